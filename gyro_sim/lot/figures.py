"""
The measured figures of a batch of parts: what a test lab's datasheet states, per device.

The tests (``TESTS``), each a set of columns (``FIGURES``, SI, the unit in the metadata):

- ``rate``: the factory calibration of each part (:func:`gyro_sim.model.electronics.calibrate`,
  the full model at 1 g): the raw gains ``|G_k|``, the calibrated scale factors and
  cross-axis sensitivities (:func:`gyro_sim.model.loops.sensitivity`), the untrimmed
  zero-rate bias (what the trim removes) and the quadrature at rest, rate-equivalent (the
  part's steady readings, its loops settled: :func:`gyro_sim.model.loops.steady_reading`);
  and the 2 % settling time of a rate step about E1 from the batch record below;
- ``static``: the zero-rate output of the batch record, after settling (the trimmed bias as
  the slow model reads it), the thermomechanical rate-noise density in closed form
  (:func:`gyro_sim.model.noise.thermomechanical_rate_density`, the part's physical floor)
  and each axis' white rate-noise density with the pickoff's and IEEE ``N`` beside it
  (:func:`gyro_sim.model.noise.white_rate_density` through the part's own gain: what its
  Allan deviation shows at short times, checked against the emulated part in the tests);
- ``tumble``: the bias g-sensitivity (:func:`gyro_sim.model.electronics.tumble`), its largest;
- ``temperature``: the trimmed bias and the scale factor of the part calibrated at the
  reference temperature, read at ``reference_c -+ 25 K`` (``Config.at_temperature``, the
  loops settled there): their temperature coefficients;
- ``vibration``: the drive-band sensitivity, the rate error of a 1 g tone at the drive in its
  velocity phase on E1 (axis 1) and E2 (axis 2), the full model's steady periodic response
  with the tone (:func:`gyro_sim.lab.vibration.drive_band`, shooting: the datasheet's record
  without its transient); the shock at contact, the peak of a 0.5 ms half-sine on E3 at which
  the rim reaches the gap, from one full-model pulse response scaled linearly
  (:func:`gyro_sim.lab.vibration.contact_estimate`, a reduced procedure: within 1.4 % of the
  datasheet's bisection on the fabricated part, docs/lot.md); the rectified bias per mean square
  of the datasheet's random profile, the slow model's
  (:func:`gyro_sim.lab.vibration.slow_rectification`: its rectified terms, within 3.4 % of the
  full model's multisine on the fabricated part).

The dynamic parts are one compiled run per batch (:func:`gyro_sim.model.ensemble.run`: every
device through the slow model at once). A device's figures depend on it alone, not on the
batch it ran in. Datasheet procedures of their own (``gyro_sim.lab``) can replace these.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gyro_sim.lab import vibration
from gyro_sim.lab.options import FULL
from gyro_sim.model import electronics, ensemble, loops, noise
from gyro_sim.model.params import Config, STANDARD_GRAVITY

TESTS = ('static', 'rate', 'tumble', 'temperature', 'vibration')

#: The batch record, 1 kHz: at rest until ``STEP_TIME`` (the static window is the last
#: ``STATIC_WINDOW`` of it, after ten rotor time constants 2Q/w_t), then ``STEP_RATE`` about E1.
SAMPLE_RATE = 1000.0
STEP_TIME = 0.2
STATIC_WINDOW = 0.05
STEP_RATE = 1.0
RECORD_END = 0.35
#: Settling band of the step: a fraction of the step.
SETTLING_BAND = 0.02
#: Temperatures of the temperature test, relative to the calibration temperature (K).
TEMPERATURE_OFFSETS = (-25.0, 25.0)


@dataclass(frozen=True)
class Figure:
    """One measured column: its name, SI unit, test and meaning."""

    name: str
    unit: str
    test: str
    description: str


def _per_axis(name: str, unit: str, test: str, description: str) -> list[Figure]:
    return [Figure(f'{name}_{k}', unit, test, description.format(k=k)) for k in (1, 2)]


FIGURES: tuple[Figure, ...] = tuple(
    _per_axis('gain', 'rad/(rad/s)', 'rate', '|G_{k}|, raw tilt amplitude per rate of axis {k}')
    + _per_axis('scale_factor', '1', 'rate', 'calibrated reading of axis {k} per its rate')
    + [Figure('cross_axis_12', '1', 'rate', 'reading of axis 1 per rate about E2'),
       Figure('cross_axis_21', '1', 'rate', 'reading of axis 2 per rate about E1')]
    + _per_axis('bias_raw', 'rad/s', 'rate', 'untrimmed zero-rate bias of axis {k} at 1 g '
                '(the factory trim)')
    + _per_axis('quadrature_rate', 'rad/s', 'rate', 'quadrature at rest of axis {k}, '
                'rate-equivalent (rad / |G_{k}|)')
    + [Figure('settling_time_1', 's', 'rate', f'2 % settling of axis 1 after a {STEP_RATE:g} '
              'rad/s step about E1 (slow model)')]
    + _per_axis('bias_static', 'rad/s', 'static', 'mean trimmed zero-rate output of axis {k} '
                'at rest (slow model)')
    + [Figure('noise_thermomechanical', 'rad/s/sqrt(Hz)', 'static', 'thermomechanical rate-'
              'noise density, one-sided, per axis (closed form)')]
    + _per_axis('noise_density', 'rad/s/sqrt(Hz)', 'static', 'white rate-noise density of '
                'axis {k}, one-sided: thermomechanical, pickoff and N (closed form)')
    + [Figure(f'g_sensitivity_{k}_e{j}', 'rad/s/(m/s^2)', 'tumble',
              f'bias of axis {k} per specific force along E{j}')
       for k in (1, 2) for j in (1, 2, 3)]
    + [Figure('g_sensitivity_max', 'rad/s/(m/s^2)', 'tumble', 'largest |g-sensitivity|')]
    + _per_axis('bias_tc', 'rad/s/K', 'temperature', 'trimmed bias of axis {k} per kelvin')
    + _per_axis('scale_factor_tc', '1/K', 'temperature', 'scale factor of axis {k} per kelvin')
    + _per_axis('drive_band', 'rad/s/(m/s^2)', 'vibration', 'rate error of axis {k} per '
                'specific force of a tone at the drive along E{k}, velocity phase (full model, '
                'steady)')
    + [Figure('shock_contact', 'm/s^2', 'vibration', f'peak of a {FULL.shock_duration_ms:g} ms '
              'half-sine on E3 at which the rim reaches the gap (full model, one pulse scaled '
              'linearly)')]
    + _per_axis('rectification', 'rad/s/(m/s^2)^2', 'vibration', 'rectified bias of axis {k} '
                "per mean square of the datasheet's random profile on E1-E3 (slow model)"))


def figures_of(tests: Sequence[str]) -> list[Figure]:
    """Return the figures the tests measure, in ``FIGURES`` order."""
    unknown = sorted(set(tests) - set(TESTS))
    if unknown:
        raise ValueError(f'unknown test {unknown[0]!r} (known: {", ".join(TESTS)})')
    return [f for f in FIGURES if f.test in tests]


def _rate(config: Config) -> dict[str, float]:
    part = electronics.calibrate(config)
    s = loops.sensitivity(config, part)
    rest = loops.steady_reading(config, part)  # the part as it runs: its loops settled
    raw = rest.rates + loops.trim(config, part)
    gain = np.abs([part.g1, part.g2])
    return {'gain_1': gain[0], 'gain_2': gain[1],
            'scale_factor_1': s[0, 0], 'scale_factor_2': s[1, 1],
            'cross_axis_12': s[0, 1], 'cross_axis_21': s[1, 0],
            'bias_raw_1': raw[0], 'bias_raw_2': raw[1],
            'quadrature_rate_1': rest.quadrature[0] / gain[0],
            'quadrature_rate_2': rest.quadrature[1] / gain[1]}


def _static(config: Config) -> dict[str, float]:
    part = electronics.calibrate(config)  # shared with the rate test's (cached)
    return {'noise_thermomechanical': noise.thermomechanical_rate_density(config),
            'noise_density_1': noise.white_rate_density(config, abs(part.g1)),
            'noise_density_2': noise.white_rate_density(config, abs(part.g2))}


def _tumble(config: Config) -> dict[str, float]:
    per_g = electronics.tumble(config).bias_per_g  # (sensed axis, direction of g)
    out = {f'g_sensitivity_{k + 1}_e{j + 1}': per_g[k, j] for k in range(2) for j in range(3)}
    out['g_sensitivity_max'] = np.abs(per_g).max()
    return out


def _temperature(config: Config) -> dict[str, float]:
    """TCs of the part calibrated at T0: ``(x(T0 + 25) - x(T0 - 25)) / 50 K``."""
    part = electronics.calibrate(config.reference())
    reference = config.temperature.reference_c
    bias, scale = [], []
    for offset in TEMPERATURE_OFFSETS:
        hot = config.at_temperature(reference + offset)  # its loops settle there
        bias.append(loops.steady_reading(hot, part).rates)
        scale.append(np.diag(loops.sensitivity(hot, part)))
    span = TEMPERATURE_OFFSETS[1] - TEMPERATURE_OFFSETS[0]
    bias_tc, scale_tc = (bias[1] - bias[0]) / span, (scale[1] - scale[0]) / span
    return {'bias_tc_1': bias_tc[0], 'bias_tc_2': bias_tc[1],
            'scale_factor_tc_1': scale_tc[0], 'scale_factor_tc_2': scale_tc[1]}


def _vibration(config: Config) -> dict[str, float]:
    band = vibration.drive_band(config, axes=('E1', 'E2'))
    profile = FULL.rectification_profile
    vre = vibration.slow_rectification(config, profile) / vibration.profile_mean_square(profile)
    return {'drive_band_1': band[0, 0], 'drive_band_2': band[1, 1],
            'shock_contact': STANDARD_GRAVITY * vibration.contact_estimate(
                config, FULL.shock_duration_ms),
            'rectification_1': vre[0], 'rectification_2': vre[1]}


def record_inputs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the batch record's samples ``(t, w, f)``: rest at 1 g, then a step about E1."""
    t = np.arange(round(RECORD_END * SAMPLE_RATE) + 1) / SAMPLE_RATE
    w = np.zeros((len(t), 3))
    w[t >= STEP_TIME, 0] = STEP_RATE
    f = np.tile((0.0, 0.0, STANDARD_GRAVITY), (len(t), 1))
    return t, w, f


