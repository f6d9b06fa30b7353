"""
Closed forms of what each fabrication imperfection does to the calibrated output.

To leading order: first order in each imperfection of ``../shared/MODEL.md`` section 8, and
for the device's own linear response the first-order slow flow of ``docs/model.md`` section 9
(``D``, and the drive's parametric coupling ``P`` that makes the response depend on the
forcing's phase). The mechanical imperfections become forcings and stiffness, damping and
inertia changes of the two tilt equations at the drive frequency; the readout imperfections
(pickoff angle, demodulation phase error) are exact algebra on the demodulated amplitudes.
One function per effect, each naming the equation of ``docs/imperfections.md`` (derivation,
order and expected accuracy) it implements; :func:`closed_forms` sums them into the per-axis
table that ``gyro-sim calibrate`` prints beside the full model's numbers. SI in and out;
``Z`` is a complex amplitude ``<2 x e^{i wd t}>``, axis 1 reads ``beta`` (rate about E1),
axis 2 reads ``alpha`` (rate about E2).
"""

from dataclasses import dataclass
import math
from typing import Any

import numpy as np

from gyro_sim.model import electronics
from gyro_sim.model.coeffs import potential_coeffs, tilt_mismatch
from gyro_sim.model.params import Config, STANDARD_GRAVITY
from gyro_sim.model.slow import closed_form_terms

Matrix = tuple[tuple[complex, complex], tuple[complex, complex]]


@dataclass(frozen=True)
class AxisResponse:
    """
    First-order slow flow of one tilt at the drive frequency: ``D A + P conj(A) + F = 0``.

    ``d`` is ``D`` (detuning, damping, the drive's mean stiffening), ``p`` the parametric
    coupling ``P``, ``coriolis`` the forcing ``F`` per unit dimensionless rate about the axis
    it senses (``+j Phi nu / 2`` for alpha, ``-j Phi nu / 2`` for beta).
    """

    d: complex
    p: float
    coriolis: float

    def amplitude(self, forcing: complex) -> complex:
        """``Z = 2 (P F - D conj F) / (|D|^2 - P^2)``, the steady response to ``F`` (eq. R)."""
        return 2 * (self.p * forcing - self.d * np.conj(forcing)) / (
            abs(self.d) ** 2 - self.p**2)

    @property
    def phase_ratio(self) -> float:
        """``rho = (|D|^2 - P^2) / |D - P|^2``: drive-position over Coriolis-phase gain (eq. 5)."""
        return (abs(self.d) ** 2 - self.p**2) / abs(self.d - self.p) ** 2

    @property
    def leakage(self) -> float:
        """``lambda = 2 P Im(D) / (|D|^2 - P^2)``: bias per rate-equivalent quadrature (eq. 5)."""
        return 2 * self.p * self.d.imag / (abs(self.d) ** 2 - self.p**2)


def slow_flow_axes(config: Config) -> tuple[AxisResponse, AxisResponse]:
    """``(beta, alpha)`` responses of the perfect device, axis 1 then axis 2 (eq. 2)."""
    c = config.coeffs
    d_a, p_a, d_b, p_b = closed_form_terms(c)
    coriolis = c.j * c.phi_amp * c.nu / 2
    return (AxisResponse(complex(d_b), float(p_b), -coriolis),
            AxisResponse(complex(d_a), float(p_a), coriolis))


def perfect_gains(config: Config) -> tuple[complex, complex]:
    """Gains ``(G_1, G_2)`` of the perfect device, rad per rad/s (eq. 3)."""
    return tuple(ax.amplitude(ax.coriolis) / config.w_t for ax in slow_flow_axes(config))


def _quadrature_and_bias(config: Config, k_beta: float, k_alpha: float):
    """Rate-equivalent quadrature and bias (rad/s) of drive-position forcings ``k phi`` (eq. 6)."""
    c = config.coeffs
    out = []
    for ax, k, sign in zip(slow_flow_axes(config), (k_beta, k_alpha), (-1.0, 1.0)):
        quadrature = sign * k / (c.j * c.nu) * ax.phase_ratio * config.w_t
        out.append((quadrature, ax.leakage * quadrature))
    return tuple(out)


