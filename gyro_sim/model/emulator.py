"""
The live gyroscope: input samples in, one sensor sample out per input (ROS-free).

:class:`Emulator` is what ``gyro_node``, every command and an offline replay run: each call
of :meth:`Emulator.update` with a time-stamped substrate rate and specific force (SI, sensor
frame) advances the model from the previous sample, both inputs linear in between (the
segments of :func:`gyro_sim.model.inputs.fill_segment`, as offline), and returns a
:class:`Reading`: rate estimates, in-phase and quadrature amplitudes, tilts, the true rate and
the faults (:data:`FAULTS`: ``contact`` when the rim reaches the gap, ``over range`` beyond
``rate_range``, ``input limit`` when an input rate is beyond what the model carries,
:func:`carried_rate`, and the model carries that rate instead). :meth:`Emulator.run` is
the same for a batch. Both are one compiled call of one kernel per model
(:func:`_slow_inputs`, for force rebalance :func:`_rebalanced_inputs`, and
:func:`_fast_inputs`) over the part's constants (:data:`PART`) and
the run's state (:data:`STATE`), each one packed buffer with named fields. The full and cubic
models add the configured vibration and shock (:mod:`~gyro_sim.model.environment`) to the
specific force in their own time (the random vibration's window of grid points in the part
buffer is moved along by the host before each call, :meth:`Emulator._cover`); the slow model
carries what they do to the envelope (:mod:`~gyro_sim.model.slow_environment`).

The slow model's state is the demodulated amplitude itself; the full and cubic models are
integrated on the demodulation grid and demodulated causally, over whole drive periods. The
part's noise and readout chain (filter, range, LSB) come from :mod:`~gyro_sim.model.noise` and
:mod:`~gyro_sim.model.readout_chain`; a temperature input re-derives the part
(:mod:`~gyro_sim.model.temperature`). How the models, the demodulation and the faults are
handled: ``docs/model.md`` section 10; the noise: ``docs/noise.md``.
"""

import math
from typing import NamedTuple

import numpy as np

from gyro_sim.model import (
    coeffs,
    electronics,
    environment,
    integrate,
    loops,
    mat4,
    noise,
    output,
    readout_chain,
    rng,
    slow,
    slow_environment,
    temperature,
)
from gyro_sim.model.inputs import fill_segment, SEGMENT_SIZE, TAU0
from gyro_sim.model.jit import jit
from gyro_sim.model.layout import borrowed, layout, shaped, vector, view
from gyro_sim.model.params import Config
from gyro_sim.model.simulate import MODELS

# An input row: time (s), rate (rad/s, 3), specific force (m/s^2, 3).
IN_T = 0
IN_W = 1
IN_F = 4
INPUT_SIZE = 7

# A reading's buffer, whose slices are the arrays of a Reading: the rate estimates and the
# in-phase and quadrature amplitudes per sensed axis, the tilts and bounce, the input rate,
# the fault code.
RATE = 0          # rate 1, rate 2 (rad/s)
IN_PHASE = 2      # in-phase 1, 2 (rad)
QUADRATURE = 4    # quadrature 1, 2 (rad)
TILT = 6          # alpha, beta (rad), z (m)
TRUE_RATE = 9     # the input rate (rad/s), 3
FAULT = 12        # the fault code (FAULTS)
MODEL_IN_PHASE = 13    # in-phase 1, 2 (rad) of the model's amplitudes, before the readout
MODEL_QUADRATURE = 15  # quadrature 1, 2 (rad), likewise
READING_SIZE = 17
#: The arrays of a Reading (and the columns of Readings) as slices of a reading's buffer, in
#: their order (made once: a slice built per call costs a tenth of the view it takes)
_READING = (slice(RATE, IN_PHASE), slice(IN_PHASE, QUADRATURE), slice(QUADRATURE, TILT),
            slice(TILT, TRUE_RATE), slice(TRUE_RATE, FAULT),
            slice(MODEL_IN_PHASE, MODEL_QUADRATURE), slice(MODEL_QUADRATURE, READING_SIZE))

#: The part at its temperature, what the kernels read of it; the packed noise model
#: (:func:`noise.noise_views`) follows these fields in the same buffer, then the environment
#: (:func:`environment.pack`, its rows flat, and the random vibration's window,
#: :meth:`environment.Random.window`; or the slow model's :func:`slow_environment.pack`).
PART = layout(
    'Part',
    ('model', ()),          # integrate.MODEL_INDEX of the full and cubic models; -1: slow
    ('w_t', ()),            # rad/s: tau per second
    ('force', ()),          # m/s^2: the force scale R w_t^2
    ('contact', ()),        # gap / radius
    ('radius', ()),         # m
    ('rate_range', ()),     # rad/s
    ('carried', ()),        # rad/s: the largest in-plane input rate the model carries
    ('resolution', ()),     # rad/s per LSB (0: none)
    ('n_flicker', ()),      # bias-instability processes per axis
    ('order', ()),          # readout filter order (0: none)
    ('max_step', ()),       # the slow flow's largest step (tau)
    ('grid_h', ()),         # the demodulation grid's step (tau); n of it: a drive period
    ('period_s', ()),       # the drive period (s)
    ('pickoff_std', ()),    # rad: the pickoff noise per grid sample, full and cubic
    ('coeffs', (coeffs.SIZE,)),  # the Coeffs (coeffs.unpack)
    ('l0', (4, 4)), ('l3', (4, 4)), ('k', (4, 3)), ('b', (4, slow.B_SIZE)),  # the slow flow
    ('nl', (slow.NL_SIZE,)),
    ('readout', (electronics.R_SIZE,)),  # the factory calibration (electronics.read)
    ('kick_chol', (3, 3)),  # the full and cubic models' Brownian kicks
    ('env_start', ()),      # where the environment's rows start in the buffer
    ('env_rows', ()),       # how many (0: none)
    ('nulling', ()),        # 1: quadrature nulling on (loops.py)
    ('null_gain', (2,)),    # its integrator gains per tau (loops.Nulling)
    ('null_wc', ()),        # its bandwidth per tau
    ('null_b', (4, 2)),     # the slow flow's forcing per unit u
    ('rebalance', ()),      # 1: the sense by force rebalance (loops.Rebalance)
    ('fr_kp', (4, 4)), ('fr_ki', (4, 4)),  # its PI's gains (per unit s; and per tau)
    ('fr_g', (4, 4)),       # the slow flow's forcing per unit command
    ('fr_unit', (4,)),      # the groups per unit command (loops.command_unit)
    ('fr_pickoff', ()),     # slow: the pickoff noise on each window amplitude a period (rad)
    ('fr_period', ()),      # the loop's step, the drive period (tau)
    ('fr_v0', (4,)),        # the calibration's settled command at rest
    ('fr_scale', (2,)),     # rad/s per unit command: Om1 per v_c2, Om2 per v_c1
    ('fr_block', ()),       # slow: the most drive periods of one step (within max_step)
    ('fr_e', (4, 4)),       # slow: exp(L0 T) over a drive period T (loops.period_maps)
    ('fr_p', (4, 4)),       # slow: the command's forcing over T, per unit command
    ('fr_psi', (3, 4, 4)),  # slow: the forcing's over T per c_k r^k (k = 0, 1, 2)
    ('fr_chol', (4, 4)),    # slow: the Brownian increment's factor over T
    ('fr_envelope_chol', (4, 4)),  # slow: the random vibration's envelope increment's over T
    ('fr_powers', (mat4.SERIES_TERMS, 4, 4)),  # slow: L0^k / k! (mat4.expm_series)
    ('fr_terms', ()), ('fr_squarings', ()),  # slow: the series' for a step's exp(L0 h/2)
    ('drive', ()),          # 1: the drive loop on (loops.Drive; full, cubic)
    ('drive_pole', (2,)),   # its amplitude's and phase's w T per drive period
    ('drive_std', (2,)),    # their noises per period (relative, rad)
    ('drive_l2', (2, 4, 4)),  # the slow flow's L0 at A (loops.drive_l2)
    ('drive_wb2', ()),      # its bounce stiffness per unit A^2 - 1
)

#: The most drive periods of one slow step by force rebalance (_rebalance_step).
FR_BLOCK = int(slow.MAX_STEP_PERIODS)

#: A run's state; the bias processes (:func:`noise.initial_bias`) and scratch for the normal
#: deviates follow these fields in the same buffer.
STATE = layout(
    'State',
    ('x', (6,)),            # the model's dimensionless state (slow: amplitudes, bounce)
    ('last', (INPUT_SIZE,)),  # the previous input row
    ('t0', ()),             # s: the time origin (drive phase 0)
    ('first', ()),          # 1 until the first input's reading (the time origin)
    ('index', ()),          # input intervals so far: the noise's counter
    ('seg', (SEGMENT_SIZE,)),  # the last interval's input segment
    ('slopes', (6,)),       # the last interval's rate and force slopes (SI), scratch
    ('carried', (6,)),      # the rates the model carries at the interval's ends, scratch
    ('limited', ()),        # 1 when the last input's rate was beyond what the model carries
    ('readings', (6,)),     # the chain's input (_chain_read), scratch
    ('tilts', (4,)),        # alpha, alpha', beta, beta' reconstructed (slow)
    ('noise_mats', (3, 4, 4)),  # the Brownian factor's scratch (noise.brownian_factor)
    ('exp_h', (slow.EXP_CACHE_SIZE,)),  # the slow flow's exponentials (slow._exponentials)
    ('exps', (slow.EXP_CACHE_SIZE, 2, 4, 4)),
    ('exp_cursor', (1,)),   # an int64, viewed
    ('mats', (2, 4, 4)), ('vecs', (9, 4)),  # slow.lawson_steps' scratch
    ('grid_k', ()),         # the last demodulation grid point reached (full, cubic)
    ('ring', (4 * electronics.DEMOD_SAMPLES,)),  # this period's products (2, n) complex
    ('zd', (4,)),           # (Z_alpha, Z_beta) of the last whole period, complex
    ('null_u', (2,)),       # the quadrature nulling's u (loops.py), 0 at power-on
    ('null_q', (2,)),       # the quadrature (rad) it integrates, low-passed at its bandwidth
    ('null_read', (2,)),    # scratch: the quadrature it integrates now
    ('loop_coeffs', (coeffs.SIZE,)),  # scratch: the groups with the loops (full, cubic)
    ('null_flow_b', (4, slow.B_SIZE)),  # scratch: the slow flow's b with it (slow)
    ('envelope_mats', (3, 4, 4)),  # the vibration envelope's factor (noise.envelope_factor)
    ('fr_v', (4,)),         # force rebalance's command (v_c1, v_c2, v_s1, v_s2), 0 at power-on
    ('fr_xi', (4,)),        # its integral of the window's amplitudes
    ('fr_sum', (4,)),       # slow: this period's integral of the amplitudes so far
    ('fr_k', ()),           # slow: drive periods the loop has stepped
    ('fr_s', (4,)),         # scratch: the window's amplitudes
    ('fr_fit', (3, 4)),     # scratch: the perturbation's fit over a step (slow.forcing_fit)
    ('fr_f', (4, 4)),       # scratch: its forcing per period (f0, f1, f2) and the command's
    ('fr_readings', (FR_BLOCK * readout_chain.CHANNELS,)),  # scratch: the chain's inputs
    ('drive_ap', (2,)),     # the drive loop's amplitude A (of Phi) and phase (rad)
    ('drive_k', ()),        # slow: drive periods the drive loop has stepped
    ('drive_b', (4, slow.B_SIZE)),  # scratch: the slow flow's b at A (loops.drive_flow)
    ('drive_flow_k', (4, 3)),  # scratch: its K at A
    ('drive_nl', (slow.NL_SIZE,)),  # scratch: its nl at A
    ('drive_ref', (4,)),    # scratch: the slow amplitudes in the reference's frame
)

