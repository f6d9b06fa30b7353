"""
Stability of the tilts under the drive and a prescribed bounce (the paper's section VII).

With no input rotation the untilted rotor is an exact motion of the full and the cubic model;
its linearized tilts have periodic coefficients (the drive stiffens them at ``2 nu`` and
couples them at ``nu``, a bounce stiffens them at twice its frequency): the quasi-periodically
driven Mathieu equation of the paper. Numerics on the compiled RK8 of
:mod:`gyro_sim.model.integrate`: :func:`multipliers` and :func:`floquet_exponent` in the
drive plane (the monodromy over one drive period), :func:`bounce_exponent` in the bounce plane
(the largest Lyapunov exponent of a cocycle of transition matrices, :func:`cocycle_exponent`).
Closed forms of the first-order slow flow: :func:`slow_drive_exponent`,
:func:`slow_bounce_exponent` and the settled amplitude :func:`rim_amplitude`. Maps:
:func:`drive_map`, :func:`bounce_map`; the node's check: :func:`operating_point`.
Derivations and results: ``docs/stability.md``.
"""

from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np

from gyro_sim.model import electronics, environment, integrate, mat4, setup_cache, slow
from gyro_sim.model.coeffs import Coeffs, drive_period, potential_coeffs, tilt_cubic_stiffness
from gyro_sim.model.inputs import SEGMENT_SIZE
from gyro_sim.model.jit import jit
from gyro_sim.model.params import Config
from gyro_sim.model.slow import gravity_sag

#: Bounce phases at which the one-period transition matrix is sampled (odd: no Nyquist term).
BOUNCE_PHASES = 9
#: RK8 steps per drive period for the linearization (multipliers to about 1e-9).
STEPS_PER_PERIOD = 16
#: Size of the tilt perturbation of the finite differences (odd equations: error ~ its square).
PERTURBATION = 1e-6
#: Longest product of one-period transition matrices for the Lyapunov exponent (periods).
COCYCLE_PERIODS = 2000
#: Drive frequencies (``wd / w_t``) searched for the unstable band of an operating point.
BAND_SEARCH = np.linspace(0.6, 1.6, 801)


@jit
def _transition(model, tau0, tau1, n_steps, bounce, c, delta, rk_a, rk_b, rk_c, out):
    """
    Tilt transition matrix (4 x 4) from ``tau0`` to ``tau1`` about the untilted rotor.

    The substrate at rest (a zero input segment), the bounce prescribed by ``bounce``
    (:class:`gyro_sim.model.integrate.PrescribedBounce`); columns by one-sided differences.
    """
    k = np.empty((rk_b.shape[0], 6))
    y = np.empty(6)
    x = np.empty(6)
    seg = np.zeros(SEGMENT_SIZE)
    env = np.zeros((0, environment.ROW.size))  # no vibration: the rotor at rest
    for col in range(4):
        x[:] = 0.0
        x[col] = delta
        integrate.rk_steps(model, x, tau0, tau1, n_steps, seg, c, env, rk_a, rk_b, rk_c, k, y,
                           bounce)
        for m in range(4):
            out[m, col] = x[m] / delta


@jit
def _phase_samples(model, period, n_steps, zeta0, amp, w, c, delta, rk_a, rk_b, rk_c, out):
    """One-period transition matrices at bounce phases ``2 pi m / M`` (out: M x 4 x 4)."""
    n = out.shape[0]
    for m in range(n):
        bounce = integrate.PrescribedBounce(zeta0, amp, w, 2.0 * math.pi * m / n)
        _transition(model, 0.0, period, n_steps, bounce, c, delta, rk_a, rk_b, rk_c, out[m])


