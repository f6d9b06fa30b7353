"""
Device parameters: SI values from ``config/*.yaml``, validated, and the scaling of the models.

The one place where SI units meet the scaled models (``docs/model.md`` section 3): time in
units of ``1 / w_t`` (``tau = w_t t``), lengths in units of the rim radius ``R``
(``zeta = z / R``), tilt torques in units of ``I w_t^2``, the bounce force in units of
``m R w_t^2``. :func:`read_config` reads a file and :func:`config_from_dict` validates a
mapping (the keys of ``../shared/MODEL.md`` sections 3a and 8) into a :class:`Config` of a
:class:`Device`, a :class:`Drive`, the :class:`Imperfections` and the :class:`Calibration`;
:attr:`Config.coeffs` gives the dimensionless :class:`gyro_sim.model.coeffs.Coeffs` every
model reads and :class:`Scaling` converts inputs and states both ways. Shipped
configurations by name: :mod:`gyro_sim.resources`.
"""

from dataclasses import asdict, dataclass, fields, replace
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from gyro_sim.errors import ConfigError
from gyro_sim.model.coeffs import Coeffs, drive_stiffening, tilt_cubic_stiffness

#: Drive amplitudes above this are beyond the small-angle expansion of the cubic model (rad).
MAX_DRIVE_AMPLITUDE = 0.3
#: Standard gravity (m/s^2): 1 g, for the physics and the ROS layer alike.
STANDARD_GRAVITY = 9.80665

#: The device section's keys and their SI units.
DEVICE_UNITS = {
    'mass': 'kg',
    'radius': 'm',
    'inertia_inplane': 'kg m^2',
    'inertia_axial': 'kg m^2',
    'torsion_stiffness': 'N m / rad',
    'torsion_cubic': 'N m / rad^3',
    'spring_stiffness': 'N / m',
    'spring_length': 'm',
    'prestretch': '1',
    'q_tilt': '1',
    'q_bounce': '1',
    'gap': 'm',
}
_DRIVE_KEYS = {'amplitude': 'rad', 'frequency_hz': 'Hz', 'tracking': ''}
_SECTIONS = ('device', 'drive', 'imperfections', 'calibration', 'noise', 'readout',
             'temperature', 'output', 'vibration', 'shock', 'electronics')
#: The substrate axes a vibration or shock acts along.
AXES = ('E1', 'E2', 'E3')
#: The highest vibration frequency, in drive frequencies: the full and cubic models' fixed
#: step (24 a drive period, ``integrate.STEPS_PER_PERIOD``) takes 8 steps a cycle there.
MAX_VIBRATION_DRIVES = 3.0
#: Bound on a tone's amplitude and a shock's peak (g): beyond any qualification test.
MAX_VIBRATION_G = 1.0e4
#: The output stage's decimations: integrate and dump over each output period, or the
#: reading at each sample instant.
DECIMATIONS = ('average', 'sample')
#: Bound on the output clock's frequency error (ppm): 1 %, beyond any crystal or RC clock.
MAX_CLOCK_PPM = 1.0e4
#: Bound on the output latency and stamp jitter (s): beyond it a sample is no longer news.
MAX_OUTPUT_DELAY_S = 1.0
#: Drive frequency tracking under temperature: the frequency set at T0 stays, or it follows
#: the tilt resonance w_t(T).
TRACKINGS = ('fixed', 'resonance')
#: The temperatures the model accepts (deg C): the automotive / military range of parts.
TEMPERATURE_RANGE = (-55.0, 150.0)
#: Absolute zero (deg C).
ZERO_CELSIUS = 273.15
#: Boltzmann constant (J/K).
BOLTZMANN = 1.380649e-23
#: Bound on the relative mismatches: beyond it a principal value would be <= 0.
MAX_MISMATCH = 2.0
#: Bound on the pickoff angle (rad): beyond it an axis reads the other tilt more than its own.
MAX_PICKOFF_ANGLE = math.pi / 4
#: Bound on the demodulation phase error (rad): at it the projection loses the rate.
MAX_PHASE_ERROR = math.pi / 2
#: The sense modes of ``electronics.sense`` (``../shared/MODEL.md`` section 11).
SENSE_MODES = ('open_loop', 'force_rebalance')
#: The loops' bandwidths, in drive frequencies at most: a loop fed one demodulated amplitude
#: per drive period steps its integrator once a period, and its pole ``1 - w_c T`` differs
#: from the continuous loop's ``exp(-w_c T)`` by ``w_c T / 2`` relative, 3 % at this bound.
MAX_LOOP_BANDWIDTH_DRIVES = 0.01
#: Bound on the quadrature nulling's bandwidth, in tilt resonance widths ``w_t / (2 pi Q_t)``:
#: the integrator undamps the rotor's drive-to-tilt ringing (decay ``w_t / 2 Q_t``) by half
#: its own rate, so beyond a third of the width the ringing, not the loop, is the slowest
#: (beyond twice the width the loop is unstable; docs/loops.md).
MAX_NULLING_WIDTHS = 1.0 / 3.0


@dataclass(frozen=True)
class Device:
    """Physical rotor and suspension (``../shared/MODEL.md`` section 3a), SI."""

    mass: float
    radius: float
    inertia_inplane: float
    inertia_axial: float
    torsion_stiffness: float
    torsion_cubic: float
    spring_stiffness: float
    spring_length: float
    prestretch: float
    q_tilt: float
    q_bounce: float
    gap: float


@dataclass(frozen=True)
class Drive:
    """
    Prescribed drive ``phi(t) = amplitude * sin(2 pi frequency_hz t)``; None means tuned.

    ``tracking`` (``../shared/MODEL.md`` section 9): ``'fixed'`` keeps the frequency set at
    the reference temperature, ``'resonance'`` lets it follow the tilt resonance ``w_t(T)``.
    """

    amplitude: float
    frequency_hz: float | None = None
    tracking: str = 'fixed'


@dataclass(frozen=True)
class Imperfections:
    """
    Fabrication imperfections (``../shared/MODEL.md`` section 8); zero is the perfect device.

    Relative mismatches of the in-plane inertia (``I1, I2 = I (1 +- dI/2)``), of the torsion
    stiffness ``Kt`` and of the tilt damping ``ct`` with their principal angles (rad); the
    drive-sense couplings ``(k1, k2)`` (stiffness, per ``Kt``) and ``(h1, h2)`` (damping, per
    ``ct``); the mass-centre offset ``d`` (m, rotor axes); the electronics' pickoff angle and
    demodulation phase error (rad).
    """

    inertia_asymmetry: float = 0.0
    tilt_stiffness_mismatch: float = 0.0
    tilt_stiffness_angle: float = 0.0
    tilt_damping_mismatch: float = 0.0
    tilt_damping_angle: float = 0.0
    drive_sense_stiffness: tuple[float, float] = (0.0, 0.0)
    drive_sense_damping: tuple[float, float] = (0.0, 0.0)
    mass_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pickoff_angle: float = 0.0
    demodulation_phase_error: float = 0.0


