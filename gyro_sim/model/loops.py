"""
The electronics loops of ``../shared/MODEL.md`` section 11: quadrature nulling, force rebalance.

Electrodes apply the tilt torque of the potential term ``U += -Kt phi (u1 alpha + u2 beta)``,
the drive-sense stiffness coupling's ``Kt phi (k1 alpha + k2 beta)`` with the opposite sign,
so a part nulled by ``u`` is mechanically the open-loop part with ``k - u``
(:func:`nulled`). ``u`` integrates the part's own demodulated quadrature (axis 1 reads beta,
so its quadrature drives ``u2``; axis 2's drives ``u1``): ``u_m' = -g_m q_k``, the gain
``g_m = w_c / M_km`` from the plant's DC gain ``M = dq/du`` (:func:`dc_gain`, the full
model's zero-rate response), so that the loop is first order with the closed-loop pole
``-w_c = -2 pi bandwidth_hz``. :func:`settled_u` finds the settled ``u`` on the full model,
:func:`calibrate` calibrates the closed-loop part there (the factory's calibration when the
loop is on). The emulator's kernels step ``u`` (:func:`integrate`, ``u = 0`` at power-on) in
the part's time: once per demodulated drive period in the full and cubic models, which then
run with the groups of :func:`null_groups`; around each of the slow flow's Lawson steps by
halves (a trapezoidal, Strang splitting) in the slow model, whose zero-rate forcing gains
``b_u u`` (:func:`slow_forcing`; ``b_u = -L0 ds0/du``, :func:`state_per_u`). Derivation and
measurements: ``docs/loops.md``.

Force rebalance commands ``v = (v_c1, v_c2, v_s1, v_s2)``, acting as ``h -> h - v_c``,
``k -> k - v_s`` (:func:`rebalanced`, :func:`rebalance_groups`), from the PI ``v = -Kp s -
Ki int s`` on the window's amplitudes, ``Kp = w_c G^-1``, ``Ki = w_c M^-1`` with ``M = ds/dv``
(:func:`state_per_v`) and ``G = -L0 M`` (:func:`rebalance`), stepped once per drive period on
every model (:func:`rebalance_step`). The rate is the in-phase command through the
closed-loop factory calibration (:func:`rebalance_calibration`).

The drive loop holds the drive's amplitude ``Phi A`` and phase ``theta`` by first-order loops
stepped once per drive period (:func:`drive`, :func:`drive_step`): the full and cubic models
run the next period with its groups (:func:`drive_groups`), the slow model in the drive's
frame with its terms at ``A`` (:func:`drive_flow`), read in the reference's (:func:`rotate`).
:func:`reading_per_amplitude` gives the steady reading's dependence on ``A``, which the
start-up's and the amplitude noise's closed forms use.
"""

from dataclasses import replace
from functools import lru_cache
import math
from typing import NamedTuple

import numpy as np

from gyro_sim.model import coeffs, electronics, rng, setup_cache, slow
from gyro_sim.model.jit import jit
from gyro_sim.model.params import Config, Electronics

#: Step of the central difference in ``u``, relative to the largest ``|k|`` of the part (at
#: least ``U_STEP_FLOOR``): the zero-rate response is linear in ``u`` to 1e-4 over the part's
#: whole ``k`` (docs/loops.md), so the step only has to stay above round-off.
U_STEP = 1e-2
U_STEP_FLOOR = 1e-7
#: The settled ``u``'s fixed point stops when a step moves ``u`` by less than this, relative.
SETTLE_TOL = 1e-12
SETTLE_ITERATIONS = 12
#: Settled: each axis' quadrature is below this share of what its ``u`` cancels (``M u``),
#: or below ``SETTLED_FLOOR`` rad/s rate-equivalent (a part with no quadrature to null).
SETTLED = 0.01
SETTLED_FLOOR = 1e-4


def enabled(config: Config) -> bool:
    """Whether ``config``'s quadrature nulling is on."""
    return config.electronics.quadrature_nulling.enabled


def nulled(config: Config, u) -> Config:
    """Return the open-loop part with the nulling torque ``u`` applied: ``k -> k - u``."""
    im = config.imperfections
    k1, k2 = im.drive_sense_stiffness
    return replace(config, electronics=Electronics(), imperfections=replace(
        im, drive_sense_stiffness=(k1 - float(u[0]), k2 - float(u[1]))))


def zero_rate_state(config: Config, u, model: str = 'full',
                    force_si: tuple[float, float, float] = electronics.FLAT) -> np.ndarray:
    """``(Re Z_alpha, Im Z_alpha, Re Z_beta, Im Z_beta)`` at rest under ``force_si``, nulled."""
    z_beta, z_alpha, _ = electronics.zero_rate_response(nulled(config, u), force_si, model)
    return np.array([z_alpha.real, z_alpha.imag, z_beta.real, z_beta.imag])


def u_step(config: Config) -> float:
    """Return the central difference's step in ``u`` (see ``U_STEP``)."""
    k = config.imperfections.drive_sense_stiffness
    return max(U_STEP * max(abs(k[0]), abs(k[1])), U_STEP_FLOOR)