#: Temperature change (K) below which the emulated part is not re-derived: 6e-7 of the
#: stiffness at the default coefficient, far below the tilt resonance's half-width.
TEMPERATURE_QUANTUM = 0.01

#: The faults, by bit of the code: :func:`_faults`' two, an input rate beyond
#: :func:`carried_rate` (the model carried that rate instead), and the drive's amplitude
#: off its set point by more than ``loops.LOCK`` (the drive loop starting, or lost).
FAULT_NAMES = ('contact', 'over range', 'input limit', 'drive unlocked')
INPUT_LIMIT = 4
DRIVE_UNLOCKED = 8
#: Fault names by code.
FAULTS = tuple(tuple(name for bit, name in enumerate(FAULT_NAMES) if code >> bit & 1)
               for code in range(2 ** len(FAULT_NAMES)))

#: The in-plane input rate the models carry, in contact rates (:func:`carried_rate`).
CONTACT_MARGIN = 2.0


def carried_rate(config: Config, gains: electronics.Readout) -> float:
    """
    Return the largest in-plane input rate (rad/s) the models carry for this part.

    ``CONTACT_MARGIN`` contact rates, ``(gap / R) / max |G|`` (the steady rate whose tilt
    reaches the gap, through the calibrated ``gains``), and at most the slow flow's regime
    ``slow.SMALL_RATE w_t``: a real part is in contact beyond it, and the models' state
    would leave what they describe (``docs/model.md`` section 10).
    """
    contact = config.device.gap / config.device.radius / max(abs(gains.g1), abs(gains.g2))
    return min(CONTACT_MARGIN * contact, slow.SMALL_RATE * config.w_t)


@jit(inline=True)
def _carry(w, carried, out):
    """
    Write the rate (rad/s, (3,)) the model carries of ``w`` into ``out``; return 1 if clipped.

    The in-plane part's magnitude at most ``carried``, its direction kept; the normal rate,
    which does not tilt the rotor, as it is.
    """
    in_plane = math.hypot(w[0], w[1])
    scale = carried / in_plane if in_plane > carried else 1.0
    out[0], out[1], out[2] = w[0] * scale, w[1] * scale, w[2]
    return 1.0 if scale < 1.0 else 0.0


class Run(NamedTuple):
    """
    A kernel call's views of the part, the run's state and the chain, made once per call.

    A view's offsets and shape are arithmetic, as much as a reading's: the per-input steps
    take these, not the buffers.
    """

    c: coeffs.Coeffs          # the part's dimensionless groups
    readout: np.ndarray       # (R_SIZE,) the factory calibration
    p: np.ndarray             # (P_SIZE,) the noise's parameters (noise.noise_views)
    flicker_tau: np.ndarray   # (n,) s
    flicker_sigma: np.ndarray  # (n,) rad/s
    x: np.ndarray             # (6,) the model's state
    last: np.ndarray          # (INPUT_SIZE,) the previous input
    seg: np.ndarray           # (SEGMENT_SIZE,) the interval's segment
    slopes: np.ndarray        # (6,) its rate and force slopes (SI)
    readings: np.ndarray      # (6,) the chain's input
    bias: np.ndarray          # the bias processes (noise.initial_bias)
    z: np.ndarray             # scratch for normal deviates
    chain: readout_chain.ChainViews


@jit(inline=True)
def _run_views(part, state, chain):
    """Return the :class:`Run` of the buffers (the kernels' arguments)."""
    n = int(part[PART.n_flicker.start])
    p, _, _, flicker_tau, flicker_sigma = noise.noise_views(part[PART.size:], n)
    end = STATE.size + noise.B_FLICKER + 2 * n + 2
    return Run(coeffs.unpack(vector(part, PART.coeffs)), vector(part, PART.readout), p,
               flicker_tau, flicker_sigma, vector(state, STATE.x), vector(state, STATE.last),
               vector(state, STATE.seg), vector(state, STATE.slopes),
               vector(state, STATE.readings), state[STATE.size:end], state[end:],
               readout_chain.chain_views(chain, int(part[PART.order.start])))


@jit(inline=True)
def _interval(part, state, v, row):
    """
    Return the length (s) of the interval that ``row`` ends (0: the first input), its segment.

    NaN when its time does not follow the last input's (nothing changes then); else counts
    the interval (``index``, the noise's counter) and writes its segment into ``v.seg``:
    slopes from the two samples, the start at the last one (:func:`fill_segment`), or for
    the first input the segment of ``row`` with zero slopes. The rates are those the model
    carries (:func:`_carry`); ``limited`` says whether ``row``'s was clipped.
    """
    dt = 0.0
    start = row
    w_dot, f_dot = v.slopes[:3], v.slopes[3:]
    v.slopes[:] = 0.0
    carried = vector(state, STATE.carried)
    w0, w1 = carried[:3], carried[3:]
    limit = part[PART.carried.start]
    if state[STATE.first.start] != 0.0:
        state[STATE.first.start] = 0.0
    else:
        dt = row[IN_T] - v.last[IN_T]
        if not dt > 0.0:
            return math.nan
        state[STATE.index.start] += 1.0
        start = v.last
    _carry(start[IN_W:IN_W + 3], limit, w0)
    state[STATE.limited.start] = _carry(row[IN_W:IN_W + 3], limit, w1)
    if dt > 0.0:
        for k in range(3):
            w_dot[k] = (w1[k] - w0[k]) / dt
            f_dot[k] = (row[IN_F + k] - start[IN_F + k]) / dt
    fill_segment(part[PART.w_t.start], part[PART.force.start],
                 start[IN_T] - state[STATE.t0.start], w0, w_dot, start[IN_F:IN_F + 3], f_dot,
                 v.seg)
    return dt


@jit(inline=True)
def _readings(v, z_beta, z_alpha):
    """Write the readout chain's input of these amplitudes (:func:`electronics.read`)."""
    _write_readings(v.readings, 0, z_beta, z_alpha, v.readout)


@jit(inline=True)
def _write_readings(u, at, z_beta, z_alpha, readout):
    """Write :func:`electronics.read` of these amplitudes into ``u[at:at + 6]``."""
    r1, r2, p1, p2 = electronics.read(z_beta, z_alpha, readout)
    u[at], u[at + 1], u[at + 2], u[at + 3], u[at + 4], u[at + 5] = (r1, r2, p1.real, p1.imag,
                                                                    p2.real, p2.imag)


@jit(inline=True)
def _chain_step(v, h, index, sub):
    """Step the readout chain (:func:`readout_chain.step`) over ``h`` s to its input."""
    readout_chain.step(v.readings, h, int(v.p[noise.P_SEED]), index, sub,
                       v.p[noise.P_WHITE] != 0.0, v.chain, v.z)


@jit(inline=True)
def _chain_read(v, z_beta, z_alpha, h, index, sub):
    """Step the readout chain (:func:`readout_chain.step`) over ``h`` s to these amplitudes."""
    _readings(v, z_beta, z_alpha)
    _chain_step(v, h, index, sub)


@jit(inline=True)
def _loop_read(part, state, v, z_beta, z_alpha, h, index, sub):
    """:func:`_chain_read`; by force rebalance the rates are the command's, calibrated."""
    _readings(v, z_beta, z_alpha)
    if part[PART.rebalance.start] != 0.0:
        loops.command_rates(v.readings, 0, vector(state, STATE.fr_v),
                            vector(part, PART.fr_v0), vector(part, PART.fr_scale))
    _chain_step(v, h, index, sub)


@jit(inline=True)
def _faults(alpha, beta, zeta, r1, r2, p1, p2, contact, radius, rate_range, out):
    """
    Write the readings into ``out`` (a reading's buffer), saturated; return the fault code.

    1 contact (the rim at the gap: tilts and bounce saturate there), 2 over range (rates
    clipped to ``rate_range``), 3 both.
    """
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