@dataclass(frozen=True)
class Calibration:
    """What the factory calibration applies (``../shared/MODEL.md`` section 8)."""

    trim_bias: bool = True
    cross_axis_compensation: bool = False


@dataclass(frozen=True)
class Noise:
    """
    Stochastic terms (``../shared/MODEL.md`` section 9); all zero or off is noiseless.

    Thermomechanical torques and force (on or off: their level follows from ``kB T`` and the
    damping), pickoff noise on each measured tilt (rad/sqrt(Hz), one-sided), the IEEE Std 952
    rate terms: white ``N`` (rad/sqrt(s)), bias instability ``B`` (rad/s) over a band (Hz),
    rate random walk ``K`` (rad/s/sqrt(s)), a turn-on bias (rad/s, 1 sigma per axis), and the
    seed of the counter-based random numbers.
    """

    thermomechanical: bool = False
    pickoff: float = 0.0
    rate_white: float = 0.0
    bias_instability: float = 0.0
    bias_instability_band: tuple[float, float] = (1.0e-3, 1.0)
    rate_random_walk: float = 0.0
    turn_on_bias: float = 0.0
    seed: int = 0

    @property
    def any(self) -> bool:
        """Whether any stochastic term is on."""
        return bool(self.thermomechanical or self.pickoff or self.rate_white
                    or self.bias_instability or self.rate_random_walk or self.turn_on_bias)


@dataclass(frozen=True)
class ReadoutChain:
    """
    The readout after demodulation (``../shared/MODEL.md`` section 9).

    A Butterworth low-pass of ``filter_order`` at ``bandwidth_hz`` (None: none beyond the
    rotor's own dynamics) on the demodulated amplitudes, then (after the node's decimation and
    range) quantization to ``resolution`` rad/s per LSB (0: none). ``rated_range`` (rad/s,
    None: the range the part reads) is the datasheet's: the rate table's span.
    """

    bandwidth_hz: float | None = None
    filter_order: int = 2
    resolution: float = 0.0
    rated_range: float | None = None


@dataclass(frozen=True)
class Output:
    """
    The part's output stage (``../shared/MODEL.md`` section 12; ``gyro_sim.model.output``).

    ``data_rate_hz`` None: one reading per input (the stage is off); else samples on the
    part's own clock (``clock_ppm`` off), decimated (``decimation``), high-passed
    (``high_pass_hz``, None: none), then range and LSB; stamped ``latency_s`` after the sample
    instant with ``stamp_jitter_s`` rms jitter, each lost with ``drop_probability``.
    """

    data_rate_hz: float | None = None
    clock_ppm: float = 0.0
    decimation: str = 'average'
    high_pass_hz: float | None = None
    latency_s: float = 0.0
    stamp_jitter_s: float = 0.0
    drop_probability: float = 0.0


@dataclass(frozen=True)
class Tone:
    """
    A sinusoidal specific force: ``f_axis += amplitude_g g0 sin(2 pi frequency_hz t + phase_rad)``.

    ``t`` the model time (drive phase 0 at ``t = 0``); ``frequency_hz`` ``'drive'`` is exactly
    the drive's ``wd / 2 pi``, so phase 0 is in phase with the drive angle, ``pi / 2`` with
    its velocity.
    """

    axis: str
    amplitude_g: float
    frequency_hz: float | str
    phase_rad: float = 0.0


@dataclass(frozen=True)
class Vibration:
    """
    The vibration environment (``../shared/MODEL.md`` section 10; ``docs/vibration.md``).

    ``random``: per axis (``E1``, ``E2``, ``E3``) the one-sided PSD of specific force as
    breakpoints ``((Hz, g^2/Hz), ...)``, log-log between them, zero outside (and on a segment
    with a zero end); ``tones``; ``seed`` keys its own stream of the counter-based generator.
    """

    random: tuple[tuple[str, tuple[tuple[float, float], ...]], ...] = ()
    tones: tuple[Tone, ...] = ()
    seed: int = 0

    @property
    def any(self) -> bool:
        """Whether any vibration acts (a nonzero tone or PSD)."""
        return (any(tone.amplitude_g != 0.0 for tone in self.tones)
                or any(psd != 0.0 for _, points in self.random for _, psd in points))


@dataclass(frozen=True)
class Shock:
    """A half-sine pulse of specific force along ``axis``: ``peak_g`` g0 over ``duration_ms``."""

    axis: str
    peak_g: float
    duration_ms: float
    at_s: float


@dataclass(frozen=True)
class Temperature:
    """
    The part's temperature (``../shared/MODEL.md`` section 9), deg C, and its coefficients.

    Stiffnesses ``Kt, Kt3, k`` scale by ``1 + stiffness_tc (T - T0)`` and the Q factors by
    ``1 + q_tc (T - T0)``, ``T0 = reference_c`` the calibration temperature; ``initial_c``
    is the temperature the part is at (until an input changes it).
    """

    reference_c: float = 25.0
    initial_c: float = 25.0
    stiffness_tc: float = -6.0e-5
    q_tc: float = 0.0

    @property
    def stiffness_scale(self) -> float:
        """``1 + stiffness_tc (T - T0)`` at ``initial_c``."""
        return 1.0 + self.stiffness_tc * (self.initial_c - self.reference_c)

    @property
    def q_scale(self) -> float:
        """``1 + q_tc (T - T0)`` at ``initial_c``."""
        return 1.0 + self.q_tc * (self.initial_c - self.reference_c)


@dataclass(frozen=True)
class DriveLoop:
    """The drive's amplitude control and phase lock (``../shared/MODEL.md`` section 11)."""

    enabled: bool = False
    amplitude_bandwidth_hz: float = 20.0
    phase_bandwidth_hz: float = 100.0
    amplitude_noise: float = 0.0   # relative, one-sided ASD (1/sqrt(Hz))
    phase_noise: float = 0.0       # rad/sqrt(Hz), one-sided
    start_from_rest: bool = False


@dataclass(frozen=True)
class QuadratureNulling:
    """
    Quadrature nulling (``../shared/MODEL.md`` section 11; ``docs/loops.md``).

    Electrodes apply the tilt torque ``-Kt phi (u1 alpha + u2 beta)``, ``u`` integrating the
    demodulated quadrature to zero with the closed-loop bandwidth ``bandwidth_hz``.
    """

    enabled: bool = False
    bandwidth_hz: float = 5.0


@dataclass(frozen=True)
class Sense:
    """
    The sense channel: read open loop, or by force rebalance at ``bandwidth_hz``.

    The feedback electrodes' torque per unit command scales by ``1 + feedback_tc (T - T0)``
    (1/K): the closed-loop scale factor's own temperature coefficient.
    """

    mode: str = 'open_loop'
    bandwidth_hz: float = 100.0
    feedback_tc: float = 0.0

    @property
    def rebalanced(self) -> bool:
        """Whether the sense runs by force rebalance (else open loop)."""
        return self.mode == 'force_rebalance'