def _central_difference(state, n: int, step: float) -> np.ndarray:
    """Return ``d state / d x`` (4 x n, read-only) at ``x = 0``: central differences."""
    out = np.empty((4, n))
    for m in range(n):
        dx = np.zeros(n)
        dx[m] = step
        out[:, m] = (state(dx) - state(-dx)) / (2 * step)
    out.flags.writeable = False
    return out


@lru_cache(maxsize=32)
def state_per_u(config: Config, model: str = 'full') -> np.ndarray:
    """Return ``ds0/du`` (4 x 2): the zero-rate demodulated state per unit ``u`` at ``u = 0``."""
    return _central_difference(lambda du: zero_rate_state(config, du, model), 2,
                               u_step(config))


def quadrature(readout: electronics.Readout, s: np.ndarray) -> np.ndarray:
    """Return the quadrature (rad, axes 1, 2) of demodulated state ``s`` through ``readout``."""
    _, _, p1, p2 = electronics.read(complex(s[2], s[3]), complex(s[0], s[1]), readout.packed)
    return np.array([p1.imag, p2.imag])


def dc_gain(config: Config, readout: electronics.Readout, model: str = 'full') -> np.ndarray:
    """``M[k, m] = dq_k/du_m`` (rad per unit ``u``): the plant the loop sees, at DC."""
    ds = state_per_u(config, model)
    return np.column_stack([quadrature(readout, ds[:, m]) for m in range(2)])


@lru_cache(maxsize=64)
@setup_cache.on_disk('nulling')
def settled_u(config: Config, model: str = 'full',
              force_si: tuple[float, float, float] = electronics.FLAT) -> np.ndarray:
    """
    Return the settled nulling ``u`` (2,): the quadrature the part reads is zero there.

    At the factory's conditions (reference temperature, 1 g on E3) the readout is the
    calibration of the nulled part itself, so a fixed point: Newton steps ``u -= M^-1 q(u)``
    with the readout of each ``u``'s calibration (the gains' phase moves with ``u`` only at
    second order: 3 steps). Elsewhere (another temperature, specific force ``force_si``) the
    loop reads through the factory's readout.
    """
    reference = config.temperature.initial_c == config.temperature.reference_c \
        and tuple(force_si) == electronics.FLAT
    factory = None if reference else calibrate(config.reference(), model)
    u = np.zeros(2)
    gain = None
    for _ in range(SETTLE_ITERATIONS):
        part = nulled(config, u)
        readout = electronics.calibrate(part, model) if reference else factory
        if gain is None:
            gain = dc_gain(config, readout, model)
        q = quadrature(readout, zero_rate_state(config, u, model, tuple(force_si)))
        step = np.linalg.solve(gain, q)
        u = u - step
        if np.abs(step).max() <= SETTLE_TOL * max(np.abs(u).max(), U_STEP_FLOOR):
            break
    u.flags.writeable = False
    return u


def calibrate(config: Config, model: str = 'full') -> electronics.Readout:
    """Calibrate the closed-loop part as the factory does: the nulled part at settled ``u``."""
    return electronics.calibrate(nulled(config, settled_u(config, model)), model)


def settled_part(config: Config, force_si: tuple[float, float, float] = electronics.FLAT,
                 model: str = 'full') -> Config:
    """
    Return the part as it runs at rest under ``force_si``: ``config`` itself with the loop off.

    With nulling on, the open-loop part nulled at the loop's settled ``u`` there, which the
    open-loop procedures (steady responses, rate tables) then read through the closed-loop
    calibration.
    """
    if not enabled(config):
        return config
    return nulled(config, settled_u(config, model, tuple(force_si)))


def closed_forms(config: Config) -> dict:
    """
    Return ``imperfections.closed_forms`` of the closed-loop ``config`` (docs/loops.md).

    The closed forms are linear in ``u``: two unit steps give the quadrature's ``M`` and the
    raw bias' ``B = dbias/du``. The table is that of the part nulled to zero closed-form
    quadrature, ``u = -M^-1 q(0)``; the loop settles again under each specific force, so the
    g-sensitivities become ``g_bias - B M^-1 g_quad`` and the quadrature's vanish.
    """
    from gyro_sim.model import imperfections  # it builds on electronics, as this module

    bias_key, quad_key = 'zero-rate bias, raw (rad/s)', 'quadrature (rad)'
    tables = [imperfections.closed_forms(nulled(config, u))
              for u in (np.zeros(2), *(u_step(config) * np.eye(2)))]
    q0, b0 = (np.array(tables[0][key]) for key in (quad_key, bias_key))
    m = np.column_stack([(np.array(t[quad_key]) - q0) / u_step(config) for t in tables[1:]])
    b = np.column_stack([(np.array(t[bias_key]) - b0) / u_step(config) for t in tables[1:]])
    table = imperfections.closed_forms(nulled(config, -np.linalg.solve(m, q0)))
    g_quad = np.array(table['quadrature g-sensitivity (rad per m/s^2)'])
    g_bias = np.array(table['bias g-sensitivity (rad/s per m/s^2)'])
    table['bias g-sensitivity (rad/s per m/s^2)'] = (g_bias - b @ np.linalg.solve(m, g_quad)
                                                     ).tolist()
    for key in ('quadrature g-sensitivity (rad per m/s^2)',
                'quadrature g-sensitivity, rate-equivalent (rad/s per m/s^2)'):
        table[key] = np.zeros((2, 3)).tolist()
    return table