@jit
def _cocycle_product(cos_coef, sin_coef, theta0, rotation, n_periods, out):
    """``out = prod_n Psi(theta0 + n rotation)`` over ``n_periods``, scaled; returns log(scale)."""
    harmonics = cos_coef.shape[0]
    psi = np.empty((4, 4))
    tmp = np.empty((4, 4))
    out[:, :] = 0.0
    for i in range(4):
        out[i, i] = 1.0
    log_scale = 0.0
    theta = theta0
    for _ in range(n_periods):
        psi[:, :] = cos_coef[0]
        for h in range(1, harmonics):
            ch, sh = math.cos(h * theta), math.sin(h * theta)
            for i in range(4):
                for j in range(4):
                    psi[i, j] += ch * cos_coef[h, i, j] + sh * sin_coef[h, i, j]
        big = mat4.matmul(psi, out, tmp)
        for i in range(4):
            for j in range(4):
                out[i, j] = tmp[i, j] / big
        log_scale += math.log(big)
        theta += rotation
    return log_scale


# --- Floquet multipliers and Lyapunov exponents of the models --------------------------------


def monodromy(c: Coeffs, model: str = 'full', zeta0: float = 0.0,
              steps_per_period: int = STEPS_PER_PERIOD) -> np.ndarray:
    """
    Return the tilt monodromy matrix over one drive period about the untilted, driven rotor.

    Linearization of ``model`` (``'full'`` or ``'cubic'``) in ``(alpha, alpha', beta, beta')``
    at zero rate, the bounce held at ``zeta0``; columns by one-sided differences.
    """
    out = np.empty((4, 4))
    bounce = integrate.PrescribedBounce(zeta0, 0.0, 0.0, 0.0)
    _transition(integrate.MODEL_INDEX[model], 0.0, drive_period(c), steps_per_period, bounce, c,
                PERTURBATION, integrate.RK_A, integrate.RK_B, integrate.RK_C, out)
    return out


def multipliers(c: Coeffs, model: str = 'full', zeta0: float = 0.0) -> np.ndarray:
    """Return the Floquet multipliers of the linearized tilt motion, largest modulus first."""
    mult = np.linalg.eigvals(monodromy(c, model, zeta0))
    return mult[np.argsort(-np.abs(mult))]


def floquet_exponent(c: Coeffs, model: str = 'full', zeta0: float = 0.0) -> float:
    """Return the tilts' largest Floquet exponent ``log max |multiplier| / T`` (per tau)."""
    return math.log(np.abs(multipliers(c, model, zeta0)).max()) / drive_period(c)


def phase_samples(c: Coeffs, amplitude: float, w: float, model: str = 'full',
                  zeta0: float = 0.0, phases: int = BOUNCE_PHASES,
                  steps_per_period: int = STEPS_PER_PERIOD) -> np.ndarray:
    """
    Return one-drive-period tilt transition matrices at ``phases`` bounce phases (M x 4 x 4).

    The bounce is prescribed, ``zeta = zeta0 + amplitude cos(w tau + 2 pi m / M)``, row ``m``.
    """
    n_steps = int(math.ceil(steps_per_period * max(1.0, w / c.nu)))  # the faster of the two
    out = np.empty((phases, 4, 4))
    _phase_samples(integrate.MODEL_INDEX[model], drive_period(c), n_steps, zeta0, amplitude, w,
                   c, PERTURBATION, integrate.RK_A, integrate.RK_B, integrate.RK_C, out)
    return out


def return_time(rotation: float, max_periods: int = COCYCLE_PERIODS) -> int:
    """
    Return the step count ``q <= max_periods`` after which ``q rotation`` is nearest ``2 pi k``.

    The largest denominator of the continued-fraction convergents of ``rotation / 2 pi``
    (the best near-returns of the rotation); 1 when it is a whole turn.
    """
    r = (rotation / (2 * math.pi)) % 1.0
    q_prev, q = 0, 1
    x = r
    while True:
        if min(x, 1 - x) < 1e-12:
            return q
        a = math.floor(1 / x)
        x = 1 / x - a
        q_prev, q = q, a * q + q_prev
        if q > max_periods:
            return q_prev
        if x < 1e-12:
            return q


