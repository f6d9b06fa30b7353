"""
Sense electronics: demodulation, factory calibration, rate estimates.

Complex amplitude of a tilt ``x(t)`` against the drive references (:func:`demodulate`): with
``theta = wd t``, ``x ~ a_c cos(theta) + a_s sin(theta)`` and ``Z = a_c + i a_s``, where
``a_c = 2 <x cos(theta)>`` (in phase with the drive velocity), ``a_s = 2 <x sin(theta)>``
(with the drive position), ``<>`` the average over one drive period. A rate about E1 tilts
the rotor about E2, so axis 1 reads ``beta`` and axis 2 reads ``alpha``. Calibration
(:func:`calibrate`), as a real part's factory trim: the small-rate steady complex response
``G_k = dZ_k / dOm_k`` of the full model (:func:`periodic_orbit` by shooting, +/- a small
rate, at rest under gravity). Then ``in_phase_k = Re(Z_k conj(G_k) / |G_k|)``,
``quadrature_k = Im(...)`` (rad, :func:`project`) and ``rate_k = in_phase_k / |G_k|`` (rad/s).
The physics: ``../shared/MODEL.md`` section 5; the demodulated state: ``docs/model.md``
section 9.
"""

import cmath
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
import math
from typing import NamedTuple

import numpy as np

from gyro_sim.errors import ConfigError
from gyro_sim.model import environment, integrate, setup_cache
from gyro_sim.model.coeffs import Coeffs, drive_period
from gyro_sim.model.inputs import F, OM, SEGMENT_SIZE
from gyro_sim.model.jit import jit
from gyro_sim.model.params import Config, STANDARD_GRAVITY

#: Samples per drive period of the demodulator (exact for tilt harmonics below 16).
DEMOD_SAMPLES = 32
#: Rate used for the small-rate calibration (rad/s): deep in the linear range.
CALIBRATION_RATE = 1e-3
#: Rates of the scale-factor nonlinearity table (rad/s).
NONLINEARITY_RATES = (1.0, 10.0, 100.0, 300.0, 1000.0)


def demodulate(theta: np.ndarray, x: np.ndarray) -> np.ndarray:
    """
    Complex amplitude ``Z = a_c + i a_s`` of ``x`` over the drive period ending at each sample.

    ``theta`` (drive phase) must be a uniform grid of exactly ``DEMOD_SAMPLES`` samples per
    period; the first period's samples (no full window yet) are NaN.
    """
    ref = np.exp(1j * theta)  # cos + i sin
    prod = 2.0 * np.asarray(x) * ref
    n = DEMOD_SAMPLES
    csum = np.concatenate([[0.0], np.cumsum(prod)])
    z = np.full(len(theta), np.nan + 0j)
    z[n - 1:] = (csum[n:] - csum[:-n]) / n
    return z


@jit
def project(z, g, norm):
    """Amplitude ``z`` in the frame of gain ``g``: ``z conj(g) / |g|`` (``norm``: ``|g|``)."""
    return z * g.conjugate() / norm


class ReadoutCoeffs(NamedTuple):
    """The part's readout, field by field (``../shared/MODEL.md`` section 8)."""

    pickoff_cos: float    # cos g, g the pickoff angle
    pickoff_sin: float    # sin g
    reference: complex    # e^{-i e}: the part demodulates against a reference off by e
    g1: complex           # calibrated gain of axis 1 (beta_m per rate about E1)
    g2: complex           # of axis 2 (alpha_m per rate about E2)
    compensate: bool      # cross-axis compensation: rates from the inverted gain matrix
    inv11: complex        # the inverse gain matrix, row by row
    inv12: complex
    inv21: complex
    inv22: complex
    trim1: float          # zero-rate rate readings subtracted (rad/s), 0 without trim
    trim2: float

    def packed(self) -> np.ndarray:
        """Return the float array :func:`read` takes (fields ``R_*``; complex as re, im)."""
        out = np.empty(R_SIZE)
        out[R_PICKOFF_COS], out[R_PICKOFF_SIN] = self.pickoff_cos, self.pickoff_sin
        for index, value in ((R_REFERENCE, self.reference), (R_G1, self.g1), (R_G2, self.g2),
                             (R_INV, self.inv11), (R_INV + 2, self.inv12),
                             (R_INV + 4, self.inv21), (R_INV + 6, self.inv22)):
            out[index], out[index + 1] = value.real, value.imag
        out[R_COMPENSATE] = float(self.compensate)
        out[R_TRIM], out[R_TRIM + 1] = self.trim1, self.trim2
        out[R_NORM], out[R_NORM + 1] = abs(self.g1), abs(self.g2)  # hypot, as compiled
        return out