class Nulling(NamedTuple):
    """The loop's constants as the kernels take them (``PART``'s ``null_*`` fields)."""

    gain: np.ndarray   # (2,) per tau and rad of quadrature: u1 from axis 2's, u2 from axis 1's
    b_u: np.ndarray    # (4, 2) the slow flow's zero-rate forcing per unit u (zero: full, cubic)
    w_c: float         # the closed-loop bandwidth, per tau


def nulling(config: Config, readout: electronics.Readout, l0: np.ndarray | None) -> Nulling:
    """
    Return the loop of ``config`` (calibrated by ``readout``); ``l0``: the slow flow's or None.

    Per axis, the part's own readout: ``u1' = -w_c q_2 / M[1, 0]``, ``u2' = -w_c q_1 /
    M[0, 1]`` (per ``tau``: ``w_c / w_t``), the DC gain at the reference temperature.
    """
    reference = config.reference()
    w_c = 2 * math.pi * config.electronics.quadrature_nulling.bandwidth_hz / reference.w_t
    m = dc_gain(reference, readout)
    gain = np.array([w_c / m[1, 0], w_c / m[0, 1]])
    b_u = np.zeros((4, 2)) if l0 is None else -l0 @ state_per_u(config)
    return Nulling(gain, b_u, w_c)


def settled(q: np.ndarray, u: np.ndarray, m: np.ndarray, readout: electronics.Readout) -> bool:
    """Whether the loop has settled: the smoothed ``|q_k| <= SETTLED |M u|_k`` or the floor."""
    cancelled = np.abs(m @ u)
    floor = SETTLED_FLOOR * np.array([abs(readout.g1), abs(readout.g2)])
    return bool(np.all((np.abs(q) <= SETTLED * cancelled) | (np.abs(q) <= floor)))


#: Where ``k_ds1``, ``k_ds2`` are in a packed ``Coeffs``.
K_DS1 = coeffs.Coeffs._fields.index('k_ds1')
K_DS2 = coeffs.Coeffs._fields.index('k_ds2')
KT = coeffs.Coeffs._fields.index('kt')


@jit(inline=True)
def null_groups(buf, u):
    """Apply the nulling torque ``u`` (2,) to the packed groups ``buf``: ``k_ds -= u kt``."""
    buf[K_DS1] -= u[0] * buf[KT]
    buf[K_DS2] -= u[1] * buf[KT]


@jit(inline=True)
def integrate(u, q, gain, dt, smoothed, w_c):
    """
    Step ``u_m' = -gain_m q`` by ``dt`` (tau): ``u1`` on axis 2's ``q``, ``u2`` on axis 1's.

    ``smoothed`` follows ``q`` through a first-order low-pass at the loop's ``w_c`` (per
    tau): the settled flag's signal, free of the rotor's noise at the drive-to-tilt beat.
    """
    u[0] -= gain[0] * q[1] * dt
    u[1] -= gain[1] * q[0] * dt
    a = 1.0 - math.exp(-w_c * dt)
    smoothed[0] += a * (q[0] - smoothed[0])
    smoothed[1] += a * (q[1] - smoothed[1])


@jit(inline=True)
def read_quadrature(z_beta, z_alpha, readout, out):
    """Write the part's quadrature (rad) of amplitudes ``Z_beta, Z_alpha`` into ``out``."""
    _, _, p1, p2 = electronics.read(z_beta, z_alpha, readout)
    out[0], out[1] = p1.imag, p2.imag


@jit(inline=True)
def slow_forcing(b, b_u, u, out):
    """Return the slow flow's ``b`` with the nulling's forcing ``b_u u`` added, in ``out``."""
    out[:, :] = b
    for m in range(4):
        out[m, 0] += b_u[m, 0] * u[0] + b_u[m, 1] * u[1]
    return out


# Force rebalance (docs/loops.md, "Force rebalance"): the command v = (v_c1, v_c2, v_s1, v_s2)
# acts as h -> h - v_c, k -> k - v_s at the reference temperature (electrodes' torques,
# :func:`command_unit`); the PI v = -Kp s - Ki int s on the window's amplitudes.

#: Where ``mu_ds1``, ``mu_ds2`` are in a packed ``Coeffs``.
MU_DS1 = coeffs.Coeffs._fields.index('mu_ds1')
MU_DS2 = coeffs.Coeffs._fields.index('mu_ds2')


def command_unit(config: Config) -> np.ndarray:
    """
    Return the groups (4,) one unit of each command adds to ``mu_ds1, mu_ds2, k_ds1, k_ds2``.

    The electrodes' torque per unit command is fixed (SI), but for ``1 + feedback_tc (T -
    T0)``: at the reference ``mu_t`` and ``kt``, whose torques per ``I w_t^2`` the command
    at the drive's velocity (per ``I w_t w_d``) and position (per ``I w_t^2``) gives at
    ``T`` (docs/loops.md).
    """
    ref = config.reference()
    c0 = ref.coeffs
    t = config.temperature
    feedback = 1.0 + config.electronics.sense.feedback_tc * (t.initial_c - t.reference_c)
    mu = c0.mu_t * ((ref.w_t * ref.w_d) / (config.w_t * config.w_d)) * feedback
    k = c0.kt * (ref.w_t / config.w_t) ** 2 * feedback
    return np.array([mu, mu, k, k])


