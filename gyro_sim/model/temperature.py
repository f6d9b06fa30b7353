"""
The part at another temperature: its slow flow without a new Floquet set-up, and closed forms.

A temperature change scales every stiffness alike (``s = 1 + stiffness_tc (T - T0)``) and the
Q factors (``q = 1 + q_tc (T - T0)``), so in the part's own units at ``T`` (time by
``1 / w_t(T)``) only the drive ratio ``nu = w_d / w_t`` (fixed tracking) and the dampings
``mu = 1 / Q`` move. :func:`flow_at` moves a Floquet slow flow there for the cost of two
first-order closed forms (what the emulator does each time the temperature input moves);
:func:`coefficients` gives the scale-factor and bias temperature coefficients of a part
calibrated at ``T0`` from the first-order slow flow. Derivation and accuracy:
``docs/model.md`` section 12; the physics: ``../shared/MODEL.md`` section 9.
"""

from dataclasses import replace
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from gyro_sim.model import electronics, imperfections, slow
from gyro_sim.model.coeffs import Coeffs
from gyro_sim.model.params import Config

#: Relative step of ``nu`` for the derivatives of the closed-form ``D``, ``P`` (eq. T3).
NU_STEP = 1e-6
#: Step (K) of the central difference of the zero-rate forcing (eq. T6; linear in 1/w_t^2, mu).
FORCING_STEP_K = 0.5


