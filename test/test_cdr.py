"""The node's CDR codec against rclpy's serialization, for random messages."""

from geometry_msgs.msg import Twist, TwistStamped, Vector3Stamped
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu

from gyro_sim.model.emulator import Reading
from gyro_sim.resources import load_config
from gyro_sim.ros import cdr, conversions
from gyro_sim.ros.processor import Processor, UNDECODABLE
from gyro_sim.ros.recording import default_parameters

RNG = np.random.default_rng(17)
FRAMES = ['', 'e', 'gyro', 'base_link', 'sensor_frame_01', 'ünï', 'x' * 37]


def _values(n):
    """Random doubles of all magnitudes and signs, with exact zeros and negative zeros."""
    v = RNG.standard_normal(n) * 10.0 ** RNG.integers(-300, 300, n)
    v[RNG.random(n) < 0.1] = -0.0
    return v.tolist()


def _stamp(msg):
    msg.header.stamp.sec = int(RNG.integers(-2**31, 2**31))
    msg.header.stamp.nanosec = int(RNG.integers(0, 10**9))
    msg.header.frame_id = str(RNG.choice(FRAMES))


def _random_imu():
    msg = Imu()
    _stamp(msg)
    v = _values(37)
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = v[:4]
    msg.orientation_covariance = v[4:13]
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = v[13:16]
    msg.angular_velocity_covariance = v[16:25]
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = v[25:28]
    msg.linear_acceleration_covariance = v[28:]
    return msg


def _twist(msg):
    v = _values(6)
    msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z = v
    return msg


def _random_twist_stamped():
    msg = TwistStamped()
    _stamp(msg)
    _twist(msg.twist)
    return msg