def cocycle_exponent(samples: np.ndarray, rotation: float, theta0: float = 0.0,
                     max_periods: int = COCYCLE_PERIODS) -> float:
    """
    Return the largest Lyapunov exponent per step of the transition matrices ``samples``.

    ``samples[m]`` is the matrix at phase ``2 pi m / M``, interpolated by its Fourier series
    (``M`` odd); step ``n`` applies the one at ``theta0 + n rotation``. The product is taken
    over a near-return time ``q`` of the rotation (:func:`return_time`), where the phase is
    back at ``theta0`` to within ``2 pi / q``: its spectral radius to the power ``1 / q`` is
    then the growth per step (exact for a rational rotation of denominator ``q``; a norm or
    power-iteration estimate instead converges like ``1 / n`` and slowly between two nearly
    equal exponents, as those of the two tilt axes are).
    """
    m = samples.shape[0]
    coef = np.fft.rfft(samples, axis=0) / m
    harmonics = (m + 1) // 2
    cos_coef = np.ascontiguousarray(2.0 * coef.real[:harmonics])
    sin_coef = np.ascontiguousarray(-2.0 * coef.imag[:harmonics])
    cos_coef[0] *= 0.5
    q = return_time(rotation, max_periods)
    product = np.empty((4, 4))
    log_scale = _cocycle_product(cos_coef, sin_coef, theta0, rotation, q, product)
    return (log_scale + math.log(np.abs(np.linalg.eigvals(product)).max())) / q


def bounce_exponent(c: Coeffs, amplitude: float, w: float, model: str = 'full',
                    zeta0: float = 0.0) -> float:
    """Return the tilts' largest Lyapunov exponent (per tau) under the drive and a bounce."""
    period = drive_period(c)
    samples = phase_samples(c, amplitude, w, model, zeta0)
    return cocycle_exponent(samples, w * period) / period


# --- The slow flow's closed forms ------------------------------------------------------------


def axis_terms(c: Coeffs) -> tuple[tuple[float, float], tuple[float, float]]:
    """Return ``((d_alpha, P_alpha), (d_beta, P_beta))``, ``d = Re D``, of the first-order flow."""
    d_a, p_a, d_b, p_b = slow.closed_form_terms(c)
    return (d_a.real, p_a), (d_b.real, p_b)


def _locking(c: Coeffs) -> list[tuple[float, float]]:
    """Per axis ``(d, S^2)``, ``S^2 = P^2 - mu^2 nu^2``: the first-order flow locks where > 0."""
    return [(d, p * p - (c.mu_t * c.nu) ** 2) for d, p in axis_terms(c)]


def slow_drive_exponent(c: Coeffs) -> float:
    """Return the largest ``-mu/2 +- Re sqrt(P^2 - d^2) / (2 nu)`` of both axes (per tau)."""
    best = -math.inf
    for d, p in axis_terms(c):
        best = max(best, -c.mu_t / 2 + math.sqrt(max(p * p - d * d, 0.0)) / (2 * c.nu))
    return best


def slow_drive_boundaries(c: Coeffs) -> list[np.ndarray]:
    """
    Return per axis the drive amplitudes ``Phi`` of the transition curves at the drive ``c.nu``.

    ``d = e + q Phi^2`` (``e = 1 - nu^2``) and ``P = p Phi^2``, so ``d^2 = P^2 - mu^2 nu^2`` is
    ``(q^2 - p^2) X^2 + 2 e q X + e^2 + mu^2 nu^2 = 0`` in ``X = Phi^2``: its positive roots.
    """
    e = 1.0 - c.nu**2
    damping = (c.mu_t * c.nu) ** 2
    out = []
    for d, p in axis_terms(c._replace(phi_amp=1.0)):
        q = d - e
        roots = np.roots([q * q - p * p, 2 * e * q, e * e + damping])
        real = roots[np.abs(roots.imag) <= 1e-12 * np.abs(roots).max()].real
        out.append(np.sort(np.sqrt(real[real > 0])))
    return out


def slow_bounce_tongues(c: Coeffs, amplitude: float):
    """Return ``(centre w, strength beta)`` of the bounce's resonances, per axis and tongue."""
    _, _, _, _, c_z, _, _ = potential_coeffs(c)
    b = c_z * amplitude**2 / 4
    tongues = []
    for d, p in axis_terms(c):
        d += c_z * amplitude**2 / 2  # the bounce's mean stiffening
        if d * d <= p * p:
            continue  # the drive alone destabilizes this axis
        a_, c_ = (d - p) / (2 * c.nu), (d + p) / (2 * c.nu)
        om_s = math.copysign(math.sqrt(a_ * c_), d)
        k = math.sqrt(c_ / a_)
        kappa = (k + 1 / k) / 2
        tongues.append((c.nu + om_s, b * (kappa + 1) / (4 * c.nu)))
        tongues.append((c.nu - om_s, b * (kappa - 1) / (4 * c.nu)))
    return tongues


