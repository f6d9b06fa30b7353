"""
The live gyroscope: input samples in, one sensor sample out per input (ROS-free).

:class:`Emulator` is what ``gyro_node`` and an offline replay run: each call of
:meth:`Emulator.update` with a time-stamped substrate rate and specific force (SI, sensor
frame) advances the model from the previous sample, both inputs linear in between (the
segments of :func:`gyro_sim.model.inputs.linear_segment`, as offline), and returns a
:class:`Reading`: rate estimates, in-phase and quadrature amplitudes, tilts, the true rate and
the faults (:data:`FAULTS`: ``contact`` when the rim reaches the gap, ``over range`` beyond
``rate_range``). The slow model's state is the demodulated amplitude itself; the full and
cubic models are integrated on the demodulation grid and demodulated causally, over whole
drive periods. The part's noise and readout chain (filter, range, LSB) come from
:mod:`~gyro_sim.model.noise` and :mod:`~gyro_sim.model.readout_chain`; a temperature input
re-derives the part (:mod:`~gyro_sim.model.temperature`). How the models, the demodulation
and the faults are handled: ``docs/model.md`` section 10; the noise: ``docs/noise.md``.
"""

import math
from typing import NamedTuple

import numpy as np

from gyro_sim.model import (
    coeffs,
    electronics,
    integrate,
    noise,
    readout_chain,
    rng,
    slow,
    temperature,
)
from gyro_sim.model.inputs import linear_segment, linear_segments, TAU0
from gyro_sim.model.jit import jit
from gyro_sim.model.params import Config
from gyro_sim.model.simulate import MODELS

# Layout of a reading's buffer, whose slices are the arrays of a Reading: the rate estimates
# and the in-phase and quadrature amplitudes per sensed axis, the tilts and bounce, the input.
RATE = 0          # rate 1, rate 2 (rad/s)
IN_PHASE = 2      # in-phase 1, 2 (rad)
QUADRATURE = 4    # quadrature 1, 2 (rad)
TILT = 6          # alpha, beta (rad), z (m)
TRUE_RATE = 9     # the input rate (rad/s), 3
READING_SIZE = 12

# Layout of the packed part (Emulator._packed), what the noisy slow kernel reads of the part at
# its temperature, in one argument: these scalars, then the fields of :func:`part_views`.
S_MAX_STEP = 0    # the slow flow's largest step (tau)
S_W_T = 1         # w_t (rad/s): tau per second
S_CONTACT = 2     # gap / radius
S_RADIUS = 3      # m
S_RANGE = 4       # rate range (rad/s)
S_LSB = 5         # resolution (rad/s; 0: none)
S_FLICKER = 6     # bias-instability processes per axis
S_ORDER = 7       # readout filter order (0: none)
S_SIZE = 8


@jit(inline=True)
def part_views(buf):
    """
    Return ``(scalars, c, l0, l3, k, b, nl, readout, noise)`` of a packed part (``S_*``).

    The scalars, the :class:`~gyro_sim.model.coeffs.Coeffs`, the slow flow's matrices, the
    packed readout (:mod:`~gyro_sim.model.electronics`) and the packed noise
    (:func:`noise.noise_views`' buffer): views, but the Coeffs.
    """
    o1 = S_SIZE
    o2 = o1 + coeffs.SIZE
    o3 = o2 + 16
    o4 = o3 + 16
    o5 = o4 + 12
    o6 = o5 + 8
    o7 = o6 + slow.NL_SIZE
    o8 = o7 + electronics.R_SIZE
    return (buf[:o1], coeffs.unpack(buf[o1:o2]), buf[o2:o3].reshape((4, 4)),
            buf[o3:o4].reshape((4, 4)), buf[o4:o5].reshape((4, 3)), buf[o5:o6].reshape((4, 2)),
            buf[o6:o7], buf[o7:o8], buf[o8:])