def rebalanced(config: Config, v) -> Config:
    """Return the open-loop part under the command ``v`` (4,): its groups less ``v`` units."""
    im, c = config.imperfections, config.coeffs
    h, k = im.drive_sense_damping, im.drive_sense_stiffness
    unit = command_unit(config)
    dh = (float(v[0]) * (unit[0] / c.mu_t), float(v[1]) * (unit[1] / c.mu_t))
    dk = (float(v[2]) * (unit[2] / c.kt), float(v[3]) * (unit[3] / c.kt))
    return replace(config, electronics=Electronics(), imperfections=replace(
        im, drive_sense_damping=(h[0] - dh[0], h[1] - dh[1]),
        drive_sense_stiffness=(k[0] - dk[0], k[1] - dk[1])))


def window_state(config: Config, v, rate_si=(0.0, 0.0, 0.0), model: str = 'full',
                 force_si: tuple[float, float, float] = electronics.FLAT) -> np.ndarray:
    """Return ``s`` (Re, Im of ``Z_alpha``, ``Z_beta``), steady at ``rate_si``, under ``v``."""
    z_beta, z_alpha = _steady(rebalanced(config, v), rate_si, force_si, model)[:2]
    return np.array([z_alpha.real, z_alpha.imag, z_beta.real, z_beta.imag])


def _steady(config: Config, rate_si, force_si, model: str) -> tuple[complex, complex, float]:
    """``(Z_beta, Z_alpha, largest tilt / R)`` of ``config``'s steady orbit at rest, turning."""
    c = config.coeffs
    path = electronics.periodic_orbit(model, c, electronics.rest_segment(
        config, np.asarray(rate_si, dtype=float), tuple(force_si)))
    z_beta, z_alpha = electronics.orbit_amplitudes(c, path)
    return z_beta, z_alpha, float(np.hypot(path[:, 0], path[:, 2]).max())


def v_step(config: Config) -> float:
    """Return the central difference's step in ``v``: ``U_STEP`` of the largest ``|h|, |k|``."""
    im = config.imperfections
    largest = max(map(abs, (*im.drive_sense_damping, *im.drive_sense_stiffness)))
    return max(U_STEP * largest, U_STEP_FLOOR)


@lru_cache(maxsize=32)
def state_per_v(config: Config, model: str = 'full') -> np.ndarray:
    """Return ``M = ds/dv`` (4 x 4) at zero rate and ``v = 0`` (eight shootings)."""
    return _central_difference(lambda dv: window_state(config, dv, model=model), 4,
                               v_step(config))


def settled_v(config: Config, rate_si=(0.0, 0.0, 0.0), model: str = 'full',
              force_si: tuple[float, float, float] = electronics.FLAT,
              guess: np.ndarray | None = None) -> np.ndarray:
    """
    Return the settled command (4,) at a constant rate under ``force_si``: ``s = 0``.

    Newton steps ``v -= M^-1 s(v)`` with the reference part's ``M`` from ``guess`` (0 when
    None), while the residual ``|s|`` at least halves (then it is the shooting's round-off);
    the loop's integral holds all four amplitudes at zero wherever it settles.
    """
    m = state_per_v(config.reference(), model)
    v = np.zeros(4) if guess is None else np.array(guess, dtype=float)
    best, settled = math.inf, v
    for _ in range(SETTLE_ITERATIONS):
        s = window_state(config, v, rate_si, model, force_si)
        residual = np.abs(s).max()
        if not residual < best / 2:  # no longer converging: the shooting's round-off
            if residual < best:
                best, settled = residual, v
            break
        best, settled = residual, v
        v = v - np.linalg.solve(m, s)
    if not best <= electronics.SHOOTING_TOL:
        raise RuntimeError(f'force rebalance did not settle at rate '
                           f'{np.asarray(rate_si).tolist()} rad/s, specific force '
                           f'{list(force_si)} m/s^2: the amplitudes stay at {best:.3g}')
    return settled


class Calibration(NamedTuple):
    """The closed-loop factory calibration of a rebalanced part (docs/loops.md)."""

    v0: np.ndarray     # (4,) the settled command at rest: the trim
    scale: np.ndarray  # (2,) rad/s per unit command: Om1 per v_c2, Om2 per v_c1


@lru_cache(maxsize=32)
@setup_cache.on_disk('rebalance')
def rebalance_calibration(config: Config, model: str = 'full') -> Calibration:
    """Calibrate the closed loop as the factory: settled command at rest and +-the rate."""
    config = config.reference()
    v0 = settled_v(config, model=model)
    scale = np.empty(2)
    for axis, channel in ((0, 1), (1, 0)):
        rate = np.zeros(3)
        rate[axis] = electronics.CALIBRATION_RATE
        dv = settled_v(config, rate, model)[channel] - settled_v(config, -rate, model)[channel]
        scale[axis] = 2 * electronics.CALIBRATION_RATE / dv
    return Calibration(v0, scale)


def calibrate_rebalanced(config: Config, model: str = 'full') -> electronics.Readout:
    """Return the readout of what the loop leaves: the open-loop part's at the settled ``v0``."""
    return electronics.calibrate(rebalanced(config, rebalance_calibration(config, model).v0),
                                 model)