def slow_bounce_exponent(c: Coeffs, amplitude: float, w: float) -> float:
    """
    Return the slow flow's largest exponent (per tau) under the drive and a bounce at ``w``.

    In the drive frame each axis is a slow oscillator, ``x' = -(d - P) y / (2 nu)``,
    ``y' = (d + P) x / (2 nu)``, of frequency ``W = sqrt(d^2 - P^2) / (2 nu)`` (lab frequencies
    ``nu +- W``), and the bounce adds ``c_z Z^2 e^{2 i (w - nu) tau} conj(A) / 4``. Averaging again
    near ``w = nu +- W``: ``-mu/2 + sqrt(beta^2 - (w - nu -+ W)^2)`` with
    ``beta = c_z Z^2 (kappa +- 1) / (16 nu)``, ``kappa = (k + 1/k) / 2``,
    ``k = sqrt((d + P) / (d - P))`` (the ellipticity of the slow oscillation).
    """
    if amplitude == 0.0:
        return slow_drive_exponent(c)
    best = slow_drive_exponent(c)
    for centre, strength in slow_bounce_tongues(c, amplitude):
        best = max(best, -c.mu_t / 2 + math.sqrt(max(strength**2 - (w - centre) ** 2, 0.0)))
    return best


def slow_bounce_boundaries(c: Coeffs, amplitude: float) -> list[tuple[float, float]]:
    """Return the bounce frequencies ``(w_low, w_high)`` bounding each unstable tongue at ``Z``."""
    out = []
    for centre, strength in slow_bounce_tongues(c, amplitude):
        half = strength**2 - c.mu_t**2 / 4
        if half > 0:
            out.append((centre - math.sqrt(half), centre + math.sqrt(half)))
    return out


def rim_amplitude(c: Coeffs) -> float | None:
    """
    Return the rim excursion ``max sqrt(alpha^2 + beta^2)`` (rad) the cubic terms settle at.

    First-order slow flow at zero rate: the parametrically excited axes lock to the drive
    with a common phase (the rotor rocks about a fixed diagonal), so with ``|A|^2 = a2``,
    ``|B|^2 = b2``: ``3 c3 a2 - h nu^2 b2 = S_alpha - d_alpha`` and the same for ``beta``
    (``S = sqrt(P^2 - mu^2 nu^2)``, ``h = j - 1``); one axis alone when the other comes out
    negative; the excursion is ``2 sqrt(a2 + b2)``. None where no oscillation settles (the
    rest is the only state), ``inf`` where the cubic stiffness cannot bound it. Away from the
    unstable band this is the large oscillation that coexists with the stable rest.
    """
    c3 = tilt_cubic_stiffness(c)
    h = c.j - 1.0
    rhs = [math.sqrt(s2) - d if s2 > 0 else -math.inf for d, s2 in _locking(c)]
    if max(rhs) <= 0:
        return None
    coupling = h * c.nu**2
    if c3 <= 0 or 3 * c3 <= abs(coupling):
        return math.inf
    if min(rhs) > 0:
        a2, b2 = np.linalg.solve([[3 * c3, -coupling], [-coupling, 3 * c3]], rhs)
        if a2 > 0 and b2 > 0:
            return 2.0 * math.sqrt(a2 + b2)
    return 2.0 * math.sqrt(max(rhs) / (3 * c3))


def disturbance_threshold(c: Coeffs) -> float | None:
    """
    Return the rim tilt (rad) above which a disturbance of the stable rest grows (or None).

    Beyond the unstable band on the hardening side the rest is stable but the large
    oscillation of :func:`rim_amplitude` coexists with it; between them lies the unstable
    branch ``|A|^2 = (-S - d) / (3 c3)`` of the first-order slow flow (one axis), whose
    excursion ``2 |A|`` is the threshold. None where there is no such branch.
    """
    c3 = tilt_cubic_stiffness(c)
    best = None
    for d, s2 in _locking(c):
        if s2 > 0 and c3 > 0 and -math.sqrt(s2) - d > 0:
            tilt = 2.0 * math.sqrt((-math.sqrt(s2) - d) / (3 * c3))
            best = tilt if best is None else min(best, tilt)
    return best