@jit
def _advance_demodulated(model, x, tau0, tau1, seg, c, k_last, h, ring, z, steps_per_period,
                         rk_a, rk_b, rk_c, noise_p, kick_chol, pickoff_std, scratch, chain_on,
                         readout, period_s, noisy, views):
    """
    Integrate ``x`` to ``tau1``, demodulating alpha and beta at each grid point ``k h``.

    The products ``2 x e^(i nu k h)`` of the current period go into ``ring`` (2 x n, n points
    a period); at each period's end ``z`` gets their means, ``(Z_alpha, Z_beta)``. One call
    per input. Returns the index of the last grid point reached. Noise, keyed by the grid
    point: Brownian kicks (:func:`noise.kick`) and the pickoff's samples (std
    ``pickoff_std``) on the tilts the demodulator reads. With ``chain_on`` each period's
    amplitudes step the readout chain (:func:`_chain_read`, the arguments after it).
    """
    n = ring.shape[1]
    k = np.empty((rk_b.shape[0], 6))
    y = np.empty(6)
    k1 = int(math.floor(tau1 / h + 1e-9))
    tau = tau0
    seed = int(noise_p[noise.P_SEED])
    for point in range(k_last + 1, k1 + 1):
        # the last point may lie up to 1e-9 h past tau1 (the tolerance above): taken at tau1
        target = min(point * h, tau1)
        if target > tau:
            integrate.advance(model, x, tau, target, seg, c, steps_per_period, rk_a, rk_b,
                              rk_c, k, y)
            tau = target
        if noise_p[noise.P_BROWNIAN] != 0.0:
            noise.kick(x, h, kick_chol, seed, point, scratch)
        ref = 2.0 * np.exp(1j * (c.nu * point * h))
        if pickoff_std != 0.0:
            rng.normals(seed, rng.PICKOFF, point, scratch[:2])
            ring[0, point % n] = (x[0] + pickoff_std * scratch[0]) * ref
            ring[1, point % n] = (x[2] + pickoff_std * scratch[1]) * ref
        else:
            ring[0, point % n] = x[0] * ref
            ring[1, point % n] = x[2] * ref
        if point % n == 0:
            z[0] = ring[0].sum() / n
            z[1] = ring[1].sum() / n
            if chain_on and z[0] == z[0]:
                _chain_read(z[1], z[0], readout, period_s, seed, point // n, 0, noisy, views,
                            scratch)
    if tau1 > tau:
        integrate.advance(model, x, tau, tau1, seg, c, steps_per_period, rk_a, rk_b, rk_c, k, y)
    return k1


@jit
def _outputs(alpha, beta, zeta, z_beta, z_alpha, readout, contact, radius, rate_range, out):
    """
    Sensor outputs of tilts and amplitudes into ``out[:TRUE_RATE]``; return the fault code.

    ``out``: the reading buffer (``RATE``, ``IN_PHASE``, ``QUADRATURE``, ``TILT``). Axis 1
    reads ``Z_beta``, axis 2 ``Z_alpha``, through the part's readout
    (:func:`electronics.read`). Faults: 1 contact (the rim at the gap: tilts and bounce
    saturate there), 2 over range (rates clipped to ``rate_range``), 3 both.
    """
    r1, r2, p1, p2 = electronics.read(z_beta, z_alpha, readout)
    return _faults(alpha, beta, zeta, r1, r2, p1, p2, contact, radius, rate_range, out)


@jit
def _faults(alpha, beta, zeta, r1, r2, p1, p2, contact, radius, rate_range, out):
    """Check and saturate as :func:`_outputs` does, on readings ``r1, r2, p1, p2``."""
    faults = 0
    rim = math.hypot(alpha, beta)
    if abs(zeta) + rim >= contact:
        faults += 1
        scale = max(contact - abs(zeta), 0.0) / rim if rim > 0 else 0.0
        alpha, beta = alpha * min(scale, 1.0), beta * min(scale, 1.0)
        zeta = math.copysign(min(abs(zeta), contact), zeta)
    if max(abs(r1), abs(r2)) > rate_range:
        faults += 2
        r1 = min(max(r1, -rate_range), rate_range)
        r2 = min(max(r2, -rate_range), rate_range)
    out[RATE], out[RATE + 1] = r1, r2
    out[IN_PHASE], out[IN_PHASE + 1] = p1.real, p2.real
    out[QUADRATURE], out[QUADRATURE + 1] = p1.imag, p2.imag
    out[TILT], out[TILT + 1], out[TILT + 2] = alpha, beta, zeta * radius
    return faults


@jit
def _slow_outputs(c, s, seg, tilts, readout, contact, radius, rate_range, out):
    """:func:`_outputs` of slow state ``s``, its tilts reconstructed at the segment's start."""
    slow.tilt_signals(c, s, seg[TAU0], seg, tilts)
    return _outputs(tilts[0], tilts[2], s[4], complex(s[2], s[3]), complex(s[0], s[1]),
                    readout, contact, radius, rate_range, out)


@jit(inline=True)
def _chain_read(z_beta, z_alpha, readout, h, seed, index, sub, noisy, views, z):
    """Step the readout chain (:func:`readout_chain.step`) to the readings of amplitudes."""
    r1, r2, p1, p2 = electronics.read(z_beta, z_alpha, readout)
    u1 = np.empty(6)
    u1[0], u1[1], u1[2], u1[3], u1[4], u1[5] = r1, r2, p1.real, p1.imag, p2.real, p2.imag
    readout_chain.step(u1, h, seed, index, sub, noisy, views, z)


