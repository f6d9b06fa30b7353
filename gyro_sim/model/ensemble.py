"""
Monte Carlo over devices: N configurations with parameter spreads through the slow model at once.

:func:`spread` draws the devices, :func:`run` feeds them all the same input samples, as N
:class:`gyro_sim.model.emulator.Emulator` instances (slow model) fed sample by sample would,
but in one compiled loop: each device's slow flow and calibration are built once, then
:func:`gyro_sim.model.slow.advance_many` steps every device through every interval.
:func:`linear_segments` builds the input segments of all samples as one array. The amplitudes
equal the emulators' bit for bit; the rate estimates are the same gains applied as arrays
(equal to round-off). Contact and over-range faults are not applied: a Monte Carlo wants the
raw estimates. The slow flow: ``docs/model.md`` section 9; costs: ``docs/performance.md``.
"""

import copy
from dataclasses import dataclass

import numpy as np

from gyro_sim.model import electronics, slow
from gyro_sim.model.inputs import linear_segments
from gyro_sim.model.jit import jit
from gyro_sim.model.params import Config, config_from_dict


def spread(config: Config, sigma: dict[str, float], n: int, seed: int = 0,
           imperfections: dict[str, float] | None = None) -> list[Config]:
    """
    Draw ``n`` devices around ``config``: device parameters relative, imperfections absolute.

    ``sigma`` maps a device parameter of the configuration file (e.g. ``q_tilt``,
    ``spring_stiffness``) to its relative standard deviation ``s``: the value times
    ``1 + s z``. ``imperfections`` maps a key of the ``imperfections`` section to its absolute
    standard deviation: the value plus ``s z``, each component of a vector drawn on its own
    (an imperfection is 0 on the nominal device, so a relative spread would not move it).
    ``z`` is standard normal (``numpy.random.default_rng(seed)``), independent per parameter,
    component and device. Only the named parameters change (a spread of ``mass`` leaves the
    inertias as given). Each device is validated like a configuration file; the drive keeps
    its setting (tuned to each device when ``frequency_hz`` is None).
    """
    base = config.to_dict()
    imperfections = imperfections or {}
    for name in sigma:
        if base['device'].get(name) is None:
            raise ValueError(f'{name!r} is not a set device parameter')
    for name in imperfections:
        if name not in base['imperfections']:
            raise ValueError(f'{name!r} is not an imperfection '
                             f'(one of {", ".join(base["imperfections"])})')
    rng = np.random.default_rng(seed)
    draws = {name: base['device'][name] * (1.0 + s * rng.standard_normal(n))
             for name, s in sigma.items()}
    offsets = {name: np.asarray(base['imperfections'][name], dtype=float)
               + s * rng.standard_normal((n, *np.shape(base['imperfections'][name])))
               for name, s in imperfections.items()}
    configs = []
    for i in range(n):
        data = copy.deepcopy(base)
        data['device'].update({name: float(v[i]) for name, v in draws.items()})
        data['imperfections'].update({name: v[i].tolist() for name, v in offsets.items()})
        configs.append(config_from_dict(data, source=f'{config.source} (device {i})'))
    return configs


@dataclass(frozen=True)
class Batch:
    """Readings of N devices at the n input times: amplitudes (rad) and rate estimates."""

    t: np.ndarray     # (n,) s
    z1: np.ndarray    # (N, n) complex: beta against the drive (axis 1)
    z2: np.ndarray    # (N, n) complex: alpha against the drive (axis 2)
    rate: np.ndarray  # (N, n, 2) rad/s, calibrated estimates of Om1, Om2


@jit
def _advance_devices(x, tau, segs, l0, l3, k, b, nl, mu_z, max_step, cache, mats, vecs, out):
    hs = cache[0]
    for d in range(x.shape[0]):
        hs[:] = np.nan  # the cached exponentials are those of the previous device's L0
        slow.advance_many(x[d], tau[d], segs[d], l0[d], l3[d], k[d], b[d], nl[d], mu_z[d],
                          max_step[d], cache, mats, vecs, out[d])


def run(configs: list[Config], t: np.ndarray, w: np.ndarray, f: np.ndarray) -> Batch:
    """
    Run every device of ``configs`` (slow model, at rest) on the same input samples.

    :param configs: the devices (e.g. from :func:`spread`)
    :param t: sample times (s), increasing; the first is the time origin and drive phase 0
    :param w: (n, 3) rates (rad/s), sensor frame
    :param f: (n, 3) specific forces (m/s^2), sensor frame
    :returns: the readings of each device at each sample
    """
    t = np.asarray(t, dtype=float)
    w = np.asarray(w, dtype=float)
    f = np.asarray(f, dtype=float)
    if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
        raise ValueError('t must be at least two increasing times')
    if w.shape != (len(t), 3) or f.shape != (len(t), 3):
        raise ValueError(f'w and f must be ({len(t)}, 3), got {w.shape} and {f.shape}')
    n_dev = len(configs)
    steppers = [slow.SlowStepper(config) for config in configs]
    gains = [electronics.calibrate(config) for config in configs]
    segs = np.stack([linear_segments(config.scaling, t, w, f) for config in configs])
    tau = np.stack([config.scaling.w_t * (t - t[0]) for config in configs])
    x = np.stack([s.initial(np.zeros(6), config.scaling.rate(w[0]),
                            config.scaling.force(f[0])[2])
                  for s, config in zip(steppers, configs)])
    states = np.empty((n_dev, len(t), 6))
    states[:, 0] = x
    flows = [s.flow for s in steppers]
    _advance_devices(x, tau, segs, np.stack([fl.l0 for fl in flows]),
                     np.stack([fl.l3 for fl in flows]), np.stack([fl.k for fl in flows]),
                     np.stack([fl.b for fl in flows]),
                     np.stack([fl.nl for fl in flows]),
                     np.array([config.coeffs.mu_z for config in configs]),
                     np.array([s.max_step for s in steppers]), slow.new_exp_cache(),
                     np.empty((2, 4, 4)), np.zeros((9, 4)), states[:, 1:])
    z2 = states[:, :, 0] + 1j * states[:, :, 1]
    z1 = states[:, :, 2] + 1j * states[:, :, 3]
    rate = np.stack([g.read(z1[d], z2[d])[0] for d, g in enumerate(gains)])
    return Batch(t=t, z1=z1, z2=z2, rate=rate)