class Steady(NamedTuple):
    """The part's steady reading at rest, turning at a constant rate, its loops settled."""

    rates: np.ndarray       # (2,) rad/s, trimmed as at the factory
    quadrature: np.ndarray  # (2,) rad
    tilt: float             # the orbit's largest rim excursion over the radius (rad)


def steady_reading(config: Config, readout: electronics.Readout, rate_si=(0.0, 0.0, 0.0),
                   force_si: tuple[float, float, float] = electronics.FLAT,
                   model: str = 'full') -> Steady:
    """
    Return the steady reading of ``config`` at ``rate_si`` (rad/s) under ``force_si`` (m/s^2).

    The full (or ``model``'s) periodic orbit of the part as it runs there, read through the
    factory's ``readout``: open loop, the part itself; nulled, at the loop's settled ``u``
    (:func:`settled_part`, which a rate moves only by the quadrature it brings); by force
    rebalance, under the command settled at this rate and force (:func:`settled_v`), the
    rates from its in-phase command through the factory's :func:`rebalance_calibration`
    and the quadrature the residual amplitudes read. Amplitudes below the shooting's
    tolerance read 0, as :func:`electronics.zero_rate_response`'s.
    """
    rate = np.asarray(rate_si, dtype=float)
    if config.electronics.sense.rebalanced:
        cal = rebalance_calibration(config.reference(), model)
        guess = np.array(cal.v0)
        guess[[1, 0]] += rate[:2] / cal.scale  # the command that rate needs, to first order
        v = settled_v(config, rate, model, force_si, guess)
        part = rebalanced(config, v)
    else:
        part = settled_part(config, force_si, model)
    z_beta, z_alpha, tilt = _steady(part, rate, force_si, model)
    z_beta, z_alpha = (z if abs(z) > electronics.SHOOTING_TOL else 0j for z in (z_beta, z_alpha))
    rates, _, quad = readout.read(z_beta, z_alpha)
    rates = rates[0]
    if config.electronics.sense.rebalanced:
        command_rates(rates, 0, v, cal.v0, cal.scale)
    return Steady(rates, quad[0], tilt)


def command_rate(config: Config) -> np.ndarray:
    """
    Return the rate (2,) rad/s per unit in-phase command, leading order: ``(-1, 1) w_t / (j Q_t)``.

    Axis 1 reads ``v_c2``, axis 2 ``v_c1``: the command's torque ``v_c mu_t phi'`` balances
    the Coriolis ``j phi' Om`` (per ``w_t``) with the tilts at zero.
    """
    c = config.coeffs
    per_command = config.w_t * c.mu_t / c.j
    return np.array([-per_command, per_command])


def rebalance_closed_forms(config: Config) -> dict:
    """
    Return :func:`imperfections.closed_forms`'s table of a part read by force rebalance.

    Leading order, the tilts held at zero (docs/loops.md): the in-phase command balances the
    drive-velocity torques, Coriolis ``j phi' Om`` and the damping coupling ``mu_ds phi'``,
    so the reading is the rate (scale factor 1 after the closed-loop calibration, no
    cross-axis) and the raw bias ``(-h2, h1) w_t / (j Q_t)``; the position-phase torques
    (stiffness coupling, the mass offset's under g) go to the quadrature command, which
    leaves no quadrature and no g-sensitivity.
    """
    h1, h2 = config.imperfections.drive_sense_damping
    per_command = command_rate(config)
    zeros = np.zeros((2, 3)).tolist()
    return {
        'scale factor (reading / rate)': (1.0, 1.0),
        'cross-axis sensitivity (%)': (0.0, 0.0),
        'zero-rate bias, raw (rad/s)': (float(per_command[0] * h2),
                                        float(per_command[1] * h1)),
        'quadrature (rad)': (0.0, 0.0),
        'quadrature, rate-equivalent (rad/s)': (0.0, 0.0),
        'bias g-sensitivity (rad/s per m/s^2)': zeros,
        'quadrature g-sensitivity (rad per m/s^2)': zeros,
        'quadrature g-sensitivity, rate-equivalent (rad/s per m/s^2)': zeros,
    }


def sensitivity(config: Config, readout: electronics.Readout, model: str = 'full') -> np.ndarray:
    """Return ``S[j, k]`` (2, 2): axis ``j``'s steady reading per rate about ``E(k+1)``, small."""
    def reading(rate):
        return (steady_reading(config, readout, rate, model=model).rates,)

    return np.column_stack([electronics.rate_derivative(reading, k)[0] for k in (0, 1)])


def trim(config: Config, readout: electronics.Readout, model: str = 'full') -> np.ndarray:
    """Return the zero-rate readings (2,) rad/s the factory trims: by force rebalance, ``v0``'s."""
    if not config.electronics.sense.rebalanced:
        return np.array(readout.trim)
    cal = rebalance_calibration(config.reference(), model)
    rates = np.empty(2)
    command_rates(rates, 0, cal.v0, np.zeros(4), cal.scale)
    return rates