def settling_time(t: np.ndarray, reading: np.ndarray, start: float, final: float,
                  band: float) -> float:
    """
    Time after ``start`` when ``reading`` enters ``final +- band`` for good (s).

    Linear interpolation between the last sample outside the band and the next one; NaN if
    the last sample is still outside.
    """
    after = t >= start
    tt, x = t[after], reading[after]
    outside = np.flatnonzero(np.abs(x - final) > band)
    if len(outside) == 0:
        return 0.0
    i = outside[-1]
    if i == len(x) - 1:
        return float('nan')
    e0, e1 = abs(x[i] - final) - band, abs(x[i + 1] - final) - band  # > 0, <= 0
    return float(tt[i] + (tt[i + 1] - tt[i]) * e0 / (e0 - e1) - start)


def _record(configs: list[Config]) -> dict[str, np.ndarray]:
    t, w, f = record_inputs()
    # the parts' deterministic response, on purpose: without their noise and readout chain
    # (the noise has its own columns; a lot compares the mechanics of its parts)
    rate = ensemble.run([config.mechanics() for config in configs], t, w, f).rate  # (N, n, 2)
    static = (t >= STEP_TIME - STATIC_WINDOW) & (t < STEP_TIME)
    bias = rate[:, static].mean(axis=1)
    final = rate[:, t >= RECORD_END - STATIC_WINDOW, 0].mean(axis=1)
    return {'bias_static_1': bias[:, 0], 'bias_static_2': bias[:, 1],
            'settling_time_1': np.array([
                settling_time(t, r[:, 0], STEP_TIME, final[d], SETTLING_BAND * STEP_RATE)
                for d, r in enumerate(rate)])}


def measure(configs: list[Config], tests: Sequence[str]) -> dict[str, np.ndarray]:
    """
    Measure every figure of ``tests`` on each device of a batch: column name -> (N,) array.

    The per-device procedures run device by device; the record (static, rate) once for the
    batch. The columns are those of :func:`figures_of`, in its order.
    """
    columns: dict[str, list[float] | np.ndarray] = {}
    per_device = [fn for test, fn in (('static', _static), ('rate', _rate), ('tumble', _tumble),
                                      ('temperature', _temperature),
                                      ('vibration', _vibration)) if test in tests]
    for config in configs:
        for fn in per_device:
            for name, value in fn(config).items():
                columns.setdefault(name, []).append(float(value))
    if 'static' in tests or 'rate' in tests:
        columns.update(_record(configs))
    return {f.name: np.asarray(columns[f.name], dtype=float) for f in figures_of(tests)}