def crossings(fun, grid: np.ndarray) -> list[float]:
    """Return the zeros of ``fun`` between consecutive points of ``grid`` (sign changes)."""
    from scipy.optimize import brentq  # 0.2 s to import: only when a map is computed

    values = np.array([fun(x) for x in grid])
    out = []
    for i in np.nonzero(np.diff(np.sign(values)) != 0)[0]:
        out.append(brentq(fun, grid[i], grid[i + 1], xtol=1e-10))
    return out


# --- Maps and the operating point (SI at the interface) --------------------------------------


def _rest_sag(c: Coeffs, config: Config) -> float:
    return gravity_sag(c, electronics.flat_f3(config))


@dataclass(frozen=True)
class DriveMap:
    """Tilt stability over drive amplitude and detuning, zero rate, lying flat under gravity."""

    amplitudes: np.ndarray    # rad, Phi (rows)
    detunings: np.ndarray     # wd / w_t - 1 (columns)
    max_multiplier: np.ndarray  # largest |Floquet multiplier| per drive period (numerical)
    slow_exponent: np.ndarray   # per tau, the slow flow's largest exponent (closed form)
    rim: np.ndarray           # rad, rim excursion the cubic terms settle at (nan: none, inf)
    stable: np.ndarray        # bool, max_multiplier < 1


@dataclass(frozen=True)
class BounceMap:
    """Tilt stability over a prescribed bounce's amplitude and frequency, the drive on."""

    amplitudes: np.ndarray    # m, bounce amplitude (rows)
    frequencies: np.ndarray   # w / w_t (columns)
    multiplier: np.ndarray    # exp(largest Lyapunov exponent x drive period) (numerical)
    slow_exponent: np.ndarray   # per tau (closed form)


def drive_map(config: Config, amplitudes: np.ndarray, detunings: np.ndarray,
              model: str = 'full') -> DriveMap:
    """Compute the tilt stability at every drive amplitude (rad) and relative detuning."""
    base = config.coeffs
    shape = (len(amplitudes), len(detunings))
    mult, slow_exp, rim = np.empty(shape), np.empty(shape), np.empty(shape)
    for i, phi in enumerate(amplitudes):
        for k, det in enumerate(detunings):
            c = base._replace(phi_amp=float(phi), nu=1.0 + float(det))
            zeta0 = _rest_sag(c, config)
            mult[i, k] = np.abs(multipliers(c, model, zeta0)).max()
            slow_exp[i, k] = slow_drive_exponent(c)
            r = rim_amplitude(c)
            rim[i, k] = np.nan if r is None else r
    return DriveMap(amplitudes=np.asarray(amplitudes, dtype=float),
                    detunings=np.asarray(detunings, dtype=float), max_multiplier=mult,
                    slow_exponent=slow_exp, rim=rim, stable=mult < 1.0)


def bounce_map(config: Config, amplitudes: np.ndarray, frequencies: np.ndarray,
               model: str = 'full') -> BounceMap:
    """Compute the tilt stability at every bounce amplitude (m) and frequency ``w / w_t``."""
    c = config.coeffs
    zeta0 = _rest_sag(c, config)
    period = drive_period(c)
    shape = (len(amplitudes), len(frequencies))
    mult, slow_exp = np.empty(shape), np.empty(shape)
    for i, z in enumerate(amplitudes):
        zeta = float(z) / config.device.radius
        for k, w in enumerate(frequencies):
            mult[i, k] = math.exp(bounce_exponent(c, zeta, float(w), model, zeta0) * period)
            slow_exp[i, k] = slow_bounce_exponent(c, zeta, float(w))
    return BounceMap(amplitudes=np.asarray(amplitudes, dtype=float),
                     frequencies=np.asarray(frequencies, dtype=float), multiplier=mult,
                     slow_exponent=slow_exp)