@dataclass(frozen=True)
class Electronics:
    """The electronics loops (``../shared/MODEL.md`` section 11); the default: all off."""

    drive_loop: DriveLoop = DriveLoop()
    quadrature_nulling: QuadratureNulling = QuadratureNulling()
    sense: Sense = Sense()


@dataclass(frozen=True)
class Scaling:
    """SI <-> dimensionless conversions (time by 1 / w_t, lengths by R)."""

    w_t: float  # rad/s, linear tilt natural frequency
    radius: float

    def tau(self, t: float | np.ndarray) -> float | np.ndarray:
        """Dimensionless time ``tau = w_t t``."""
        return self.w_t * np.asarray(t, dtype=float) if np.ndim(t) else self.w_t * float(t)

    def rate(self, w: np.ndarray) -> np.ndarray:
        """Angular velocity (rad/s) -> ``Om / w_t``."""
        return np.asarray(w, dtype=float) / self.w_t

    def rate_dot(self, w_dot: np.ndarray) -> np.ndarray:
        """Angular acceleration (rad/s^2) -> ``Om' / w_t^2``."""
        return np.asarray(w_dot, dtype=float) / self.w_t**2

    @property
    def force_unit(self) -> float:
        """The specific force (m/s^2) of one dimensionless unit: ``R w_t^2``."""
        return self.radius * self.w_t**2

    def force(self, f: np.ndarray) -> np.ndarray:
        """Specific force (m/s^2) -> ``f / (R w_t^2)``."""
        return np.asarray(f, dtype=float) / self.force_unit

    def _state_units(self) -> np.ndarray:
        """SI size of one dimensionless unit of each state component."""
        return np.array([1.0, self.w_t, 1.0, self.w_t, self.radius, self.radius * self.w_t])

    def state_to_si(self, x: np.ndarray) -> np.ndarray:
        """Dimensionless (alpha, alpha', beta, beta', zeta, zeta') -> SI (rad, rad/s, m, m/s)."""
        return np.asarray(x, dtype=float) * self._state_units()

    def state_from_si(self, x: np.ndarray) -> np.ndarray:
        """SI (alpha, alpha_rate, beta, beta_rate, z, z_rate) -> dimensionless state."""
        return np.asarray(x, dtype=float) / self._state_units()