# Fields of the packed readout (a float array: compiled code takes it far faster from Python
# than a named tuple of complex numbers). Complex values take two slots, real then imaginary.
R_PICKOFF_COS = 0
R_PICKOFF_SIN = 1
R_REFERENCE = 2
R_G1 = 4
R_G2 = 6
R_COMPENSATE = 8
R_INV = 9          # inv11, inv12, inv21, inv22
R_TRIM = 17        # trim1, trim2
R_NORM = 19        # |g1|, |g2|: read once per part, not per reading
R_SIZE = 21


@jit
def _complex(r, index):
    return complex(r[index], r[index + 1])


@jit
def pickoff(z_beta, z_alpha, cos_g, sin_g):
    """Measured ``(beta_m, alpha_m)``, ``beta_m = sin g alpha + cos g beta`` (section 8)."""
    if sin_g == 0.0:
        return z_beta, z_alpha
    return sin_g * z_alpha + cos_g * z_beta, cos_g * z_alpha - sin_g * z_beta


@jit(inline=True)
def read(z_beta, z_alpha, r):
    """
    Rates (rad/s) and projected amplitudes (rad) of the true tilt amplitudes: section 8.

    The :func:`pickoff` mixing, the reference error, then
    ``rate_k = Re(Z_k conj(G_k)) / |G_k|^2`` per axis, or
    ``Re(G^-1 Z)`` with cross-axis compensation, less the trim; ``p_k = Z_k conj(G_k) / |G_k|``
    (in-phase + i quadrature). ``r``: the packed readout. Returns ``(rate_1, rate_2, p_1, p_2)``.
    """
    z1, z2 = pickoff(z_beta, z_alpha, r[R_PICKOFF_COS], r[R_PICKOFF_SIN])
    reference = _complex(r, R_REFERENCE)
    if reference != 1.0:
        z1, z2 = z1 * reference, z2 * reference
    n1, n2 = r[R_NORM], r[R_NORM + 1]
    p1 = project(z1, _complex(r, R_G1), n1)
    p2 = project(z2, _complex(r, R_G2), n2)
    if r[R_COMPENSATE] != 0.0:
        r1 = (_complex(r, R_INV) * z1 + _complex(r, R_INV + 2) * z2).real
        r2 = (_complex(r, R_INV + 4) * z1 + _complex(r, R_INV + 6) * z2).real
    else:
        r1, r2 = p1.real / n1, p2.real / n2
    return r1 - r[R_TRIM], r2 - r[R_TRIM + 1], p1, p2


@jit
def _read_many(z1, z2, r, rates, p):
    for i in range(z1.shape[0]):
        rates[i, 0], rates[i, 1], p[i, 0], p[i, 1] = read(z1[i], z2[i], r)


@dataclass(frozen=True)
class Readout:
    """
    The part's readout as calibrated at the factory (section 8 of ``../shared/MODEL.md``).

    ``matrix[j][k]``: the steady response of axis ``j``'s measured amplitude per rate about
    ``E(k+1)`` (rad per rad/s; axis 1 reads beta_m, axis 2 alpha_m); ``g1, g2`` its diagonal,
    the per-axis gains; ``zero_rate``: the measured amplitudes at zero rate, 1 g on E3;
    ``trim``: the zero-rate rate readings the part subtracts.
    """

    coeffs: ReadoutCoeffs
    matrix: tuple[tuple[complex, complex], tuple[complex, complex]]
    zero_rate: tuple[complex, complex]

    @cached_property
    def packed(self) -> np.ndarray:
        """The packed readout that :func:`read` takes."""
        return self.coeffs.packed()

    @property
    def g1(self) -> complex:
        """Calibrated gain of axis 1 (rad per rad/s)."""
        return self.coeffs.g1

    @property
    def g2(self) -> complex:
        """Calibrated gain of axis 2 (rad per rad/s)."""
        return self.coeffs.g2

    @property
    def trim(self) -> tuple[float, float]:
        """The zero-rate rate readings subtracted (rad/s)."""
        return self.coeffs.trim1, self.coeffs.trim2

    def sensitivity(self) -> np.ndarray:
        """``S[j, k]``: reading of axis ``j`` per unit rate about ``E(k+1)``, rad/s per rad/s."""
        columns = [self.read_measured(self.matrix[0][k], self.matrix[1][k], trim=False)[0][0]
                   for k in (0, 1)]
        return np.column_stack(columns)

    def read_measured(self, z1, z2, trim: bool = True):
        """:meth:`read` of amplitudes measured after the pickoff (``Z_1, Z_2``), trim optional."""
        chain = self.coeffs._replace(pickoff_cos=1.0, pickoff_sin=0.0)
        if not trim:
            chain = chain._replace(trim1=0.0, trim2=0.0)
        return Readout(chain, self.matrix, self.zero_rate).read(z1, z2)

    def read(self, z1: np.ndarray, z2: np.ndarray):
        """Return ``(rates, in_phase, quadrature)`` (n x 2 each) of true ``Z_beta, Z_alpha``."""
        z1 = np.atleast_1d(np.asarray(z1, dtype=complex))
        z2 = np.atleast_1d(np.asarray(z2, dtype=complex))
        rates = np.empty((len(z1), 2))
        p = np.empty((len(z1), 2), dtype=complex)
        _read_many(z1, z2, self.packed, rates, p)
        return rates, p.real.copy(), p.imag.copy()