@jit(inline=True)
def _finish(part, state, v, alpha, beta, zeta, dt, row, out):
    """
    Write the reading of the chain's output into ``out``: bias processes, range, LSB.

    The filter's output (without a filter the readings plus the white noise averaged over
    the interval, :func:`readout_chain.averaged_noise`), the rate biases
    (:func:`noise.bias_sum`) added, then the faults and saturation of :func:`_faults`, then
    the rates rounded to ``resolution`` with the remainder carried to the next sample, as a
    delta-angle output does: the output's integral stays within half an LSB of the exact
    one, which gives quantization its Allan slope of -1. Beside them the model's in-phase and
    quadrature amplitudes before the chain. Before the chain has a reading (the full and
    cubic models' first drive period) the rates are NaN.
    """
    n_flicker = v.flicker_tau.shape[0]
    contact, radius = part[PART.contact.start], part[PART.radius.start]
    rate_range = part[PART.rate_range.start]
    index = int(state[STATE.index.start])
    y = v.chain.out
    if v.chain.settled[0] == 0.0:  # no whole drive period yet
        nan = complex(math.nan, math.nan)
        faults = _faults(alpha, beta, zeta, math.nan, math.nan, nan, nan, contact, radius,
                         rate_range, out)
        for k in range(4):
            out[MODEL_IN_PHASE + k] = math.nan
    else:
        # the chain's last input: the model's amplitudes through the calibration
        out[MODEL_IN_PHASE], out[MODEL_IN_PHASE + 1] = v.readings[2], v.readings[4]
        out[MODEL_QUADRATURE], out[MODEL_QUADRATURE + 1] = v.readings[3], v.readings[5]
        if v.chain.a.shape[0] == 0 and v.p[noise.P_WHITE] != 0.0 and index > 0:
            y = v.readings  # free again: the chain has read them
            y[:] = v.chain.out
            readout_chain.averaged_noise(y, v.chain.white, dt, int(v.p[noise.P_SEED]), index,
                                         v.z)
        bias = v.bias
        faults = _faults(alpha, beta, zeta, y[0] + noise.bias_sum(bias, 0, n_flicker),
                         y[1] + noise.bias_sum(bias, 1, n_flicker), complex(y[2], y[3]),
                         complex(y[4], y[5]), contact, radius, rate_range, out)
        resolution = part[PART.resolution.start]
        if resolution != 0.0:
            carry = noise.B_FLICKER + 2 * n_flicker
            for axis in range(2):
                exact = out[RATE + axis] + bias[carry + axis]
                out[RATE + axis] = output.to_lsb(exact, resolution)
                bias[carry + axis] = exact - out[RATE + axis]
    for axis in range(3):
        out[TRUE_RATE + axis] = row[IN_W + axis]
    code = faults + INPUT_LIMIT * state[STATE.limited.start]
    if part[PART.drive.start] != 0.0 and abs(1.0 - state[STATE.drive_ap.start]) > loops.LOCK:
        code += DRIVE_UNLOCKED
    out[FAULT] = code


class SlowRun(NamedTuple):
    """The slow model's views in a kernel call, beside :class:`Run`'s."""

    l0: np.ndarray            # (4, 4) the slow flow
    l3: np.ndarray            # (4, 4)
    k: np.ndarray             # (4, 3)
    b: np.ndarray             # (4, slow.B_SIZE)
    nl: np.ndarray            # (NL_SIZE,)
    diffusion: np.ndarray     # (4, 4) the amplitudes' Brownian diffusion, per tau
    stationary: np.ndarray    # (4, 4) their stationary covariance
    cache: tuple              # slow._exponentials' cache
    mats: np.ndarray          # (2, 4, 4) scratch of slow.lawson_steps
    vecs: np.ndarray          # (9, 4)
    noise_mats: np.ndarray    # (3, 4, 4) scratch of noise.brownian_factor
    tilts: np.ndarray         # (4,) alpha, alpha', beta, beta' reconstructed
    env: np.ndarray           # (n, slow_environment.ROW.size) the vibration and shock
    envelope: np.ndarray      # (4, 4) the random vibration's envelope diffusion, per tau
    envelope_stationary: np.ndarray  # (4, 4) its stationary covariance
    envelope_mats: np.ndarray  # (3, 4, 4) scratch of noise.envelope_factor


class Rebalancing(NamedTuple):
    """Force rebalance's views for the slow model's steps, made once an interval."""

    cmd: np.ndarray    # (4,) the command (v_c1, v_c2, v_s1, v_s2)
    xi: np.ndarray     # (4,) its PI's integral
    kp: np.ndarray     # (4, 4) the PI's gains
    ki: np.ndarray     # (4, 4)
    g: np.ndarray      # (4, 4) the flow's forcing per unit command
    v0: np.ndarray     # (4,) the calibration's command at rest
    scale: np.ndarray  # (2,) rad/s per unit command
    e: np.ndarray      # (4, 4) exp(L0 T) (loops.period_maps)
    p: np.ndarray      # (4, 4) the command's forcing over T
    psi: np.ndarray    # (3, 4, 4) the forcing's over T per c_k r^k
    total: np.ndarray  # (4,) this period's integral of the amplitudes so far
    mean: np.ndarray   # (4,) scratch: the window's amplitudes
    fit: np.ndarray    # (3, 4) scratch: slow.forcing_fit's coefficients
    f: np.ndarray      # (4, 4) scratch: the forcing per period (f0, f1, f2) and G v
    readings: np.ndarray  # (FR_BLOCK * 6,) scratch: the chain's inputs, period by period


@jit(inline=True)
def _rebalance_views(part, state):
    """Return the :class:`Rebalancing` of the buffers."""
    return Rebalancing(vector(state, STATE.fr_v), vector(state, STATE.fr_xi),
                       view(part, PART.fr_kp), view(part, PART.fr_ki), view(part, PART.fr_g),
                       vector(part, PART.fr_v0), vector(part, PART.fr_scale),
                       view(part, PART.fr_e), view(part, PART.fr_p), view(part, PART.fr_psi),
                       vector(state, STATE.fr_sum), vector(state, STATE.fr_s),
                       view(state, STATE.fr_fit), view(state, STATE.fr_f),
                       vector(state, STATE.fr_readings))


@jit(inline=True)
def _slow_views(part, state):
    """Return the :class:`SlowRun` of the buffers."""
    _, diffusion, stationary, _, _ = noise.noise_views(part[PART.size:],
                                                       int(part[PART.n_flicker.start]))
    envelope, envelope_stationary = noise.envelope_views(part[PART.size:],
                                                         int(part[PART.n_flicker.start]))
    start, rows = int(part[PART.env_start.start]), int(part[PART.env_rows.start])
    size = slow_environment.ROW.size
    return SlowRun(view(part, PART.l0), view(part, PART.l3), view(part, PART.k),
                   view(part, PART.b), vector(part, PART.nl), diffusion, stationary,
                   (vector(state, STATE.exp_h), view(state, STATE.exps),
                    vector(state, STATE.exp_cursor).view(np.int64)),
                   view(state, STATE.mats), view(state, STATE.vecs),
                   view(state, STATE.noise_mats), vector(state, STATE.tilts),
                   part[start:start + rows * size].reshape((rows, size)), envelope,
                   envelope_stationary, view(state, STATE.envelope_mats))


@jit(inline=True)
def _slow_interval(part, state, v, s, tau0, tau1):
    """
    Advance the slow flow over one interval with its noise, step by step (slow.advance).

    After each internal step the Brownian increment (:func:`noise.slow_brownian`, its factor
    :func:`noise.brownian_factor` once for the interval's equal steps), the random
    vibration's drive-band increment likewise (:func:`noise.slow_envelope`,
    ``docs/vibration.md`` S6) and a step of the readout chain on the amplitudes reached: the
    chain sees the rotor at the flow's own pace (at most 8 drive periods), whatever the
    input rate.
    """
    x, p, mu_z = v.x, v.p, v.c.mu_z
    index = int(state[STATE.index.start])
    n_steps = max(1, int(math.ceil((tau1 - tau0) / part[PART.max_step.start] - 1e-9)))
    h = (tau1 - tau0) / n_steps
    h_s = h / part[PART.w_t.start]
    brownian = p[noise.P_BROWNIAN] != 0.0
    envelope = p[noise.P_ENVELOPE] != 0.0
    nulling = part[PART.nulling.start] != 0.0
    driven = part[PART.drive.start] != 0.0
    if not (brownian or envelope or v.chain.a.shape[0] or nulling or driven):  # one call
        slow.lawson_steps(x, tau0, h, n_steps, v.seg, s.l0, s.l3, s.k, s.b, s.nl, mu_z,
                          s.cache, s.mats, s.vecs, s.env)
        _chain_read(v, complex(x[2], x[3]), complex(x[0], x[1]), h_s, index, n_steps - 1)
        return
    chol = s.noise_mats[2]
    if brownian:  # the steps' increments share one factor (one h)
        chol = noise.brownian_factor(slow._exponentials(s.l0, h, s.cache, s.mats)[1], h, p,
                                     s.diffusion, s.stationary, s.noise_mats)
    envelope_chol = s.envelope_mats[2]
    if envelope:
        envelope_chol = noise.envelope_factor(slow._exponentials(s.l0, h, s.cache, s.mats)[1],
                                              h, p, s.envelope, s.envelope_stationary,
                                              s.envelope_mats)
    k, nl = s.k, s.nl
    for j in range(n_steps):
        # the steps of slow.advance, one at a time: the same arithmetic
        b = s.b
        if nulling:
            z_beta, z_alpha = _reference(part, state, x)
            b = _null_half_step(part, state, v, s, z_beta, z_alpha, h)
        if driven:
            b, k, nl, theta, _ = _driven_flow(part, state, p, v.z, b, s.k, s.nl, tau0 + j * h,
                                              h)
        slow.lawson_steps(x, tau0 + j * h, h, 1, v.seg, s.l0, s.l3, k, b, nl, mu_z,
                          s.cache, s.mats, s.vecs, s.env)
        if driven:
            _turn(state, x, theta)
        if nulling:
            z_beta, z_alpha = _reference(part, state, x)
            _null_half_step(part, state, v, s, z_beta, z_alpha, h)
        if brownian:
            noise.slow_brownian(x, chol, h, p, nl[slow.NL_WB2], mu_z, index, j, v.z)
        if envelope:
            noise.slow_envelope(x, envelope_chol, p, index, j, v.z)
        z_beta, z_alpha = _reference(part, state, x)
        _chain_read(v, z_beta, z_alpha, h_s, index, j)