class Rebalance(NamedTuple):
    """The loop's constants as the kernels take them (``PART``'s ``fr_*`` fields)."""

    kp: np.ndarray      # (4, 4) per unit s: w_c G^-1, G at the reference
    ki: np.ndarray      # (4, 4) per unit s and tau: w_c M^-1
    g: np.ndarray       # (4, 4) the slow flow's forcing per unit command: -L0 M at T0
    v0: np.ndarray      # (4,) the calibration's settled command
    scale: np.ndarray   # (2,) rad/s per unit command


def rebalance(config: Config) -> Rebalance:
    """Return the loop of ``config``: ``Kp = w_c G^-1``, ``Ki = w_c M^-1`` at the reference."""
    reference = config.mechanics().reference()
    w_c = 2 * math.pi * config.electronics.sense.bandwidth_hz / reference.w_t
    m = state_per_v(reference)
    g = -slow.slow_flow(reference).l0 @ m
    cal = rebalance_calibration(reference)
    return Rebalance(w_c * np.linalg.inv(g), w_c * np.linalg.inv(m), g, np.array(cal.v0),
                     np.array(cal.scale))


def forcing_per_command(loop: Rebalance, config: Config) -> np.ndarray:
    """Return the slow flow's ``G`` (4, 4) at ``config``'s temperature: :func:`command_unit`'s."""
    unit = command_unit(config)
    return loop.g * (unit / command_unit(config.reference()))


def period_maps(l0: np.ndarray, g: np.ndarray, period: float) -> tuple[np.ndarray, ...]:
    """
    Return the slow flow's maps over one drive period ``T`` for its steps of whole periods.

    ``s(T) = E s(0) + P v + sum_k Psi_k c_k`` for ``s' = L0 s + G v + sum_k c_k r^k``:
    ``E = exp(L0 T)``, ``Psi_k = int_0^T exp(L0 (T - r)) r^k dr`` (k = 0, 1, 2), ``P = Psi_0 G``
    (docs/loops.md "The slow model's periods"). Van Loan's block exponential. Returns
    ``(E (4, 4), P (4, 4), Psi (3, 4, 4))``.
    """
    from scipy.linalg import expm  # 0.15 s to import: only for a rebalanced slow part

    n = l0.shape[0]
    block = np.zeros((4 * n, 4 * n))
    block[:n, :n] = l0
    for k in range(3):
        block[k * n:(k + 1) * n, (k + 1) * n:(k + 2) * n] = np.eye(n)
    x = expm(block * period)
    # x's first row of blocks: exp(L0 T), then int exp(L0 (T - r)) r^k / k! dr
    psi = np.stack([x[:n, (k + 1) * n:(k + 2) * n] * math.factorial(k) for k in range(3)])
    return x[:n, :n], psi[0] @ g, psi


#: A term of :func:`piece_step`'s series below this share of the state ends it.
PIECE_SMALL = 2.0**-56
#: The most terms it sums (a piece is under a drive period: |L0 h| < 0.13 on the shipped
#: parts, 11 terms).
PIECE_TERMS = 40


@jit(inline=True)
def piece_step(s, h, l0, g, c1, c2, d):
    """
    ``s[:4] <- s(h)`` of ``s' = L0 s + g + c1 r + c2 r^2``: its Taylor series at ``r = 0``.

    The derivatives ``d1 = L0 s + g``, ``d2 = L0 d1 + c1``, ``d3 = L0 d2 + 2 c2``,
    ``d_k = L0 d_(k-1)``, summed with ``h^k / k!`` until a term is below ``PIECE_SMALL`` of
    the state's largest element (docs/loops.md "The slow model's periods"). ``g``, ``c1``,
    ``c2`` (4,); ``d`` (>= 2, 4) scratch.
    """
    big = 0.0
    for m in range(4):
        d[0, m] = s[m]
        big = max(big, abs(s[m]))
    coef = 1.0
    for k in range(1, PIECE_TERMS):
        prev, cur = (k - 1) % 2, k % 2
        coef *= h / k
        largest = 0.0
        for m in range(4):
            acc = (l0[m, 0] * d[prev, 0] + l0[m, 1] * d[prev, 1] + l0[m, 2] * d[prev, 2]
                   + l0[m, 3] * d[prev, 3])
            if k == 1:
                acc += g[m]
            elif k == 2:
                acc += c1[m]
            elif k == 3:
                acc += 2.0 * c2[m]
            d[cur, m] = acc
            largest = max(largest, abs(coef * acc))
        for m in range(4):
            s[m] += coef * d[cur, m]
            big = max(big, abs(s[m]))
        if k >= 3 and largest <= PIECE_SMALL * big:
            break


@jit(inline=True)
def rebalance_groups(buf, v, unit):
    """Apply the command ``v`` (4,) to the groups: ``mu_ds, k_ds -= v unit`` (unit: (4,))."""
    buf[MU_DS1] -= v[0] * unit[0]
    buf[MU_DS2] -= v[1] * unit[1]
    buf[K_DS1] -= v[2] * unit[2]
    buf[K_DS2] -= v[3] * unit[3]


@jit(inline=True)
def command_rates(u, at, v, v0, scale):
    """
    Write the rates read from the command into ``u[at:at + 2]``.

    ``Om1 = c1 (v_c2 - v0_c2)``, ``Om2 = c2 (v_c1 - v0_c1)``; ``v``, ``v0`` (4,) and ``scale``
    ``(c1, c2)`` as :class:`Calibration`'s.
    """
    u[at] = scale[0] * (v[1] - v0[1])
    u[at + 1] = scale[1] * (v[0] - v0[0])


