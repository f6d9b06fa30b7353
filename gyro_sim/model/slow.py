"""
Slow flow of the tilts: the method of multiple scales on the cubic model.

State ``s = (a_c, a_s, b_c, b_s)``: the in-phase (``cos theta``, drive velocity) and
quadrature (``sin theta``, drive position) amplitudes of ``alpha`` and ``beta``,
``theta = nu tau``, exactly what :mod:`gyro_sim.model.electronics` demodulates, plus the
bounce ``(zeta, zeta')``. :func:`slow_flow` builds a :class:`SlowFlow`,
``s' = (L0 + om3 L3) s + K om`` plus first-order cubic, centrifugal and quasi-static terms, of
one of two orders: ``'first'``, the closed form of first-order averaging
(:func:`closed_form_terms`), or ``'floquet'`` (default), whose linear part and forcing match
the exact linearization of the full model over a drive period. :func:`advance` steps it
(Lawson RK4, the bounce exactly), :class:`SlowStepper` runs it in real time,
:func:`tilt_signals` rebuilds the fast tilts and :func:`validity` says when inputs leave its
regime. Derivation: ``docs/model.md`` sections 8 and 9; the physics: ``../shared/MODEL.md``
section 4 (level 3).
"""

from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np

from gyro_sim.model import electronics, mat4, setup_cache, slow_environment
from gyro_sim.model.coeffs import (
    Coeffs,
    drive_period,
    drive_stiffening,
    potential_coeffs,
    tilt_cubic_stiffness,
)
from gyro_sim.model.inputs import F3, F3_DOT, OM, OM_DOT, TAU0
from gyro_sim.model.jit import jit
from gyro_sim.model.params import Config, STANDARD_GRAVITY

ORDERS = ('floquet', 'first')
#: Largest internal step of the slow flow, in drive periods.
MAX_STEP_PERIODS = 8.0
#: Internal steps whose ``exp(L0 h)`` a stepper remembers (regular stamps repeat a few h).
EXP_CACHE_SIZE = 32

# Fields of ``SlowFlow.nl``, the slow flow's scalar terms packed for the compiled kernels (a
# float array, so that an ensemble stacks one row per device and a call passes one array).
NL_H = 0        # h = j - 1
NL_C3 = 1       # cubic tilt stiffness c3
NL_CZ = 2       # tilt-bounce stiffening c_z
NL_NU = 3       # drive frequency nu = wd / w_t
NL_WB2 = 4      # bounce stiffness with the drive's mean: iota (kz + c_zphi Phi^2 / 2)
NL_IOTA_CZ = 5  # iota c_z: the tilts' mean stiffening of the bounce, per <alpha^2 + beta^2>
NL_KP = 6       # drive-tilt coupling kp
NL_J = 7        # j = I3 / I
NL_PHI = 8      # drive amplitude Phi
NL_FORCED = 9   # 1 when the imperfections force the tilts at zero rate (``SlowFlow.b``), else 0
NL_F3_REF = 10  # f3 of the factory's 1 g, where ``SlowFlow.b[:, B_FORCE]`` holds
NL_SIZE = 11

# Columns of ``SlowFlow.b``, the imperfections' zero-rate terms of the flow (docs/model.md 9):
# ``b[:, B_FORCE] + b[:, B_F3] (f3 - f3_ref) + b[:, B_CUBIC0] + b[:, B_CUBIC1:] s``.
B_FORCE = 0     # the forcing that holds the full model's zero-rate state s0 at the factory's 1 g
B_F3 = 1        # its change per unit f3
B_CUBIC0 = 2    # -(N(s0) - J s0) and -J, J = dN/ds at s0: the first-order cubic terms N to
B_CUBIC1 = 3    # first order about s0, which L0 and the forcing already hold, taken out
B_SIZE = 7


@dataclass(frozen=True)
class SlowFlow:
    """Coefficients of the slow flow ``s' = (L0 + om3 L3) s + K om + first-order terms``."""

    order: str
    c: Coeffs
    l0: np.ndarray   # 4 x 4
    l3: np.ndarray   # 4 x 4, per unit om3
    k: np.ndarray    # 4 x 3, per unit om
    nl: np.ndarray   # (NL_SIZE,): the scalar terms, fields NL_H ... NL_PHI
    d: np.ndarray    # 4 x 4: tilt state -> demodulated amplitudes of the window ending there
    y_star: np.ndarray  # 4 x 3: tilt state at drive phase 0 of the periodic response, per om
    b: np.ndarray    # 4 x B_SIZE: the imperfections' zero-rate terms (columns B_*)
    y_b: np.ndarray  # 4 x 2: zero-rate tilt state at phase 0, at NL_F3_REF and per unit f3
    g: np.ndarray    # 4 x 6: drive-band forcing per unit force (slow_environment)

    def _forced(self, table: np.ndarray, f3: float) -> np.ndarray:
        return table[:, 0] + table[:, 1] * (f3 - self.nl[NL_F3_REF])

    def initial(self, y0: np.ndarray, om0: np.ndarray, f3: float | None = None) -> np.ndarray:
        """
        Slow tilt state for tilt state ``y0`` (alpha, alpha', beta, beta') at drive phase 0.

        ``s0 = s*(om0, f3) + D (y0 - y*(om0, f3))``: exact for the linear dynamics, so that the
        slow flow matches the demodulated full model from the first complete window on;
        ``f3`` (dimensionless, default the factory's 1 g) sets the imperfections' forcing.
        """
        f3 = self.nl[NL_F3_REF] if f3 is None else f3
        s_star = -np.linalg.solve(self.l0, self.k @ om0 + self._forced(self.b, f3))
        return s_star + self.d @ (np.asarray(y0) - self.y_star @ om0 - self._forced(self.y_b, f3))

    @property
    def period(self) -> float:
        """Drive period in tau."""
        return drive_period(self.c)


