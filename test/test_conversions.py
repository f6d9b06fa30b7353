"""The message conversions of gyro_node, without spinning ROS."""

import math

from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pytest

from gyro_sim.model.emulator import Emulator
from gyro_sim.resources import load_config
from gyro_sim.ros import conversions, rules


def test_stamps_round_trip_in_integer_nanoseconds():
    from builtin_interfaces.msg import Time
    stamp = Time()
    ns = 1_700_000_000_123_456_789
    conversions.ns_to_stamp(ns, stamp)
    assert (stamp.sec, stamp.nanosec) == (1_700_000_000, 123_456_789)
    assert conversions.stamp_to_ns(stamp) == ns


def test_yaw_90_puts_e1_on_input_y_and_e2_on_input_minus_x():
    mounting = rules.Mounting(rpy=(0.0, 0.0, math.pi / 2))
    w, f = mounting.to_sensor(0, np.array([5.0, 0.0, 0.0]), np.array([0.0, 0.0, 9.8]))
    np.testing.assert_allclose(w, [0.0, -5.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(f, [0.0, 0.0, 9.8], atol=1e-12)
    w, _ = mounting.to_sensor(1, np.array([0.0, 5.0, 0.0]), np.zeros(3))
    np.testing.assert_allclose(w, [5.0, 0.0, 0.0], atol=1e-12)


def test_rpy_matrix_is_a_rotation_composed_z_y_x():
    r = rules.rpy_matrix(0.3, -0.2, 1.1)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    rx = rules.rpy_matrix(0.3, 0.0, 0.0)
    ry = rules.rpy_matrix(0.0, -0.2, 0.0)
    rz = rules.rpy_matrix(0.0, 0.0, 1.1)
    np.testing.assert_allclose(r, rz @ ry @ rx, atol=1e-12)


def test_identity_mounting_passes_inputs_through_unchanged():
    w, f = np.array([5.0, 0.1, -0.2]), np.array([0.1, 0.2, 9.8])
    w_e, f_e = rules.Mounting().to_sensor(0, w, f)
    assert w_e is w and f_e is f


def test_lever_arm_adds_centripetal_and_tangential_terms():
    mounting = rules.Mounting(lever_arm=(0.1, 0.0, 0.0))
    w0 = np.array([0.0, 0.0, 2.0])
    _, f = mounting.to_sensor(0, w0, np.zeros(3))
    np.testing.assert_allclose(f, [-0.4, 0.0, 0.0])  # w x (w x r) = -w^2 r
    _, f = mounting.to_sensor(10_000_000, np.array([0.0, 0.0, 3.0]), np.zeros(3))
    # w' = 100 rad/s^2 about z: w' x r = (0, 10, 0); centripetal -9 * 0.1
    np.testing.assert_allclose(f, [-0.9, 10.0, 0.0])


def test_twist_force_is_gravity_up_or_the_differentiated_velocity():
    up = rules.Mounting(up_axis='-y')
    np.testing.assert_allclose(up.twist_force(0, np.zeros(3), np.ones(3)),
                               [0.0, -rules.STANDARD_GRAVITY, 0.0])
    diff = rules.Mounting(twist_linear='differentiate')
    g = [0.0, 0.0, rules.STANDARD_GRAVITY]
    np.testing.assert_allclose(diff.twist_force(0, np.zeros(3), np.zeros(3)), g)
    f = diff.twist_force(100_000_000, np.zeros(3), np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(f, [10.0, 0.0, g[2]])


@pytest.mark.parametrize('w, f, reason', [
    ([math.nan, 0, 0], [0, 0, 9.8], 'not finite'),
    ([0, 0, 0], [0, math.inf, 9.8], 'not finite'),
    ([2e4, 0, 0], [0, 0, 9.8], 'absurd magnitude'),
    ([0, 0, 0], [0, 0, 2e5], 'absurd magnitude'),
    ([5, 0, 0], [0, 0, 9.8], None),
])
def test_input_problem_names_the_reason(w, f, reason):
    assert rules.input_problem(np.array(w, float), np.array(f, float),
                                     rules.MAX_INPUT_FORCE) == reason


def test_output_messages_follow_rep_145_and_carry_the_reading():
    emulator = Emulator(load_config('default'))
    g = np.array([0.0, 0.0, rules.STANDARD_GRAVITY])
    emulator.update(0.0, np.array([5.0, 1.0, 0.0]), g)
    reading = emulator.update(1e-3, np.array([5.0, 1.0, 0.0]), g)
    messages = conversions.OutputMessages()
    imu, tilt, quadrature, error = messages.fill(reading, 1_700_000_000_000_001_000, 'gyro',
                                                 (4e-4, 1e-4))
    assert conversions.stamp_to_ns(imu.header.stamp) == 1_700_000_000_000_001_000
    assert imu.header.frame_id == tilt.header.frame_id == 'gyro'
    assert (imu.angular_velocity.x, imu.angular_velocity.y) == tuple(reading.rate)
    assert imu.angular_velocity.z == 0.0
    assert imu.orientation_covariance[0] == -1.0
    assert imu.linear_acceleration_covariance[0] == -1.0
    assert list(imu.angular_velocity_covariance[[0, 4, 8]]) == [
        4e-4, 1e-4, rules.UNSENSED_VARIANCE]
    assert (tilt.vector.x, tilt.vector.y, tilt.vector.z) == tuple(reading.tilt)
    assert (quadrature.vector.x, quadrature.vector.y) == tuple(reading.quadrature)
    assert (error.vector.x, error.vector.y, error.vector.z) == (*reading.rate_error, 0.0)


def test_rate_variance_is_the_parameter_squared_or_the_error_budget():
    emulator = Emulator(load_config('default'))
    g = np.array([0.0, 0.0, rules.STANDARD_GRAVITY])
    emulator.update(0.0, np.array([5.0, 0.0, 0.0]), g)
    reading = emulator.update(1e-3, np.array([5.0, 0.0, 0.0]), g)
    assert rules.rate_variance(0.02, reading) == (0.02 * 0.02, 0.02 * 0.02)
    budget = rules.rate_variance(0.0, reading)
    # 1 % of the rate read on E1; the E2 reading is near zero: the floor
    assert budget[0] == pytest.approx((0.01 * abs(reading.rate[0])) ** 2, rel=1e-12)
    assert abs(reading.rate[1]) < 1e-2 and budget[1] == rules.MIN_RATE_STDDEV ** 2


_COMPONENT = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@given(st.lists(_COMPONENT, min_size=6, max_size=6))
def test_the_mountings_cross_product_is_np_cross_bit_for_bit(values):
    a, b = np.array(values[:3]), np.array(values[3:])
    np.testing.assert_array_equal(rules.cross(a, b), np.cross(a, b))