@lru_cache(maxsize=32)
def _base_linear(c: Coeffs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the first-order ``(L0, L3, K)`` at a base flow's ``c`` (cached per flow)."""
    return slow.first_order_linear(c)


def flow_at(flow: slow.SlowFlow, config_t: Config) -> slow.SlowFlow:
    """
    Move ``flow`` to the part at ``config_t``'s temperature, without a Floquet set-up (T1).

    ``L0, L3, K``: ``flow``'s plus the change of the first-order closed form from
    ``flow.c`` to ``config_t.coeffs`` (the detuning and damping move; the Floquet
    correction is kept, it varies with ``nu`` at the next order only); ``nl`` from
    ``config_t`` (``slow.scalar_terms``). Kept: the imperfections' forcing ``b, y_b`` and the
    maps ``d, y_star`` (neglected: the forcing's own dependence on ``T``, through ``mu`` and
    the 1 g in units of ``R w_t(T)^2``, relative ``|dT| stiffness_tc`` or ``|dT| q_tc``, small
    against the detuning's effect on the response, ``nu' / mu`` larger). Returns a
    ``SlowFlow`` in the part's own units at ``T``; costs 0.1-0.2 ms (``bench/``).
    """
    c = config_t.coeffs
    l0, l3, k = slow.first_order_linear(c)
    l0_b, l3_b, k_b = _base_linear(flow.c)
    return replace(flow, c=c, l0=flow.l0 + (l0 - l0_b), l3=flow.l3 + (l3 - l3_b),
                   k=flow.k + (k - k_b), nl=slow.scalar_terms(config_t, flow.b))


class Coefficients(NamedTuple):
    """Temperature coefficients of the calibrated part at ``T0``, per axis (1, 2)."""

    scale_factor: tuple[float, float]  # 1/K: relative change of the reading per unit rate
    bias: tuple[float, float]          # rad/s/K: change of the trimmed zero-rate reading


def _rates(config: Config) -> tuple[float, float]:
    """``(nu', mu' / mu)`` per kelvin at ``config``'s temperature (eq. T2)."""
    t = config.temperature
    s, q = t.stiffness_scale, t.q_scale
    nu_rate = 0.0 if config.drive.tracking == 'resonance' else -t.stiffness_tc / (2 * s)
    return nu_rate * config.coeffs.nu, -t.q_tc / q


def _terms_rates(config: Config) -> tuple[tuple[complex, float, float], ...]:
    """Per axis (beta, alpha): ``(D', P, P')`` of the first-order flow, per kelvin (T2, T3)."""
    c = config.coeffs
    nu_dot, mu_rel = _rates(config)
    h = NU_STEP * c.nu
    plus = slow.closed_form_terms(c._replace(nu=c.nu + h))
    minus = slow.closed_form_terms(c._replace(nu=c.nu - h))
    d_nu = [(p - m) / (2 * h) for p, m in zip(plus, minus)]  # dD_a, dP_a, dD_b, dP_b
    _, p_a, _, p_b = slow.closed_form_terms(c)
    damping = 1j * c.nu * mu_rel * c.mu_t  # dD/dmu mu'
    return ((d_nu[2] * nu_dot + damping, float(p_b), d_nu[3].real * nu_dot),
            (d_nu[0] * nu_dot + damping, float(p_a), d_nu[1].real * nu_dot))


def _solve(d: complex, p: float, r: complex) -> complex:
    """``X`` with ``D X + P conj(X) = R`` (eq. T4)."""
    return (np.conj(d) * r - p * np.conj(r)) / (abs(d) ** 2 - p**2)


def rebalanced_coefficients(config: Config) -> Coefficients:
    """
    Closed-form coefficients of a part read by force rebalance at ``T0`` (docs/loops.md).

    The scale factor is the Coriolis torque's ``Phi w_d`` over the electrodes' torque per
    command: ``d ln w_d / dT - feedback_tc``. The raw bias (:func:`loops.rebalance_closed_forms`)
    is the damping coupling's torque ``h Phi w_t w_d / Q_t`` through the same command:
    ``d ln (w_t w_d / Q_t) / dT - feedback_tc`` of it.
    """
    from gyro_sim.model import loops  # loops builds on the modules this one does

    ref = config.reference()
    t = ref.temperature
    nu_dot, mu_rel = _rates(ref)
    w_t_rel = t.stiffness_tc / (2 * t.stiffness_scale)
    feedback = ref.electronics.sense.feedback_tc
    scale = w_t_rel + nu_dot / ref.coeffs.nu - feedback
    raw = np.array(loops.rebalance_closed_forms(ref)['zero-rate bias, raw (rad/s)'])
    bias = raw * (w_t_rel + scale + mu_rel)
    return Coefficients((float(scale), float(scale)), tuple(float(v) for v in bias))


def coefficients(config: Config) -> Coefficients:
    """
    Closed-form scale-factor and bias temperature coefficients of the calibrated part (T5, T6).

    The part is calibrated and trimmed at ``T0`` (``electronics.calibrate(config.reference())``,
    the full model). Per axis, the first-order slow flow ``D A + P conj(A) = F`` differentiated
    in ``T``: ``D A' + P conj(A') = F' - D' A - P' conj(A)``, ``D', P'`` from ``nu'``, ``mu'``
    (eqs. T2, T3). ``D`` itself is the one the calibrated gain implies, ``(F - P conj(A)) / A``
    (so the Floquet-matched detuning, not the first-order one); the Coriolis forcing per
    rad/s moves as ``nu / w_t``, the zero-rate forcing as its first-order form
    (``imperfections.zero_rate_forcing``), ``A`` the full model's zero-rate response at
    ``T0``. Read through the part's readout (pickoff, phase error, compensation). By force
    rebalance, :func:`rebalanced_coefficients`.
    """
    if config.electronics.sense.rebalanced:
        return rebalanced_coefficients(config)
    ref = config.reference()
    readout = electronics.calibrate(ref)
    c, t = ref.coeffs, ref.temperature
    forcing_rel = _rates(ref)[0] / c.nu - t.stiffness_tc / (2 * t.stiffness_scale)
    g = ref.imperfections.pickoff_angle
    cos_g, sin_g = np.cos(g), np.sin(g)
    gains = np.array(readout.matrix, dtype=complex)
    coriolis = c.j * c.phi_amp * c.nu / 2  # F per unit dimensionless rate: +beta, -alpha
    scale, z_dot = [], []
    zero_rate = electronics.zero_rate_response(ref)[:2]  # (Z_beta, Z_alpha) at T0
    # the zero-rate forcing's own change (D A + P conj(A) + F_0 = 0): damping coupling with
    # mu, the mass offset's 1 g with 1 / w_t^2 (eqs. 7, 11 of docs/imperfections.md)
    step = FORCING_STEP_K
    hot, cold = (imperfections.zero_rate_forcing(config.at_temperature(t.initial_c + sign * step))
                 for sign in (1.0, -1.0))
    forcing_dot = [(h - k) / (2 * step) for h, k in zip(hot, cold)]
    for k, ((dd, p, dp), sign, z0, f0_dot) in enumerate(zip(_terms_rates(ref), (1.0, -1.0),
                                                            zero_rate, forcing_dot)):
        # the tilt amplitude per unit rate (the pickoff undone), and the D it implies
        z = electronics.pickoff(gains[0, k], gains[1, k], cos_g, -sin_g)[k] * ref.w_t
        a = np.conj(z) / 2
        f = sign * coriolis
        d = (f - p * np.conj(a)) / a
        a_dot = _solve(d, p, f * forcing_rel - dd * a - dp * np.conj(a))
        ratio = np.conj(a_dot / a)  # Z'/Z of Z = 2 conj(A) (eq. T5)
        scale.append(readout.read_measured(*(gains[:, k] * ratio), trim=False)[0][0][k])
        a0 = np.conj(z0) / 2  # eq. T6: the zero-rate response at T0 and its change
        z_dot.append(2 * np.conj(_solve(d, p, -f0_dot - dd * a0 - dp * np.conj(a0))))
    measured = electronics.pickoff(complex(z_dot[0]), complex(z_dot[1]), cos_g, sin_g)
    bias = readout.read_measured(*measured, trim=False)[0][0]
    return Coefficients(tuple(float(v) for v in scale), tuple(float(v) for v in bias))