@jit(inline=True)
def _reference(part, state, x):
    """Return ``(Z_beta, Z_alpha)`` of the slow state ``x`` in the reference's frame."""
    z_beta, z_alpha = complex(x[2], x[3]), complex(x[0], x[1])
    if part[PART.drive.start] == 0.0:
        return z_beta, z_alpha
    theta = state[STATE.drive_ap.start + 1]
    return loops.rotate(z_beta, theta), loops.rotate(z_alpha, theta)


@jit(inline=True)
def _driven_flow(part, state, p, z, b, k0, nl0, tau, h):
    """
    Step the drive loop over the periods ending in ``(tau, tau + h]``; the flow's terms there.

    The loop is autonomous, so it steps first: ``A`` and ``A^2`` are its means over the step
    (``A`` held over each period, as the full model holds it), which set the flow's ``b``,
    ``K`` and ``nl`` (:func:`loops.drive_flow`). Returns them, the phase at ``tau`` and the
    mean ``A`` (which scales force rebalance's command, a torque on the drive's motion); the
    state's frame turns by the phase's change after the step (:func:`_turn`).

    Parameters
    ----------
    part, state : the kernels' buffers (:data:`PART`, :data:`STATE`)
    p : (noise.P_SIZE,) float
        The noise's parameters (its seed).
    z : (>= 2,) float
        Scratch for the loop's normals.
    b, k0, nl0 : (4, slow.B_SIZE), (4, 3), (slow.NL_SIZE,) float
        The flow's terms at ``A = 1`` (``b`` with the other loops' forcing).
    tau, h : float
        The step's start and length (tau).
    """
    ap = vector(state, STATE.drive_ap)
    theta = ap[1]
    period = part[PART.grid_h.start] * electronics.DEMOD_SAMPLES
    done = state[STATE.drive_k.start]
    ends = int(math.floor((tau + h) / period + 1e-12)) - int(done)  # periods ending in it
    a, a1, a2, t = ap[0], 0.0, 0.0, tau
    if ends > 0:  # the periods in one loop over locals (per period a call cost 5x the step)
        pole, std = vector(part, PART.drive_pole), vector(part, PART.drive_std)
        seed = int(p[noise.P_SEED])
        z = z[:2]
        th = theta
        for i in range(ends):
            end = (done + 1.0 + i) * period
            a1 += (end - t) * a
            a2 += (end - t) * a * a
            a, th = loops.drive_period(a, th, pole, std, seed, int(done) + 1 + i, z)
            t = end
        ap[0], ap[1] = a, th
        state[STATE.drive_k.start] = done + ends
    last = max(tau + h - t, 0.0)
    a1, a2 = (a1 + last * a) / h, (a2 + last * a * a) / h
    k, nl = view(state, STATE.drive_flow_k), vector(state, STATE.drive_nl)
    b = loops.drive_flow(b, k0, nl0, view(part, PART.drive_l2), part[PART.drive_wb2.start],
                         a1, a2, view(state, STATE.drive_b), k, nl)
    return b, k, nl, theta, a1


@jit(inline=True)
def _turn(state, x, theta):
    """Turn the slow state ``x`` into the drive's frame at its phase now, from ``theta``."""
    turn = state[STATE.drive_ap.start + 1] - theta
    if turn == 0.0:
        return
    c = complex(math.cos(turn), math.sin(turn))
    z_alpha, z_beta = complex(x[0], x[1]) * c, complex(x[2], x[3]) * c
    x[0], x[1], x[2], x[3] = z_alpha.real, z_alpha.imag, z_beta.real, z_beta.imag


@jit(inline=True)
def _accumulate(total, w, z_beta, z_alpha):
    """Add ``w`` times the amplitudes (``Z_alpha``, ``Z_beta`` as 4 reals) to ``total``."""
    total[0] += w * z_alpha.real
    total[1] += w * z_alpha.imag
    total[2] += w * z_beta.real
    total[3] += w * z_beta.imag


@jit(inline=True)
def _rebalance_interval(part, state, v, s, fr, tau0, tau1):
    """
    :func:`_slow_interval` by force rebalance: steps of at most ``fr_block`` drive periods.

    A step ends at the interval's end or at the ``fr_block``-th period's end from its start
    (:func:`_rebalance_step`); within it the PI steps at each period's end on the period's
    mean of the amplitudes (trapezoidal; in the reference's frame) plus the pickoff noise the
    demodulator averages over it, as the full model's loop on its window (docs/loops.md: a
    continuous loop misses the full model's by 1.7-2.9 %).
    """
    index = int(state[STATE.index.start])
    period = part[PART.grid_h.start] * electronics.DEMOD_SAMPLES
    block = part[PART.fr_block.start]
    tau, j = tau0, 0
    while tau < tau1:
        end = min(tau1, (state[STATE.fr_k.start] + block) * period)
        j = _rebalance_step(part, state, v, s, fr, tau, end, index, j)
        tau = end


@jit(inline=True)
def _rebalance_step(part, state, v, s, fr, ta, tb, index, j):
    """
    Step ``[ta, tb]`` by force rebalance, sub-step ``j`` of the interval on; the next ``j``.

    The perturbation is fitted once over the step (:func:`slow.forcing_fit`, its stages
    carrying the step's first command); then the piece of a period from ``ta`` to the next
    period's start (:func:`_rebalance_piece`), the whole periods (:func:`_rebalance_periods`)
    and the piece from the last one's end to ``tb``, under the fit and the command, each a
    sub-step (the noises' and the readout chain's counter). docs/loops.md "The slow model's
    periods".
    """
    x, p, seg = v.x, v.p, v.seg
    period = part[PART.grid_h.start] * electronics.DEMOD_SAMPLES
    tol = 1e-12 * period + 1e-15 * tb  # a period's end within it is reached (a few ulps)
    h = tb - ta
    cmd, fit, f, psi, g_t = fr.cmd, fr.fit, fr.f, fr.psi, fr.g
    b, k, nl, theta, a = s.b, s.k, s.nl, 0.0, 1.0
    driven = part[PART.drive.start] != 0.0
    if driven:
        b, k, nl, theta, a = _driven_flow(part, state, p, v.z, s.b, s.k, s.nl, ta, h)
    rot = complex(math.cos(theta), -math.sin(theta))  # loops.rotate: the reference's frame
    wb2, zeta2 = slow.bounce_terms(x, seg, ta, nl, s.env, s.vecs[8, :3])
    g = f[3]
    _command_forcing(g_t, cmd, a, g)
    e_half, e_full = s.mats[0], s.mats[1]
    _flow_exponential(part, 0.5 * h, e_half, e_full)
    mat4.matmul(e_half, e_half, e_full)
    slow.forcing_fit(x, ta, h, seg, s.l3, k, b, nl, g, zeta2, e_half, e_full, s.vecs,
                     s.env, fit)
    for r in range(4):  # a whole period's forcing from q into the step: f0 + q f1 + q^2 f2
        f0 = f1 = f2 = 0.0
        for q in range(4):
            f0 += psi[0, r, q] * fit[0, q] + psi[1, r, q] * fit[1, q] + psi[2, r, q] * fit[2, q]
            f1 += psi[0, r, q] * fit[1, q] + 2.0 * psi[1, r, q] * fit[2, q]
            f2 += psi[0, r, q] * fit[2, q]
        f[0, r], f[1, r], f[2, r] = f0, f1, f2
    t, done = ta, state[STATE.fr_k.start]
    if t > done * period + tol:  # the rest of a period begun before the step
        end = min(tb, (done + 1.0) * period)
        j = _rebalance_piece(part, state, v, s, fr, t, end - t, t - ta, rot, wb2, a, nl, index,
                             j, end >= (done + 1.0) * period - tol)
        t, done = end, state[STATE.fr_k.start]
    whole = 0  # the periods' ends as the interval's steps compute them, k T
    while (done + whole + 1.0) * period <= tb + tol:
        whole += 1
    if whole > 0:
        _rebalance_periods(part, state, v, s, fr, done * period, whole, done * period - ta,
                           rot, wb2, a, nl, index, j)
        j += whole
        t = (done + whole) * period
    if tb > t + tol:  # the start of a period the step ends in
        j = _rebalance_piece(part, state, v, s, fr, t, tb - t, t - ta, rot, wb2, a, nl, index,
                             j, False)
    if driven:
        _turn(state, x, theta)
    return j


@jit(inline=True)
def _flow_exponential(part, h, out, tmp):
    """``out = exp(L0 h)`` of a rebalanced part's step or piece (:func:`mat4.expm_series`)."""
    mat4.expm_series(view(part, PART.fr_powers), int(part[PART.fr_terms.start]),
                     int(part[PART.fr_squarings.start]), h, out, tmp)


@jit(inline=True)
def _command_forcing(g_t, cmd, a, out):
    """``out = A G v``: the flow's forcing by the command ``v`` at drive amplitude ``A``."""
    for r in range(4):
        out[r] = a * (g_t[r, 0] * cmd[0] + g_t[r, 1] * cmd[1] + g_t[r, 2] * cmd[2]
                      + g_t[r, 3] * cmd[3])