@jit(inline=True)
def rebalance_step(v, xi, s, kp, ki, period):
    """One drive period of the PI: ``xi += T s``, ``v = -Kp s - Ki xi`` (``s``: the window's)."""
    for m in range(4):
        xi[m] += period * s[m]
    for m in range(4):
        acc = 0.0
        for j in range(4):
            acc -= kp[m, j] * s[j] + ki[m, j] * xi[j]
        v[m] = acc


# The drive loop (../shared/MODEL.md section 11; docs/loops.md "The drive loop"). The drive
# stays prescribed, ``phi = Phi A sin(nu tau + theta)``, with its relative amplitude ``A`` and
# phase ``theta`` (against the demodulator's reference) from an amplitude control and a phase
# lock, each a first-order loop at its bandwidth towards its set point plus its noise.

#: Where ``phi_amp`` and ``drive_phase`` are in a packed ``Coeffs``.
PHI_AMP = coeffs.Coeffs._fields.index('phi_amp')
DRIVE_PHASE = coeffs.Coeffs._fields.index('drive_phase')
#: The drive counts as locked while its amplitude is within this share of its set point
#: (the fault 'drive unlocked' otherwise).
LOCK = 0.01
#: The relative drive amplitude's step of :func:`reading_per_amplitude`'s differences.
AMPLITUDE_STEP = 1e-3


def drive_enabled(config: Config) -> bool:
    """Whether ``config``'s drive loop is on."""
    return config.electronics.drive_loop.enabled


class Drive(NamedTuple):
    """The drive loop's constants as the kernels take them (``PART``'s ``drive_*`` fields)."""

    pole: np.ndarray    # (2,) w T per drive period: the amplitude's and the phase's loop
    std: np.ndarray     # (2,) their noises per period: relative, rad
    start: float        # A at power-on: 0 from rest, else 1 (the loop locked)
    l2: np.ndarray      # (2, 4, 4) the slow flow's L0 at A: L0 + (A^2 - 1)(l2[0] + A^2 l2[1])
    wb2: float          # the bounce stiffness per unit A^2 - 1 (slow.NL_WB2's drive share)


def drive(config: Config, l0: np.ndarray | None = None) -> Drive:
    """
    Return the drive loop of ``config``: poles ``w T`` and the noises per drive period ``T``.

    A one-sided ASD ``S`` is a white sequence of variance ``S^2 / (2 T)`` per period (its
    two-sided density ``S^2 / 2``); the loop passes it below its bandwidth, so ``S`` is the
    amplitude's (the phase's) own density in band. ``l0``: the slow flow's Floquet ``L0``,
    for its terms at ``A`` (:func:`drive_l2`); None (full, cubic): no slow terms (zeros).
    """
    loop = config.electronics.drive_loop
    period = 2 * math.pi / config.reference().w_d
    pole = 2 * math.pi * period * np.array([loop.amplitude_bandwidth_hz, loop.phase_bandwidth_hz])
    std = np.array([loop.amplitude_noise, loop.phase_noise]) / math.sqrt(2 * period)
    c = config.coeffs
    wb2 = slow.bounce_stiffness(c) - slow.bounce_stiffness(c._replace(phi_amp=0.0))
    l2 = np.zeros((2, 4, 4)) if l0 is None else drive_l2(config, l0)
    return Drive(pole, std, 0.0 if loop.start_from_rest else 1.0, l2, wb2)


def drive_l2(config: Config, l0: np.ndarray) -> np.ndarray:
    """
    Return ``l2`` (2, 4, 4): ``L0(A) = L0 + (A^2 - 1)(l2[0] + A^2 l2[1])``, ``L0 = l0``.

    The quadratic in ``A^2`` through the Floquet ``L0`` at ``A^2 = 0, 1/2, 1`` (``l0``, the
    slow flow's, at 1): the drive's
    stiffening detunes the tilts by ``Phi^2``, and a line in ``A^2`` would miss the
    half-amplitude beat by 1.3 %.
    """
    c = config.coeffs
    seg = electronics.rest_segment(config, np.zeros(3))
    l_0, l_h = (slow.linear_part(c._replace(phi_amp=c.phi_amp * math.sqrt(u)), seg)[0]
                for u in (0.0, 0.5))
    l_1 = l0
    # L(u) - L(1) = (u - 1)(p + u q) through L(0), L(1/2): p = L1 - L0, q = 2 (L0 + L1) - 4 Lh
    q = 2 * (l_0 + l_1) - 4 * l_h
    return np.stack([l_1 - l_0, q])


def moves(config: Config) -> bool:
    """
    Whether ``config``'s drive loop moves the drive: a start from rest, or a noise.

    Locked and noiseless the loop holds ``A = 1``, ``theta = 0``: the prescribed drive
    itself, bit for bit, which the slow model then runs as it is (at its own step).
    """
    loop = config.electronics.drive_loop
    return loop.enabled and bool(loop.start_from_rest or loop.amplitude_noise
                                 or loop.phase_noise)