@dataclass(frozen=True)
class Config:
    """A validated configuration: the SI device and drive, and what follows from them."""

    device: Device
    drive: Drive
    source: str = '<built-in>'
    imperfections: Imperfections = Imperfections()
    calibration: Calibration = Calibration()
    noise: Noise = Noise()
    readout: ReadoutChain = ReadoutChain()
    temperature: Temperature = Temperature()
    output: Output = Output()
    vibration: Vibration = Vibration()
    shock: tuple[Shock, ...] = ()
    electronics: Electronics = Electronics()

    @property
    def environment(self) -> bool:
        """Whether a vibration or shock acts (sections ``vibration``, ``shock``)."""
        return self.vibration.any or any(pulse.peak_g != 0.0 for pulse in self.shock)

    def _w_t_nominal(self) -> float:
        """``sqrt(K / I)`` at the reference temperature, ``K = Kt + 2 k Delta R (R + l0)``."""
        d = self.device
        k_tilt = d.torsion_stiffness + 2 * d.spring_stiffness * d.prestretch * d.radius * (
            d.radius + d.spring_length)
        return math.sqrt(k_tilt / d.inertia_inplane)

    @property
    def w_t(self) -> float:
        """Linear tilt natural frequency (rad/s) at the part's temperature: ``sqrt(K / I)``."""
        return self._w_t_nominal() * math.sqrt(self.temperature.stiffness_scale)

    @property
    def w_b(self) -> float:
        """Bounce natural frequency (rad/s) at temperature: ``sqrt(4 k Delta / m)``."""
        d = self.device
        return math.sqrt(4 * d.spring_stiffness * self.temperature.stiffness_scale
                         * d.prestretch / d.mass)

    @property
    def w_d(self) -> float:
        """
        Drive frequency (rad/s); tuned (``wd = w_t``) unless the config gives one.

        Set at the reference temperature; with ``tracking: resonance`` it moves with ``w_t``.
        """
        w_d = self._w_t_nominal() if self.drive.frequency_hz is None \
            else 2 * math.pi * self.drive.frequency_hz
        if self.drive.tracking == 'resonance':
            return w_d * math.sqrt(self.temperature.stiffness_scale)
        return w_d

    @property
    def kelvin(self) -> float:
        """The part's temperature ``initial_c`` in kelvin."""
        return self.temperature.initial_c + ZERO_CELSIUS

    def at_temperature(self, temperature_c: float) -> 'Config':
        """Return the same part at ``temperature_c`` (deg C): its frequencies, Q and coeffs."""
        _check_temperature(temperature_c, 'temperature')
        return replace(self, temperature=replace(self.temperature,
                                                 initial_c=float(temperature_c)))

    def reference(self) -> 'Config':
        """Return the part at its calibration temperature ``temperature.reference_c``."""
        return self.at_temperature(self.temperature.reference_c)

    def mechanics(self) -> 'Config':
        """Return the part without noise, readout chain, environment: what set-ups depend on."""
        return replace(self, noise=Noise(), readout=ReadoutChain(), vibration=Vibration(),
                       shock=())

    def with_noise(self, **changes: Any) -> 'Config':
        """Return a copy with noise keys replaced (validated like the file's)."""
        data = self.to_dict()
        data['noise'].update(changes)
        return config_from_dict(data, source=self.source)

    def with_output(self, **changes: Any) -> 'Config':
        """Return a copy with output-stage keys replaced (validated like the file's)."""
        data = self.to_dict()
        data['output'] = {**asdict(self.output), **changes}
        return config_from_dict(data, source=self.source)

    def with_environment_scale(self, scale: float) -> 'Config':
        """
        Return the part in its environment scaled by ``scale`` (validated like the file's).

        Tone amplitudes and shock peaks times ``scale``, the random PSD times ``scale^2`` (the
        same realization, ``scale`` times larger): 0 is no environment, 1 this one
        (``docs/vibration.md``, "In the product"). A scaled value beyond what a section
        accepts is the ConfigError of that key.
        """
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) \
                or not (math.isfinite(scale) and scale >= 0):
            raise ConfigError(f'environment scale: must be a finite number >= 0, got {scale!r}')
        if scale == 1.0 or (self.vibration == Vibration() and not self.shock):
            return self
        data = self.to_dict()
        if 'vibration' in data:
            vibration = data['vibration']
            vibration['random'] = {axis: [[hz, psd * scale**2] for hz, psd in points]
                                   for axis, points in vibration['random'].items()}
            vibration['tones'] = [{**tone, 'amplitude_g': tone['amplitude_g'] * scale}
                                  for tone in vibration['tones']]
        if 'shock' in data:
            data['shock'] = [{**pulse, 'peak_g': pulse['peak_g'] * scale}
                             for pulse in data['shock']]
        return config_from_dict(data, source=self.source)

    def with_seed(self, seed: int) -> 'Config':
        """Return a copy whose noise has another seed."""
        return self.with_noise(seed=seed)

    @property
    def scaling(self) -> Scaling:
        """The SI <-> dimensionless conversion of this device."""
        return Scaling(w_t=self.w_t, radius=self.device.radius)

    @property
    def coeffs(self) -> Coeffs:
        """Dimensionless groups (see :class:`Coeffs`)."""
        d, im = self.device, self.imperfections
        # at temperature: every stiffness scales alike, so the groups per I w_t(T)^2 do not
        s, q = self.temperature.stiffness_scale, self.temperature.q_scale
        i_wt2 = d.inertia_inplane * self.w_t**2
        l0 = d.spring_length / d.radius
        kt = d.torsion_stiffness * s / i_wt2
        mu_t = 1.0 / (d.q_tilt * q)
        return Coeffs(
            j=d.inertia_axial / d.inertia_inplane,
            iota=d.inertia_inplane / (d.mass * d.radius**2),
            kt=kt,
            kt3=d.torsion_cubic * s / i_wt2,
            ks=d.spring_stiffness * s * d.radius**2 / i_wt2,
            l0=l0,
            lu=l0 * (1.0 - d.prestretch),
            delta=d.prestretch,
            mu_t=mu_t,
            mu_z=(self.w_b / self.w_t) / (d.q_bounce * q),
            phi_amp=self.drive.amplitude,
            nu=self.w_d / self.w_t,
            inertia_asym=im.inertia_asymmetry,
            k_mis=im.tilt_stiffness_mismatch * kt,
            theta_k=im.tilt_stiffness_angle,
            mu_mis=im.tilt_damping_mismatch * mu_t,
            theta_c=im.tilt_damping_angle,
            k_ds1=im.drive_sense_stiffness[0] * kt,
            k_ds2=im.drive_sense_stiffness[1] * kt,
            mu_ds1=im.drive_sense_damping[0] * mu_t,
            mu_ds2=im.drive_sense_damping[1] * mu_t,
            d1=im.mass_offset[0] / d.radius,
            d2=im.mass_offset[1] / d.radius,
            d3=im.mass_offset[2] / d.radius,
        )

    def eps(self, rate: float) -> float:
        """Small parameter of the expansion for an input rate (rad/s): ``|rate| / w_t``."""
        return abs(rate) / self.w_t

    def with_drive(self, amplitude: float | None = None,
                   frequency_hz: float | None = None) -> 'Config':
        """Return a copy with the drive amplitude and/or frequency replaced (validated)."""
        drive = Drive(
            amplitude=self.drive.amplitude if amplitude is None else float(amplitude),
            frequency_hz=self.drive.frequency_hz if frequency_hz is None else frequency_hz,
            tracking=self.drive.tracking)
        _check_drive(drive)
        return replace(self, drive=drive)

    def to_dict(self) -> dict[str, Any]:
        """Return the configuration as the YAML mapping it was read from (SI, vectors as lists)."""
        return {'device': asdict(self.device), 'drive': asdict(self.drive),
                'imperfections': {k: list(v) if isinstance(v, tuple) else v
                                  for k, v in asdict(self.imperfections).items()},
                'calibration': asdict(self.calibration),
                'noise': {k: list(v) if isinstance(v, tuple) else v
                          for k, v in asdict(self.noise).items()},
                'readout': asdict(self.readout), 'temperature': asdict(self.temperature),
                # only when set: a part without the stage keeps its mapping (and its caches)
                **({'output': asdict(self.output)} if self.output != Output() else {}),
                **({'vibration': _vibration_dict(self.vibration)}
                   if self.vibration != Vibration() else {}),
                **({'shock': [asdict(pulse) for pulse in self.shock]} if self.shock else {}),
                **({'electronics': asdict(self.electronics)}
                   if self.electronics != Electronics() else {})}

    def summary(self) -> dict[str, float]:
        """Return the derived numbers a user wants: frequencies, Q, detuning, nonlinear groups."""
        c = self.coeffs
        return {
            'tilt natural frequency w_t/2pi (Hz)': self.w_t / (2 * math.pi),
            'bounce natural frequency w_b/2pi (Hz)': self.w_b / (2 * math.pi),
            'drive frequency wd/2pi (Hz)': self.w_d / (2 * math.pi),
            'Q tilt': self.device.q_tilt,
            'Q bounce': self.device.q_bounce,
            'drive amplitude Phi (rad)': c.phi_amp,
            'wd / w_t': c.nu,
            'w_b / w_t': self.w_b / self.w_t,
            'I3 / I': c.j,
            'spring share of tilt stiffness': 1.0 - c.kt,
            'cubic tilt stiffness c3': tilt_cubic_stiffness(c),
            'drive stiffening c_phi': drive_stiffening(c),
            'mean drive detuning c_phi Phi^2 / 4': drive_stiffening(c) * c.phi_amp**2 / 4,
            'eps at 1 rad/s': self.eps(1.0),
            'contact tilt gap / R (rad)': self.device.gap / self.device.radius,
        }


def _number(section: dict, key: str, where: str, *, allow_none: bool = False) -> float | None:
    if key not in section:
        raise ConfigError(f'{where}.{key}: missing')
    value = section[key]
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{where}.{key}: expected a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f'{where}.{key}: must be finite, got {value!r}')
    return value


def _positive(section: dict, key: str, where: str) -> float:
    value = _number(section, key, where)
    if value <= 0:
        raise ConfigError(f'{where}.{key}: must be > 0 ({DEVICE_UNITS.get(key, "")}), '
                          f'got {value!r}')
    return value


def _check_drive(drive: Drive) -> None:
    if not 0 <= drive.amplitude <= MAX_DRIVE_AMPLITUDE:
        raise ConfigError(
            f'drive.amplitude: {drive.amplitude!r} rad is outside [0, {MAX_DRIVE_AMPLITUDE}]: '
            'beyond the small-angle regime of the model')
    if drive.frequency_hz is not None and not drive.frequency_hz > 0:
        raise ConfigError(f'drive.frequency_hz: must be > 0 or null (tuned), '
                          f'got {drive.frequency_hz!r}')
    if drive.tracking not in TRACKINGS:
        raise ConfigError(f'drive.tracking: {drive.tracking!r} is not one of '
                          f'{", ".join(TRACKINGS)}')