def quadrature_from_stiffness_coupling(config: Config) -> dict[str, tuple[float, float]]:
    """
    Quadrature and its leakage bias from the drive-sense stiffness coupling ``k`` (eq. 6).

    Per axis (1, 2): ``quadrature`` rate-equivalent (rad/s), ``quadrature_rad`` (rad, times
    the closed-form gain) and ``bias`` (rad/s, raw), before any readout imperfection.
    """
    c = config.coeffs
    (q1, b1), (q2, b2) = _quadrature_and_bias(config, c.k_ds2, c.k_ds1)
    g1, g2 = perfect_gains(config)
    return {'quadrature': (q1, q2), 'quadrature_rad': (q1 * abs(g1), q2 * abs(g2)),
            'bias': (b1, b2)}


def bias_from_damping_coupling(config: Config) -> tuple[float, float]:
    """Zero-rate bias (rad/s) ``(-h2, h1) ct / I3`` of the drive-sense damping coupling (eq. 7)."""
    d = config.device
    ct_over_i3 = d.inertia_inplane * config.w_t / d.q_tilt / d.inertia_axial
    h1, h2 = config.imperfections.drive_sense_damping
    return -h2 * ct_over_i3, h1 * ct_over_i3


def _relative_gain_change(ax: AxisResponse, d_d: complex, d_c: float) -> complex:
    """First-order ``dG / G`` for ``D -> D + d_d``, ``F -> F (1 + d_c)`` (eq. 8)."""
    n = abs(ax.d) ** 2 - ax.p**2
    return d_c - d_d / (ax.p - ax.d) - 2 * (np.conj(ax.d) * d_d).real / n


def _mismatch_shifts(config: Config) -> tuple[complex, complex]:
    """``(dD, kappa)``: the mismatches' shift of ``D_alpha`` (``-dD`` on beta); coupling (eq 8)."""
    c = config.coeffs
    kc, ks, mc, ms = tilt_mismatch(c)
    return kc + 1j * c.nu * mc, ks + 1j * c.nu * ms


def gain_change_from_mismatches(config: Config) -> tuple[float, float]:
    """Relative change of ``|G_1|, |G_2|`` from the tilt stiffness, damping mismatches (eq. 8)."""
    ax1, ax2 = slow_flow_axes(config)
    dd, _ = _mismatch_shifts(config)
    return (_relative_gain_change(ax1, -dd, 0.0).real, _relative_gain_change(ax2, dd, 0.0).real)


def _cross_gains(config: Config, g1: complex, g2: complex) -> tuple[complex, complex]:
    """``(G_12, G_21)``: each axis's response to the other's rate through ``kappa`` (eq. 9)."""
    ax1, ax2 = slow_flow_axes(config)
    _, kappa = _mismatch_shifts(config)
    n1 = abs(ax1.d) ** 2 - ax1.p**2
    n2 = abs(ax2.d) ** 2 - ax2.p**2
    g12 = (ax1.p * kappa * np.conj(g2) - ax1.d * np.conj(kappa) * g2) / n1
    g21 = (ax2.p * kappa * np.conj(g1) - ax2.d * np.conj(kappa) * g1) / n2
    return complex(g12), complex(g21)


def cross_axis_from_mismatches(config: Config) -> tuple[float, float]:
    """Cross-axis sensitivity (fraction) of axes 1, 2 from the mismatches (eq. 9)."""
    g1, g2 = perfect_gains(config)
    g12, g21 = _cross_gains(config, g1, g2)
    return (g12 * np.conj(g1)).real / abs(g1) ** 2, (g21 * np.conj(g2)).real / abs(g2) ** 2