def readout(config: Config, matrix, zero_rate) -> Readout:
    """Build the part's readout from a measured gain matrix and zero-rate amplitudes."""
    imperfect, cal = config.imperfections, config.calibration
    g = imperfect.pickoff_angle
    inverse = np.linalg.inv(np.array(matrix, dtype=complex)) if cal.cross_axis_compensation \
        else np.eye(2, dtype=complex)
    untrimmed = ReadoutCoeffs(
        math.cos(g), math.sin(g), complex(cmath.exp(-1j * imperfect.demodulation_phase_error))
        if imperfect.demodulation_phase_error else 1.0 + 0j,
        complex(matrix[0][0]), complex(matrix[1][1]), bool(cal.cross_axis_compensation),
        complex(inverse[0, 0]), complex(inverse[0, 1]), complex(inverse[1, 0]),
        complex(inverse[1, 1]), 0.0, 0.0)
    part = Readout(untrimmed, tuple(tuple(complex(v) for v in row) for row in matrix),
                   tuple(complex(v) for v in zero_rate))
    if not cal.trim_bias:
        return part
    trim = part.read_measured(*part.zero_rate)[0][0]
    return replace(part, coeffs=untrimmed._replace(trim1=float(trim[0]), trim2=float(trim[1])))


#: The factory's specific force: lying flat, 1 g on E3 (m/s^2).
FLAT = (0.0, 0.0, STANDARD_GRAVITY)


def flat_f3(config: Config) -> float:
    """Return the dimensionless ``f3`` of :data:`FLAT`, the factory's 1 g on E3."""
    return float(config.scaling.force(np.asarray(FLAT, dtype=float))[2])


def rest_segment(config: Config, rate_si, force_si=FLAT) -> np.ndarray:
    """Dimensionless input segment: constant rate ``rate_si`` (rad/s) and specific force."""
    sc = config.scaling
    seg = np.zeros(SEGMENT_SIZE)
    seg[OM:OM + 3] = sc.rate(np.asarray(rate_si, dtype=float))
    seg[F:F + 3] = sc.force(np.asarray(force_si, dtype=float))
    return seg


#: Residual of the shooting for a periodic orbit, relative to max(|state|, 1).
SHOOTING_TOL = 1e-14


def periodic_orbit(model: str, c: Coeffs, seg: np.ndarray, x_guess: np.ndarray | None = None,
                   tol: float = SHOOTING_TOL, max_iter: int = 30,
                   env: np.ndarray = environment.NONE) -> np.ndarray:
    """
    Steady periodic response under constant inputs, by shooting (Newton on the period map).

    Returns the states (DEMOD_SAMPLES + 1, 6) on a uniform grid over one drive period,
    starting at drive phase 0. ``env``: an environment periodic with the drive (tones at
    ``'drive'``, :func:`environment.pack`), none by default.
    """
    x = np.zeros(6) if x_guess is None else np.array(x_guess, dtype=float)
    jac = None
    for _ in range(max_iter):
        path = period_path(model, c, seg, x, env)
        resid = path[-1] - x
        scale = max(np.abs(x).max(), 1e-12)
        if np.abs(resid).max() <= tol * max(scale, 1.0) and jac is not None:
            return path
        if jac is None or np.abs(resid).max() > 1e-3 * scale:
            jac = path_jacobians(model, c, seg, x, 1e-6 * max(scale, 1e-6), env=env)[-1]
        x = x - np.linalg.solve(jac - np.eye(6), resid)
    raise RuntimeError('shooting did not converge: no stable periodic response found')