@jit(inline=True)
def _rebalance_piece(part, state, v, s, fr, t, h, q, rot, wb2, a, nl, index, j, ends):
    """
    Step a piece ``h`` (tau) of a drive period from ``t``, ``q`` into its step; next ``j``.

    The flow under the step's fit and the present command (:func:`loops.piece_step`), the
    bounce's exact step, the noises over ``h``, the window's share; with ``ends`` the period
    ends with it and the PI steps on its window (:func:`_rebalance_window`).
    """
    x, p, mu_z, seg, fit = v.x, v.p, v.c.mu_z, v.seg, fr.fit
    period = part[PART.grid_h.start] * electronics.DEMOD_SAMPLES
    _accumulate(fr.total, 0.5 * h, complex(x[2], x[3]) * rot, complex(x[0], x[1]) * rot)
    g, c1, c2 = fr.f[3], s.vecs[6], s.vecs[7]
    _command_forcing(fr.g, fr.cmd, a, g)
    for m in range(4):  # the fit from q on: c(q + r) = (c0 + c1 q + c2 q^2) + ...
        g[m] += fit[0, m] + q * (fit[1, m] + q * fit[2, m])
        c1[m] = fit[1, m] + 2.0 * q * fit[2, m]
        c2[m] = fit[2, m]
    loops.piece_step(x, h, s.l0, g, c1, c2, s.mats[0])
    x[4], x[5] = slow.bounce_step_by(x[4], x[5], t, h, seg, wb2, mu_z,
                                     slow.bounce_transition(h, wb2, mu_z))
    brownian, envelope = p[noise.P_BROWNIAN] != 0.0, p[noise.P_ENVELOPE] != 0.0
    if brownian or envelope:
        _flow_exponential(part, h, s.mats[0], s.mats[1])
    if brownian:
        chol = noise.brownian_factor(s.mats[0], h, p, s.diffusion, s.stationary, s.noise_mats)
        noise.slow_brownian(x, chol, h, p, nl[slow.NL_WB2], mu_z, index, j, v.z)
    if envelope:
        chol = noise.envelope_factor(s.mats[0], h, p, s.envelope, s.envelope_stationary,
                                     s.envelope_mats)
        noise.slow_envelope(x, chol, p, index, j, v.z)
    z_beta, z_alpha = complex(x[2], x[3]) * rot, complex(x[0], x[1]) * rot
    _accumulate(fr.total, 0.5 * h, z_beta, z_alpha)
    if ends:
        for m in range(4):
            fr.mean[m] = fr.total[m] / period
            fr.total[m] = 0.0
        _rebalance_window(part, state, v, fr, period)
    _rebalance_read(part, v, fr, z_beta, z_alpha, h, index, j)
    return j + 1


@jit(inline=True)
def _rebalance_window(part, state, v, fr, period):
    """Step the PI on a drive period's window ``fr.mean``, with the pickoff noise in it."""
    counter = int(state[STATE.fr_k.start]) + 1
    pickoff = part[PART.fr_pickoff.start]
    if pickoff != 0.0:
        _window_pickoff(fr.mean, pickoff, int(v.p[noise.P_SEED]), counter, v.z)
    loops.rebalance_step(fr.cmd, fr.xi, fr.mean, fr.kp, fr.ki, period)
    state[STATE.fr_k.start] = counter


@jit(inline=True)
def _window_pickoff(mean, pickoff, seed, counter, z):
    """Add what the demodulator reads of the pickoff noise over drive period ``counter``."""
    rng.normals(seed, rng.WINDOW_PICKOFF, counter, z[:4])
    for m in range(4):
        mean[m] += pickoff * z[m]


@jit(inline=True)
def _rebalance_read(part, v, fr, z_beta, z_alpha, h, index, sub):
    """:func:`_loop_read` of a rebalanced slow part over ``h`` (tau), its views made."""
    _readings(v, z_beta, z_alpha)
    loops.command_rates(v.readings, 0, fr.cmd, fr.v0, fr.scale)
    _chain_step(v, h / part[PART.w_t.start], index, sub)


@jit(inline=True)
def _rebalance_periods(part, state, v, s, fr, tau, m, q, rot, wb2, a, nl, index, j):
    """
    ``m`` whole drive periods from ``tau`` (a period's start), ``q`` into their step.

    Each period takes the exact linear map with the fit's forcing (``fr.f``: its rows 0-2
    from the step's start) and the command's (:func:`loops.period_maps`), the bounce's exact
    step, the noises (``j + n``: the interval's sub-step) and the PI on the period's window
    (trapezoidal, as the pieces'); the readings of each period's end go to the readout chain
    in one call (:func:`readout_chain.steps`).
    """
    x, p, mu_z, seg, z = v.x, v.p, v.c.mu_z, v.seg, v.z
    period = part[PART.grid_h.start] * electronics.DEMOD_SAMPLES
    cmd, xi, kp, ki, mean = fr.cmd, fr.xi, fr.kp, fr.ki, fr.mean
    f, e_t, p_t = fr.f, fr.e, fr.p
    bounce = slow.bounce_transition(period, wb2, mu_z)  # every period's
    brownian = p[noise.P_BROWNIAN] != 0.0
    envelope = p[noise.P_ENVELOPE] != 0.0
    chol, envelope_chol = view(part, PART.fr_chol), view(part, PART.fr_envelope_chol)
    pickoff, seed = part[PART.fr_pickoff.start], int(p[noise.P_SEED])
    y, wb2_noise, counter = s.vecs[7], nl[slow.NL_WB2], int(state[STATE.fr_k.start])
    u, readout, v0, scale = fr.readings, v.readout, fr.v0, fr.scale
    # the loop over locals: the views taken from the tuple and the counter kept in the state
    # inside it (_rebalance_window's) cost 130 ns a period more, measured
    for n in range(m):
        z_alpha0, z_beta0 = complex(x[0], x[1]) * rot, complex(x[2], x[3]) * rot
        qn = q + n * period
        for r in range(4):
            acc = f[0, r] + qn * (f[1, r] + qn * f[2, r])
            for c in range(4):
                acc += e_t[r, c] * x[c] + a * p_t[r, c] * cmd[c]
            y[r] = acc
        x[0], x[1], x[2], x[3] = y[0], y[1], y[2], y[3]
        t = tau + n * period
        x[4], x[5] = slow.bounce_step_by(x[4], x[5], t, period, seg, wb2, mu_z, bounce)
        if brownian:
            noise.slow_brownian(x, chol, period, p, wb2_noise, mu_z, index, j + n, z)
        if envelope:
            noise.slow_envelope(x, envelope_chol, p, index, j + n, z)
        z_alpha, z_beta = complex(x[0], x[1]) * rot, complex(x[2], x[3]) * rot
        mean[0] = 0.5 * (z_alpha0.real + z_alpha.real)
        mean[1] = 0.5 * (z_alpha0.imag + z_alpha.imag)
        mean[2] = 0.5 * (z_beta0.real + z_beta.real)
        mean[3] = 0.5 * (z_beta0.imag + z_beta.imag)
        counter += 1
        if pickoff != 0.0:
            _window_pickoff(mean, pickoff, seed, counter, z)
        loops.rebalance_step(cmd, xi, mean, kp, ki, period)
        at = n * readout_chain.CHANNELS
        _write_readings(u, at, z_beta, z_alpha, readout)
        loops.command_rates(u, at, cmd, v0, scale)
    state[STATE.fr_k.start] = counter
    readout_chain.steps(u, m, period / part[PART.w_t.start], seed, index, j,
                        p[noise.P_WHITE] != 0.0, v.chain, z)


@jit(inline=True)
def _null_half_step(part, state, v, s, z_beta, z_alpha, h):
    """
    Half a step ``h`` (tau) of the nulling's ``u`` on the amplitudes; the flow's ``b``.

    Called before and after each Lawson step, which runs with the ``u`` of its middle: the
    trapezoidal (Strang) splitting of the loop and the flow, second order in ``h``
    (docs/loops.md). Returns ``b`` with the forcing ``b_u u`` added.
    """
    u, q = vector(state, STATE.null_u), vector(state, STATE.null_read)
    loops.read_quadrature(z_beta, z_alpha, v.readout, q)
    loops.integrate(u, q, vector(part, PART.null_gain), 0.5 * h, vector(state, STATE.null_q),
                    part[PART.null_wc.start])
    return loops.slow_forcing(s.b, view(part, PART.null_b), u, view(state, STATE.null_flow_b))


@jit(inline=True)
def _looped(part, state, c):
    """Return ``c`` under the loops' present commands (full, cubic); ``c`` when all are off."""
    nulling, rebalance = part[PART.nulling.start] != 0.0, part[PART.rebalance.start] != 0.0
    driven = part[PART.drive.start] != 0.0
    if not (nulling or rebalance or driven):
        return c
    buf = vector(state, STATE.loop_coeffs)
    buf[:] = vector(part, PART.coeffs)
    if nulling:
        loops.null_groups(buf, vector(state, STATE.null_u))
    if rebalance:
        loops.rebalance_groups(buf, vector(state, STATE.fr_v), vector(part, PART.fr_unit))
    if driven:
        loops.drive_groups(buf, vector(state, STATE.drive_ap))
    return coeffs.unpack(buf)


@jit(inline=True)
def _null_period(part, state, v, zd):
    """Step the nulling's ``u`` over the drive period that ended, on its quadrature."""
    if part[PART.nulling.start] == 0.0:
        return
    q = vector(state, STATE.null_read)
    loops.read_quadrature(zd[1], zd[0], v.readout, q)
    loops.integrate(vector(state, STATE.null_u), q, vector(part, PART.null_gain),
                    part[PART.grid_h.start] * electronics.DEMOD_SAMPLES,
                    vector(state, STATE.null_q), part[PART.null_wc.start])


@jit(inline=True)
def _rebalance_period(part, state, zd):
    """Step force rebalance's PI over the drive period that ended, on its window ``zd``."""
    if part[PART.rebalance.start] == 0.0:
        return
    s = vector(state, STATE.fr_s)
    s[0], s[1], s[2], s[3] = zd[0].real, zd[0].imag, zd[1].real, zd[1].imag
    loops.rebalance_step(vector(state, STATE.fr_v), vector(state, STATE.fr_xi), s,
                         view(part, PART.fr_kp), view(part, PART.fr_ki),
                         part[PART.fr_period.start])


@jit(inline=True)
def _drive_period(part, state, v, period):
    """Step the drive loop over drive period ``period`` (its noises' counter)."""
    if part[PART.drive.start] == 0.0:
        return
    ap = vector(state, STATE.drive_ap)
    ap[0], ap[1] = loops.drive_period(ap[0], ap[1], vector(part, PART.drive_pole),
                                      vector(part, PART.drive_std), int(v.p[noise.P_SEED]),
                                      period, v.z[:2])