@dataclass(frozen=True)
class OperatingPoint:
    """Stability of the untilted rotor at a configuration's drive, zero rate, lying flat."""

    stable: bool
    max_multiplier: float      # largest |Floquet multiplier| per drive period (full model)
    growth_rate: float         # 1/s, its log over the period (< 0: disturbances decay)
    unstable_band: tuple[float, float] | None  # Hz, drive frequencies at this amplitude
    bounded_amplitude: float | None  # rad, rim excursion the cubic terms allow when unstable
    disturbance_threshold: float | None  # rad, stable: rim tilt above which a kick grows
    touches_down: bool         # the rim reaches the gap (unstable, or the bounded state would)
    message: str               # one line for a human


@lru_cache(maxsize=32)
@setup_cache.on_disk('operating_point')
def operating_point(config: Config) -> OperatingPoint:
    """
    Return the stability of the linearized tilt motion at the drive (cached, also on disk).

    Floquet multipliers of the full model at zero rate; the unstable band of drive
    frequencies at the configured amplitude (Floquet, searched over ``BAND_SEARCH``; an end
    outside it is reported at the search's end); where unstable, the rim excursion the cubic
    stiffness allows (first-order slow flow, :func:`rim_amplitude`) against the contact tilt
    ``(gap - |z_sag|) / R``; where stable, :func:`disturbance_threshold`.
    """
    c = config.coeffs
    w_t = config.w_t
    zeta0 = _rest_sag(c, config)
    mult = float(np.abs(multipliers(c, 'full', zeta0)).max())
    stable = mult < 1.0
    growth = math.log(mult) / drive_period(c) * w_t
    band = None
    if c.phi_amp > 0:
        def exponent(nu):
            return floquet_exponent(c._replace(nu=nu), 'full', zeta0)

        edges = crossings(exponent, BAND_SEARCH)
        if exponent(BAND_SEARCH[0]) > 0:
            edges.insert(0, BAND_SEARCH[0])
        if exponent(BAND_SEARCH[-1]) > 0:
            edges.append(BAND_SEARCH[-1])
        if edges:
            band = (edges[0] * w_t / (2 * math.pi), edges[-1] * w_t / (2 * math.pi))
    contact = (config.device.gap - abs(zeta0) * config.device.radius) / config.device.radius
    bounded = threshold = None
    if stable:
        threshold = disturbance_threshold(c)
    else:
        rim = rim_amplitude(c)
        bounded = 0.0 if rim is None else rim  # None: at the band's edge, where it vanishes
    touches = bounded is not None and bounded >= contact
    message = _message(config, stable, mult, band, bounded, threshold, touches, contact)
    return OperatingPoint(stable=stable, max_multiplier=mult, growth_rate=growth,
                          unstable_band=band, bounded_amplitude=bounded,
                          disturbance_threshold=threshold, touches_down=touches,
                          message=message)


def _message(config, stable, mult, band, bounded, threshold, touches, contact) -> str:
    f_d = config.w_d / (2 * math.pi)
    where = (f'drive {config.drive.amplitude:.3g} rad at {f_d / 1e3:.4g} kHz')
    band_text = ('' if band is None else
                 f'; tilts unstable for drive frequencies {band[0] / 1e3:.4g}-'
                 f'{band[1] / 1e3:.4g} kHz at this amplitude')
    if stable:
        text = f'tilts stable at the {where} (largest |Floquet multiplier| {mult:.6f})'
        if threshold is not None and threshold < contact:
            text += (f', but a kick above {threshold / contact:.0%} of the contact tilt grows '
                     'into a large oscillation (hardening)')
        return text + band_text
    if math.isinf(bounded):
        amount = 'unbounded by the cubic stiffness'
    else:
        amount = f'settling at a rim tilt of {bounded / contact:.0%} of the contact tilt'
    verdict = 'the rotor touches down' if touches else 'the rotor stays clear of the substrate'
    return (f'tilts parametrically unstable at the {where} (|Floquet multiplier| {mult:.6f}), '
            f'{amount}: {verdict}{band_text}')