def closed_form_terms(c: Coeffs) -> tuple[complex, complex, complex, complex]:
    """``(D_alpha, P_alpha, D_beta, P_beta)`` of the first-order slow flow at rest."""
    _, kp, _, c_phi, _, _, _ = potential_coeffs(c)
    j, nu, phi2 = c.j, c.nu, c.phi_amp**2
    q_a = c_phi / 2 - (j * nu**2 - kp) ** 2 / 4 + (j * nu**2 + kp) ** 2 / (4 * (4 * nu**2 - 1))
    q_b = c_phi / 2 - kp**2 / 4 + (j * nu**2 - kp / 2) ** 2 / (4 * nu**2 - 1)
    base = 1 - nu**2 + 1j * c.mu_t * nu
    p_a = ((j * nu**2 - kp) ** 2 - c_phi) * phi2 / 4
    p_b = (kp**2 - c_phi) * phi2 / 4
    return base + phi2 * q_a, p_a, base + phi2 * q_b, p_b


def _block(q: complex, d: complex, p: complex = 0.0) -> list[list[float]]:
    """2 x 2 real block of ``(a_c, a_s)' = q (d A + p conj(A))``, ``A = (a_c - i a_s) / 2``."""
    u, v = q * (d + p), -1j * q * (d - p)
    return [[u.real, v.real], [-u.imag, -v.imag]]


def first_order_linear(c: Coeffs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    ``(L0, L3, K)`` of the first-order closed form at ``c`` (docs/model.md section 9).

    ``2 i nu A' + E_alpha = 0`` and likewise for ``B``, written for ``s = (a_c, a_s, b_c,
    b_s)``: the linear part at rest, its coupling per unit ``om3`` and the Coriolis forcing
    per unit rate. Plain float algebra: ``temperature.flow_at`` calls it per 0.01 K.
    """
    d_a, p_a, d_b, p_b = closed_form_terms(c)
    nu, j = c.nu, c.j
    q = 1j / (2 * nu)  # A' = i / (2 nu) E
    (a1, a2), (a3, a4) = _block(q, d_a, p_a)
    (b1, b2), (b3, b4) = _block(q, d_b, p_b)
    l0 = np.array([[a1, a2, 0.0, 0.0], [a3, a4, 0.0, 0.0],
                   [0.0, 0.0, b1, b2], [0.0, 0.0, b3, b4]])
    (a1, a2), (a3, a4) = _block(q, (j - 2) * 1j * nu)  # alpha's coupling to B, per om3
    (b1, b2), (b3, b4) = _block(q, (2 - j) * 1j * nu)
    l3 = np.array([[0.0, 0.0, a1, a2], [0.0, 0.0, a3, a4],
                   [b1, b2, 0.0, 0.0], [b3, b4, 0.0, 0.0]])
    f = q * (j * c.phi_amp * nu / 2)  # the Coriolis forcing: +om2 on alpha, -om1 on beta
    k = np.zeros((4, 3))
    k[0, 1], k[1, 1] = 2 * f.real, -2 * f.imag
    k[2, 0], k[3, 0] = -2 * f.real, 2 * f.imag
    return l0, l3, k


def _matrices_first_order(c: Coeffs):
    l0, l3, k = first_order_linear(c)
    # Leading order: alpha = a_c cos(theta) + a_s sin(theta) read at theta = 0.
    d = np.diag([1.0, 1.0 / c.nu, 1.0, 1.0 / c.nu])
    y_star = np.linalg.solve(d, -np.linalg.solve(l0, k))
    return l0, l3, k, d, y_star


def _monodromy(c: Coeffs, seg: np.ndarray):
    """Tilt transition matrices over one period (samples x 4 x 4) of the full model, by FD."""
    x0 = electronics.periodic_orbit('full', c, seg)[0]
    return electronics.path_jacobians('full', c, seg, x0, 1e-7, 4)[:, :4]


def _demod_map(c: Coeffs, phis: np.ndarray) -> np.ndarray:
    """``D``: tilt state at the end of a window -> demodulated amplitudes over that window."""
    ref = np.exp(1j * electronics.window_phases())
    psi_inv = np.linalg.inv(phis[-1])
    d = np.empty((4, 4))
    for row, (k, part) in enumerate(((0, 'r'), (0, 'i'), (2, 'r'), (2, 'i'))):
        z = 2.0 * np.mean(ref[:, None] * phis[1:, k, :], axis=0)  # window from its start
        d[row] = (z.real if part == 'r' else z.imag) @ psi_inv
    return d


def linear_part(c: Coeffs, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(L, D)``: slow linear dynamics ``D log(Psi) D^-1 / T`` and the demodulation map."""
    from scipy.linalg import logm  # 0.15 s to import: only when a slow flow is built

    phis = _monodromy(c, seg)
    d = _demod_map(c, phis)
    period = drive_period(c)
    return d @ (np.real(logm(phis[-1])) / period) @ np.linalg.inv(d), d


