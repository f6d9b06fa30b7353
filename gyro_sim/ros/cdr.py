"""
CDR (little-endian XCDR1, what Fast DDS and rosbag2 carry) of the node's messages, by struct.

rclpy's ``deserialize_message`` builds eight Python objects per Imu and ``publish`` of a
message object serializes it field by field: together more than the whole model step. The
node takes its inputs as bytes (raw subscriptions) and publishes bytes, so this module reads
the input fields straight from the buffer (:func:`imu`, :func:`twist`, :func:`twist_stamped`)
and writes the outputs into templates where only the stamp and the values change
(:class:`OutputEncoder`). Layout: a 4-byte encapsulation header, then the fields, each
aligned to its size counted from the end of that header; a string is its length (with the
NUL) and its bytes. Padding is written as zeros (rclpy leaves whatever its buffer held:
byte equality holds outside the padding). :class:`UnsupportedError` for other encodings (a
big-endian peer): the caller decodes those with rclpy.
"""

import struct

import numpy as np

#: Encapsulation header of little-endian plain CDR.
CDR_LE = b'\x00\x01\x00\x00'
_STAMP_LEN = struct.Struct('<iII')      # header.stamp.sec, .nanosec, frame_id length
_STAMP = struct.Struct('<iI')
_TWO = struct.Struct('<2d')
_THREE = struct.Struct('<3d')
_DOUBLE = struct.Struct('<d')
_SIX = struct.Struct('<6d')
_NINE = struct.Struct('<9d')
# Imu after its header, in doubles: orientation 4, its covariance 9, angular_velocity 3,
# its covariance 9, linear_acceleration 3, its covariance 9.
IMU_DOUBLES = 37
IMU_ANGULAR_VELOCITY = 13
IMU_ANGULAR_VELOCITY_COVARIANCE = 16
IMU_LINEAR_ACCELERATION = 25


class UnsupportedError(ValueError):
    """Bytes this module does not read: another encapsulation, or too short for the type."""


def _header(data: bytes) -> tuple[int, str, int]:
    """Return ``(stamp ns, frame_id, offset of the body)`` of a message with a Header."""
    if data[:2] != CDR_LE[:2] or len(data) < 16:
        raise UnsupportedError('not little-endian CDR')
    sec, nanosec, length = _STAMP_LEN.unpack_from(data, 4)
    if length == 0 or len(data) < 16 + length:
        raise UnsupportedError('truncated frame_id')
    try:
        frame_id = data[16:15 + length].decode()
    except UnicodeDecodeError:
        raise UnsupportedError('frame_id is not UTF-8') from None
    return sec * 1_000_000_000 + nanosec, frame_id, 4 + ((12 + length + 7) & ~7)


def _need(data: bytes, end: int) -> None:
    if len(data) < end:
        raise UnsupportedError(f'{len(data)} bytes, the type needs {end}')


def imu(data: bytes) -> tuple[int, np.ndarray, np.ndarray, str]:
    """Return ``(stamp ns, angular_velocity, linear_acceleration, frame_id)`` of an Imu's CDR."""
    t_ns, frame_id, body = _header(data)
    _need(data, body + 8 * IMU_DOUBLES)
    w = np.array(_THREE.unpack_from(data, body + 8 * IMU_ANGULAR_VELOCITY))
    f = np.array(_THREE.unpack_from(data, body + 8 * IMU_LINEAR_ACCELERATION))
    return t_ns, w, f, frame_id