def _check_temperature(value: Any, where: str) -> float:
    """Validate a temperature (deg C): a finite number within ``TEMPERATURE_RANGE``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ConfigError(f'{where}: expected a finite temperature in deg C, got {value!r}')
    low, high = TEMPERATURE_RANGE
    if not low <= value <= high:
        raise ConfigError(f'{where}: {value!r} deg C is outside {low:g}..{high:g} deg C, '
                          'the range the part is specified for')
    return float(value)


def _non_negative(section: dict, key: str, where: str, unit: str) -> float:
    value = _number(section, key, where)
    if value < 0:
        raise ConfigError(f'{where}.{key}: must be >= 0 ({unit}), got {value!r}')
    return value


def check_seed(seed: Any, where: str) -> int:
    """Validate a seed of the counter-based generator: an integer in [0, 2^63)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ConfigError(f'{where}: expected an integer in [0, 2^63), got {seed!r}')
    return seed


def _noise(data: dict) -> Noise:
    """Validate the ``noise`` section (``../shared/MODEL.md`` section 9)."""
    where = 'noise'
    section = _optional_section(data, where, tuple(f.name for f in fields(Noise)))
    values: dict[str, Any] = {}
    if 'thermomechanical' in section:
        if not isinstance(section['thermomechanical'], bool):
            raise ConfigError(f'{where}.thermomechanical: expected true or false, '
                              f'got {section["thermomechanical"]!r}')
        values['thermomechanical'] = section['thermomechanical']
    for key, unit in (('pickoff', 'rad/sqrt(Hz)'), ('rate_white', 'rad/sqrt(s)'),
                      ('bias_instability', 'rad/s'), ('rate_random_walk', 'rad/s/sqrt(s)'),
                      ('turn_on_bias', 'rad/s')):
        if key in section:
            values[key] = _non_negative(section, key, where, unit)
    if 'bias_instability_band' in section:
        low, high = _vector(section, 'bias_instability_band', where, 2)
        if not 0 < low < high:
            raise ConfigError(f'{where}.bias_instability_band: expected [f_low, f_high] Hz '
                              f'with 0 < f_low < f_high, got {[low, high]!r}')
        values['bias_instability_band'] = (low, high)
    if 'seed' in section:
        values['seed'] = check_seed(section['seed'], f'{where}.seed')
    return Noise(**values)


#: Highest Butterworth order accepted (higher orders ring more and buy little).
MAX_FILTER_ORDER = 8


def _below_demodulator(section: dict, key: str, where: str, drive_hz: float) -> float:
    """Validate a frequency (Hz) > 0 and below half the demodulator's rate ``drive_hz``."""
    value = _positive(section, key, where)
    if not value < drive_hz / 2:
        raise ConfigError(
            f"{where}.{key}: {value!r} Hz is not below half the demodulator's rate "
            f'(one amplitude per drive period, {drive_hz:.6g} Hz)')
    return value


def _readout(data: dict, drive_hz: float) -> ReadoutChain:
    """Validate the ``readout`` section; ``drive_hz``: the demodulator's output rate."""
    where = 'readout'
    section = _optional_section(data, where, tuple(f.name for f in fields(ReadoutChain)))
    values: dict[str, Any] = {}
    if section.get('bandwidth_hz') is not None:
        values['bandwidth_hz'] = _below_demodulator(section, 'bandwidth_hz', where, drive_hz)
    if 'filter_order' in section:
        order = section['filter_order']
        if isinstance(order, bool) or not isinstance(order, int) \
                or not 1 <= order <= MAX_FILTER_ORDER:
            raise ConfigError(f'{where}.filter_order: expected an integer 1..{MAX_FILTER_ORDER}, '
                              f'got {order!r}')
        values['filter_order'] = order
    if 'resolution' in section:
        values['resolution'] = _non_negative(section, 'resolution', where, 'rad/s per LSB')
    if section.get('rated_range') is not None:
        values['rated_range'] = _positive(section, 'rated_range', where)
    return ReadoutChain(**values)


def _output(data: dict, drive_hz: float) -> Output:
    """
    Validate the ``output`` section; ``drive_hz``: the demodulator's output rate.

    The demodulator gives one amplitude per drive period, so the part cannot sample its
    readings at half that rate or above: like ``readout.bandwidth_hz``, ``data_rate_hz`` must
    be below ``drive_hz / 2``. The other keys need ``data_rate_hz`` (they act on its samples).
    """
    where = 'output'
    section = _optional_section(data, where, tuple(f.name for f in fields(Output)))
    values: dict[str, Any] = {}
    rate = None
    if section.get('data_rate_hz') is not None:
        rate = values['data_rate_hz'] = _below_demodulator(section, 'data_rate_hz', where,
                                                           drive_hz)
    if 'clock_ppm' in section:
        ppm = _number(section, 'clock_ppm', where)
        if not abs(ppm) <= MAX_CLOCK_PPM:
            raise ConfigError(f'{where}.clock_ppm: |{ppm!r}| ppm must be <= {MAX_CLOCK_PPM:g} '
                              '(a clock off by more than 1 %)')
        values['clock_ppm'] = ppm
    if 'decimation' in section:
        if section['decimation'] not in DECIMATIONS:
            raise ConfigError(f'{where}.decimation: {section["decimation"]!r} is not one of '
                              f'{", ".join(DECIMATIONS)}')
        values['decimation'] = section['decimation']
    if section.get('high_pass_hz') is not None:
        corner = _positive(section, 'high_pass_hz', where)
        if rate is not None and not corner < rate / 2:
            raise ConfigError(f'{where}.high_pass_hz: {corner!r} Hz is not below half the data '
                              f'rate ({rate!r} Hz / 2)')
        values['high_pass_hz'] = corner
    for key in ('latency_s', 'stamp_jitter_s'):
        if key in section:
            delay = _non_negative(section, key, where, 's')
            if delay > MAX_OUTPUT_DELAY_S:
                raise ConfigError(f'{where}.{key}: {delay!r} s must be <= '
                                  f'{MAX_OUTPUT_DELAY_S:g} s')
            values[key] = delay
    if 'drop_probability' in section:
        p = _number(section, 'drop_probability', where)
        if not 0.0 <= p < 1.0:
            raise ConfigError(f'{where}.drop_probability: {p!r} is not in [0, 1)')
        values['drop_probability'] = p
    output = Output(**values)
    if rate is None:
        for key in ('clock_ppm', 'high_pass_hz', 'latency_s', 'stamp_jitter_s',
                    'drop_probability'):
            if getattr(output, key) != getattr(Output(), key):
                raise ConfigError(f'{where}.{key}: needs {where}.data_rate_hz (it acts on the '
                                  "samples of the part's own clock)")
    return output


def _vibration_dict(vibration: Vibration) -> dict[str, Any]:
    """Return the ``vibration`` section's mapping (as read)."""
    return {'random': {axis: [list(point) for point in points]
                       for axis, points in vibration.random},
            'tones': [asdict(tone) for tone in vibration.tones], 'seed': vibration.seed}


def _axis(entry: dict, where: str) -> str:
    if entry.get('axis') not in AXES:
        raise ConfigError(f'{where}.axis: {entry.get("axis")!r} is not one of {", ".join(AXES)}')
    return entry['axis']