@jit(inline=True)
def _slow_interval(x, tau0, tau1, seg, l0, l3, k, b, nl, mu_z, max_step, cache, mats, vecs, p,
                   diffusion, stationary, noise_mats, z, w_t, index, chain_on, readout, noisy,
                   views):
    """
    Advance the slow flow over one interval with its noise, step by step (slow.advance).

    After each internal step the Brownian increment (:func:`noise.slow_brownian`, its factor
    :func:`noise.brownian_factor` once for the interval's equal steps) and, with
    ``chain_on``, a step of the readout chain on the amplitudes reached: the chain sees the
    rotor at the flow's own pace (at most 8 drive periods), whatever the input rate.
    ``views``: the chain (:func:`readout_chain.chain_views`).
    """
    n_steps = max(1, int(math.ceil((tau1 - tau0) / max_step - 1e-9)))
    h = (tau1 - tau0) / n_steps
    seed = int(p[noise.P_SEED])
    brownian = p[noise.P_BROWNIAN] != 0.0
    chol = noise_mats[2]
    if brownian:  # the steps' increments share one factor (one h)
        chol = noise.brownian_factor(slow._exponentials(l0, h, cache, mats)[1], h, p,
                                     diffusion, stationary, noise_mats)
    for j in range(n_steps):
        # the steps of slow.advance, one at a time: the same arithmetic
        slow.lawson_steps(x, tau0 + j * h, h, 1, seg, l0, l3, k, b, nl, mu_z, cache, mats,
                          vecs)
        if brownian:
            noise.slow_brownian(x, chol, h, p, nl[slow.NL_WB2], mu_z, index, j, z)
        if chain_on:
            _chain_read(complex(x[2], x[3]), complex(x[0], x[1]), readout, h / w_t, seed,
                        index, j, noisy, views, z)


@jit
def _slow_noisy_update(part, x, tau0, tau1, seg, cache, mats, vecs, bias, noise_mats, z, chain,
                       tilts, index, dt, out):
    """
    Run one input of the noisy slow model in one call (the calls cost more than the work).

    :func:`_slow_interval`, the bias processes, the tilts at the interval's end and
    :func:`_chain_finish`: the steps the emulator would otherwise take one call each. The
    part's constants come packed (``part``: :func:`part_views`): numba's dispatch costs
    about 0.1 us an argument, 2 us for a NamedTuple of floats.
    """
    sc, c, l0, l3, k, b, nl, readout, noise_buf = part_views(part)
    n_flicker = int(sc[S_FLICKER])
    p, diffusion, stationary, flicker_tau, flicker_sigma = noise.noise_views(noise_buf,
                                                                             n_flicker)
    noisy = p[noise.P_WHITE] != 0.0
    views = readout_chain.chain_views(chain, int(sc[S_ORDER]))
    _slow_interval(x, tau0, tau1, seg, l0, l3, k, b, nl, c.mu_z, sc[S_MAX_STEP], cache,
                   mats, vecs, p, diffusion, stationary, noise_mats, z, sc[S_W_T], index, True,
                   readout, noisy, views)
    noise.advance_bias(bias, dt, p, flicker_tau, flicker_sigma, index, z)
    slow.tilt_signals(c, x, tau1, seg, tilts)
    y = _filtered(views, noisy, dt, int(p[noise.P_SEED]), index, z)
    return _chain_finish(tilts[0], tilts[2], x[4], y, bias, n_flicker, sc[S_CONTACT],
                         sc[S_RADIUS], sc[S_RANGE], sc[S_LSB], out)


@jit(inline=True)
def _filtered(views, noisy, dt, seed, index, z):
    """
    Return the chain's readings at an input ``dt`` s after the last (interval ``index``).

    The filter's output; without a filter the readings plus the white noise averaged over
    the interval (:func:`readout_chain.averaged_noise`).
    """
    y = views[9]
    if views[0].shape[0] == 0 and noisy and index > 0:
        y = y.copy()
        readout_chain.averaged_noise(y, views[4], dt, seed, index, z)
    return y


@jit(inline=True)
def _chain_finish(alpha, beta, zeta, y, bias, n_flicker, contact, radius, rate_range,
                  resolution, out):
    """
    :func:`_outputs` of the chain's filtered readings ``y``: bias processes, range, LSB.

    The rate biases (:func:`noise.bias_sum`) add to the filtered rates, then the faults and
    saturation of :func:`_faults`, then the rates round to ``resolution`` (0: none) with the
    remainder carried to the next sample (``bias``' last two fields), as a delta-angle output
    does: the output's integral stays within half an LSB of the exact one, which is what
    gives quantization its Allan slope of -1.
    """
    faults = _faults(alpha, beta, zeta, y[0] + noise.bias_sum(bias, 0, n_flicker),
                     y[1] + noise.bias_sum(bias, 1, n_flicker), complex(y[2], y[3]),
                     complex(y[4], y[5]), contact, radius, rate_range, out)
    if resolution != 0.0:
        carry = noise.B_FLICKER + 2 * n_flicker
        for axis in range(2):
            exact = out[RATE + axis] + bias[carry + axis]
            out[RATE + axis] = round(exact / resolution) * resolution
            bias[carry + axis] = exact - out[RATE + axis]
    return faults