@jit
def _slow_inputs(part, state, chain, inputs, out):
    """
    :meth:`Emulator.update` of the slow model for each row of ``inputs``, in one call.

    Each input: its interval (:func:`_slow_interval`), the bias processes, the reading at its
    end from the tilts reconstructed there (:func:`_slow_begin`, :func:`_slow_end`). The
    first input (the time origin) has no interval: its reading settles the chain on the
    initial state. Force rebalance's parts run :func:`_rebalanced_inputs` instead.

    Parameters
    ----------
    part : (PART.size + noise,) float
        The part at its temperature (:data:`PART`, then the packed noise model).
    state : (STATE.size + bias + scratch,) float
        The run's state (:data:`STATE`), updated in place.
    chain : (readout_chain.chain_size(order),) float
        The readout chain's buffer (:func:`readout_chain.chain_views`), updated in place.
    inputs : (n, INPUT_SIZE) float
        Input rows (``IN_T``, ``IN_W``, ``IN_F``), SI.
    out : (n * READING_SIZE,) float
        The readings, row after row (flat: a reading's own buffer is one row).

    Returns
    -------
    int
        The index of the first row whose time does not follow the last one's (nothing of it
        or after it ran), or ``n``.
    """
    part, state, chain, inputs, out = _borrowed(part, state, chain, inputs, out)
    v, s = _run_views(part, state, chain), _slow_views(part, state)
    for i in range(inputs.shape[0]):
        dt, tau1 = _slow_begin(part, state, v, inputs[i])
        if dt != dt:
            return i
        if dt != 0.0:
            _slow_interval(part, state, v, s, v.seg[TAU0], tau1)
        _slow_end(part, state, v, s, inputs[i], dt, tau1, out[i])
    return inputs.shape[0]


@jit
def _rebalanced_inputs(part, state, chain, inputs, out):
    """
    :func:`_slow_inputs` of a force rebalance part (the same arguments and result).

    Its intervals are :func:`_rebalance_interval`'s, inlined with the functions it calls:
    a kernel of its own, so that the open-loop parts' kernel neither carries nor compiles
    them (docs/performance.md "Setup and test times").
    """
    part, state, chain, inputs, out = _borrowed(part, state, chain, inputs, out)
    v, s = _run_views(part, state, chain), _slow_views(part, state)
    fr = _rebalance_views(part, state)
    for i in range(inputs.shape[0]):
        dt, tau1 = _slow_begin(part, state, v, inputs[i])
        if dt != dt:
            return i
        if dt != 0.0:
            _rebalance_interval(part, state, v, s, fr, v.seg[TAU0], tau1)
        _slow_end(part, state, v, s, inputs[i], dt, tau1, out[i])
    return inputs.shape[0]


@jit(inline=True)
def _borrowed(part, state, chain, inputs, out):
    """
    Return the kernels' arguments as views without an owner, ``out`` as (n, READING_SIZE).

    Nothing for numba to count in the loops (:func:`layout.borrowed`): the caller keeps the
    arrays alive for the call and no view outlives it.
    """
    inputs = borrowed(inputs)
    return (borrowed(part), borrowed(state), borrowed(chain), inputs,
            shaped(borrowed(out), (inputs.shape[0], READING_SIZE)))


@jit(inline=True)
def _slow_begin(part, state, v, row):
    """
    Return the slow model's interval that ``row`` ends (s; :func:`_interval`) and ``tau1``.

    ``tau1`` is the model time at ``row``. At the first input (``dt`` 0) the reading of the
    initial state settles the readout chain; ``dt`` NaN: ``row`` is out of order.
    """
    dt = _interval(part, state, v, row)
    tau1 = part[PART.w_t.start] * (row[IN_T] - state[STATE.t0.start])
    if dt == 0.0:
        z_beta, z_alpha = _reference(part, state, v.x)
        _loop_read(part, state, v, z_beta, z_alpha, 0.0, 0, 0)
    return dt, tau1


@jit(inline=True)
def _slow_end(part, state, v, s, row, dt, tau1, out):
    """
    Finish the slow model's input ``row`` after its interval: bias, tilts, reading ``out``.

    The tilts are reconstructed at ``tau1`` from the amplitudes in the reference's frame
    (the drive loop's phase turns it).
    """
    x = v.x
    if dt != 0.0:
        noise.advance_bias(v.bias, dt, v.p, v.flicker_tau, v.flicker_sigma,
                           int(state[STATE.index.start]), v.z)
    seen = x
    if part[PART.drive.start] != 0.0:  # the reference's frame, where tau's phase is
        seen = vector(state, STATE.drive_ref)
        z_beta, z_alpha = _reference(part, state, x)
        seen[0], seen[1], seen[2], seen[3] = z_alpha.real, z_alpha.imag, z_beta.real, \
            z_beta.imag
    slow.tilt_signals(v.c, seen, tau1, v.seg, s.tilts)
    v.last[:] = row
    _finish(part, state, v, s.tilts[0], s.tilts[2], x[4], dt, row, out)