def _entries(value: Any, where: str, required: tuple[str, ...],
             optional: tuple[str, ...] = ()) -> list[dict]:
    """Return a list of mappings with the ``required`` keys and some ``optional`` ones."""
    if not isinstance(value, list):
        raise ConfigError(f'{where}: expected a list of mappings, got {value!r}')
    for i, entry in enumerate(value):
        if not isinstance(entry, dict):
            raise ConfigError(f'{where}[{i}]: expected a mapping, got {entry!r}')
        unknown = sorted(set(entry) - set(required) - set(optional), key=str)
        if unknown:
            raise ConfigError(f'{where}[{i}].{unknown[0]}: unknown key (known: '
                              f'{", ".join(required + optional)})')
        missing = [key for key in required if key not in entry]
        if missing:
            raise ConfigError(f'{where}[{i}].{missing[0]}: missing')
    return value


def _random_psd(value: Any, where: str, max_hz: float) -> tuple[tuple[float, float], ...]:
    """Validate one axis' PSD breakpoints ``[[Hz, g^2/Hz], ...]``."""
    if not isinstance(value, list) or len(value) < 2:
        raise ConfigError(f'{where}: expected a list of at least two [Hz, g^2/Hz] breakpoints, '
                          f'got {value!r}')
    points = []
    for i, point in enumerate(value):
        if not isinstance(point, list) or len(point) != 2:
            raise ConfigError(f'{where}[{i}]: expected [Hz, g^2/Hz], got {point!r}')
        hz = _number({'Hz': point[0]}, 'Hz', f'{where}[{i}]')
        psd = _number({'g^2/Hz': point[1]}, 'g^2/Hz', f'{where}[{i}]')
        if not hz > 0:
            raise ConfigError(f'{where}[{i}]: frequency {hz!r} Hz must be > 0 (log-log)')
        if points and not hz > points[-1][0]:
            raise ConfigError(f'{where}[{i}]: frequencies must increase ({hz!r} Hz after '
                              f'{points[-1][0]!r} Hz)')
        if hz > max_hz:
            raise ConfigError(f'{where}[{i}]: {hz!r} Hz is above what the full model resolves '
                              f'on its time grid ({max_hz:.6g} Hz, {MAX_VIBRATION_DRIVES:g} '
                              'drive frequencies)')
        if psd < 0:
            raise ConfigError(f'{where}[{i}]: PSD {psd!r} g^2/Hz must be >= 0')
        points.append((hz, psd))
    return tuple(points)


def _vibration(data: dict, drive_hz: float) -> Vibration:
    """Validate the ``vibration`` section; ``drive_hz`` the drive frequency."""
    where = 'vibration'
    section = _optional_section(data, where, tuple(f.name for f in fields(Vibration)))
    max_hz = MAX_VIBRATION_DRIVES * drive_hz
    values: dict[str, Any] = {}
    if section.get('random') is not None:
        random = section['random']
        if not isinstance(random, dict):
            raise ConfigError(f'{where}.random: expected a mapping of axes, got {random!r}')
        unknown = sorted(set(random) - set(AXES), key=str)
        if unknown:
            raise ConfigError(f'{where}.random.{unknown[0]}: not an axis (one of '
                              f'{", ".join(AXES)})')
        values['random'] = tuple((axis, _random_psd(random[axis], f'{where}.random.{axis}',
                                                    max_hz))
                                 for axis in AXES if axis in random)
    if section.get('tones') is not None:
        tones = []
        entries = _entries(section['tones'], f'{where}.tones',
                           ('axis', 'amplitude_g', 'frequency_hz'), ('phase_rad',))
        for i, entry in enumerate(entries):
            at = f'{where}.tones[{i}]'
            amplitude = _number(entry, 'amplitude_g', at)
            if not 0 <= amplitude <= MAX_VIBRATION_G:
                raise ConfigError(f'{at}.amplitude_g: {amplitude!r} must be in [0, '
                                  f'{MAX_VIBRATION_G:g}] g (a sign is a phase of pi)')
            frequency = entry['frequency_hz']
            if frequency != 'drive':
                if isinstance(frequency, str):
                    raise ConfigError(f"{at}.frequency_hz: expected a number or 'drive', got "
                                      f'{frequency!r}')
                frequency = _positive(entry, 'frequency_hz', at)
                if frequency > max_hz:
                    raise ConfigError(
                        f'{at}.frequency_hz: {frequency!r} Hz is above what the full model '
                        f'resolves on its time grid ({max_hz:.6g} Hz, '
                        f'{MAX_VIBRATION_DRIVES:g} drive frequencies)')
            phase = _number(entry, 'phase_rad', at) if 'phase_rad' in entry else 0.0
            tones.append(Tone(axis=_axis(entry, at), amplitude_g=amplitude,
                              frequency_hz=frequency, phase_rad=phase))
        values['tones'] = tuple(tones)
    if 'seed' in section:
        values['seed'] = check_seed(section['seed'], f'{where}.seed')
    return Vibration(**values)


def _shock(data: dict, drive_hz: float) -> tuple[Shock, ...]:
    """Validate the ``shock`` section: a list of half-sine pulses."""
    where = 'shock'
    if data.get(where) is None:
        return ()
    pulses = []
    for i, entry in enumerate(_entries(data[where], where,
                                       ('axis', 'peak_g', 'duration_ms', 'at_s'))):
        at = f'{where}[{i}]'
        peak = _number(entry, 'peak_g', at)
        if not abs(peak) <= MAX_VIBRATION_G:
            raise ConfigError(f'{at}.peak_g: |{peak!r}| must be <= {MAX_VIBRATION_G:g} g')
        duration = _number(entry, 'duration_ms', at)
        if not duration > 0:
            raise ConfigError(f'{at}.duration_ms: must be > 0 (ms), got {duration!r}')
        # a half-sine of duration D is a half cycle at 1 / (2 D)
        shortest = 1e3 / (2 * MAX_VIBRATION_DRIVES * drive_hz)
        if duration < shortest:
            raise ConfigError(f'{at}.duration_ms: {duration!r} ms is shorter than the full '
                              f'model resolves on its time grid ({shortest:.3g} ms)')
        start = _number(entry, 'at_s', at)
        if start < 0:
            raise ConfigError(f'{at}.at_s: must be >= 0 (s, model time), got {start!r}')
        pulses.append(Shock(axis=_axis(entry, at), peak_g=peak, duration_ms=duration,
                            at_s=start))
    return tuple(pulses)


def _temperature(data: dict) -> Temperature:
    """Validate the ``temperature`` section (``../shared/MODEL.md`` section 9)."""
    where = 'temperature'
    section = _optional_section(data, where, tuple(f.name for f in fields(Temperature)))
    values = {key: _check_temperature(section[key], f'{where}.{key}')
              for key in ('reference_c', 'initial_c') if key in section}
    for key, scale in (('stiffness_tc', 'stiffnesses'), ('q_tc', 'Q factors')):
        if key in section:
            reference_c = values.get('reference_c', Temperature.reference_c)
            values[key] = _temperature_coefficient(section, key, where, scale, reference_c)
    return Temperature(**values)


