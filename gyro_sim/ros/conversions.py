"""
Messages to model inputs and model outputs to messages: the only module touching fields.

Inputs: ``sensor_msgs/Imu`` (stamp, rate ``w``, specific force ``f``), ``TwistStamped`` and
``Twist`` (``w`` and a velocity ``v``; ``f`` from gravity along ``up_axis``, or with
``twist_linear='differentiate'`` also ``dv/dt + w x v``), ``sensor_msgs/Temperature`` (the
substrate's temperature, deg C: :func:`temperature_input`); the rules applied to them, the
mounting into the sensor frame E among them, are :mod:`gyro_sim.ros.rules`.
Outputs (REP 145, frame E, stamped with the input): :class:`OutputMessages`, or their CDR
(:class:`OutputBytes`, what the node publishes); inputs as CDR: :func:`decode_input`. The E3
rate is not sensed (variance ``UNSENSED_VARIANCE``), the E1/E2 variances are
:func:`rate_variance`. QoS: ``INPUT_QOS``, ``OUTPUT_QOS``. docs/node.md has the conventions.
"""

import math

from geometry_msgs.msg import Twist, TwistStamped, Vector3Stamped
import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, Temperature

from gyro_sim.model.assembly import COVARIANCE_DIAGONAL
from gyro_sim.model.emulator import Reading
from gyro_sim.model.params import TEMPERATURE_RANGE
from gyro_sim.ros import cdr
from gyro_sim.ros.rules import UNSENSED_VARIANCE

OUTPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# Inputs: rclpy's sensor-data profile (best effort, volatile, keep last) with a deeper queue:
# 5 samples are 5 ms at 1 kHz, less than one pause of the Python process.
INPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


def stamp_to_ns(stamp) -> int:
    """Return a ``builtin_interfaces/Time`` as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_stamp(ns: int, stamp) -> None:
    """Write integer nanoseconds into a ``builtin_interfaces/Time`` in place."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def _vector(v) -> np.ndarray:
    return np.array((v.x, v.y, v.z), dtype=float)


def imu_input(msg: Imu) -> tuple[int, np.ndarray, np.ndarray]:
    """Return ``(stamp ns, w, f)`` of an Imu message (input frame)."""
    return stamp_to_ns(msg.header.stamp), _vector(msg.angular_velocity), _vector(
        msg.linear_acceleration)


def twist_input(msg: Twist) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(w, v)`` of a Twist message (input frame)."""
    return _vector(msg.angular), _vector(msg.linear)


def twist_stamped_input(msg: TwistStamped) -> tuple[int, np.ndarray, np.ndarray]:
    """Return ``(stamp ns, w, v)`` of a TwistStamped message (input frame)."""
    w, v = twist_input(msg.twist)
    return stamp_to_ns(msg.header.stamp), w, v


#: Message class of each input source.
INPUT_TYPES = {'imu': Imu, 'twist': Twist, 'twist_stamped': TwistStamped,
               'temperature': Temperature}


class UndecodableError(ValueError):
    """Input bytes that are no CDR of their topic's type."""


def message_input(source: str, msg) -> tuple:
    """
    Return ``(stamp ns, w, f or v, frame_id)`` of an input message of ``source``.

    ``f`` for ``imu``, the velocity ``v`` for the twists; plain Twist has no stamp and no
    frame (None). A ``temperature`` input gives :func:`temperature_input`'s triple.
    """
    if source == 'temperature':
        return temperature_input(msg)
    if source == 'imu':
        return (*imu_input(msg), msg.header.frame_id)
    if source == 'twist_stamped':
        return (*twist_stamped_input(msg), msg.header.frame_id)
    return (None, *twist_input(msg), None)


def decode_input(source: str, data: bytes) -> tuple:
    """
    :func:`message_input` of the CDR ``data`` of an input (a raw subscription, a bag record).

    Little-endian CDR of the motion inputs is read in place (:mod:`gyro_sim.ros.cdr`);
    anything else (a temperature: one message a second at most) goes through rclpy. Raises
    :class:`UndecodableError` when neither reads it.
    """
    try:
        if source == 'imu':
            return cdr.imu(data)
        if source == 'twist_stamped':
            return cdr.twist_stamped(data)
        if source == 'twist':
            return (None, *cdr.twist(data), None)
    except cdr.UnsupportedError:
        pass
    try:
        msg = deserialize_message(data, INPUT_TYPES[source])
    except Exception as error:  # noqa: BLE001 -- rclpy raises plain exceptions on bad CDR
        raise UndecodableError(f'does not decode as {INPUT_TYPES[source].__name__} ({error})') \
            from None
    return message_input(source, msg)


def temperature_input(msg: Temperature) -> tuple[int, float, str | None]:
    """
    Return the stamp (ns), the temperature (deg C) and why it is rejected (None when fine).

    Rejected: a non-finite value (``not finite``) or one outside ``TEMPERATURE_RANGE``, the
    range the model accepts (``temperature out of range``).
    """
    value = float(msg.temperature)
    if not math.isfinite(value):
        return stamp_to_ns(msg.header.stamp), value, 'not finite'
    low, high = TEMPERATURE_RANGE
    if not low <= value <= high:
        return stamp_to_ns(msg.header.stamp), value, 'temperature out of range'
    return stamp_to_ns(msg.header.stamp), value, None