@jit(inline=True)
def _demodulated_interval(part, state, v, tau0, tau1):
    """
    Integrate the full or cubic model to ``tau1``, demodulating at each grid point ``k h``.

    The products ``2 x e^(i nu k h)`` of the current period go into the ring (n points a
    period); at each period's end ``zd`` gets their means, ``(Z_alpha, Z_beta)``, which step
    the readout chain. Noise, keyed by the grid point: Brownian kicks (:func:`noise.kick`)
    and the pickoff's samples on the tilts the demodulator reads.
    """
    x, p, z = v.x, v.p, v.z
    c = _looped(part, state, v.c)
    n = electronics.DEMOD_SAMPLES
    ring = vector(state, STATE.ring).view(np.complex128).reshape((2, n))
    zd = vector(state, STATE.zd).view(np.complex128)
    kick_chol = view(part, PART.kick_chol)
    model = int(part[PART.model.start])
    h = part[PART.grid_h.start]
    pickoff_std = part[PART.pickoff_std.start]
    start, rows = int(part[PART.env_start.start]), int(part[PART.env_rows.start])
    env = part[start:start + rows * environment.ROW.size].reshape((rows, environment.ROW.size))
    k = np.empty((integrate.RK_B.shape[0], 6))
    y = np.empty(6)
    k1 = int(math.floor(tau1 / h + 1e-9))
    tau = tau0
    seed = int(p[noise.P_SEED])
    for point in range(int(state[STATE.grid_k.start]) + 1, k1 + 1):
        # the last point may lie up to 1e-9 h past tau1 (the tolerance above): taken at tau1
        target = min(point * h, tau1)
        if target > tau:
            integrate.advance(model, x, tau, target, v.seg, c, env, integrate.STEPS_PER_PERIOD,
                              integrate.RK_A, integrate.RK_B, integrate.RK_C, k, y)
            tau = target
        if p[noise.P_BROWNIAN] != 0.0:
            noise.kick(x, h, kick_chol, seed, point, z)
        ref = 2.0 * np.exp(1j * (c.nu * point * h))
        if pickoff_std != 0.0:
            rng.normals(seed, rng.PICKOFF, point, z[:2])
            ring[0, point % n] = (x[0] + pickoff_std * z[0]) * ref
            ring[1, point % n] = (x[2] + pickoff_std * z[1]) * ref
        else:
            ring[0, point % n] = x[0] * ref
            ring[1, point % n] = x[2] * ref
        if point % n == 0:
            zd[0] = ring[0].sum() / n
            zd[1] = ring[1].sum() / n
            if zd[0] == zd[0]:
                _rebalance_period(part, state, zd)
                _loop_read(part, state, v, zd[1], zd[0], part[PART.period_s.start], point // n,
                           0)
                _null_period(part, state, v, zd)
                _drive_period(part, state, v, point // n)
                c = _looped(part, state, v.c)
    if tau1 > tau:
        integrate.advance(model, x, tau, tau1, v.seg, c, env, integrate.STEPS_PER_PERIOD,
                          integrate.RK_A, integrate.RK_B, integrate.RK_C, k, y)
    state[STATE.grid_k.start] = k1


@jit
def _fast_inputs(part, state, chain, inputs, out):
    """
    :func:`_slow_inputs` of the full and cubic models (the same arguments).

    Each input: its interval (:func:`_demodulated_interval`), the bias processes, the
    reading of the last whole drive period's amplitudes and the tilts at the input.
    """
    part, state, chain, inputs, out = _borrowed(part, state, chain, inputs, out)
    v = _run_views(part, state, chain)
    x = v.x
    for i in range(inputs.shape[0]):
        row = inputs[i]
        dt = _interval(part, state, v, row)
        if dt != dt:
            return i
        if dt > 0.0:
            _demodulated_interval(part, state, v, v.seg[TAU0],
                                  part[PART.w_t.start] * (row[IN_T] - state[STATE.t0.start]))
            noise.advance_bias(v.bias, dt, v.p, v.flicker_tau, v.flicker_sigma,
                               int(state[STATE.index.start]), v.z)
        v.last[:] = row
        _finish(part, state, v, x[0], x[2], x[4], dt, row, out[i])
    return inputs.shape[0]


class Reading(NamedTuple):
    """One sensor sample (SI); the arrays are views of the reading's own buffer."""

    t: float                  # s, the input time it represents
    rate: np.ndarray          # (2,) rad/s, estimates of Om1, Om2 (saturated on a fault)
    in_phase: np.ndarray      # (2,) rad
    quadrature: np.ndarray    # (2,) rad
    tilt: np.ndarray          # (3,) alpha (rad), beta (rad), z (m)
    true_rate: np.ndarray     # (3,) rad/s, the input
    faults: tuple[str, ...]   # () when healthy, else 'contact' and/or 'over range'
    model_in_phase: np.ndarray    # (2,) rad, the model's amplitudes before the readout chain
    model_quadrature: np.ndarray  # (2,) rad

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
    model_in_phase: np.ndarray    # (n, 2) rad
    model_quadrature: np.ndarray  # (n, 2) rad

    def take(self, rows) -> 'Readings':
        """Return rows ``rows`` (indices or a mask) of these readings."""
        return Readings(*(field[rows] for field in self))


class Emulator:
    """A gyroscope driven by input samples; see the module docstring."""

    def __init__(self, config: Config, model: str = 'slow', rate_range: float = math.inf,
                 initial: np.ndarray | None = None):
        if model not in MODELS:
            raise ValueError(f'unknown model {model!r} (one of {", ".join(MODELS)})')
        environment.check_model(config, model)
        self.config = config
        self.model = model
        self._rate_range = rate_range
        # the factory calibration is the one made at the reference temperature; the set-ups
        # do not depend on the noise (so a Monte Carlo over seeds shares them)
        self.gains = electronics.calibrate(config.mechanics().reference())
        self._part = config  # the part at its temperature now
        self._sc = config.scaling
        self._x0 = np.zeros(6) if initial is None else self._sc.state_from_si(initial)
        if model == 'slow':
            self._slow = slow.SlowStepper(config)  # the flow of its mechanics, its environment
            self._base_flow = self._slow.flow  # Floquet at the start temperature
        if model != 'slow':
            self._kernel = _fast_inputs
        elif config.electronics.sense.rebalanced:
            self._kernel = _rebalanced_inputs
        else:
            self._kernel = _slow_inputs
        self._noise = noise.noise_model(config, *((self._slow.flow.l0, self._slow.flow.g)
                                                  if model == 'slow' else ()))
        # the random vibration's realization, its window's grid indices and model times (s)
        self._random = environment.random(config) if model != 'slow' else None
        self._window = (0, 0)
        self._span = (0.0, 0.0)
        # the input time before which the window holds (no window: any)
        self._covered_until = math.inf if self._random is None else -math.inf
        self._nulling = loops.nulling(config.mechanics(), self.gains, self._slow.flow.l0
                                      if model == 'slow' else None) \
            if loops.enabled(config) else None
        self._rebalance = loops.rebalance(config) if config.electronics.sense.rebalanced else None
        # locked and noiseless the drive is the prescribed one: the slow model keeps its step
        self._drive = loops.drive(config, self._slow.flow.l0 if model == 'slow' else None) \
            if loops.drive_enabled(config) and (
            model != 'slow' or loops.moves(config)) else None
        self._variances: dict[float, tuple[float, float]] = {}
        self._chain = self._new_chain()
        bias = noise.initial_bias(self._noise)  # the bias processes' state
        scratch = max(8, 6 * (self._chain.order + 1), 2 * (self._noise.flicker_sigma.size + 1))
        self._state = np.zeros(STATE.size + bias.size + scratch)
        self._state[STATE.size:STATE.size + bias.size] = bias
        self._state[STATE.first.start] = 1.0
        self._state[STATE.drive_ap.start] = 1.0 if self._drive is None else self._drive.start
        self._state[STATE.zd.start:STATE.zd.stop] = np.nan  # no whole drive period yet
        self._clear_flow_cache()
        self._started = False
        self._packed = self._pack()
        self._rows = np.empty((1, INPUT_SIZE))  # update's input, as a batch of one
        self._row_views()

    def _row_views(self) -> None:
        """Make update's views of its input row: a slice per call costs as much as a copy."""
        self._row_w, self._row_f = self._rows[0, IN_W:IN_W + 3], self._rows[0, IN_F:IN_F + 3]

    def __getstate__(self) -> dict:
        """Return the state a copy gets (deepcopy, pickle): row views made of its own row."""
        state = self.__dict__.copy()
        del state['_row_w'], state['_row_f']
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._row_views()

    def _new_chain(self) -> readout_chain.Chain:
        """Return the readout chain: filter, white noise (pickoff through the readout, N)."""
        config = self.config
        psd = np.zeros((readout_chain.CHANNELS, readout_chain.CHANNELS))
        if self.model == 'slow' and config.noise.pickoff:
            # white pickoff noise on each demodulated amplitude component (two-sided PSD
            # sigma^2), through the part's linear readout; by force rebalance the rates get
            # theirs through the loop's window (_rebalance_interval), as the full model's
            lin = self._readout_matrix()
            if self._rebalance is not None:
                lin[:2] = 0.0
            psd += config.noise.pickoff**2 * lin @ lin.T
        psd[0, 0] += config.noise.rate_white**2
        psd[1, 1] += config.noise.rate_white**2
        return readout_chain.new_chain(config, psd)

    def _clear_flow_cache(self) -> None:
        """Empty the slow flow's cache of exponentials, valid for one flow (slow._exponentials)."""
        self._state[STATE.exp_h.start:STATE.exp_h.stop] = np.nan
        self._state[STATE.exp_cursor.start] = 0.0  # an int64 0 has the bits of 0.0

    def _pack(self) -> np.ndarray:
        """Return the part at its temperature as the kernels read it (:data:`PART`)."""
        part, sc = self._part, self._sc
        buf = np.zeros(PART.size)
        fields = {'model': integrate.MODEL_INDEX.get(self.model, -1), 'w_t': sc.w_t,
                  'force': sc.force_unit, 'contact': part.device.gap / sc.radius,
                  'radius': sc.radius, 'rate_range': self._rate_range,
                  'carried': carried_rate(part, self.gains),
                  'resolution': self.config.readout.resolution,
                  'n_flicker': self._noise.flicker_sigma.size, 'order': self._chain.order,
                  'coeffs': np.array(part.coeffs, dtype=float), 'readout': self.gains.packed,
                  'kick_chol': self._noise.kick_chol}
        h = 2 * math.pi / part.coeffs.nu / electronics.DEMOD_SAMPLES  # the loops' periods
        if self.model == 'slow':
            flow = self._slow.flow
            fields.update(max_step=self._slow.max_step, l0=flow.l0, l3=flow.l3, k=flow.k,
                          b=flow.b, nl=flow.nl, grid_h=h)
        else:
            fields.update(grid_h=h, period_s=2 * math.pi / part.w_d,
                          pickoff_std=self.config.noise.pickoff * math.sqrt(sc.w_t / (2 * h)))
        fields.update(self._nulling_fields())
        fields.update(self._rebalance_fields(h * electronics.DEMOD_SAMPLES))
        if self._drive is not None:
            fields.update(drive=1.0, drive_pole=self._drive.pole, drive_std=self._drive.std,
                          drive_l2=self._drive.l2, drive_wb2=self._drive.wb2)
        env = environment.pack(part) if self.model != 'slow' else self._slow.env
        if self._random is not None:
            env, *self._window = self._random.window(env, *self._span, sc)
            self._covered_until = -math.inf  # the time origin may move: _cover checks again
        fields.update(env_start=PART.size + self._noise.buf.size, env_rows=env.shape[0])
        for name, value in fields.items():
            field = getattr(PART, name)
            buf[field.start:field.stop] = np.ravel(value)
        return np.concatenate([buf, self._noise.buf, env.ravel()])

    def _nulling_fields(self) -> dict:
        """Return the quadrature nulling's fields of :data:`PART` (none when it is off)."""
        if self._nulling is None:
            return {}
        fields = {'nulling': 1.0, 'null_gain': self._nulling.gain, 'null_b': self._nulling.b_u,
                  'null_wc': self._nulling.w_c}
        if self.model == 'slow':  # the flow takes its zero-rate forcing, b_u u, whatever b is
            nl = self._slow.flow.nl.copy()
            nl[slow.NL_FORCED] = 1.0
            fields['nl'] = nl
        return fields

    def _rebalance_fields(self, period: float) -> dict:
        """Return force rebalance's fields of :data:`PART` (none when the sense is open)."""
        r = self._rebalance
        if r is None:
            return {}
        part = self._part
        fields = {'rebalance': 1.0, 'fr_kp': r.kp, 'fr_ki': r.ki,
                  'fr_g': loops.forcing_per_command(r, part), 'fr_unit': loops.command_unit(part),
                  'fr_period': coeffs.drive_period(part.coeffs), 'fr_v0': r.v0,
                  'fr_scale': r.scale}
        if self.model == 'slow':  # the flow takes its zero-rate forcing, G v, whatever b is
            nl = self._slow.flow.nl.copy()
            nl[slow.NL_FORCED] = 1.0
            fields['nl'] = nl
            # a two-sided density p^2 on each amplitude, averaged over the period T: p^2 / T
            fields['fr_pickoff'] = self.config.noise.pickoff * math.sqrt(
                self._sc.w_t / fields['fr_period'])
            # periods a step (_rebalance_step), T the kernels' own drive period
            whole = math.floor(self._slow.max_step / period * (1 + 1e-12))
            fields['fr_block'] = min(FR_BLOCK, max(1, whole))
            fields['fr_e'], fields['fr_p'], fields['fr_psi'] = loops.period_maps(
                self._slow.flow.l0, fields['fr_g'], period)
            fields['fr_chol'], fields['fr_envelope_chol'] = self._period_factors(
                fields['fr_e'], period)
            # a step's exp(L0 h/2) (h up to fr_block periods), a piece's exp(L0 h)
            fields['fr_powers'], fields['fr_terms'], fields['fr_squarings'] = mat4.powers(
                self._slow.flow.l0, max(0.5 * fields['fr_block'], 1.0) * period)
        return fields

    def _period_factors(self, e: np.ndarray, period: float) -> tuple:
        """Return the Brownian and envelope increments' factors over a drive period (tau)."""
        buf, n = self._noise.buf, self._noise.flicker_sigma.size
        p, diffusion, stationary, _, _ = noise.noise_views(buf, n)
        envelope, envelope_stationary = noise.envelope_views(buf, n)
        mats = np.zeros((3, 4, 4))
        chol = noise.brownian_factor(e, period, p, diffusion, stationary, mats).copy()
        return chol, noise.envelope_factor(e, period, p, envelope, envelope_stationary, mats)

    def nulling(self) -> dict[str, float]:
        """Return the nulling's diagnostics: ``u`` and whether it settled (empty: off)."""
        if self._nulling is None:
            return {}
        state = self._state
        u = state[STATE.null_u.start:STATE.null_u.stop].copy()
        q = state[STATE.null_q.start:STATE.null_q.stop]
        m = loops.dc_gain(self.config.mechanics().reference(), self.gains)
        return {'nulling u1': float(u[0]), 'nulling u2': float(u[1]),
                'nulling settled': float(self._started and loops.settled(q, u, m, self.gains))}

    def rebalance(self) -> dict[str, float]:
        """Return force rebalance's diagnostics: its command and the window it leaves (rad)."""
        if self._rebalance is None:
            return {}
        state = self._state
        v, s = state[STATE.fr_v.start:STATE.fr_v.stop], state[STATE.fr_s.start:STATE.fr_s.stop]
        names = ('v_c1', 'v_c2', 'v_s1', 'v_s2')
        return {**{f'rebalance {name}': float(x) for name, x in zip(names, v)},
                'rebalance residual (rad)': float(np.abs(s).max())}

    def loop_states(self) -> dict[str, float]:
        """Return the loops' states: :meth:`nulling`'s, :meth:`rebalance`'s, :meth:`drive`'s."""
        return {**self.nulling(), **self.rebalance(), **self.drive()}

    def drive(self) -> dict[str, float]:
        """Return the drive loop's diagnostics: amplitude (of Phi), phase, locked (empty: off)."""
        if self._drive is None:
            return {}
        a, theta = self._state[STATE.drive_ap.start:STATE.drive_ap.stop]
        return {'drive amplitude': float(a), 'drive phase (rad)': float(theta),
                'drive locked': float(abs(1.0 - a) <= loops.LOCK)}

    @property
    def rate_range(self) -> float:
        """Rate range (rad/s): readings beyond it saturate with the ``over range`` fault."""
        return self._rate_range

    @rate_range.setter
    def rate_range(self, value: float) -> None:
        self._rate_range = value
        self._packed[PART.rate_range.start] = value

    @property
    def carried_rate(self) -> float:
        """The largest in-plane rate (rad/s) the model carries now; beyond: ``input limit``."""
        return float(self._packed[PART.carried.start])

    @property
    def state(self) -> np.ndarray:
        """The model's dimensionless state (6,) now: a view (slow: amplitudes and bounce)."""
        return self._state[STATE.x.start:STATE.x.stop]

    def _readout_matrix(self) -> np.ndarray:
        """Return the readout's linear part: (rates, amplitudes) per amplitude component."""
        basis = [(1, 0), (1j, 0), (0, 1), (0, 1j)]
        zero = np.array(self._read(0j, 0j))
        return np.column_stack([np.array(self._read(complex(a), complex(b))) - zero
                                for a, b in basis])

    def _read(self, z_beta: complex, z_alpha: complex) -> tuple[float, ...]:
        r1, r2, p1, p2 = electronics.read(z_beta, z_alpha, self.gains.packed)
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
        """Return the readout's figures (filter bandwidth, group delay, noise), the loops'."""
        return {'bandwidth (Hz)': self.config.readout.bandwidth_hz or math.inf,
                'group delay (s)': readout_chain.group_delay(self.config),
                'noise': float(self._noise.any), **self.loop_states()}


    @property
    def started(self) -> bool:
        """Whether a first sample has set the time origin."""
        return self._started

    def update(self, t: float, w: np.ndarray, f: np.ndarray,
               temperature_c: float | None = None) -> Reading:
        """
        Advance to time ``t`` (s) with rate ``w`` (rad/s) and specific force ``f`` (m/s^2).

        The first call sets the time origin and the drive phase 0. Pass ``t`` from a nearby
        origin (e.g. seconds since the first stamp, from integer nanoseconds): a float of
        epoch seconds has a 0.2 us resolution, a visible drive phase at tens of kHz.
        ``temperature_c`` (deg C, None: unchanged) holds from ``t`` on: the interval that
        ends at ``t`` ran at the previous temperature; the part is re-derived when it moves
        by ``TEMPERATURE_QUANTUM`` or more.
        """
        rows = self._rows
        rows[0, IN_T] = t
        self._row_w[...] = w
        self._row_f[...] = f
        values = np.empty(READING_SIZE)
        if self._started and t < self._covered_until and (
                temperature_c is None or not self._moves(temperature_c)):
            # most calls, the node's too (its temperature rarely moves): the kernel alone
            if not self._kernel(self._packed, self._state, self._chain.buf, rows, values):
                self._refuse(rows, 0)
        else:
            self._feed(rows, values, temperature_c)
        rate, in_phase, quadrature, tilt, true_rate, model_in_phase, model_quadrature = _READING
        # the named tuple made as its own __new__ makes it, without that Python-level call
        return tuple.__new__(Reading, (
            t, values[rate], values[in_phase], values[quadrature], values[tilt],
            values[true_rate], FAULTS[int(values[FAULT])], values[model_in_phase],
            values[model_quadrature]))

    def run(self, t: np.ndarray, w: np.ndarray, f: np.ndarray) -> Readings:
        """
        Feed samples ``t`` (n,) s, ``w`` (n, 3) rad/s, ``f`` (n, 3) m/s^2 in one call.

        The batch form of :meth:`update`, continuing from any earlier samples: the same
        kernel over the same state, so the same readings, bit for bit, as arrays.
        """
        t = np.asarray(t, dtype=float)
        rows = np.empty((len(t), INPUT_SIZE))
        rows[:, IN_T] = t
        rows[:, IN_W:IN_W + 3] = np.asarray(w, dtype=float).reshape(len(t), 3)
        rows[:, IN_F:IN_F + 3] = np.asarray(f, dtype=float).reshape(len(t), 3)
        flat = np.empty(len(t) * READING_SIZE)
        if len(t):
            self._feed(rows, flat, None)
        values = flat.reshape(len(t), READING_SIZE)
        rate, in_phase, quadrature, tilt, true_rate, model_in_phase, model_quadrature = (
            values[:, field] for field in _READING)
        return Readings(t=t.copy(), rate=rate, in_phase=in_phase, quadrature=quadrature,
                        tilt=tilt, true_rate=true_rate, faults=values[:, FAULT].astype(np.int8),
                        model_in_phase=model_in_phase, model_quadrature=model_quadrature)

    def _feed(self, rows: np.ndarray, values: np.ndarray, temperature_c: float | None) -> None:
        """Run the model's kernel over ``rows`` into ``values`` (flat); then the temperature."""
        moved = temperature_c is not None and self._moves(temperature_c)
        if not self._started:
            if moved:  # the part starts at this temperature
                self._set_temperature(rows[0, IN_T], float(temperature_c))
                moved = False
            self._start(rows[0])
        if self._random is None:
            done = self._kernel(self._packed, self._state, self._chain.buf, rows, values)
        else:
            done = self._feed_random(rows, values)
        if done < len(rows):
            self._refuse(rows, done)
        if moved:
            self._set_temperature(rows[-1, IN_T], float(temperature_c))

    def _moves(self, temperature_c: float) -> bool:
        """Whether ``temperature_c`` (deg C) is far enough from the part's to re-derive it."""
        return abs(temperature_c - self.temperature_c) >= TEMPERATURE_QUANTUM

    def _feed_random(self, rows: np.ndarray, values: np.ndarray) -> int:
        """
        Run the kernel over ``rows`` in pieces of at most a block of the random vibration.

        Before each piece the window is made to hold its time span (:meth:`_cover`); the
        kernel steps row by row, so the pieces give the readings of one call, bit for bit.
        Returns the rows done, as the kernel does.
        """
        span = self._random.block * self._random.dt
        state, done = self._state, 0
        while done < len(rows):
            t_a = rows[done, IN_T] if state[STATE.first.start] else state[STATE.last.start + IN_T]
            stop = max(done + 1, int(np.searchsorted(rows[:, IN_T], t_a + span, side='right')))
            self._cover(t_a, float(np.max(rows[done:stop, IN_T])))
            n = self._kernel(self._packed, state, self._chain.buf, rows[done:stop],
                             values[done * READING_SIZE:stop * READING_SIZE])
            done += n
            if done < stop:
                break
        return done

    def _cover(self, t_a: float, t_b: float) -> None:
        """Make the part buffer's window of the random vibration hold input times [t_a, t_b]."""
        random, t0 = self._random, self._state[STATE.t0.start]
        k_lo = max(0, math.floor((t_a - t0) / random.dt) - 1)
        k_hi = math.floor((t_b - t0) / random.dt) + 2
        if not self._window[0] <= k_lo <= k_hi < self._window[1]:
            self._span = (t_a - t0, t_b - t0)
            env, *self._window = random.window(environment.pack(self._part), *self._span,
                                               self._sc)
            start = PART.size + self._noise.buf.size
            self._packed = np.concatenate([self._packed[:start], env.ravel()])
            self._packed[PART.env_rows.start] = env.shape[0]
        self._covered_until = t0 + (self._window[1] - 2) * random.dt

    def _refuse(self, rows: np.ndarray, done: int) -> None:
        """Raise the error of input ``rows[done]``, whose time does not follow the last one's."""
        last = rows[done - 1, IN_T] if done else self._state[STATE.last.start + IN_T]
        raise ValueError(f'time {rows[done, IN_T]!r} does not follow {float(last)!r}')

    def _start(self, row: np.ndarray) -> None:
        """Set the time origin at input ``row`` and the model's initial state."""
        state = self._state
        state[STATE.t0.start] = row[IN_T]
        x = self._x0
        if self.model == 'slow':
            w = np.empty(3)
            _carry(row[IN_W:IN_W + 3], self._packed[PART.carried.start], w)
            x = self._slow.initial(self._x0, self._sc.rate(w),
                                   self._sc.force(np.array([0.0, 0.0, row[IN_F + 2]]))[2])
            if self._drive is not None and self._drive.start == 0.0:
                x[:4] = self._x0[:4]  # from rest: no drive, nothing forces the tilts yet
        state[STATE.x.start:STATE.x.stop] = x
        self._started = True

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
        state = self._state
        if self._started:
            t0 = state[STATE.t0.start]
            state[STATE.t0.start] = t - old_w_d * (t - t0) / self._part.w_d
        self._sc = self._part.scaling
        ratio = old_w_t / self._sc.w_t
        x = self.state
        if self.model == 'slow':
            # the Floquet flow moved by the closed form's change (0.2 ms, not a 0.5 s set-up)
            flow = temperature.flow_at(self._base_flow, self._part.mechanics())
            self._slow = slow.SlowStepper(self._part, flow=flow)
            x[5] *= ratio
        else:
            x[1::2] *= ratio
        self._noise = noise.noise_model(self._part, *((self._slow.flow.l0, self._slow.flow.g)
                                                      if self.model == 'slow' else ()))
        self._clear_flow_cache()  # the exponentials of the old flow
        self._packed = self._pack()
        self._variances = {}