def _temperature_coefficient(section: dict, key: str, where: str, scaled: str,
                             reference_c: float) -> float:
    """Return the coefficient ``tc`` (1/K): ``1 + tc (T - T0)`` > 0.5 over TEMPERATURE_RANGE."""
    tc = _number(section, key, where)
    low, high = TEMPERATURE_RANGE
    worst = min(1 + tc * (t - reference_c) for t in (low, high))
    if not worst > 0.5:
        raise ConfigError(f'{where}.{key}: {tc!r} 1/K would scale the {scaled} by '
                          f'{worst:.3g} within {low:g}..{high:g} deg C (must stay > 0.5)')
    return tc


def _flag(section: dict, key: str, where: str) -> bool:
    value = section[key]
    if not isinstance(value, bool):
        raise ConfigError(f'{where}.{key}: expected true or false, got {value!r}')
    return value


def _loop_bandwidth(section: dict, key: str, where: str, drive_hz: float) -> float:
    """Validate a loop's closed-loop bandwidth (Hz): > 0 and what its integrator resolves."""
    value = _number(section, key, where)
    if not value > 0:
        raise ConfigError(f'{where}.{key}: must be > 0 (Hz), got {value!r}')
    limit = MAX_LOOP_BANDWIDTH_DRIVES * drive_hz
    if not value <= limit:
        raise ConfigError(
            f'{where}.{key}: {value!r} Hz is above {limit:.6g} Hz '
            f'({MAX_LOOP_BANDWIDTH_DRIVES:g} of the drive frequency): the loop steps once per '
            'demodulated drive period and would not be the first-order loop it is designed as')
    return value


def _electronics(data: dict, drive_hz: float, width_hz: float,
                 reference_c: float) -> Electronics:
    """
    Validate the ``electronics`` section (``../shared/MODEL.md`` section 11) key by key.

    ``drive_hz``: the demodulator's rate; ``width_hz``: the tilt resonance's width
    ``w_t / (2 pi Q_t)``, which bounds the quadrature nulling (``MAX_NULLING_WIDTHS``);
    ``reference_c``: the calibration temperature, where the temperature coefficients start.
    """
    section = _optional_section(data, 'electronics',
                                tuple(f.name for f in fields(Electronics)))
    values: dict[str, Any] = {}
    for name, kind in (('drive_loop', DriveLoop), ('quadrature_nulling', QuadratureNulling),
                       ('sense', Sense)):
        where = f'electronics.{name}'
        sub = _optional_section({where: section.get(name)}, where,
                                tuple(f.name for f in fields(kind)))
        parsed: dict[str, Any] = {}
        for key in sub:
            default = getattr(kind(), key)
            if isinstance(default, bool):
                parsed[key] = _flag(sub, key, where)
            elif key.endswith('bandwidth_hz'):
                parsed[key] = _loop_bandwidth(sub, key, where, drive_hz)
            elif key == 'feedback_tc':
                parsed[key] = _temperature_coefficient(sub, key, where, 'feedback torque',
                                                       reference_c)
            elif key == 'mode':
                if sub[key] not in SENSE_MODES:
                    raise ConfigError(f'{where}.mode: {sub[key]!r} is not one of '
                                      f'{", ".join(SENSE_MODES)}')
                parsed[key] = sub[key]
            else:
                parsed[key] = _non_negative(sub, key, where, '1/sqrt(Hz)' if 'amplitude' in key
                                            else 'rad/sqrt(Hz)')
        values[name] = kind(**parsed)
    electronics = Electronics(**values)
    nulling = electronics.quadrature_nulling.bandwidth_hz
    given = 'bandwidth_hz' in (section.get('quadrature_nulling') or {})
    if (given or electronics.quadrature_nulling.enabled) \
            and not nulling <= MAX_NULLING_WIDTHS * width_hz:
        raise ConfigError(
            f'electronics.quadrature_nulling.bandwidth_hz: {nulling!r} Hz is above '
            f'{MAX_NULLING_WIDTHS * width_hz:.4g} Hz, a third of the tilt resonance width '
            f"w_t / (2 pi Q_t) = {width_hz:.4g} Hz: the loop would undamp the rotor's "
            'drive-to-tilt ringing below its own rate (and beyond twice the width go unstable)')
    if electronics.sense.rebalanced and electronics.quadrature_nulling.enabled:
        raise ConfigError('electronics.sense.mode: force_rebalance with '
                          'electronics.quadrature_nulling.enabled: its quadrature command does '
                          "the nulling's job; turn one of them off")
    return electronics


def _optional_section(data: dict, name: str, known: tuple[str, ...]) -> dict:
    """Return an optional section: absent or empty means all defaults; no key but ``known``."""
    section = data.get(name)
    if section is None:
        return {}
    if not isinstance(section, dict):
        raise ConfigError(f'{name}: expected a mapping, got {section!r}')
    unknown = sorted(set(section) - set(known))
    if unknown:
        raise ConfigError(f'{name}.{unknown[0]}: unknown key (known: {", ".join(known)})')
    return section


def _vector(section: dict, key: str, where: str, n: int) -> tuple[float, ...]:
    value = section[key]
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ConfigError(f'{where}.{key}: expected a list of {n} numbers, got {value!r}')
    return tuple(_number({key: v}, key, where) for v in value)


def _imperfections(data: dict, device: Device) -> Imperfections:
    """Validate the ``imperfections`` section (``../shared/MODEL.md`` section 8)."""
    where = 'imperfections'
    known = tuple(f.name for f in fields(Imperfections))
    section = _optional_section(data, where, known)
    lengths = {'drive_sense_stiffness': 2, 'drive_sense_damping': 2, 'mass_offset': 3}
    values = {key: _vector(section, key, where, lengths[key]) if key in lengths
              else _number(section, key, where) for key in known if key in section}
    im = Imperfections(**values)
    for key, principal in (('inertia_asymmetry', 'moments I (1 +- dI/2)'),
                           ('tilt_stiffness_mismatch', 'torsion stiffnesses Kt (1 +- dk/2)'),
                           ('tilt_damping_mismatch', 'dampings ct (1 +- dc/2)')):
        if not abs(getattr(im, key)) < MAX_MISMATCH:
            raise ConfigError(f'{where}.{key}: |{getattr(im, key)!r}| must be < {MAX_MISMATCH}: '
                              f'the principal {principal} would not all be positive')
    if abs(im.inertia_asymmetry) * device.inertia_inplane > device.inertia_axial * (1 + 1e-12):
        raise ConfigError(
            f'{where}.inertia_asymmetry: {im.inertia_asymmetry!r} makes |I1 - I2| exceed '
            'device.inertia_axial: no rigid body has I3 < |I1 - I2| (triangle inequality)')
    offset = math.sqrt(sum(x * x for x in im.mass_offset))
    if not offset < device.radius:
        raise ConfigError(f'{where}.mass_offset: |d| = {offset!r} m puts the mass centre '
                          f'outside the rotor (radius {device.radius!r} m)')
    for key, bound, why in (
            ('pickoff_angle', MAX_PICKOFF_ANGLE, 'an axis would read the other tilt more than '
             'its own'),
            ('demodulation_phase_error', MAX_PHASE_ERROR, 'the projection would lose the rate')):
        if not abs(getattr(im, key)) < bound:
            raise ConfigError(f'{where}.{key}: |{getattr(im, key)!r}| rad must be < {bound:.4g}: '
                              f'{why}')
    return im