def twist(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(angular, linear)`` of a Twist's CDR."""
    if data[:2] != CDR_LE[:2]:
        raise UnsupportedError('not little-endian CDR')
    _need(data, 4 + 48)
    values = _SIX.unpack_from(data, 4)
    return np.array(values[3:]), np.array(values[:3])


def twist_stamped(data: bytes) -> tuple[int, np.ndarray, np.ndarray, str]:
    """Return ``(stamp ns, angular, linear, frame_id)`` of a TwistStamped's CDR."""
    t_ns, frame_id, body = _header(data)
    _need(data, body + 48)
    values = _SIX.unpack_from(data, body)
    return t_ns, np.array(values[3:]), np.array(values[:3]), frame_id


def imu_many(records: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """
    :func:`imu` of many records at once: ``(stamps ns (n,), w (n, 3), f (n, 3), frame_ids)``.

    Records of one size and frame_id length (a recording's, as a rule) are read as one
    array; the others one by one. Raises :class:`UnsupportedError` as :func:`imu` does.
    """
    n = len(records)
    t_ns = np.empty(n, dtype=np.int64)
    w, f = np.empty((n, 3)), np.empty((n, 3))
    frame_ids = [''] * n
    groups: dict[tuple[int, bytes], list[int]] = {}
    for i, data in enumerate(records):
        groups.setdefault((len(data), data[:2] + data[12:16]), []).append(i)
    for (size, head), rows in groups.items():
        length = int.from_bytes(head[2:], 'little')
        body = 4 + ((12 + length + 7) & ~7)
        if head[:2] != CDR_LE[:2] or length == 0 or size < body + 8 * IMU_DOUBLES:
            for i in rows:
                t_ns[i], w[i], f[i], frame_ids[i] = imu(records[i])
            continue
        block = np.frombuffer(b''.join(records[i] for i in rows), np.uint8).reshape(-1, size)
        t_ns[rows] = (block[:, 4:8].copy().view('<i4')[:, 0].astype(np.int64) * 1_000_000_000
                      + block[:, 8:12].copy().view('<u4')[:, 0])
        for out, field in ((w, IMU_ANGULAR_VELOCITY), (f, IMU_LINEAR_ACCELERATION)):
            start = body + 8 * field
            out[rows] = block[:, start:start + 24].copy().view('<f8')
        names = {}
        for i in rows:
            name = records[i][16:15 + length]
            if name not in names:
                try:
                    names[name] = name.decode()
                except UnicodeDecodeError:
                    raise UnsupportedError('frame_id is not UTF-8') from None
            frame_ids[i] = names[name]
    return t_ns, w, f, frame_ids


def imu_rate_values(data: bytes) -> np.ndarray:
    """Return ``angular_velocity`` and its covariance (12 values) of an Imu's CDR."""
    _, _, body = _header(data)
    _need(data, body + 8 * IMU_DOUBLES)
    return np.frombuffer(data, '<f8', 12, body + 8 * IMU_ANGULAR_VELOCITY).copy()


def imu_rate_variances(data: bytes) -> tuple[float, float]:
    """Return the E1 and E2 rate variances (covariance entries 0 and 4) of an Imu's CDR."""
    _, _, body = _header(data)
    _need(data, body + 8 * IMU_DOUBLES)
    start = body + 8 * IMU_ANGULAR_VELOCITY_COVARIANCE
    return _DOUBLE.unpack_from(data, start)[0], _DOUBLE.unpack_from(data, start + 32)[0]


def vector3_stamped_values(data: bytes) -> np.ndarray:
    """Return ``vector`` (3 values) of a Vector3Stamped's CDR."""
    _, _, body = _header(data)
    _need(data, body + 24)
    return np.frombuffer(data, '<f8', 3, body).copy()


def _template(frame_id: str, doubles: np.ndarray) -> tuple[bytearray, int]:
    """Return a message with a Header stamped 0 and ``doubles`` after it, and their offset."""
    name = frame_id.encode() + b'\0'
    body = 4 + ((12 + len(name) + 7) & ~7)
    out = bytearray(body + 8 * len(doubles))
    out[:4] = CDR_LE
    _STAMP_LEN.pack_into(out, 4, 0, 0, len(name))
    out[16:16 + len(name)] = name
    out[body:] = np.asarray(doubles, dtype='<f8').tobytes()
    return out, body


def _rows(template: bytearray, stamps_ns: np.ndarray, fields) -> list[bytes]:
    """
    Return copies of ``template`` stamped ``stamps_ns`` (n,), with ``fields`` written in.

    ``fields``: ``(offset, values)`` pairs, ``values`` (n, k) doubles written at ``offset``
    of each copy; filled as arrays, the same bytes as packing each copy.
    """
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    n = len(stamps)
    sec, nanosec = np.divmod(stamps, 1_000_000_000)
    block = np.tile(np.frombuffer(template, np.uint8), (n, 1))
    block[:, 4:8] = sec.astype('<i4').view(np.uint8).reshape(n, 4)
    block[:, 8:12] = nanosec.astype('<u4').view(np.uint8).reshape(n, 4)
    for offset, values in fields:
        values = np.ascontiguousarray(values, dtype='<f8').reshape(n, -1)
        block[:, offset:offset + 8 * values.shape[1]] = values.view(np.uint8)
    data, size = block.tobytes(), block.shape[1]
    return [data[k:k + size] for k in range(0, n * size, size)]


class OutputEncoder:
    """
    The CDR of the four outputs for one ``frame_id``, written into fixed templates.

    ``gyro/imu``, ``gyro/tilt``, ``gyro/quadrature``, ``gyro/rate_error``: the fields that
    :class:`gyro_sim.ros.conversions.OutputMessages` fills. ``imu_template``: the CDR of an
    output Imu (any stamp, frame and values), for its constant fields (orientation,
    covariances).
    """

    def __init__(self, imu_template: bytes, frame_id: str) -> None:
        _, _, body = _header(imu_template)
        _need(imu_template, body + 8 * IMU_DOUBLES)
        constants = np.frombuffer(imu_template, '<f8', IMU_DOUBLES, body)
        self.frame_id = frame_id
        self._imu, body = _template(frame_id, constants)
        self._rate = body + 8 * IMU_ANGULAR_VELOCITY
        self._var1 = body + 8 * IMU_ANGULAR_VELOCITY_COVARIANCE
        self._var2 = self._var1 + 8 * 4
        self._vector, self._xyz = _template(frame_id, np.zeros(3))

    def encode(self, stamp_ns: int, rate, tilt, quadrature, rate_error,
               rate_variance: tuple[float, float]) -> tuple[bytes, bytes, bytes, bytes]:
        """Return the four messages' CDR; ``quadrature`` and ``rate_error`` have two values."""
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        buf = self._imu
        _STAMP.pack_into(buf, 4, sec, nanosec)
        _TWO.pack_into(buf, self._rate, *rate)
        _DOUBLE.pack_into(buf, self._var1, rate_variance[0])
        _DOUBLE.pack_into(buf, self._var2, rate_variance[1])
        out = [bytes(buf)]
        vec = self._vector
        _STAMP.pack_into(vec, 4, sec, nanosec)
        for xyz in (tilt, (*quadrature, 0.0), (*rate_error, 0.0)):
            _THREE.pack_into(vec, self._xyz, *xyz)
            out.append(bytes(vec))
        return tuple(out)

    def encode_many(self, stamps_ns: np.ndarray, rate: np.ndarray, tilt: np.ndarray,
                    quadrature: np.ndarray, rate_error: np.ndarray,
                    rate_variance: np.ndarray) -> tuple[list[bytes], ...]:
        """
        :meth:`encode` of n readings at once (arrays, one row each): four lists of n CDRs.

        The same bytes as n calls of :meth:`encode`; the rows are filled as arrays.
        """
        n = len(stamps_ns)

        def rows(template: bytearray, fields) -> list[bytes]:
            return _rows(template, stamps_ns, fields)

        variance = np.asarray(rate_variance, dtype=float).reshape(n, 2)
        zeros = np.zeros((n, 1))
        return (rows(self._imu, ((self._rate, rate), (self._var1, variance[:, :1]),
                                 (self._var2, variance[:, 1:]))),
                rows(self._vector, ((self._xyz, tilt),)),
                rows(self._vector, ((self._xyz, np.hstack([quadrature, zeros])),)),
                rows(self._vector, ((self._xyz, np.hstack([rate_error, zeros])),)))


class BoardImuEncoder:
    """
    The CDR of an assembly's ``gyro/imu`` for one ``frame_id``: three rates, 3x3 covariance.

    ``imu_template``: the CDR of an output Imu, for its constant fields (orientation and
    linear acceleration not provided), as :class:`OutputEncoder` takes it.
    """

    def __init__(self, imu_template: bytes, frame_id: str) -> None:
        _, _, body = _header(imu_template)
        _need(imu_template, body + 8 * IMU_DOUBLES)
        self.frame_id = frame_id
        self._imu, body = _template(frame_id, np.frombuffer(imu_template, '<f8', IMU_DOUBLES,
                                                            body))
        self._rate = body + 8 * IMU_ANGULAR_VELOCITY
        self._covariance = body + 8 * IMU_ANGULAR_VELOCITY_COVARIANCE

    def encode(self, stamp_ns: int, rates, variances, diagonal: tuple[int, ...]) -> bytes:
        """
        Return the CDR of one message: ``rates`` (3, rad/s) and a diagonal covariance.

        ``variances`` (3) sit at the row-major indices ``diagonal``, the other entries are 0.
        """
        buf = self._imu
        _STAMP.pack_into(buf, 4, *divmod(int(stamp_ns), 1_000_000_000))
        _THREE.pack_into(buf, self._rate, *rates)
        _NINE.pack_into(buf, self._covariance, *(0.0,) * 9)
        for index, variance in zip(diagonal, variances):
            _DOUBLE.pack_into(buf, self._covariance + 8 * index, variance)
        return bytes(buf)

    def encode_many(self, stamps_ns: np.ndarray, rates: np.ndarray,
                    covariance: np.ndarray) -> list[bytes]:
        """Return the CDR of n messages: ``rates`` (n, 3) rad/s, ``covariance`` (n, 9)."""
        return _rows(self._imu, stamps_ns, ((self._rate, rates),
                                            (self._covariance, covariance)))
