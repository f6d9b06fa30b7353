"""
The node's rules that need no message: input limits, the mounting, the rate variances.

ROS-free (numpy only), so that the offline commands that run the node's processing
(``gyro-sim simulate`` to a CSV) load no rclpy; :mod:`gyro_sim.ros.conversions` maps
messages to and from these. docs/node.md has the conventions.
"""

import math
from typing import Any

import numpy as np

from gyro_sim.errors import ConfigError
from gyro_sim.model.emulator import Reading
from gyro_sim.model.params import Config, STANDARD_GRAVITY
from gyro_sim.model.rotation import rpy_matrix

UNSENSED_VARIANCE = 1.0e6  # (rad/s)^2: the E3 rate is not sensed
# Inputs beyond these are not physical for a MEMS part on a vehicle: rejected, not simulated.
MAX_INPUT_RATE = 1.0e4  # rad/s
MAX_INPUT_FORCE = 1.0e5  # m/s^2, about 10^4 g
MAX_INPUT_SPEED = 1.0e4  # m/s
UP_AXES = {'+x': (1.0, 0.0, 0.0), '-x': (-1.0, 0.0, 0.0), '+y': (0.0, 1.0, 0.0),
           '-y': (0.0, -1.0, 0.0), '+z': (0.0, 0.0, 1.0), '-z': (0.0, 0.0, -1.0)}
TWIST_LINEAR_MODES = ('gravity', 'differentiate')
MODEL_RELATIVE_ERROR = 0.01  # the calibrated slow model's accuracy: within 1 % of the full model
MIN_RATE_STDDEV = 1.0e-4  # rad/s
#: The node parameters of the configuration's ``output`` section (the output stage), by key.
OUTPUT_PARAMETERS = {f'output_{key}': key for key in (
    'data_rate_hz', 'clock_ppm', 'decimation', 'high_pass_hz', 'latency_s', 'stamp_jitter_s',
    'drop_probability')}
#: The output parameters whose 0 stands for the configuration's null (a ROS double has none).
OUTPUT_NULLS = ('output_data_rate_hz', 'output_high_pass_hz')


def output_parameters(config: Config) -> dict[str, Any]:
    """Return the node parameters that mirror ``config.output`` (null as 0)."""
    values = {name: getattr(config.output, key) for name, key in OUTPUT_PARAMETERS.items()}
    return {name: 0.0 if name in OUTPUT_NULLS and value is None else value
            for name, value in values.items()}


def with_output(config: Config, params: dict[str, Any]) -> Config:
    """
    Return ``config`` with the output stage the node parameters ``params`` ask for.

    Parameters absent from ``params`` keep the configuration's. The stage decimates on the
    part's clock, ``output_rate`` by input stamp: both at once is an error.

    :raises ConfigError: naming the parameter, for a value the ``output`` section refuses
    """
    changes = {key: params[name] for name, key in OUTPUT_PARAMETERS.items() if name in params}
    changes = {key: None if f'output_{key}' in OUTPUT_NULLS and value == 0 else value
               for key, value in changes.items()}
    if any(getattr(config.output, key) != value for key, value in changes.items()):
        try:
            config = config.with_output(**changes)
        except ConfigError as error:
            key = str(error).split(':')[0].removeprefix('output.')
            raise ConfigError(f'parameter output_{key}: {error}') from None
    if config.output.data_rate_hz is not None and params.get('output_rate', 0.0) > 0:
        raise ConfigError('parameter output_rate: must be 0 with output_data_rate_hz set (the '
                          "output stage samples on the part's clock)")
    return config


def input_problem(w, other, other_limit: float) -> str | None:
    """
    Return why an input is rejected (None when it is fine).

    :param w: the rate (rad/s), three numbers
    :param other: the specific force (m/s^2) or the linear velocity (m/s), three numbers
    :param other_limit: the largest magnitude accepted for ``other``
    :returns: a short reason, also the diagnostics key of the count
    """
    # Scalar checks on Python floats: numpy reductions would cost more than the check itself.
    values = np.asarray(w, dtype=float).tolist() + np.asarray(other, dtype=float).tolist()
    if not all(map(math.isfinite, values)):
        return 'not finite'
    if max(map(abs, values[:3])) > MAX_INPUT_RATE or max(map(abs, values[3:])) > other_limit:
        return 'absurd magnitude'
    return None


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return ``a x b`` of two 3-vectors: np.cross's arithmetic, without its ~25 us a call."""
    a1, a2, a3 = a.tolist()
    b1, b2, b3 = b.tolist()
    return np.array((a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1))


class Mounting:
    """
    Input-frame motion to the sensor frame E: rotation, lever arm, twist's specific force.

    It keeps the previous input for the finite differences; :meth:`reset_history` forgets it.
    """

    def __init__(self, rpy=(0.0, 0.0, 0.0), lever_arm=(0.0, 0.0, 0.0), up_axis: str = '+z',
                 twist_linear: str = 'gravity', gravity: float = STANDARD_GRAVITY) -> None:
        rpy = tuple(float(a) for a in rpy)
        self.rotation = None if rpy == (0.0, 0.0, 0.0) else rpy_matrix(*rpy).T  # v_E = M v_in
        r = np.array(lever_arm, dtype=float)
        self.lever_arm = r if np.any(r != 0.0) else None
        self.gravity = gravity * np.array(UP_AXES[up_axis])
        self.twist_linear = twist_linear
        self.reset_history()

    def reset_history(self) -> None:
        """Forget the previous input (the next difference quotients are zero)."""
        self._prev_w = None  # (t ns, w) of the previous input, for w'
        self._prev_v = None  # (t ns, v) of the previous twist, for dv/dt

    def twist_force(self, t_ns: int, w: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return the specific force (input frame) for a twist input at ``t_ns``."""
        if self.twist_linear == 'gravity':
            return self.gravity.copy()
        a = np.zeros(3)
        if self._prev_v is not None and t_ns > self._prev_v[0]:
            a = (v - self._prev_v[1]) / ((t_ns - self._prev_v[0]) * 1e-9)
        self._prev_v = (t_ns, v)
        return self.gravity + a + cross(w, v)

    def to_sensor(self, t_ns: int, w: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(w, f)`` in E for an accepted input at ``t_ns`` (input frame in)."""
        if self.lever_arm is not None:
            r = self.lever_arm
            w_dot = np.zeros(3)
            if self._prev_w is not None and t_ns > self._prev_w[0]:
                w_dot = (w - self._prev_w[1]) / ((t_ns - self._prev_w[0]) * 1e-9)
            f = f + cross(w_dot, r) + cross(w, cross(w, r))
        self._prev_w = (t_ns, w)
        if self.rotation is not None:
            return self.rotation @ w, self.rotation @ f
        return w, f


def rate_variance(rate_stddev: float, reading: Reading,
                  noise: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
    """
    Return the E1 and E2 rate variances of ``gyro/imu`` for ``reading``.

    :param rate_stddev: the node's ``rate_stddev`` parameter (rad/s); 0 = the error budget,
        1 % of each rate read and at least ``MIN_RATE_STDDEV``, plus ``noise``
    :param noise: the configured noise's variances at the output rate (rad/s)^2
        (:meth:`gyro_sim.model.emulator.Emulator.noise_variance`)
    :returns: (rad/s)^2 for E1 and E2
    """
    if rate_stddev > 0:
        return rate_stddev * rate_stddev, rate_stddev * rate_stddev
    s1, s2 = (max(MODEL_RELATIVE_ERROR * abs(r), MIN_RATE_STDDEV) for r in reading.rate)
    return s1 * s1 + noise[0], s2 * s2 + noise[1]