def _matrices_floquet(config: Config):
    c = config.coeffs
    l0, d = linear_part(c, electronics.rest_segment(config, np.zeros(3)))
    # Steady response per unit (dimensionless) rate, from the full model's periodic orbits at
    # +/- the calibration's small rate: demodulated amplitudes and the state at drive phase 0.
    om = electronics.CALIBRATION_RATE / config.w_t

    def response(rate):
        path = electronics.periodic_orbit('full', c, electronics.rest_segment(config, rate))
        return (*electronics.orbit_amplitudes(c, path), path[0, :4])

    dz = np.empty((4, 3))
    dy = np.empty((4, 3))
    for axis in range(3):
        zb, za, dy[:, axis] = electronics.rate_derivative(response, axis, om)
        dz[:, axis] = (za.real, za.imag, zb.real, zb.imag)
    k = -l0 @ dz
    # Normal-rate coupling: the linear part at +/- that small om3.
    l3, = electronics.rate_derivative(
        lambda rate: linear_part(c, electronics.rest_segment(config, rate))[:1], 2, om)
    b, y_b = _zero_rate_forcing(config, l0)
    if np.any(b != 0.0):
        # K's om3 column is the full model's whole response to om3 about the zero-rate state
        # s0: the flow's om3 L3 s must add only om3 L3 (s - s0) to it (docs/model.md 9).
        k[:, 2] -= l3 @ zero_rate_state(l0, b)
    return l0, l3, k, d, dy, b, y_b


#: Relative step of f3 for the imperfections' g-sensitivity (the response is smooth in f3).
F3_STEP = 1e-2