@jit(inline=True)
def drive_flow(b, k, nl, l2, wb2, a, a2, b_out, k_out, nl_out):
    """
    Write the slow flow's ``b`` (4, B_SIZE), ``K`` (4, 3), ``nl`` at the drive amplitude ``A``.

    ``a``, ``a2``: the means of ``A`` and ``A^2`` over the step. Returns ``b_out``.

    The forcing is linear in the drive (``Phi A``): the zero-rate columns and ``K`` times
    ``A``, the cubic columns about ``s0 A`` times ``A^3`` and ``A^2``; the drive's stiffening
    ``L0(A) - L0`` (:func:`drive_l2`) goes into the linear columns (``B_CUBIC1``), the
    bounce's into ``NL_WB2``; the quasi-static cross-axis terms' ``Phi`` times ``A``. In the
    drive's frame.
    """
    for m in range(4):
        b_out[m, slow.B_FORCE] = a * b[m, slow.B_FORCE]
        b_out[m, slow.B_F3] = a * b[m, slow.B_F3]
        b_out[m, slow.B_CUBIC0] = a2 * a * b[m, slow.B_CUBIC0]  # cubic about s0 A
        for n in range(4):
            b_out[m, slow.B_CUBIC1 + n] = (a2 * b[m, slow.B_CUBIC1 + n]
                                           + (a2 - 1.0) * (l2[0, m, n] + a2 * l2[1, m, n]))
        for n in range(3):
            k_out[m, n] = a * k[m, n]
    nl_out[:] = nl
    nl_out[slow.NL_PHI] = a * nl[slow.NL_PHI]
    nl_out[slow.NL_WB2] = nl[slow.NL_WB2] + (a2 - 1.0) * wb2
    nl_out[slow.NL_FORCED] = 1.0
    return b_out


@jit(inline=True)
def rotate(z, theta):
    """Return the complex amplitude ``z`` of the drive's frame in a frame ``theta`` behind."""
    return z * complex(math.cos(theta), -math.sin(theta))


def reading_per_amplitude(config: Config,
                          rate_si=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``dR/dA`` and ``d2R/dA2`` (each (2,), rad/s): the steady reading's curve in ``A``.

    The full model's periodic response under the rate ``rate_si`` (rad/s, (3,)), at rest
    under 1 g, at the drive amplitude ``Phi A``, read through the factory's readout at
    ``A = 1`` (central differences over ``AMPLITUDE_STEP``); a nulled part at its settled
    ``u`` (which does not move with ``A``: the quadrature it nulls is ``A (k - u)``).
    """
    reference = config.mechanics().reference()
    electronics.require_open_sense(reference, 'the reading per drive amplitude')
    readout = electronics.calibrate(reference)
    settled = settled_part(reference)
    phi = reference.drive.amplitude

    def reading(scale: float) -> np.ndarray:
        part = settled.with_drive(amplitude=phi * scale)
        path = electronics.periodic_orbit('full', part.coeffs, electronics.rest_segment(
            part, np.asarray(rate_si, dtype=float), electronics.FLAT))
        z_beta, z_alpha = electronics.orbit_amplitudes(part.coeffs, path)
        return np.array(electronics.read(z_beta, z_alpha, readout.packed)[:2])

    low, mid, high = (reading(1 + d) for d in (-AMPLITUDE_STEP, 0.0, AMPLITUDE_STEP))
    return (high - low) / (2 * AMPLITUDE_STEP), (high - 2 * mid + low) / AMPLITUDE_STEP**2


def nulling_leak(config: Config) -> np.ndarray:
    """
    Return the zero-rate reading (2,) rad/s of the part at ``u = 0``: what the nulling removes.

    Read through the closed-loop calibration (whose trim is the settled part's reading), so
    the nulling's power-on deficit, which decays at its bandwidth with the quadrature.
    """
    reference = config.mechanics().reference()
    z_beta, z_alpha, _ = electronics.zero_rate_response(nulled(reference, (0.0, 0.0)))
    return np.array(electronics.read(z_beta, z_alpha, electronics.calibrate(reference).packed)[:2])


@jit(inline=True)
def drive_step(a, theta, pole, std, z):
    """
    One drive period of the loops: ``A += wT (1 + n_A - A)``, ``theta += wT (n_theta - theta)``.

    ``pole``, ``std`` (2,): :class:`Drive`'s; ``z`` (2,): this period's standard normals.
    Returns the new ``(A, theta)``.
    """
    return (a + pole[0] * (1.0 + std[0] * z[0] - a),
            theta + pole[1] * (std[1] * z[1] - theta))


@jit(inline=True)
def drive_period(a, theta, pole, std, seed, period, z):
    """
    :func:`drive_step` over drive period ``period`` with its normals (``rng.DRIVE_LOOP``).

    ``z`` (2,): scratch, the normals; zeros when the loop is noiseless (no draws). Returns
    ``(A, theta)``.
    """
    z[0] = z[1] = 0.0
    if std[0] != 0.0 or std[1] != 0.0:
        z[0], z[1] = rng.normal_pair(seed, rng.DRIVE_LOOP, period)
    return drive_step(a, theta, pole, std, z)


@jit(inline=True)
def drive_groups(buf, ap):
    """Apply the drive's ``(A, theta)`` (2,) to the packed groups: ``Phi A``, phase ``theta``."""
    buf[PHI_AMP] *= ap[0]
    buf[DRIVE_PHASE] = ap[1]