class OutputMessages:
    """
    The four output messages of a reading, allocated once and refilled for each reading.

    Building fresh messages costs about 130 us a reading in rclpy, refilling about 10 us.
    Publishing serializes at once, so a filled set may be published and then refilled.
    """

    def __init__(self) -> None:
        self.imu = Imu()
        self.imu.orientation.w = 0.0  # the zero quaternion: not an orientation
        self.imu.orientation_covariance[0] = -1.0
        self.imu.angular_velocity_covariance[8] = UNSENSED_VARIANCE
        self.imu.linear_acceleration_covariance[0] = -1.0
        self.tilt = Vector3Stamped()
        self.quadrature = Vector3Stamped()
        self.rate_error = Vector3Stamped()

    def fill(self, reading: Reading, stamp_ns: int, frame_id: str,
             rate_variance: tuple[float, float],
             ) -> tuple[Imu, Vector3Stamped, Vector3Stamped, Vector3Stamped]:
        """
        Return ``(imu, tilt, quadrature, rate_error)`` holding ``reading``.

        :param stamp_ns: the stamp of all four (the input stamp)
        :param frame_id: the sensor frame's name
        :param rate_variance: (rad/s)^2 of the E1 and E2 rates
        """
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        rate = reading.rate.tolist()
        var = [float(v) for v in rate_variance]
        imu = self.imu
        imu.header.stamp.sec, imu.header.stamp.nanosec = sec, nanosec
        imu.header.frame_id = frame_id
        imu.angular_velocity.x, imu.angular_velocity.y = rate
        imu.angular_velocity_covariance[0], imu.angular_velocity_covariance[4] = var
        error = reading.rate_error.tolist()
        quadrature = reading.quadrature.tolist()
        for msg, xyz in ((self.tilt, reading.tilt.tolist()),
                         (self.quadrature, (*quadrature, 0.0)),
                         (self.rate_error, (*error, 0.0))):
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            msg.header.frame_id = frame_id
            msg.vector.x, msg.vector.y, msg.vector.z = xyz
        return imu, self.tilt, self.quadrature, self.rate_error


class OutputBytes:
    """
    The four outputs of a reading as CDR, the same fields as :class:`OutputMessages` fills.

    What the node publishes and records: ``publish`` of bytes skips rclpy's serialization
    (about 30 us a message). The constant fields come from an :class:`OutputMessages`
    serialized once, so both classes describe one message.
    """

    def __init__(self) -> None:
        self._template = serialize_message(OutputMessages().imu)
        self._encoder: cdr.OutputEncoder | None = None

    def fill(self, reading: Reading, stamp_ns: int, frame_id: str,
             rate_variance: tuple[float, float]) -> tuple[bytes, bytes, bytes, bytes]:
        """Return the CDR of ``(imu, tilt, quadrature, rate_error)``, as OutputMessages.fill."""
        if self._encoder is None or self._encoder.frame_id != frame_id:
            self._encoder = cdr.OutputEncoder(self._template, frame_id)
        return self._encoder.encode(stamp_ns, reading.rate.tolist(), reading.tilt.tolist(),
                                    reading.quadrature.tolist(), reading.rate_error.tolist(),
                                    rate_variance)

    def fill_many(self, readings, stamps_ns: np.ndarray, frame_id: str,
                  rate_variances: np.ndarray) -> list[tuple[bytes, bytes, bytes, bytes]]:
        """:meth:`fill` of every row of ``readings`` (``Emulator.run``'s), the same bytes."""
        if self._encoder is None or self._encoder.frame_id != frame_id:
            self._encoder = cdr.OutputEncoder(self._template, frame_id)
        rate = readings.rate
        return list(zip(*self._encoder.encode_many(
            stamps_ns, rate, readings.tilt, readings.quadrature,
            rate - readings.true_rate[:, :2], rate_variances)))


class BoardBytes:
    """
    The CDR of an assembly's ``gyro/imu``: the board's three rates and their 3x3 covariance.

    REP 145: ``angular_velocity_covariance`` row-major, the rates' error covariance
    (:meth:`gyro_sim.model.assembly.Assembly.board_covariance`); orientation and linear
    acceleration not provided, as the part's ``gyro/imu``.
    """

    def __init__(self) -> None:
        self._template = serialize_message(OutputMessages().imu)
        self._encoder: cdr.BoardImuEncoder | None = None

    def _encoder_for(self, frame_id: str) -> cdr.BoardImuEncoder:
        if self._encoder is None or self._encoder.frame_id != frame_id:
            self._encoder = cdr.BoardImuEncoder(self._template, frame_id)
        return self._encoder

    def fill(self, stamp_ns: int, frame_id: str, rates, variances) -> bytes:
        """Return the CDR of one message: ``rates`` (3), the variances of its diagonal (3)."""
        return self._encoder_for(frame_id).encode(stamp_ns, rates, variances,
                                                  COVARIANCE_DIAGONAL)

    def fill_many(self, stamps_ns: np.ndarray, frame_id: str, rates: np.ndarray,
                  covariance: np.ndarray) -> list[bytes]:
        """Return the CDR of one message per row: ``rates`` (n, 3), ``covariance`` (n, 9)."""
        return self._encoder_for(frame_id).encode_many(stamps_ns, rates, covariance)