@jit
def _slow_run(part, x, taus, segs, nows, cache, mats, vecs, bias, noise_mats, z, chain, tilts,
              index, dts, chain_on, values, faults):
    """
    :meth:`Emulator.update` of the slow model over many inputs in one call: row ``i``.

    Input ``i`` ends the interval of segment ``segs[i]`` at ``taus[i]``: with the chain
    (``chain_on``) :func:`_slow_noisy_update` (interval ``index + i``), without it the slow
    step and :func:`_slow_outputs` under ``nows[i]``, the segment at the input. The same
    calls as one update each, so the same bits; ``values``, ``faults``: the readings.
    """
    sc, c, l0, l3, k, b, nl, readout, _ = part_views(part)
    for i in range(segs.shape[0]):
        out = values[i]
        if chain_on:
            faults[i] = _slow_noisy_update(part, x, segs[i, TAU0], taus[i], segs[i], cache,
                                           mats, vecs, bias, noise_mats, z, chain, tilts,
                                           index + i, dts[i], out)
        else:
            slow.advance(x, segs[i, TAU0], taus[i], segs[i], l0, l3, k, b, nl, c.mu_z,
                         sc[S_MAX_STEP], cache, mats, vecs)
            faults[i] = _slow_outputs(c, x, nows[i], tilts, readout, sc[S_CONTACT],
                                      sc[S_RADIUS], sc[S_RANGE], out)


#: Temperature change (K) below which the emulated part is not re-derived: 6e-7 of the
#: stiffness at the default coefficient, far below the tilt resonance's half-width.
TEMPERATURE_QUANTUM = 0.01

#: Fault names by :func:`_outputs`'s code.
FAULTS = ((), ('contact',), ('over range',), ('contact', 'over range'))


class Reading(NamedTuple):
    """One sensor sample (SI); the arrays are read-only views of one buffer."""

    t: float                  # s, the input time it represents
    rate: np.ndarray          # (2,) rad/s, estimates of Om1, Om2 (saturated on a fault)
    in_phase: np.ndarray      # (2,) rad
    quadrature: np.ndarray    # (2,) rad
    tilt: np.ndarray          # (3,) alpha (rad), beta (rad), z (m)
    true_rate: np.ndarray     # (3,) rad/s, the input
    faults: tuple[str, ...]   # () when healthy, else 'contact' and/or 'over range'

    @property
    def rate_error(self) -> np.ndarray:
        """Estimate minus truth for the two sensed axes (rad/s)."""
        return self.rate - self.true_rate[:2]


class Readings(NamedTuple):
    """Sensor samples of a run as arrays (SI): row i is what the i-th update returns."""

    t: np.ndarray            # (n,) s
    rate: np.ndarray         # (n, 2) rad/s
    in_phase: np.ndarray     # (n, 2) rad
    quadrature: np.ndarray   # (n, 2) rad
    tilt: np.ndarray         # (n, 3) alpha (rad), beta (rad), z (m)
    true_rate: np.ndarray    # (n, 3) rad/s
    faults: np.ndarray       # (n,) codes: ``FAULTS[code]`` names them