def period_path(model: str, c: Coeffs, seg: np.ndarray, x0: np.ndarray,
                env: np.ndarray = environment.NONE) -> np.ndarray:
    """Return the states (DEMOD_SAMPLES + 1, 6) over one drive period from ``x0`` at phase 0."""
    period = drive_period(c)
    taus = np.linspace(0.0, period, DEMOD_SAMPLES + 1)
    return integrate.solve(model, c, seg, np.array([0.0, period]), x0, taus, env=env)


def path_jacobians(model: str, c: Coeffs, seg: np.ndarray, x0: np.ndarray, h: float,
                   columns: int = 6, env: np.ndarray = environment.NONE) -> np.ndarray:
    """
    Return ``d path / d x0[:columns]`` along :func:`period_path` (DEMOD_SAMPLES + 1, 6, columns).

    Central differences of step ``h``: the transition matrices from drive phase 0 to each
    sample, the last one the period map's Jacobian (about a periodic orbit, its monodromy).
    """
    out = np.empty((DEMOD_SAMPLES + 1, 6, columns))
    for k in range(columns):
        dx = np.zeros(6)
        dx[k] = h
        out[:, :, k] = (period_path(model, c, seg, x0 + dx, env)
                        - period_path(model, c, seg, x0 - dx, env)) / (2 * h)
    return out


def window_phases() -> np.ndarray:
    """Return the drive phases of one window's DEMOD_SAMPLES samples, from 2 pi / n to 2 pi."""
    return np.linspace(0.0, 2 * math.pi, DEMOD_SAMPLES + 1)[1:]


def orbit_amplitudes(c: Coeffs, path: np.ndarray) -> tuple[complex, complex]:
    """Complex amplitudes ``(Z_beta, Z_alpha)`` of a periodic orbit from :func:`periodic_orbit`."""
    theta = window_phases()
    z_alpha = demodulate(theta, path[1:, 0])[-1]
    z_beta = demodulate(theta, path[1:, 2])[-1]
    return complex(z_beta), complex(z_alpha)


def steady_response(config: Config, rate_si, model: str = 'full') -> tuple[complex, complex]:
    """Return the steady amplitudes ``(Z_1, Z_2)`` (axis 1: beta, 2: alpha) at a constant rate."""
    c = config.coeffs
    path = periodic_orbit(model, c, rest_segment(config, rate_si))
    return orbit_amplitudes(c, path)


@lru_cache(maxsize=64)
def zero_rate_response(config: Config, force_si: tuple[float, float, float] = FLAT,
                       model: str = 'full') -> tuple[complex, complex, np.ndarray]:
    """
    ``(Z_beta, Z_alpha, y)``: the imperfections' steady response at rest under ``force_si``.

    ``y`` is the tilt state (alpha, alpha', beta, beta') at drive phase 0. Values below the
    shooting's tolerance are not resolved and read 0: so the ideal device, whose zero-rate
    response is exactly untilted, reads exactly 0 and not its round-off. Cached: the
    calibration, the slow flow and the tumble ask for the same orbits; ``y`` is read-only.
    """
    c = config.coeffs
    path = periodic_orbit(model, c, rest_segment(config, np.zeros(3), force_si))
    z_beta, z_alpha = (z if abs(z) > SHOOTING_TOL else 0j for z in orbit_amplitudes(c, path))
    y = np.where(np.abs(path[0, :4]) > SHOOTING_TOL, path[0, :4], 0.0)
    y.flags.writeable = False
    return z_beta, z_alpha, y


def rate_derivative(response: Callable[[np.ndarray], Sequence], axis: int,
                    unit: float = CALIBRATION_RATE) -> list:
    """
    Return the derivatives of ``response`` in the rate about ``axis``, at +/- the calibration's.

    ``response`` maps a rate (rad/s, (3,)) to a sequence of values; each value's central
    difference is taken over ``2 unit``, the step in the derivative's unit of rate
    (``CALIBRATION_RATE``: per rad/s; ``CALIBRATION_RATE / w_t``: per dimensionless rate).
    """
    rate = np.zeros(3)
    rate[axis] = CALIBRATION_RATE
    plus, minus = response(rate), response(-rate)
    return [(p - m) / (2 * unit) for p, m in zip(plus, minus)]