def _inertia_shifts(config: Config) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((dD, dF/F) beta, (dD, dF/F) alpha)`` of the inertia asymmetry ``dI`` (eq. 10)."""
    c = config.coeffs
    di, nu2 = c.inertia_asym, c.nu**2
    return (nu2 * di / 2, -di / c.j), (-nu2 * di / 2, di / c.j)


def gain_change_from_inertia_asymmetry(config: Config) -> tuple[float, float]:
    """Relative change of ``|G_1|, |G_2|`` from the inertia asymmetry (eq. 10)."""
    return tuple(_relative_gain_change(ax, dd, dc).real
                 for ax, (dd, dc) in zip(slow_flow_axes(config), _inertia_shifts(config)))


def _offset_forcing(config: Config) -> np.ndarray:
    """2 x 3: drive-position forcing ``k`` of (beta, alpha) per m/s^2 of ``f`` (eq. 11)."""
    c = config.coeffs
    kp = potential_coeffs(c)[1]
    per_si = 1.0 / (c.iota * config.device.radius * config.w_t**2)
    jn2 = c.j * c.nu**2
    return per_si * np.array([[0.0, c.d3 * kp, c.d2 * (1 - kp)],
                              [-c.d3 * (kp - jn2), 0.0, c.d1 * (1 + kp - jn2)]])


def quadrature_from_mass_offset(config: Config) -> dict[str, np.ndarray]:
    """
    g-sensitivity of quadrature and bias from the mass-centre offset (eq. 11).

    ``quadrature`` and ``bias``: 2 x 3 arrays, rad/s (rate-equivalent for the quadrature) per
    m/s^2 of ``(f1, f2, f3)``, rows axes 1 and 2, before any readout imperfection.
    """
    k = _offset_forcing(config)
    quad = np.empty((2, 3))
    bias = np.empty((2, 3))
    for i in range(3):
        (quad[0, i], bias[0, i]), (quad[1, i], bias[1, i]) = _quadrature_and_bias(
            config, k[0, i], k[1, i])
    return {'quadrature': quad, 'bias': bias}


def pickoff_mixing(config: Config, gains: Matrix | np.ndarray) -> np.ndarray:
    """
    Measured gain matrix ``Gamma G``: the pickoff angle on the mechanical one (eq. 12).

    ``gains[j][k]``: ``Z`` of (beta, alpha) per rate about ``E(k+1)``; ``Gamma`` maps
    ``(Z_beta, Z_alpha)`` to ``(Z_1, Z_2) = (cos g Z_beta + sin g Z_alpha,
    -sin g Z_beta + cos g Z_alpha)``. Exact.
    """
    g = config.imperfections.pickoff_angle
    mix = np.array([[math.cos(g), math.sin(g)], [-math.sin(g), math.cos(g)]])
    return mix @ np.array(gains, dtype=complex)


def demodulation_phase_error(config: Config, z: complex, gain: complex) -> tuple[float, float]:
    """
    ``(rate, quadrature)`` of ``z`` read against ``gain`` by a part off by ``e`` (eq. 13).

    Exact: ``rate = Re(z conj(g) e^{-ie}) / |g|^2`` = ``cos e`` x the in-phase reading plus
    ``sin e`` x the rate-equivalent quadrature; quadrature (rad) ``Im(z conj(g) e^{-ie}) / |g|``.
    """
    p = z * np.conj(gain) * np.exp(-1j * config.imperfections.demodulation_phase_error)
    return float(p.real / abs(gain) ** 2), float(p.imag / abs(gain))


def coupled_response(config: Config, f_beta: complex, f_alpha: complex) -> np.ndarray:
    """
    ``(Z_beta, Z_alpha)`` of eq. 2 with all of eq. 1's terms at once (eq. 14).

    ``D_alpha + dD_mis + dD_I``, ``D_beta - dD_mis + dD_I`` and the coupling ``kappa B``,
    ``kappa A``, for forcings ``F`` on beta and alpha: a real-linear 4 x 4 solve. To first
    order it is the sum of eqs. 6-11; it keeps their products (the large quadrature of one
    axis reaching the other through ``kappa``, the gain changes acting on it).
    """
    ax1, ax2 = slow_flow_axes(config)
    dd, kappa = _mismatch_shifts(config)
    (dd1, _), (dd2, _) = _inertia_shifts(config)
    d_b, d_a = ax1.d - dd + dd1, ax2.d + dd + dd2

    def residual(v: np.ndarray) -> np.ndarray:
        b, a = v[0] + 1j * v[1], v[2] + 1j * v[3]
        e_b = d_b * b + ax1.p * np.conj(b) + kappa * a
        e_a = d_a * a + ax2.p * np.conj(a) + kappa * b
        return np.array([e_b.real, e_b.imag, e_a.real, e_a.imag])

    matrix = np.column_stack([residual(e) for e in np.eye(4)])
    rhs = -np.array([f_beta.real, f_beta.imag, f_alpha.real, f_alpha.imag])
    v = np.linalg.solve(matrix, rhs)
    return 2 * np.conj(np.array([v[0] + 1j * v[1], v[2] + 1j * v[3]]))  # Z = 2 conj(A)


def mechanical_gain_matrix(config: Config) -> np.ndarray:
    """2 x 2 mechanical gains of (beta, alpha) per rate about (E1, E2), rad per rad/s (eq. 14)."""
    ax1, ax2 = slow_flow_axes(config)
    (_, dc1), (_, dc2) = _inertia_shifts(config)
    rate_1 = coupled_response(config, complex(ax1.coriolis * (1 + dc1)), 0j)
    rate_2 = coupled_response(config, 0j, complex(ax2.coriolis * (1 + dc2)))
    return np.column_stack([rate_1, rate_2]) / config.w_t


def zero_rate_forcing(config: Config, f=(0.0, 0.0, STANDARD_GRAVITY)) -> tuple[complex, complex]:
    """``(F_beta, F_alpha)`` of eq. 2 at zero rate: drive-sense couplings, mass offset (7, 11)."""
    c = config.coeffs
    k_beta, k_alpha = (c.k_ds2, c.k_ds1) + _offset_forcing(config) @ np.asarray(f, dtype=float)
    half = c.phi_amp / 2
    return half * (c.nu * c.mu_ds2 - 1j * k_beta), half * (c.nu * c.mu_ds1 - 1j * k_alpha)


def mechanical_zero_rate(config: Config, f=(0.0, 0.0, STANDARD_GRAVITY)) -> np.ndarray:
    """``(Z_beta, Z_alpha)`` at zero rate under specific force ``f`` (m/s^2) (eq. 14)."""
    return coupled_response(config, *zero_rate_forcing(config, f))


def _read(config: Config, gains: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Untrimmed rates (rad/s) and quadratures (rad) of measured amplitudes ``z`` (eq. 13)."""
    readout = electronics.readout(config, gains, (0j, 0j))
    rates, _, quadrature = readout.read_measured(z[0], z[1], trim=False)
    return rates[0], quadrature[0]