def _zero_rate_forcing(config: Config, l0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    ``(b, y_b)``: forcing that puts the slow flow's zero-rate steady state on the full model's.

    ``b = -L0 s0(f3)`` from the full model's zero-rate periodic response ``s0`` at the factory's
    1 g and its central difference in f3 (the imperfections' g-sensitivity; in-plane specific
    force only tilts the rotor quasi-statically, which the demodulation rejects). Zero for
    the ideal device, whose zero-rate response has no tilt.
    """
    columns = []
    for f3 in (1.0, 1.0 + F3_STEP, 1.0 - F3_STEP):
        z_beta, z_alpha, y = electronics.zero_rate_response(config,
                                                            (0.0, 0.0, f3 * STANDARD_GRAVITY))
        columns.append((np.array([z_alpha.real, z_alpha.imag, z_beta.real, z_beta.imag]), y))
    (s0, y0), (s_plus, y_plus), (s_minus, y_minus) = columns
    step = 2 * F3_STEP * electronics.flat_f3(config)
    z = np.column_stack([s0, (s_plus - s_minus) / step])
    y = np.column_stack([y0, (y_plus - y_minus) / step])
    b = np.zeros((4, B_SIZE))  # the cubic columns: _slow_flow, once the scalar terms are known
    b[:, B_FORCE:B_F3 + 1] = -l0 @ z
    return b, y


def zero_rate_state(l0: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return ``s0 = -L0^-1 b[:, B_FORCE]``: the linear part's zero-rate state at the 1 g."""
    return -np.linalg.solve(l0, b[:, B_FORCE])


def _cubic_about(nl: np.ndarray, s0: np.ndarray) -> np.ndarray:
    """
    ``b[:, B_CUBIC0:]``: the first-order cubic terms ``N`` to first order about ``s0``, negated.

    ``N`` is :func:`_perturbation` at zero rate without bounce or zero-rate terms, a
    homogeneous cubic in ``s``, so ``J d = (N(s0 + d) - N(s0 - d)) / 2 - N(d)`` exactly for
    any step ``d``; returns the columns ``-(N(s0) - J s0)``, ``-J`` (4 x 5).
    """
    nl = nl.copy()
    nl[NL_FORCED] = 0.0
    zeros3, out = np.zeros(3), np.empty(4)

    def cubic(s):
        _perturbation(s, zeros3, zeros3, 0.0, np.zeros((4, 4)), np.zeros((4, 3)),
                      np.zeros((4, B_SIZE)), nl, 0.0, out, 0.0, slow_environment.NONE)
        return out.copy()

    step = np.abs(s0).max()
    jac = np.empty((4, 4))
    for n in range(4):
        d = np.zeros(4)
        d[n] = step
        jac[:, n] = ((cubic(s0 + d) - cubic(s0 - d)) / 2 - cubic(d)) / step
    return np.column_stack([jac @ s0 - cubic(s0), -jac])


def steady_gains(flow: SlowFlow, w_t: float) -> tuple[complex, complex]:
    """Small-rate steady complex gains ``(G_1, G_2)`` (rad per rad/s) of a slow flow."""
    resp = -np.linalg.solve(flow.l0, flow.k) / w_t  # s* per unit rate (SI), 4 x 3
    return complex(resp[2, 0], resp[3, 0]), complex(resp[0, 1], resp[1, 1])


def bounce_stiffness(c: Coeffs) -> float:
    """Return ``iota (kz + c_zphi Phi^2 / 2)``: the bounce's stiffness with the drive's mean."""
    kz, _, _, _, _, c_zphi, _ = potential_coeffs(c)
    return c.iota * (kz + c_zphi * c.phi_amp**2 / 2)


def gravity_sag(c: Coeffs, f3: float) -> float:
    """Return the static bounce ``zeta = -f3 / bounce_stiffness(c)``: untilted, at zero rate."""
    return -f3 / bounce_stiffness(c)


def scalar_terms(config: Config, b: np.ndarray) -> np.ndarray:
    """
    ``SlowFlow.nl`` of ``config``: the scalar terms (fields ``NL_*``) at its temperature.

    The cubic, centrifugal and bounce terms of docs/model.md section 9 and the drive; ``b``
    (the zero-rate forcing) only says whether the imperfections force the tilts.
    """
    c = config.coeffs
    _, kp, c3, _, c_z, _, _ = potential_coeffs(c)
    nl = np.empty(NL_SIZE)
    nl[NL_H] = c.j - 1.0
    nl[NL_C3] = c3
    nl[NL_CZ] = c_z
    nl[NL_NU] = c.nu
    nl[NL_WB2] = bounce_stiffness(c)
    nl[NL_IOTA_CZ] = c.iota * c_z
    nl[NL_KP] = kp
    nl[NL_J] = c.j
    nl[NL_PHI] = c.phi_amp
    nl[NL_FORCED] = float(np.any(b != 0.0))
    nl[NL_F3_REF] = electronics.flat_f3(config)
    return nl


@lru_cache(maxsize=32)
def slow_flow(config: Config, order: str = 'floquet') -> SlowFlow:
    """Build the slow flow of ``order`` (see module doc), cached in memory and on disk."""
    if order not in ORDERS:
        raise ValueError(f'unknown slow-flow order {order!r} (one of {", ".join(ORDERS)})')
    return _slow_flow(config, order)


@setup_cache.on_disk('slow_flow')
def _slow_flow(config: Config, order: str) -> SlowFlow:
    c = config.coeffs
    if order == 'first':
        l0, l3, k, d, y_star = _matrices_first_order(c)
        b, y_b = np.zeros((4, B_SIZE)), np.zeros((4, 2))  # the closed form: no imperfection
        g = np.zeros((4, 6))  # nor the mass offset's lever
    else:
        l0, l3, k, d, y_star, b, y_b = _matrices_floquet(config)
        g = slow_environment.drive_band_forcing(config, l0)
    nl = scalar_terms(config, b)
    if nl[NL_FORCED]:
        b[:, B_CUBIC0:] = _cubic_about(nl, zero_rate_state(l0, b))
    return SlowFlow(order=order, c=c, l0=l0, l3=l3, k=k, nl=nl, d=d, y_star=y_star, b=b,
                    y_b=y_b, g=g)


@jit(inline=True)
def _perturbation(s, om, om_dot, f3, l3, k, b, nl, zeta2, out, tau, env):
    """
    ``s' - L0 s``: normal-rate coupling, forcing, centrifugal shifts, first-order cubic.

    With environment rows ``env`` (:func:`slow_environment.pack`) at ``tau``: its drive-band
    forcing, its quasi-static tilts beside ``alpha_qs, beta_qs`` and its ``f3`` in ``b``.
    """
    h, c3, c_z, nu = nl[NL_H], nl[NL_C3], nl[NL_CZ], nl[NL_NU]
    kp, j, phi_amp = nl[NL_KP], nl[NL_J], nl[NL_PHI]
    # Quasi-static tilts from angular acceleration and rate products; the drive's quadratic
    # coupling (kp phi beta + j phi'' beta, kp phi alpha) turns them into drive-frequency
    # forcing of the other tilt: the normal rate's cross-axis error.
    alpha_qs = -(om_dot[0] + h * om[1] * om[2])
    beta_qs = -(om_dot[1] - h * om[0] * om[2])
    for m in range(4):
        acc = 0.0
        for n in range(4):
            acc += om[2] * l3[m, n] * s[n]
        for n in range(3):
            acc += k[m, n] * om[n]
        if nl[NL_FORCED] != 0.0:  # the imperfections' zero-rate forcing, linear in f3
            acc += b[m, B_FORCE] + b[m, B_F3] * (f3 - nl[NL_F3_REF]) + b[m, B_CUBIC0]
            for n in range(4):  # the cubic terms below beyond first order about s0
                acc += b[m, B_CUBIC1 + n] * s[n]
        out[m] = acc
    if env.shape[0] != 0:
        alpha_v, beta_v, f3_v = slow_environment.forcing(tau, env, out)
        alpha_qs += alpha_v
        beta_qs += beta_v
        if nl[NL_FORCED] != 0.0:
            for m in range(4):
                out[m] += b[m, B_F3] * f3_v
    a = complex(s[0], -s[1]) * 0.5
    b = complex(s[2], -s[3]) * 0.5
    aa = (a * a.conjugate()).real
    bb = (b * b.conjugate()).real
    e_a = (3.0 * c3 * aa * a + h * nu * nu * (b * b * a.conjugate() - 2.0 * bb * a)
           + c_z * zeta2 * a - h * (om[1] ** 2 - om[2] ** 2) * a
           - 0.5j * (kp - j * nu * nu) * phi_amp * beta_qs)
    e_b = (3.0 * c3 * bb * b + h * nu * nu * (a * a * b.conjugate() - 2.0 * aa * b)
           + c_z * zeta2 * b - h * (om[0] ** 2 - om[2] ** 2) * b
           - 0.5j * kp * phi_amp * alpha_qs)
    # i / (2 nu) without a complex division: the same value, bit for bit (real part +0)
    q = complex(0.0, 1.0 / (2.0 * nu))
    da = q * e_a
    db = q * e_b
    out[0] += 2.0 * da.real
    out[1] -= 2.0 * da.imag
    out[2] += 2.0 * db.real
    out[3] -= 2.0 * db.imag


@jit(inline=True)
def bounce_transition(h, wb2, mu_z):
    """
    ``(e, c_plus, c_minus, sn, wd)``: the free bounce's transition over ``h`` (tau).

    Of ``zeta'' + mu_z zeta' + wb2 zeta = 0``, the matrix
    ``e [[c_plus, sn / wd], [-wb2 sn / wd, c_minus]]``: ``e = exp(-mu_z h / 2)``,
    ``wd = sqrt(wb2 - mu_z^2 / 4)``, ``sn = sin(wd h)``, ``c_+- = cos(wd h) +- mu_z sn / (2 wd)``.
    The bounce's exact step here and its exact Brownian covariance
    (:mod:`gyro_sim.model.noise`) both apply it.
    """
    g = 0.5 * mu_z
    wd = math.sqrt(max(wb2 - g * g, 1e-300))
    e = math.exp(-g * h)
    cs, sn = math.cos(wd * h), math.sin(wd * h)
    return e, cs + g / wd * sn, cs - g / wd * sn, sn, wd


@jit
def _bounce_step(zeta, zeta_d, tau0, tau1, seg, wb2, mu_z):
    """Exact step of ``zeta'' + mu_z zeta' + wb2 zeta = -f3(tau)`` with f3 linear in tau."""
    dt = tau1 - tau0
    return bounce_step_by(zeta, zeta_d, tau0, dt, seg, wb2, mu_z,
                          bounce_transition(dt, wb2, mu_z))


@jit(inline=True)
def bounce_step_by(zeta, zeta_d, tau0, dt, seg, wb2, mu_z, transition):
    """:func:`_bounce_step` over ``dt`` from ``tau0``, its :func:`bounce_transition` given."""
    f0 = f3_at(seg, tau0)
    f1 = seg[F3_DOT]
    p1 = -f1 / wb2
    p0 = (-f0 - mu_z * p1) / wb2
    u, v = zeta - p0, zeta_d - p1  # homogeneous part at tau0
    e, c_plus, c_minus, sn, wd = transition
    u1 = e * (u * c_plus + v / wd * sn)
    v1 = e * (v * c_minus - u * wb2 / wd * sn)
    return u1 + p0 + p1 * dt, v1 + p1


@jit
def om_at(seg, t, axis):
    """Rate component ``axis`` of input segment ``seg`` at ``t``."""
    return seg[OM + axis] + seg[OM_DOT + axis] * (t - seg[TAU0])


@jit
def f3_at(seg, t):
    """Specific force ``f3`` (dimensionless) of input segment ``seg`` at ``t``."""
    return seg[F3] + seg[F3_DOT] * (t - seg[TAU0])


@jit
def _rates(seg, t, out):
    for axis in range(3):
        out[axis] = om_at(seg, t, axis)


@jit(inline=True)
def _exponentials(l0, h, cache, mats):
    """
    ``(exp(L0 h/2), exp(L0 h))`` from ``cache``, computed into it on a miss.

    ``cache = (hs (K,), exps (K, 2, 4, 4), cursor (1,) int)``: the last K steps ``h`` and
    their exponentials (round robin), valid for this ``l0`` only. A hit returns exactly what
    the computation would (the same function of the same ``h``); regular input stamps give
    a few distinct ``h`` (``tau`` differences are quantized), so most calls hit.
    """
    hs, exps, cursor = cache
    for i in range(hs.shape[0]):
        if hs[i] == h:
            return exps[i, 0], exps[i, 1]
    i = cursor[0]
    cursor[0] = (i + 1) % hs.shape[0]
    mat4.expm(l0, 0.5 * h, exps[i, 0], mats[0], mats[1])
    mat4.matmul(exps[i, 0], exps[i, 0], exps[i, 1])  # exp(L0 h) = exp(L0 h/2)^2
    hs[i] = h
    return exps[i, 0], exps[i, 1]


def new_exp_cache():
    """Return an empty cache of :func:`_exponentials` (per slow flow)."""
    return (np.full(EXP_CACHE_SIZE, np.nan), np.empty((EXP_CACHE_SIZE, 2, 4, 4)),
            np.zeros(1, dtype=np.int64))


@jit
def advance(x, tau0, tau1, seg, l0, l3, k, b, nl, mu_z, max_step, cache, mats, vecs, env):
    """
    Advance the slow state ``x = (a_c, a_s, b_c, b_s, zeta, zeta')`` in place to ``tau1``.

    Lawson RK4 (integrating factor ``exp(L0 h)`` exact, the perturbation by RK4) in equal
    steps of at most ``max_step``; the bounce by its exact linear step. ``cache`` (from
    :func:`new_exp_cache`, for this ``l0``) keeps the exponentials of recent steps; ``mats``
    (2, 4, 4) and ``vecs`` (9, 4) are scratch space, so a call allocates nothing; ``env`` the
    environment's rows (:func:`slow_environment.pack`, (0, n) for none).
    """
    n_steps = max(1, int(math.ceil((tau1 - tau0) / max_step - 1e-9)))
    h = (tau1 - tau0) / n_steps
    return lawson_steps(x, tau0, h, n_steps, seg, l0, l3, k, b, nl, mu_z, cache, mats, vecs,
                        env)


@jit(inline=True)
def bounce_terms(x, seg, t, nl, env, om):
    """
    ``(wb2, zeta2)`` a step from ``t`` holds: the bounce's stiffness, its ``<zeta^2>``.

    The stiffness with the drive's and the tilts' mean coupling, ``<zeta^2>`` as the tilts
    see it (the vibration's rectified share with ``env``); ``om`` (3,) gets the rates at ``t``.
    """
    _rates(seg, t, om)
    mean_tilt2 = 0.125 * (x[0] ** 2 + x[1] ** 2 + x[2] ** 2 + x[3] ** 2)
    wb2 = max(nl[NL_WB2] - om[0] ** 2 - om[1] ** 2 + nl[NL_IOTA_CZ] * mean_tilt2, 1e-12)
    zq = -f3_at(seg, t) / wb2
    zeta2 = zq * zq + 0.5 * ((x[4] - zq) ** 2 + x[5]**2 / wb2)
    if env.shape[0] != 0:
        zeta2 += slow_environment.mean_square(env)
    return wb2, zeta2


@jit(inline=True)
def lawson_stages(s, t, h, seg, l3, k, b, nl, zeta2, e_half, e_full, vecs, env, g, carry):
    """
    Evaluate the perturbation at Lawson RK4's four stages over ``h`` from ``t``, state ``s``.

    Into ``vecs[0:4]`` (``k1..k4``), ``exp(L0 h) s`` into ``vecs[5]`` (``vecs[6:9]``
    scratch); with ``carry`` the stages propagate with ``k + g``, ``g`` (4,) a constant
    forcing (:func:`forcing_fit`). One call site of :func:`_perturbation` in a loop over
    the stages, so that inlining it costs one copy.
    """
    k1, k2, k3, k4 = vecs[0], vecs[1], vecs[2], vecs[3]
    es, eh, y, om = vecs[5], vecs[6], vecs[7], vecs[8, :3]
    om_dot = seg[OM_DOT:OM_DOT + 3]
    for stage in range(4):
        # the stage's state, time and slope: k1 at s, k2 at eh, k3 and k4 at y
        inp, out, at = s, k1, t
        if stage == 1:
            inp, out, at = eh, k2, t + 0.5 * h
        elif stage == 2:
            inp, out, at = y, k3, t + 0.5 * h
        elif stage == 3:
            inp, out, at = y, k4, t + h
        _rates(seg, at, om)
        _perturbation(inp, om, om_dot, f3_at(seg, at), l3, k, b, nl, zeta2, out, at, env)
        if stage == 0:  # y = s + h/2 k1, then eh = E_h y: k2's state
            for m in range(4):
                y[m] = s[m] + 0.5 * h * (k1[m] + g[m] if carry else k1[m])
            mat4.matvec(e_half, y, eh)
        elif stage == 1:  # y = E_h s + h/2 k2: k3's state
            mat4.matvec(e_half, s, eh)
            for m in range(4):
                y[m] = eh[m] + 0.5 * h * (k2[m] + g[m] if carry else k2[m])
        elif stage == 2:  # y = E s + h E_h k3: k4's state
            if carry:
                for m in range(4):
                    eh[m] = k3[m] + g[m]
                mat4.matvec(e_half, eh, y)
            else:
                mat4.matvec(e_half, k3, y)
            mat4.matvec(e_full, s, es)
            for m in range(4):
                y[m] = es[m] + h * y[m]


@jit
def lawson_steps(x, tau0, h, n_steps, seg, l0, l3, k, b, nl, mu_z, cache, mats, vecs, env):
    """:func:`advance`'s ``n_steps`` equal steps ``h`` from ``tau0`` (its arguments)."""
    e_half, e_full = _exponentials(l0, h, cache, mats)
    k1, k2, k3, k4 = vecs[0], vecs[1], vecs[2], vecs[3]
    s, es, eh, y, om = vecs[4], vecs[5], vecs[6], vecs[7], vecs[8, :3]
    for i in range(n_steps):
        t = tau0 + i * h
        s[:] = x[:4]
        zeta, zeta_d = x[4], x[5]
        wb2, zeta2 = bounce_terms(x, seg, t, nl, env, om)
        # Lawson RK4: s1 = E s + h/6 (E k1 + 2 E_h (k2 + k3) + k4).
        lawson_stages(s, t, h, seg, l3, k, b, nl, zeta2, e_half, e_full, vecs, env, y, False)
        mat4.matvec(e_full, k1, y)
        for m in range(4):
            k2[m] += k3[m]
        mat4.matvec(e_half, k2, eh)
        for m in range(4):
            x[m] = es[m] + h / 6.0 * (y[m] + 2.0 * eh[m] + k4[m])
        x[4], x[5] = _bounce_step(zeta, zeta_d, t, t + h, seg, wb2, mu_z)
    return x


@jit(inline=True)
def forcing_fit(x, t, h, seg, l3, k, b, nl, g, zeta2, e_half, e_full, vecs, env, c):
    """
    Fit the perturbation over a step ``h`` from ``t``: ``N(q) ~ c[0] + c[1] q + c[2] q^2``.

    :func:`_perturbation` at Lawson RK4's stages (as :func:`lawson_steps` takes them) through
    ``t``, ``t + h/2`` and ``t + h``, the stages propagated with ``N + g``: a constant forcing
    that the caller integrates apart (docs/loops.md "The slow model's periods").

    Parameters
    ----------
    x : (6,) float
        The slow state at ``t``.
    t, h : float
        The step's start and length (tau).
    seg, l3, k, b, nl : the flow's input segment and terms, as :func:`lawson_steps` takes them.
    g : (4,) float
        The constant forcing the stages carry beside ``N``.
    zeta2 : float
        The bounce's ``<zeta^2>`` over the step (:func:`bounce_terms`).
    e_half, e_full : (4, 4) float
        ``exp(L0 h/2)``, ``exp(L0 h)``.
    vecs : (9, 4) float
        Scratch.
    env : (n, slow_environment.ROW.size) float
        The environment's rows.
    c : (3, 4) float
        Out: the fit's coefficients (per tau^0, tau^1, tau^2).
    """
    n1, n2, n3, n4, s = vecs[0], vecs[1], vecs[2], vecs[3], vecs[4]
    s[:] = x[:4]
    lawson_stages(s, t, h, seg, l3, k, b, nl, zeta2, e_half, e_full, vecs, env, g, True)
    for m in range(4):
        mid = 0.5 * (n2[m] + n3[m])
        c[0, m] = n1[m]
        c[1, m] = (4.0 * mid - 3.0 * n1[m] - n4[m]) / h
        c[2, m] = 2.0 * (n1[m] - 2.0 * mid + n4[m]) / (h * h)


@jit
def advance_many(x, tau, segs, l0, l3, k, b, nl, mu_z, max_step, cache, mats, vecs, env, out):
    """:func:`advance` over each ``[tau[i], tau[i+1]]`` under ``segs[i]``; ``out[i]``: after it."""
    for i in range(segs.shape[0]):
        advance(x, tau[i], tau[i + 1], segs[i], l0, l3, k, b, nl, mu_z, max_step, cache, mats,
                vecs, env)
        out[i] = x
    return x


@jit
def tilt_signals(c, s, tau, seg, out):
    """
    Reconstruct the fast tilts ``(alpha, alpha', beta, beta')`` from slow state ``s`` at ``tau``.

    Leading-order harmonic of the drive plus the quasi-static tilts of the input segment.
    """
    th = c.nu * tau
    cs, sn = math.cos(th), math.sin(th)
    o1, o2, o3 = om_at(seg, tau, 0), om_at(seg, tau, 1), om_at(seg, tau, 2)
    h = c.j - 1.0
    out[0] = s[0] * cs + s[1] * sn - (seg[OM_DOT] + h * o2 * o3)
    out[1] = c.nu * (-s[0] * sn + s[1] * cs)
    out[2] = s[2] * cs + s[3] * sn - (seg[OM_DOT + 1] - h * o1 * o3)
    out[3] = c.nu * (-s[2] * sn + s[3] * cs)


@jit
def reconstruct(c, s, tau, segs, seg_index, out):
    """:func:`tilt_signals` for every row: ``s`` (n x 4) at ``tau`` under ``segs[seg_index]``."""
    for i in range(tau.shape[0]):
        tilt_signals(c, s[i], tau[i], segs[seg_index[i]], out[i])


class SlowStepper:
    """
    Real-time stepping of the slow flow: ``step(x, seg, tau0, tau1)`` on the slow state.

    Same interface as :class:`gyro_sim.model.integrate.Stepper`; scratch space is allocated
    once, so a step allocates nothing. ``flow``: a flow already built for ``config`` (e.g. at
    another temperature), instead of :func:`slow_flow`'s (of ``config.mechanics()``).
    ``env``: ``config``'s vibration and shock for this flow (:func:`slow_environment.pack`);
    the step resolves them (:func:`slow_environment.step_bound`).
    """

    def __init__(self, config: Config, order: str = 'floquet',
                 max_step_periods: float = MAX_STEP_PERIODS, flow: SlowFlow | None = None):
        self.flow = slow_flow(config.mechanics(), order) if flow is None else flow
        self.c = config.coeffs
        self.env = slow_environment.pack(config, self.flow.g, self.flow.nl[NL_WB2])
        self.max_step = slow_environment.step_bound(self.env,
                                                    max_step_periods * self.flow.period)
        self._cache = new_exp_cache()
        self._mats = np.empty((2, 4, 4))
        self._vecs = np.zeros((9, 4))

    def initial(self, x0: np.ndarray, om0: np.ndarray, f3: float | None = None) -> np.ndarray:
        """Slow state of a dimensionless full state ``x0`` at drive phase 0, rate ``om0``, f3."""
        return np.concatenate([self.flow.initial(x0[:4], om0, f3), x0[4:]])

    def step(self, x: np.ndarray, seg: np.ndarray, tau0: float, tau1: float) -> np.ndarray:
        """Advance the slow state ``x`` in place from ``tau0`` to ``tau1`` under ``seg``."""
        f = self.flow
        advance(x, tau0, tau1, seg, f.l0, f.l3, f.k, f.b, f.nl, self.c.mu_z, self.max_step,
                self._cache, self._mats, self._vecs, self.env)
        return x

    def run(self, x: np.ndarray, tau: np.ndarray, segs: np.ndarray) -> np.ndarray:
        """
        Advance ``x`` in place through ``[tau[i], tau[i+1]]`` under ``segs[i]``, in one call.

        The batch form of :meth:`step` (one compiled loop, the same kernel): bit for bit the
        states that ``step`` gives interval by interval. Returns them, (len(segs), 6).
        """
        segs = np.ascontiguousarray(segs, dtype=float)
        tau = np.ascontiguousarray(tau, dtype=float)
        if tau.shape != (len(segs) + 1,):
            raise ValueError(f'tau needs len(segs) + 1 = {len(segs) + 1} edges, got {tau.shape}')
        out = np.empty((len(segs), 6))
        f = self.flow
        advance_many(x, tau, segs, f.l0, f.l3, f.k, f.b, f.nl, self.c.mu_z, self.max_step,
                     self._cache, self._mats, self._vecs, self.env, out)
        return out


#: The largest input rate, in units of ``w_t``, inside the slow flow's regime (the Coriolis
#: forcing first order against the tilt frequency).
SMALL_RATE = 0.02


def validity(config: Config, max_rate: float, max_tilt: float,
             order: str = 'floquet') -> list[str]:
    """
    Return why the slow flow may be inaccurate here (empty when inside its regime).

    ``max_rate`` (rad/s) and ``max_tilt`` (rad) are the largest input rate and tilt seen.
    The regime: rates small against the tilt frequency (the Coriolis forcing is first order),
    light damping, a drive near the tilt resonance, a cubic frequency shift small enough for
    first-order averaging, and no parametric resonance of the bounce with the drive (the slow
    flow keeps only the drive's mean stiffening of the bounce). For ``order='first'`` also a
    small drive stiffening (its next order is missing there). And the environment's:
    :func:`slow_environment.reasons` (tones it leaves out or near the bounce and parametric
    resonances, shocks).
    """
    c = config.coeffs
    reasons = []
    om = abs(max_rate) / config.w_t
    if om > SMALL_RATE:
        reasons.append(f'input rate {max_rate:.3g} rad/s is {om:.3g} w_t: not small against '
                       'the tilt frequency')
    if abs(c.nu - 1) > 0.1:
        reasons.append(f'drive detuned by {abs(c.nu - 1):.3g} from the tilt resonance')
    if c.mu_t > 0.05:
        reasons.append(f'tilt damping 1/Q = {c.mu_t:.3g} is not small')
    shift = 3 * abs(tilt_cubic_stiffness(c)) * max_tilt**2 / 8
    if shift > 0.01:
        reasons.append(f'tilt {max_tilt:.3g} rad shifts the tilt frequency by {shift:.3g}: '
                       'beyond first-order averaging of the cubic terms')
    wb = math.sqrt(slow_flow(config.mechanics(), order).nl[NL_WB2])
    for n in (1, 2):
        if abs(c.nu - wb / n) < 0.02:
            reasons.append(f'drive at {c.nu:.3g} w_t is near the parametric resonance '
                           f'w_b / {n} of the bounce')
    if order == 'first':
        stiffening = drive_stiffening(c) * c.phi_amp**2 / 2
        if stiffening > 0.05:
            reasons.append(f'drive stiffening {stiffening:.3g}: the first-order closed form '
                           'misses its next order')
    return reasons + slow_environment.reasons(config, wb)
