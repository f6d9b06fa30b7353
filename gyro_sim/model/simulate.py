"""
One front door to all three models: run an input history, get states and demodulated output.

:func:`run` returns a :class:`Run`: at the requested sample times, the SI tilt and bounce
state and the complex amplitudes ``Z_1`` (beta, axis 1) and ``Z_2`` (alpha, axis 2) that the
sense electronics see. For ``full`` and ``cubic`` the amplitudes come from demodulating the
integrated tilts (:func:`gyro_sim.model.electronics.demodulate`, averaged over each drive
period and interpolated between period ends); for ``slow`` they are the state itself and the
tilts are reconstructed from them. The models: ``docs/model.md`` sections 4, 7 and 9.
"""

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np

from gyro_sim.model import electronics, environment, integrate, slow
from gyro_sim.model.inputs import F3, Inputs, OM
from gyro_sim.model.params import Config

MODELS = ('slow', 'cubic', 'full')


@dataclass(frozen=True)
class Run:
    """Samples of one run: times (s), SI state, complex amplitudes (rad) and true rates."""

    t: np.ndarray          # (n,)
    state: np.ndarray      # (n, 6): alpha, alpha_rate, beta, beta_rate, z, z_rate (SI)
    z1: np.ndarray         # (n,) complex: beta against the drive (axis 1, rate about E1)
    z2: np.ndarray         # (n,) complex: alpha against the drive (axis 2, rate about E2)
    true_rate: np.ndarray  # (n, 3) rad/s


def _segments(config: Config, inputs: Inputs, t_end: float):
    sc = config.scaling
    edges = inputs.breakpoints(0.0, t_end)
    segs = np.array([inputs.segment(t, sc) for t in edges[:-1]])
    return sc.tau(edges), segs


def run(config: Config, inputs: Inputs, duration: float, sample_rate: float,
        model: str = 'slow', initial: np.ndarray | None = None,
        progress: Callable[[float], None] | None = None,
        slow_order: str = 'floquet') -> Run:
    """
    Simulate ``duration`` seconds and sample at ``sample_rate`` Hz, from t = 0.

    ``initial`` is the SI state (alpha, alpha_rate, beta, beta_rate, z, z_rate); zeros if
    None. ``progress`` is called with the fraction done. The configuration's vibration and
    shock act on every model (:mod:`~gyro_sim.model.environment`; the slow model's envelope
    share, :mod:`~gyro_sim.model.slow_environment`), time 0 here.
    """
    if model not in MODELS:
        raise ValueError(f'unknown model {model!r} (one of {", ".join(MODELS)})')
    environment.check_model(config, model)
    fd = np.array([config.w_d / (2 * math.pi)])
    if model == 'slow' and any(environment.psd(points, fd)[0] for _, points in
                               config.vibration.random):  # not silently left out
        raise ValueError("simulate.run carries no noise: the slow model's drive-band forcing by "
                         'vibration.random is one; run it through emulator.Emulator '
                         '(docs/vibration.md section 7)')
    if config.electronics.quadrature_nulling.enabled \
            or config.electronics.sense.rebalanced:  # not silently open loop
        raise ValueError('simulate.run carries no electronics loop: run a part with '
                         'quadrature nulling or electronics.sense.mode force_rebalance '
                         'through emulator.Emulator (docs/loops.md)')
    n = int(math.floor(duration * sample_rate + 1e-9)) + 1
    if n < 2:
        raise ValueError(f'duration {duration} s at {sample_rate} Hz gives fewer than 2 samples')
    t = np.arange(n) / sample_rate
    sc = config.scaling
    x0 = np.zeros(6) if initial is None else sc.state_from_si(initial)
    tau_edges, segs = _segments(config, inputs, t[-1])
    if model == 'slow':
        state, z1, z2 = _run_slow(config, slow_order, tau_edges, segs, sc.tau(t), x0, progress)
    else:
        state, z1, z2 = _run_fast(config, model, tau_edges, segs, sc.tau(t), x0, progress)
    return Run(t=t, state=sc.state_to_si(state), z1=z1, z2=z2,
               true_rate=inputs.angular_velocity(t))


def _run_fast(config, model, tau_edges, segs, tau, x0, progress):
    c = config.coeffs
    per = 2 * math.pi / c.nu
    fine = np.arange(0.0, tau[-1] + per / electronics.DEMOD_SAMPLES / 2,
                     per / electronics.DEMOD_SAMPLES)
    grid = np.union1d(fine, tau)
    states = integrate.solve(model, c, segs, tau_edges, x0, grid, progress=progress,
                             env=environment.pack(config), random=environment.random(config))
    on_fine = np.isin(grid, fine)
    # The demodulator averages over whole drive periods and updates at each period's end;
    # samples in between interpolate linearly (NaN before the first period has ended).
    n = electronics.DEMOD_SAMPLES
    ends = slice(n, None, n)
    theta = c.nu * fine
    za = electronics.demodulate(theta, states[on_fine, 0])[ends]
    zb = electronics.demodulate(theta, states[on_fine, 2])[ends]
    t_ends = fine[ends]
    at = np.searchsorted(grid, tau)

    def interp(z):
        if not len(t_ends):
            return np.full(len(tau), np.nan + 0j)
        out = np.interp(tau, t_ends, z.real) + 1j * np.interp(tau, t_ends, z.imag)
        out[tau < t_ends[0] - 1e-9] = np.nan
        return out

    z1, z2 = interp(zb), interp(za)
    return states[at], z1, z2


def _run_slow(config, order, tau_edges, segs, tau, x0, progress):
    c = config.coeffs
    stepper = slow.SlowStepper(config, order)
    x = stepper.initial(x0, segs[0][OM:OM + 3], segs[0][F3])
    # The output times and the input breakpoints between them: each interval has one input
    # segment. SlowStepper.run steps them in compiled chunks (about 1 % of the run each, for
    # the progress report): the states of one step call per interval, bit for bit.
    inner = tau_edges[(tau_edges > tau[0]) & (tau_edges < tau[-1])]
    edges = np.union1d(tau, inner)
    seg_of = np.clip(np.searchsorted(tau_edges, edges[:-1], side='right') - 1, 0, len(segs) - 1)
    states = np.empty((len(edges), 6))
    states[0] = x
    chunk = max(1, (len(edges) - 1) // 100)
    for start in range(0, len(edges) - 1, chunk):
        stop = min(start + chunk, len(edges) - 1)
        states[start + 1:stop + 1] = stepper.run(x, edges[start:stop + 1],
                                                 segs[seg_of[start:stop]])
        if progress is not None:
            progress(stop / (len(edges) - 1))
    out = states[np.searchsorted(edges, tau)]
    seg_index = np.clip(np.searchsorted(tau_edges, tau, side='right') - 1, 0, len(segs) - 1)
    tilts = np.empty((len(tau), 4))
    slow.reconstruct(c, np.ascontiguousarray(out[:, :4]), tau, segs, seg_index, tilts)
    state = np.column_stack([tilts, out[:, 4:]])
    z2 = out[:, 0] + 1j * out[:, 1]
    z1 = out[:, 2] + 1j * out[:, 3]
    return state, z1, z2