class Emulator:
    """A gyroscope driven by input samples; see the module docstring."""

    def __init__(self, config: Config, model: str = 'slow', rate_range: float = math.inf,
                 initial: np.ndarray | None = None):
        if model not in MODELS:
            raise ValueError(f'unknown model {model!r} (one of {", ".join(MODELS)})')
        self.config = config
        self.model = model
        self.rate_range = rate_range
        # the factory calibration is the one made at the reference temperature; the set-ups
        # do not depend on the noise (so a Monte Carlo over seeds shares them)
        self.gains = electronics.calibrate(config.mechanics().reference())
        self._readout = self.gains.packed
        self._sc = config.scaling
        self._c = config.coeffs
        self._part = config  # the part at its temperature now
        self._x0 = np.zeros(6) if initial is None else self._sc.state_from_si(initial)
        self._contact = config.device.gap / config.device.radius
        self._radius = config.device.radius
        if model == 'slow':
            self._slow = slow.SlowStepper(config.mechanics())
            self._base_flow = self._slow.flow  # Floquet at the start temperature
        self._noise = noise.noise_model(config, self._slow.flow.l0 if model == 'slow' else None)
        self._variances: dict[float, tuple[float, float]] = {}
        self._chain = self._new_chain()
        self._bias = noise.initial_bias(self._noise)  # the bias processes' state
        # Per-sample arithmetic on Python floats (the same IEEE operations as numpy's, without
        # its per-call overhead, which would cost more than the slow model's step).
        self._last = None  # (t, w, f) of the previous sample, w and f as lists of floats
        self._slopes = ([0.0] * 3, [0.0] * 3)  # input slopes over the last interval
        self._tilts = np.empty(4)
        self._t0 = 0.0
        self._x = None
        self._index = 0  # input intervals so far: the noise's counter
        self._dt = 0.0  # the last interval (s)
        self._scratch = np.zeros((3, 4, 4))
        self._z = np.zeros(max(8, 6 * (config.readout.filter_order + 1),
                               2 * (self._noise.flicker_sigma.size + 1)))
        # the kernels' chain arguments when there is no chain: an empty one of the same types
        # (_chain_args, _run_slow)
        self._no_chain = readout_chain.new_chain(config.mechanics(), np.zeros((6, 6)))
        self._packed = self._pack()

    def _new_chain(self) -> readout_chain.Chain | None:
        """Return the readout chain, None when it would change nothing (no filter or noise)."""
        config, p = self.config, self._noise.packed
        if config.readout.bandwidth_hz is None and not p[noise.P_WHITE] \
                and not self._noise.flicker_sigma.size and not p[noise.P_RRW] \
                and not p[noise.P_TURN_ON] and not config.readout.resolution:
            return None
        psd = np.zeros((readout_chain.CHANNELS, readout_chain.CHANNELS))
        if self.model == 'slow' and config.noise.pickoff:
            # white pickoff noise on each demodulated amplitude component (two-sided PSD
            # sigma^2), through the part's linear readout
            lin = self._readout_matrix()
            psd += config.noise.pickoff**2 * lin @ lin.T
        psd[0, 0] += config.noise.rate_white**2
        psd[1, 1] += config.noise.rate_white**2
        return readout_chain.new_chain(config, psd)

    def _chain_args(self) -> tuple:
        """Return the kernels' chain arguments ``(noisy, views)``, an empty chain's without one."""
        if self._chain is None:
            return False, self._no_chain.views
        return bool(self._noise.packed[noise.P_WHITE]), self._chain.views

    def _pack(self) -> np.ndarray | None:
        """Return the part at its temperature as :func:`part_views` reads it (slow model)."""
        if self.model != 'slow':
            return None
        flow = self._slow.flow
        scalars = np.zeros(S_SIZE)
        scalars[S_MAX_STEP], scalars[S_W_T] = self._slow.max_step, self._sc.w_t
        scalars[S_CONTACT], scalars[S_RADIUS], scalars[S_RANGE] = \
            self._contact, self._radius, self.rate_range
        scalars[S_LSB] = self.config.readout.resolution
        scalars[S_FLICKER] = self._noise.flicker_sigma.size
        scalars[S_ORDER] = 0 if self._chain is None else self._chain.order
        return np.concatenate([scalars, np.array(self._c, dtype=float), flow.l0.ravel(),
                               flow.l3.ravel(), flow.k.ravel(), flow.b.ravel(), flow.nl,
                               self._readout, self._noise.buf])

    def _readout_matrix(self) -> np.ndarray:
        """Return the readout's linear part: (rates, amplitudes) per amplitude component."""
        basis = [(1, 0), (1j, 0), (0, 1), (0, 1j)]
        zero = np.array(self._read(0j, 0j))
        return np.column_stack([np.array(self._read(complex(a), complex(b))) - zero
                                for a, b in basis])

    def _read(self, z_beta: complex, z_alpha: complex) -> tuple[float, ...]:
        r1, r2, p1, p2 = electronics.read(z_beta, z_alpha, self._readout)
        return r1, r2, p1.real, p1.imag, p2.real, p2.imag

    def rate_variance(self, sample_rate_hz: float) -> np.ndarray:
        """
        Variance (rad^2/s^2) of each rate reading's noise at ``sample_rate_hz`` (REP 145).

        White terms (IEEE ``N``, pickoff) over the filter's noise bandwidth, or averaged over
        a sample without a filter; the Brownian noise from the slow flow's stationary
        covariance without a filter (the rotor's ringing dominates it), as white at its
        closed-form density over the filter's noise bandwidth with one; plus the turn-on and
        bias-instability variances. The rate random walk has none (it is not stationary).
        """
        config = self.config
        bandwidth = readout_chain.noise_bandwidth(config)
        band = sample_rate_hz / 2 if bandwidth is None else bandwidth
        exact = config.noise.thermomechanical and bandwidth is None and self.model == 'slow'
        # the white part; without a filter the Brownian noise is the rotor's, not white
        part = self._part.with_noise(thermomechanical=False) if exact else self._part
        variance = np.array([noise.white_rate_density(part, abs(g))**2 * band
                             for g in (self.gains.g1, self.gains.g2)])
        if exact:
            lin = self._readout_matrix()[:2]
            variance = variance + np.einsum('ij,jk,ik->i', lin, self._noise.tilt_stationary,
                                            lin)
        return variance + config.noise.turn_on_bias**2 + np.sum(self._noise.flicker_sigma**2)

    def noise_variance(self, interval_s: float | None) -> tuple[float, float]:
        """
        :meth:`rate_variance` for outputs ``interval_s`` apart (None: the first output).

        Zero without noise; cached by the rate to three digits (stamps jitter).
        """
        if not self._noise.any:
            return 0.0, 0.0
        rate = float(f'{1.0 / interval_s:.3g}') if interval_s else 1000.0
        if rate not in self._variances:
            self._variances[rate] = tuple(float(v) for v in self.rate_variance(rate))
        return self._variances[rate]

    def diagnostics(self) -> dict[str, float]:
        """Return the readout's figures: filter bandwidth and group delay, noise on or off."""
        return {'bandwidth (Hz)': self.config.readout.bandwidth_hz or math.inf,
                'group delay (s)': readout_chain.group_delay(self.config),
                'noise': float(self._noise.any)}

    @property
    def started(self) -> bool:
        """Whether a first sample has set the time origin."""
        return self._last is not None

    def update(self, t: float, w: np.ndarray, f: np.ndarray,
               temperature_c: float | None = None) -> Reading:
        """
        Advance to time ``t`` (s) with rate ``w`` (rad/s) and specific force ``f`` (m/s^2).

        The first call sets the time origin and the drive phase 0. Pass ``t`` from a nearby
        origin (e.g. seconds since the first stamp, from integer nanoseconds): a float of
        epoch seconds has a 0.2 us resolution, a visible drive phase at tens of kHz.
        ``temperature_c`` (deg C, None: unchanged) holds from ``t`` on; the part is re-derived
        when it moves by ``TEMPERATURE_QUANTUM`` or more.
        """
        w = np.asarray(w, dtype=float).tolist()
        f = np.asarray(f, dtype=float).tolist()
        if self._last is None:
            self._start(t, np.array(w), f[2])
        else:
            t_prev, w_prev, f_prev = self._last
            if not t > t_prev:
                raise ValueError(f'time {t!r} does not follow {t_prev!r}')
            dt = self._dt = t - t_prev
            self._slopes = ([(a - b) / dt for a, b in zip(w, w_prev)],
                            [(a - b) / dt for a, b in zip(f, f_prev)])
            seg = linear_segment(self._sc, t_prev - self._t0, w_prev, self._slopes[0],
                                 f_prev, self._slopes[1])
            self._index += 1
            if self.model == 'slow' and self._chain is not None and (
                    temperature_c is None
                    or abs(temperature_c - self.temperature_c) < TEMPERATURE_QUANTUM):
                self._last = (t, w, f)
                return self._slow_noisy(seg, t, w, f, dt)
            self._advance(seg, seg[TAU0], self._sc.w_t * (t - self._t0))
            if self._chain is not None:
                p = self._noise
                noise.advance_bias(self._bias, dt, p.packed, p.flicker_tau, p.flicker_sigma,
                                   self._index, self._z)
        if temperature_c is not None \
                and abs(temperature_c - self.temperature_c) >= TEMPERATURE_QUANTUM:
            self._set_temperature(t, float(temperature_c))
        self._last = (t, w, f)
        return self._reading(t, w, f)

    def _slow_noisy(self, seg: np.ndarray, t: float, w: list[float], f: list[float],
                    dt: float) -> Reading:
        """:meth:`update` of the slow model with a readout chain, in one kernel call."""
        st = self._slow
        values = np.empty(READING_SIZE)
        faults = _slow_noisy_update(
            self._packed, self._x, seg[TAU0], self._sc.w_t * (t - self._t0), seg, st._cache,
            st._mats, st._vecs, self._bias, self._scratch, self._z, self._chain.buf,
            self._tilts, self._index, dt, values)
        return self._finish(t, w, values, faults)

    def _finish(self, t: float, w: list[float], values: np.ndarray, faults: int) -> Reading:
        values[TRUE_RATE:] = w
        values.flags.writeable = False
        return Reading(t=t, rate=values[RATE:IN_PHASE], in_phase=values[IN_PHASE:QUADRATURE],
                       quadrature=values[QUADRATURE:TILT], tilt=values[TILT:TRUE_RATE],
                       true_rate=values[TRUE_RATE:], faults=FAULTS[faults])

    @property
    def temperature_c(self) -> float:
        """The part's temperature now (deg C)."""
        return self._part.temperature.initial_c

    def _set_temperature(self, t: float, temperature_c: float) -> None:
        """
        Re-derive the part at ``temperature_c`` from time ``t`` on, its state carried over.

        Time is in units of ``1 / w_t``, which moves with the temperature: the state's rates
        are rescaled, and the time origin moves so that the drive phase stays continuous (it
        does not move at all with fixed tracking). The calibration stays the factory's.
        """
        old_w_t, old_w_d = self._sc.w_t, self._part.w_d
        self._part = self.config.at_temperature(temperature_c)
        if self._last is not None:
            self._t0 = t - old_w_d * (t - self._t0) / self._part.w_d
        self._sc = self._part.scaling
        self._c = self._part.coeffs
        ratio = old_w_t / self._sc.w_t
        if self.model == 'slow':
            # the Floquet flow moved by the closed form's change (0.2 ms, not a 0.5 s set-up)
            flow = temperature.flow_at(self._base_flow, self._part.mechanics())
            self._slow = slow.SlowStepper(self._part.mechanics(), flow=flow)
            if self._x is not None:
                self._x[5] *= ratio
        elif self._x is not None:
            self._x[1::2] *= ratio
        self._noise = noise.noise_model(self._part, self._slow.flow.l0
                                        if self.model == 'slow' else None)
        self._packed = self._pack()
        self._variances = {}

    def _through_chain(self, alpha: float, beta: float, zeta: float, z_beta: complex,
                       z_alpha: complex, values: np.ndarray) -> int:
        ch = self._chain
        if not ch.settled[0]:
            if z_beta != z_beta or z_alpha != z_alpha:  # no whole drive period yet (NaN)
                return _outputs(alpha, beta, zeta, z_beta, z_alpha, self._readout,
                                self._contact, self._radius, self.rate_range, values)
            # the first reading settles the filter (the full model's first whole period
            # does it in the kernel)
            _chain_read(z_beta, z_alpha, self._readout, 0.0, int(self.config.noise.seed), 0,
                        0, bool(self._noise.packed[noise.P_WHITE]), ch.views, self._z)
        y = _filtered(ch.views, bool(self._noise.packed[noise.P_WHITE]),
                      self._dt, int(self.config.noise.seed), self._index,
                      self._z)
        return _chain_finish(alpha, beta, zeta, y, self._bias, self._noise.flicker_sigma.size,
                             self._contact, self._radius, self.rate_range,
                             self.config.readout.resolution, values)

    def run(self, t: np.ndarray, w: np.ndarray, f: np.ndarray) -> Readings:
        """
        Feed samples ``t`` (n,) s, ``w`` (n, 3) rad/s, ``f`` (n, 3) m/s^2 in one call.

        The batch form of :meth:`update`, continuing from any earlier samples: the same
        readings, bit for bit, as arrays. The slow model runs every input but the very first
        in one compiled call (:func:`_slow_run`), 10x faster than a loop over updates; a
        slow model with Brownian noise and no readout chain, and the full and cubic models,
        loop.
        """
        t = np.asarray(t, dtype=float)
        w = np.asarray(w, dtype=float).reshape(len(t), 3)
        f = np.asarray(f, dtype=float).reshape(len(t), 3)
        values = np.empty((len(t), READING_SIZE))
        faults = np.empty(len(t), dtype=np.int8)
        # the slow model's inputs after the first run in one compiled call; the first (the
        # time origin) and the other models one update each
        batch = self.model == 'slow' and (self._chain is not None
                                          or not self._noise.packed[noise.P_BROWNIAN])
        first = min(int(not self.started), len(t)) if batch else len(t)
        for i in range(first):
            reading = self.update(t[i], w[i], f[i])
            values[i, RATE:IN_PHASE] = reading.rate
            values[i, IN_PHASE:QUADRATURE] = reading.in_phase
            values[i, QUADRATURE:TILT] = reading.quadrature
            values[i, TILT:TRUE_RATE] = reading.tilt
            values[i, TRUE_RATE:] = reading.true_rate
            faults[i] = FAULTS.index(reading.faults)
        if first < len(t):
            self._run_slow(t[first:], w[first:], f[first:], values[first:], faults[first:])
        return Readings(t=t.copy(), rate=values[:, RATE:IN_PHASE],
                        in_phase=values[:, IN_PHASE:QUADRATURE],
                        quadrature=values[:, QUADRATURE:TILT], tilt=values[:, TILT:TRUE_RATE],
                        true_rate=values[:, TRUE_RATE:], faults=faults)

    def _run_slow(self, t: np.ndarray, w: np.ndarray, f: np.ndarray, values: np.ndarray,
                  faults: np.ndarray) -> None:
        """:meth:`run`'s inputs once started, slow model: one call of :func:`_slow_run`."""
        t_prev, w_prev, f_prev = self._last
        tt = np.concatenate([[t_prev], t])
        ww, ff = np.vstack([w_prev, w]), np.vstack([f_prev, f])
        dts = tt[1:] - tt[:-1]
        if not np.all(dts > 0):
            i = int(np.argmin(dts > 0))
            raise ValueError(f'time {tt[i + 1]!r} does not follow {tt[i]!r}')
        segs = linear_segments(self._sc, tt, ww, ff, origin=self._t0)
        nows = linear_segments(self._sc, tt, ww, ff, origin=self._t0, end=True)
        taus = nows[:, TAU0].copy()
        st = self._slow
        chain = (self._chain or self._no_chain).buf
        _slow_run(self._packed, self._x, taus, segs, nows, st._cache, st._mats, st._vecs,
                  self._bias, self._scratch, self._z, chain, self._tilts, self._index + 1, dts,
                  self._chain is not None, values, faults)
        values[:, TRUE_RATE:] = w
        # the state update leaves: the last sample, the slopes into it, the interval count
        self._last = (float(t[-1]), w[-1].tolist(), f[-1].tolist())
        self._slopes = (((ww[-1] - ww[-2]) / dts[-1]).tolist(),
                        ((ff[-1] - ff[-2]) / dts[-1]).tolist())
        self._index += len(t)
        self._dt = float(dts[-1])

    def _start(self, t: float, w: np.ndarray, f3: float) -> None:
        self._t0 = t
        if self.model == 'slow':
            self._x = self._slow.initial(self._x0, self._sc.rate(w),
                                         self._sc.force(np.array([0.0, 0.0, f3]))[2])
        else:
            self._x = self._x0.copy()
            n = electronics.DEMOD_SAMPLES
            self._ring = np.zeros((2, n), dtype=complex)  # alpha, beta products this period
            self._k = 0  # index of the last fine-grid point reached
            self._zd = np.full(2, np.nan + 0j)  # (Z_alpha, Z_beta) of the last whole period

    def _advance(self, seg: np.ndarray, tau0: float, tau1: float) -> None:
        p = self._noise.packed
        chain_on = self._chain is not None
        if self.model == 'slow':
            if not chain_on and not p[noise.P_BROWNIAN]:
                self._slow.step(self._x, seg, tau0, tau1)
                return
            st, flow, nm = self._slow, self._slow.flow, self._noise
            chain = self._chain_args()
            _slow_interval(self._x, tau0, tau1, seg, flow.l0, flow.l3, flow.k, flow.b, flow.nl,
                           self._c.mu_z, st.max_step, st._cache, st._mats, st._vecs, p,
                           nm.tilt_diffusion, nm.tilt_stationary, self._scratch, self._z,
                           self._sc.w_t, self._index, chain_on, self._readout, *chain)
            return
        n = electronics.DEMOD_SAMPLES
        h = 2 * math.pi / self._c.nu / n
        pickoff_std = self.config.noise.pickoff * math.sqrt(self._sc.w_t / (2 * h))
        chain = self._chain_args()
        self._k = _advance_demodulated(
            integrate.MODEL_INDEX[self.model], self._x, tau0, tau1, seg, self._c, self._k,
            h, self._ring, self._zd, integrate.STEPS_PER_PERIOD,
            integrate.RK_A, integrate.RK_B, integrate.RK_C, p, self._noise.kick_chol,
            pickoff_std, self._z, chain_on, self._readout, 2 * math.pi / self._part.w_d,
            *chain)

    def _reading(self, t: float, w: list[float], f: list[float]) -> Reading:
        x = self._x
        readout = self._readout
        values = np.empty(READING_SIZE)
        if self.model == 'slow':
            # quasi-static tilts from the slope of the interval just integrated (causal)
            seg = linear_segment(self._sc, t - self._t0, w, self._slopes[0], f, self._slopes[1])
            if self._chain is None:
                faults = _slow_outputs(self._c, x, seg, self._tilts, readout, self._contact,
                                       self._radius, self.rate_range, values)
            else:
                slow.tilt_signals(self._c, x, seg[TAU0], seg, self._tilts)
                faults = self._through_chain(self._tilts[0], self._tilts[2], x[4],
                                             complex(x[2], x[3]), complex(x[0], x[1]), values)
        elif self._chain is None:
            faults = _outputs(x[0], x[2], x[4], self._zd[1], self._zd[0], readout,
                              self._contact, self._radius, self.rate_range, values)
        else:
            faults = self._through_chain(x[0], x[2], x[4], self._zd[1], self._zd[0], values)
        return self._finish(t, w, values, faults)