def _same(a, b):
    """Arrays equal to the last bit, signs of zero included."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize('source, make', [('imu', _random_imu),
                                          ('twist_stamped', _random_twist_stamped),
                                          ('twist', lambda: _twist(Twist()))])
def test_decoded_inputs_equal_rclpy_fields(source, make):
    for _ in range(200):
        msg = make()
        t_ns, w, other, frame_id = conversions.decode_input(source, serialize_message(msg))
        t_ref, w_ref, other_ref, frame_ref = conversions.message_input(source, msg)
        assert (t_ns, frame_id) == (t_ref, frame_ref)
        assert _same(w, w_ref) and _same(other, other_ref)


def _padding_free_equal(ours: bytes, theirs: bytes, frame_id: str):
    name = len(frame_id.encode()) + 1
    body = 4 + ((12 + name + 7) & ~7)
    assert len(ours) == len(theirs)
    assert ours[:16 + name] == theirs[:16 + name]
    assert ours[16 + name:body] == bytes(body - 16 - name)  # our padding: zeros
    assert ours[body:] == theirs[body:]


def test_encoded_outputs_equal_rclpy_serialization():
    messages, encoded = conversions.OutputMessages(), conversions.OutputBytes()
    for _ in range(300):
        v = _values(13)
        reading = Reading(0.0, np.array(v[:2]), np.zeros(2), np.array(v[2:4]),
                          np.array(v[4:7]), np.array(v[7:10]), (), np.zeros(2), np.zeros(2))
        stamp = int(RNG.integers(0, 2**31 * 10**9))
        frame_id = str(RNG.choice(FRAMES[1:]))
        variance = tuple(v[11:13])
        ours = encoded.fill(reading, stamp, frame_id, variance)
        theirs = messages.fill(reading, stamp, frame_id, variance)
        for data, msg, kind in zip(ours, theirs, (Imu, Vector3Stamped, Vector3Stamped,
                                                  Vector3Stamped)):
            assert isinstance(data, bytes)
            _padding_free_equal(data, serialize_message(msg), frame_id)
            assert deserialize_message(data, kind) == msg


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00', serialize_message(Imu())[:40],
                                  b'\x00\x01\x00\x00' + bytes(8) + (10**6).to_bytes(4, 'little')
                                  + b'\xff' * 300])
def test_bad_bytes_are_undecodable_and_the_node_rejects_them(data):
    with pytest.raises(conversions.UndecodableError):
        conversions.decode_input('imu', data)
    node = Processor(load_config('default'), default_parameters(), cdr=True)
    step = node.process('imu', data, 123)
    assert step == (UNDECODABLE, 123, None, None, None, None, ())  # a rejection as any other
    assert node.rejected == {UNDECODABLE: 1} and node.last_reading is None


def test_big_endian_goes_through_rclpy():
    msg = _random_imu()
    msg.header.frame_id = 'frame'
    little = serialize_message(msg)
    with pytest.raises(cdr.UnsupportedError):
        cdr.imu(b'\x00\x00' + little[2:])  # header says big-endian: not read in place
    # big-endian CDR of the same message, built field by field
    t = np.frombuffer(little, '<f8', 37, 28)
    big = (b'\x00\x00\x00\x00' + int(msg.header.stamp.sec).to_bytes(4, 'big', signed=True)
           + msg.header.stamp.nanosec.to_bytes(4, 'big') + (6).to_bytes(4, 'big') + b'frame\0'
           + bytes(6) + t.astype('>f8').tobytes())
    t_ns, w, f, frame_id = conversions.decode_input('imu', big)
    assert (t_ns, frame_id) == (conversions.stamp_to_ns(msg.header.stamp), 'frame')
    assert _same(w, conversions.imu_input(msg)[1]) and _same(f, conversions.imu_input(msg)[2])


def test_processor_on_bytes_equals_processor_on_messages():
    config = load_config('default')
    params = default_parameters()
    typed, raw = Processor(config, params), Processor(config, params, cdr=True)
    for k in range(60):
        msg = Imu()
        conversions.ns_to_stamp(10**9 + k * 10**6 - (3 * 10**6 if k == 30 else 0),
                                msg.header.stamp)
        msg.header.frame_id = '' if k == 20 else 'base_link'
        msg.angular_velocity.x = 0.5 * np.sin(k / 7) if k != 40 else np.nan
        msg.linear_acceleration.z = 9.80665
        a, b = typed.process('imu', msg, 0), raw.process('imu', serialize_message(msg), 0)
        assert (a.reason, a.t_ns, a.gap_s) == (b.reason, b.t_ns, b.gap_s)
        assert (a.outputs is None) == (b.outputs is None)
        if a.outputs is not None:
            for out, data in zip(a.outputs, b.outputs):
                assert deserialize_message(data, type(out)) == out
    assert typed.rejected == raw.rejected and sum(raw.rejected.values()) == 3


def test_bulk_decode_equals_one_by_one():
    msgs = [_random_imu() for _ in range(300)]
    for k, msg in enumerate(msgs[:5]):
        msg.header.frame_id = 'base_link' if k % 2 else ''
    records = [serialize_message(m) for m in msgs]
    t_ns, w, f, frame_ids = cdr.imu_many(records)
    one = [cdr.imu(r) for r in records]
    assert t_ns.tolist() == [o[0] for o in one] and frame_ids == [o[3] for o in one]
    assert _same(w, [o[1] for o in one]) and _same(f, [o[2] for o in one])


def test_bulk_encode_equals_one_by_one():
    encoder = cdr.OutputEncoder(serialize_message(conversions.OutputMessages().imu), 'gyro')
    n = 50
    stamps = RNG.integers(0, 2**31 * 10**9, n)
    rate, tilt, quad, err, var = (np.array(_values(n * k)).reshape(n, k)
                                  for k in (2, 3, 2, 2, 2))
    many = encoder.encode_many(stamps, rate, tilt, quad, err, var)
    for i in range(n):
        one = encoder.encode(int(stamps[i]), rate[i].tolist(), tilt[i].tolist(),
                             quad[i].tolist(), err[i].tolist(), tuple(var[i].tolist()))
        assert tuple(m[i] for m in many) == one