@lru_cache(maxsize=32)
@setup_cache.on_disk('calibration')
def calibrate(config: Config, model: str = 'full') -> Readout:
    """
    Calibrate as in the factory (section 8): gain matrix and zero-rate output, at 1 g on E3.

    ``G_jk = dZ_j / dOm_k`` by a central difference at +/- ``CALIBRATION_RATE`` on the steady
    periodic response of ``model``; the zero-rate amplitudes for the trim. Cached in memory
    and on disk (:mod:`gyro_sim.model.setup_cache`). With quadrature nulling on, the part
    calibrated is the closed-loop one at its settled nulling (:func:`loops.calibrate`).
    """
    if config.electronics.quadrature_nulling.enabled:
        from gyro_sim.model import loops  # loops builds on this module

        return loops.calibrate(config, model)
    if config.electronics.sense.rebalanced:
        from gyro_sim.model import loops

        return loops.calibrate_rebalanced(config, model)

    def measured(rate):
        return _measured(config, *steady_response(config, rate, model))

    columns = [rate_derivative(measured, axis) for axis in (0, 1)]
    matrix = ((columns[0][0], columns[1][0]), (columns[0][1], columns[1][1]))
    z_beta, z_alpha, _ = zero_rate_response(config, model=model)
    return readout(config, matrix, _measured(config, z_beta, z_alpha))


def _measured(config: Config, z_beta: complex, z_alpha: complex) -> tuple[complex, complex]:
    g = config.imperfections.pickoff_angle
    return pickoff(z_beta, z_alpha, math.cos(g), math.sin(g))


def require_open_sense(config: Config, procedure: str) -> None:
    """Refuse ``procedure`` on a part read by force rebalance: it reads open-loop responses."""
    if config.electronics.sense.rebalanced:
        raise ConfigError(f'electronics.sense.mode: {procedure} reads the open-loop sense, not '
                          f'built for {config.electronics.sense.mode!r} (docs/loops.md)')


class Tumble(NamedTuple):
    """Zero-rate output with 1 g along +-E1, +-E2, +-E3 (a tumble test), and its slopes."""

    bias: np.ndarray                # (3, 2, 2) rad/s: [axis of g, sign +/-, sensed axis]
    quadrature: np.ndarray          # (3, 2, 2) rad, likewise
    bias_per_g: np.ndarray          # (2, 3) rad/s per m/s^2: sensed axis x direction of g
    quadrature_per_g: np.ndarray    # (2, 3) rad per m/s^2


def tumble(config: Config, model: str = 'full') -> Tumble:
    """
    Measure the trimmed zero-rate output in six orientations; slopes ``(+g - (-g)) / 2g``.

    The part as it runs in each (:func:`loops.steady_reading`: its loops settle there).
    """
    from gyro_sim.model import loops  # loops builds on this module

    part = calibrate(config, model)
    bias = np.empty((3, 2, 2))
    quadrature = np.empty((3, 2, 2))
    for axis in range(3):
        for k, sign in enumerate((1.0, -1.0)):
            force = [0.0, 0.0, 0.0]
            force[axis] = sign * STANDARD_GRAVITY
            steady = loops.steady_reading(config, part, force_si=tuple(force), model=model)
            bias[axis, k], quadrature[axis, k] = steady.rates, steady.quadrature
    return Tumble(bias, quadrature, _per_g(bias), _per_g(quadrature))


def _per_g(values: np.ndarray) -> np.ndarray:
    return ((values[:, 0] - values[:, 1]) / (2 * STANDARD_GRAVITY)).T


def nonlinearity_table(config: Config, rates=NONLINEARITY_RATES, model: str = 'full'):
    """
    Rows ``(rate, reading_1 / rate, reading_2 / rate, max tilt / contact tilt)``.

    The steady readings of the part as it runs (:func:`loops.steady_reading`: its loops
    settled) through the factory's calibration.
    """
    from gyro_sim.model import loops  # loops imports this module

    gains = calibrate(config, model)
    contact = config.device.gap / config.device.radius
    rows = []
    for rate in rates:
        readings = []
        tilt = 0.0
        for axis, k in ((0, 0), (1, 1)):
            om = np.zeros(3)
            om[axis] = rate
            steady = loops.steady_reading(config, gains, om, model=model)
            readings.append(steady.rates[k] / rate)
            tilt = max(tilt, steady.tilt)
        rows.append((rate, readings[0], readings[1], tilt / contact))
    return rows