def _calibration(data: dict) -> Calibration:
    """Validate the ``calibration`` section (``../shared/MODEL.md`` section 8)."""
    known = tuple(f.name for f in fields(Calibration))
    section = _optional_section(data, 'calibration', known)
    for key, value in section.items():
        if not isinstance(value, bool):
            raise ConfigError(f'calibration.{key}: expected true or false, got {value!r}')
    return Calibration(**section)


def config_from_dict(data: Any, source: str = '<dict>') -> Config:
    """
    Validate a configuration mapping (SI) into a Config.

    Sections ``device`` and ``drive`` (``../shared/MODEL.md`` 3a) are required,
    ``imperfections`` and ``calibration`` (section 8), ``noise``, ``readout`` and
    ``temperature`` (section 9), ``vibration`` and ``shock`` (section 10), ``output``
    (section 12) optional; any other section or key
    is an error naming it.
    """
    if not isinstance(data, dict):
        raise ConfigError(f'{source}: expected a mapping with sections device and drive')
    unknown = sorted(set(data) - set(_SECTIONS), key=str)
    if unknown:
        raise ConfigError(f'{unknown[0]}: unknown section (known: {", ".join(_SECTIONS)})')
    for section in ('device', 'drive'):
        if not isinstance(data.get(section), dict):
            raise ConfigError(f'{section}: missing or not a mapping')
    dev, drv = data['device'], data['drive']
    for where, section, known in (('device', dev, DEVICE_UNITS), ('drive', drv, _DRIVE_KEYS)):
        unknown = sorted(set(section) - set(known))
        if unknown:
            raise ConfigError(f'{where}.{unknown[0]}: unknown key (known: {", ".join(known)})')

    mass = _positive(dev, 'mass', 'device')
    radius = _positive(dev, 'radius', 'device')
    inertia = _number(dev, 'inertia_inplane', 'device', allow_none=True)
    inertia_axial = _number(dev, 'inertia_axial', 'device', allow_none=True)
    inertia = mass * radius**2 / 4 if inertia is None else inertia
    inertia_axial = mass * radius**2 / 2 if inertia_axial is None else inertia_axial
    if inertia <= 0:
        raise ConfigError(f'device.inertia_inplane: must be > 0 (kg m^2), got {inertia!r}')
    if inertia_axial <= 0:
        raise ConfigError(f'device.inertia_axial: must be > 0 (kg m^2), got {inertia_axial!r}')
    if inertia_axial > 2 * inertia * (1 + 1e-12):
        raise ConfigError(
            f'device.inertia_axial: {inertia_axial!r} exceeds 2 * inertia_inplane: no rigid body '
            'has I3 > I1 + I2 (triangle inequality of principal moments)')
    prestretch = _number(dev, 'prestretch', 'device')
    if not 0 < prestretch < 1:
        raise ConfigError(f'device.prestretch: Delta = (l0 - lu) / l0 must be in (0, 1) for '
                          f'springs under tension, got {prestretch!r}')
    torsion = _number(dev, 'torsion_stiffness', 'device')
    if torsion < 0:
        raise ConfigError(f'device.torsion_stiffness: must be >= 0 (N m / rad), got {torsion!r}')
    device = Device(
        mass=mass, radius=radius, inertia_inplane=inertia, inertia_axial=inertia_axial,
        torsion_stiffness=torsion,
        torsion_cubic=_number(dev, 'torsion_cubic', 'device'),
        spring_stiffness=_positive(dev, 'spring_stiffness', 'device'),
        spring_length=_positive(dev, 'spring_length', 'device'),
        prestretch=prestretch,
        q_tilt=_positive(dev, 'q_tilt', 'device'),
        q_bounce=_positive(dev, 'q_bounce', 'device'),
        gap=_positive(dev, 'gap', 'device'),
    )
    if device.gap >= device.radius:
        raise ConfigError(f'device.gap: {device.gap!r} m is not small against the radius '
                          f'{device.radius!r} m: the tilts would not be small before contact')
    drive = Drive(amplitude=_number(drv, 'amplitude', 'drive'),
                  frequency_hz=_number(drv, 'frequency_hz', 'drive', allow_none=True),
                  tracking=drv.get('tracking', 'fixed'))
    _check_drive(drive)
    config = Config(device=device, drive=drive, source=source,
                    imperfections=_imperfections(data, device), calibration=_calibration(data),
                    noise=_noise(data), temperature=_temperature(data))
    drive_hz = config.reference().w_d / (2 * math.pi)
    config = replace(config, readout=_readout(data, drive_hz), output=_output(data, drive_hz),
                     vibration=_vibration(data, drive_hz), shock=_shock(data, drive_hz),
                     electronics=_electronics(data, drive_hz, config.reference().w_t
                                              / (2 * math.pi * device.q_tilt),
                                              config.temperature.reference_c))
    c3 = tilt_cubic_stiffness(config.coeffs)
    contact = device.gap / device.radius
    if 1.0 + 3.0 * c3 * contact**2 < 0.5:
        raise ConfigError(
            'device.torsion_cubic: softening so strong that the tilt stiffness '
            f'1 + 3 c3 tilt^2 (c3 = {c3:.3g}) falls below half before the rotor touches down')
    return config


def yaml_error_message(error: yaml.YAMLError) -> str:
    """Return PyYAML's error as one line (its own text spans several, with a caret)."""
    mark = getattr(error, 'problem_mark', None)
    problem = getattr(error, 'problem', None)
    if problem and mark is not None:
        return f'{problem} at line {mark.line + 1}, column {mark.column + 1}'
    return ' '.join(str(error).split())


def read_config(path: str | Path) -> Config:
    """
    Read and validate the YAML configuration file at ``path``.

    A shipped configuration by its bare name: :func:`gyro_sim.resources.load_config`.
    """
    return config_from_dict(read_yaml(path, 'configuration'), source=str(path))


def read_yaml(path: str | Path, what: str) -> Any:
    """Return the YAML document at ``path`` (a ``what``), errors as one ConfigError line."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f'{p}: cannot read {what} ({exc.strerror})') from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{p}: not valid YAML: {yaml_error_message(exc)}') from None