def drive_band_rate(config: Config) -> np.ndarray:
    """
    Leading-order rate error (rad/s) per g of a drive-frequency tone (``docs/vibration.md`` V2).

    ``m d a / (I3 Phi wd)`` for ``a = 1 g``: the tone's lever torque over the Coriolis torque
    per unit rate; a (3,) array by tone axis (E1, E2: the axial offset ``d3``; E3: the in-plane
    offset ``|d_par|`` times the bounce's factor ``w_b^2 / (w_b^2 - wd^2)``).
    """
    d, im = config.device, config.imperfections
    per = d.mass * STANDARD_GRAVITY / (d.inertia_axial * config.coeffs.phi_amp * config.w_d)
    d1, d2, d3 = im.mass_offset
    bounce = config.w_b**2 / (config.w_b**2 - config.w_d**2)
    return per * np.array([abs(d3), abs(d3), math.hypot(d1, d2) * abs(bounce)])


def drive_band_forcing(config: Config, axis: int, amplitude: float,
                       phase: float) -> tuple[complex, complex]:
    """
    ``(F_beta, F_alpha)`` of eq. 2 for a tone ``amplitude sin(wd t + phase)`` (m/s^2) on E(axis+1).

    The mass offset's lever torque (``docs/vibration.md`` V1): E1 ``-m d3 f1`` on beta, E2
    ``+m d3 f2`` on alpha, E3 ``+m d1 f3`` on beta and ``-m d2 f3`` on alpha with ``f3``
    amplified by the bounce's ``w_b^2 / (w_b^2 - wd^2)``. A torque ``-(C cos + S sin)(nu tau)``
    is ``F = (C - i S) / 2``.
    """
    c = config.coeffs
    a = amplitude / (config.device.radius * config.w_t**2) / c.iota
    lever = -0.5j * a * np.exp(1j * phase)  # F of a torque -a sin(nu tau + phase)
    if axis == 0:
        return c.d3 * lever, 0j
    if axis == 1:
        return 0j, -c.d3 * lever
    bounce = config.w_b**2 / (config.w_b**2 - config.w_d**2)
    return -c.d1 * bounce * lever, c.d2 * bounce * lever


