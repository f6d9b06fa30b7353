"""
Property-based fuzzing of the input conversions: any float, any stamp, any frame_id.

Each example feeds a :class:`~gyro_sim.ros.processor.Processor` (the node's rules, no DDS)
some good inputs, one input of any content on any input topic, and one more good input. It
must never raise; a rejected input must leave the state exactly as it was (the next output
equals that of a processor that never saw it, bit for bit); an accepted one gives outputs of
the node's frame. (Accepted is not in the model's regime: an in-plane rate beyond the part's
carried rate saturates there with the fault ``input limit``, test/test_input_limit.py.)
"""

import math

from geometry_msgs.msg import Twist, TwistStamped
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from sensor_msgs.msg import Imu

from gyro_sim.resources import load_config
from gyro_sim.ros import processor, recording, rules

BASE_NS = 1_700_000_000 * 10**9
PERIOD_NS = 1_000_000
GOOD = 8  # good inputs before the fuzzed one
REASONS = {'not finite', 'absurd magnitude', 'empty frame_id', 'stamp not increasing'}
any_float = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 1e4, 1e4 + 1e-9, 1e5, -1e5, 5e-324, 1.7976931348623157e308])
vectors = st.tuples(any_float, any_float, any_float)
# builtin_interfaces/Time: int32 seconds, uint32 nanoseconds (not normalized: up to 4.29 s)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1)) | st.builds(
    lambda dt: divmod(BASE_NS + (GOOD - 1) * PERIOD_NS + dt, 10**9),
    st.integers(-2 * processor.JUMP_BACK_TOLERANCE_NS, processor.MAX_INTEGRATED_GAP_NS))
frames = st.text(max_size=30) | st.just('')


@pytest.fixture(scope='module')
def config():
    return load_config('default')


def _good(k: int) -> Imu:
    return recording.input_message(BASE_NS + k * PERIOD_NS, np.array([5.0, 1.0, 0.0]),
                                   np.array([0.0, 0.0, rules.STANDARD_GRAVITY]))


def _message(source: str, stamp: tuple[int, int], w, other, frame_id: str):
    if source == 'imu':
        msg = Imu()
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = w
        (msg.linear_acceleration.x, msg.linear_acceleration.y,
         msg.linear_acceleration.z) = other
    else:
        msg = TwistStamped() if source == 'twist_stamped' else Twist()
        twist = msg.twist if source == 'twist_stamped' else msg
        twist.angular.x, twist.angular.y, twist.angular.z = w
        twist.linear.x, twist.linear.y, twist.linear.z = other
    if source != 'twist':
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        msg.header.frame_id = frame_id
    return msg


def _numbers(outputs: tuple) -> list[float]:
    imu, *vectors = outputs
    return [imu.angular_velocity.x, imu.angular_velocity.y, *[
        x for v in vectors for x in (v.vector.x, v.vector.y, v.vector.z)]]


@settings(max_examples=300, deadline=None)
@given(source=st.sampled_from(['imu', 'twist_stamped', 'twist']), stamp=stamps, w=vectors,
       other=vectors, frame_id=frames,
       twist_linear=st.sampled_from(rules.TWIST_LINEAR_MODES))
def test_any_input_is_handled_and_a_rejected_one_changes_nothing(
        config, source, stamp, w, other, frame_id, twist_linear):
    params = {**recording.default_parameters(), 'twist_linear': twist_linear,
              'lever_arm': [0.01, 0.0, 0.0]}  # the lever arm differentiates the rates too
    node, reference = processor.Processor(config, params), processor.Processor(config, params)
    for k in range(GOOD):
        node.process('imu', _good(k), 0)
        reference.process('imu', _good(k), 0)
    msg = _message(source, stamp, w, other, frame_id)
    sec, nanosec = stamp
    step = node.process(source, msg, sec * 10**9 + nanosec)  # a plain Twist's receive time
    after = _good(GOOD + 5000)  # 5 s later: after the fuzzed stamp unless it jumped ahead
    if step.reason is not None:
        assert step.reason in REASONS and step.reading is None and step.outputs is None
        assert sum(node.rejected.values()) == 1 and node.time_jumps == 0
        expected = reference.process('imu', after, 0)
        assert _numbers(node.process('imu', after, 0).outputs) == _numbers(expected.outputs)
        return
    assert all(map(math.isfinite, w)) and all(map(math.isfinite, other))
    assert frame_id != '' or source == 'twist'
    assert all(isinstance(x, float) for x in _numbers(step.outputs))
    assert step.outputs[0].header.frame_id == params['frame_id']
    node.process('imu', after, 0)  # and it goes on