def drive_band_error(config: Config, axis: int, amplitude: float,
                     phase: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Rates (rad/s) and quadratures (rad) a drive tone adds to a reading (``docs/vibration.md`` V3).

    The forcing of :func:`drive_band_forcing` through the coupled first-order response
    (eq. 14) and the readout (pickoff, phase error, calibrated gains: eqs. 12, 13).
    """
    gains = pickoff_mixing(config, mechanical_gain_matrix(config))
    g_mix = pickoff_mixing(config, ((1.0, 0.0), (0.0, 1.0)))
    z = coupled_response(config, *drive_band_forcing(config, axis, amplitude, phase))
    return _read(config, gains, g_mix @ z)


def closed_forms(config: Config) -> dict[str, Any]:
    """
    Return the per-axis closed-form table for ``gyro-sim calibrate`` (eq. 15).

    Tuples are (axis 1, axis 2); the g-sensitivities 2 x 3 lists (rows axes 1, 2), per
    m/s^2 of ``(f1, f2, f3)``, the slopes a tumble measures. Scale factor ``|G_kk| cos e``
    relative to the perfect device's (what calibration absorbs, but for ``cos e``, the
    calibrated reading per unit rate); cross-axis sensitivity the reading per unit rate about
    the other axis (%); bias and quadrature untrimmed at zero rate, 1 g on E3. With
    quadrature nulling on, the closed-loop part's (:func:`loops.closed_forms`); by force
    rebalance, :func:`loops.rebalance_closed_forms` (a table without the relative change).
    """
    from gyro_sim.model import loops  # loops builds on electronics, as this module

    if loops.enabled(config):
        return loops.closed_forms(config)
    if config.electronics.sense.rebalanced:
        return loops.rebalance_closed_forms(config)
    g0 = perfect_gains(config)
    gains = pickoff_mixing(config, mechanical_gain_matrix(config))
    e = config.imperfections.demodulation_phase_error
    eye3 = np.eye(3)
    g_mix = pickoff_mixing(config, ((1.0, 0.0), (0.0, 1.0)))
    scale = tuple(float(abs(gains[k, k]) * math.cos(e) / abs(g0[k]) - 1) for k in range(2))
    cross = []
    for k in range(2):
        other = 1 - k
        rates, _ = _read(config, gains, gains[:, other])
        cross.append(float(100.0 * rates[k]))
    bias, quad = _read(config, gains, g_mix @ mechanical_zero_rate(config))
    quad_rate = quad / np.abs(np.diag(gains))
    z0 = mechanical_zero_rate(config, (0.0, 0.0, 0.0))
    g_bias = np.empty((2, 3))
    g_quad = np.empty((2, 3))
    for i in range(3):
        rates, q = _read(config, gains, g_mix @ (mechanical_zero_rate(config, eye3[i]) - z0))
        g_bias[:, i] = rates
        g_quad[:, i] = q
    per_gain = 1.0 / np.abs(np.diag(gains))
    return {
        'scale factor (reading / rate)': (math.cos(e), math.cos(e)),
        'scale factor relative change': scale,
        'cross-axis sensitivity (%)': tuple(cross),
        'zero-rate bias, raw (rad/s)': tuple(float(b) for b in bias),
        'quadrature (rad)': tuple(float(q) for q in quad),
        'quadrature, rate-equivalent (rad/s)': tuple(float(q) for q in quad_rate),
        'bias g-sensitivity (rad/s per m/s^2)': g_bias.tolist(),
        'quadrature g-sensitivity (rad per m/s^2)': g_quad.tolist(),
        'quadrature g-sensitivity, rate-equivalent (rad/s per m/s^2)':
            (g_quad * per_gain[:, None]).tolist(),
    }
