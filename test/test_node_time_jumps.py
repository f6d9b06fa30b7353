"""
gyro_node over DDS when time jumps: looping bags (with and without --loop-offset), /clock.

The node runs as in test_node.py (a real process on loopback, this run's domain). Inputs
go best effort, so a few may be lost; the output stamps name the inputs the node
integrated, and an offline :class:`~gyro_sim.ros.processor.Processor` fed exactly those,
restarted where the node restarted, must give the same outputs bit for bit.
"""

from pathlib import Path
import signal
import subprocess
import sys

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from test_node import (
    BASE_NS,
    EXIT_TIMEOUT_S,
    gyro_node,
    imu_msg,
    outputs,
    PERIOD_NS,
    READY_TIMEOUT_S,
)

from gyro_sim.bag import topics
from gyro_sim.bag.reader import BagReader
from gyro_sim.resources import load_config
from gyro_sim.ros import conversions, processor, recording

REPO_ROOT = Path(__file__).resolve().parent.parent
LOOP_BAG = REPO_ROOT / 'bags' / 'demo_turntable.mcap'  # 601 inputs at 1 kHz, 0.6 s
LOOP_RATE = '0.5'  # an input every 2 ms of wall time, the pace of test_node.py
PASS_WALL_S = 1.2  # one pass of LOOP_BAG at LOOP_RATE


def _bag_inputs(bag: Path) -> tuple[dict[int, Imu], tuple]:
    """Return the bag's Imu inputs by stamp and its configuration, parameters, initial."""
    reader = BagReader(bag, warn=print)
    inputs = {m.publish_time: deserialize_message(m.data, Imu)
              for m in reader.messages() if m.topic == topics.INPUT_IMU}
    return inputs, recording.recorded_setup(reader)


def _play_looped(h, ros_env, passes: float, *options: str) -> str:
    """Run ``replay --ros --loop`` for about ``passes`` passes, stop it with Ctrl-C."""
    # Ctrl-C of a command in the foreground: a run started in the background by a shell
    # (CI, `make test &`) inherits SIGINT ignored, and Python then installs no handler
    player = subprocess.Popen(
        [sys.executable, '-m', 'gyro_sim.cli', 'replay', str(LOOP_BAG), '--ros', '--rate',
         LOOP_RATE, '--loop', *options], env=ros_env, cwd=REPO_ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        wanted = int(passes * 601 * 0.8)  # best effort: a few inputs may be lost
        assert h.spin_until(lambda: len(h.imu) >= wanted, READY_TIMEOUT_S), len(h.imu)
        player.send_signal(signal.SIGINT)
        played = player.communicate(timeout=EXIT_TIMEOUT_S)[0]
    finally:
        if player.poll() is None:
            player.kill()
            player.wait()
    assert player.returncode == 0, played
    h.spin_until(lambda: False, 0.5)  # the outputs of the last inputs
    return played


def _offline(setup: tuple, runs: list[list[Imu]]) -> list[tuple[float, float]]:
    """Return the rates a processor gives for ``runs`` of inputs, restarted before each run."""
    config, params, initial = setup
    reference = processor.Processor(config, params, initial)
    rates = []
    for k, run in enumerate(runs):
        if k:
            reference.restart()
        for msg in run:
            imu = reference.imu(msg)[0]
            rates.append((imu.angular_velocity.x, imu.angular_velocity.y))
    return rates


def test_a_looped_bag_restarts_the_emulation_each_pass_one_reading_per_input(
        harness, ros_env):
    inputs, setup = _bag_inputs(LOOP_BAG)
    with gyro_node(ros_env) as output:
        harness.wait_matched('imu')
        played = _play_looped(harness, ros_env, 2.6)
        diag = harness.wait_diagnostics(
            lambda d: int(d['outputs']) == len(harness.imu) and int(d['time_jumps']) >= 2)
        assert any('stamps jumped back' in line and 'WARN' in line
                   for line in output.drain()), output.lines[-10:]
    stamps, rates = outputs(harness)
    passes = np.split(stamps, np.flatnonzero(np.diff(stamps) < 0) + 1)
    assert len(passes) >= 3, [len(p) for p in passes]
    # every input the node got was accepted and read: no pass is rejected after the first
    assert diag['rejected'] == '0' and diag['outputs'] == diag['inputs imu']
    assert int(diag['time_jumps']) == len(passes) - 1
    assert diag['level'] == 1 and 'emulation restarted' in diag['message']
    for full in passes[:-1]:
        assert len(full) >= 0.8 * len(inputs), [len(p) for p in passes]
        assert set(full.tolist()) <= set(inputs) and np.all(np.diff(full) > 0)
    assert 'published' in played
    expected = _offline(setup, [[inputs[ns] for ns in p.tolist()] for p in passes])
    np.testing.assert_array_equal(rates, expected)


def test_loop_offset_keeps_time_increasing_and_the_emulation_continuous(harness, ros_env):
    inputs, setup = _bag_inputs(LOOP_BAG)
    bag_stamps = sorted(inputs)
    offset = bag_stamps[-1] - bag_stamps[0] + (bag_stamps[1] - bag_stamps[0])
    with gyro_node(ros_env):
        harness.wait_matched('imu')
        _play_looped(harness, ros_env, 2.6, '--loop-offset')
        diag = harness.wait_diagnostics(lambda d: int(d['outputs']) == len(harness.imu))
    stamps, rates = outputs(harness)
    assert np.all(np.diff(stamps) > 0)
    assert diag['time_jumps'] == '0' and diag['rejected'] == '0'
    passes = (stamps - bag_stamps[0]) // offset
    assert passes.max() >= 2
    delivered = []
    for ns, k in zip(stamps.tolist(), passes.tolist()):
        # pass k is the bag with its stamps shifted by k offsets
        shifted = deserialize_message(serialize_message(inputs[ns - k * offset]), Imu)
        conversions.ns_to_stamp(ns, shifted.header.stamp)
        delivered.append(shifted)
    for k in range(int(passes.max())):  # every full pass was delivered (nearly) whole
        assert np.count_nonzero(passes == k) >= 0.8 * len(inputs)
    np.testing.assert_array_equal(rates, _offline(setup, [delivered]))


def test_a_ros_clock_jumping_back_under_use_sim_time_restarts_the_emulation(
        harness, ros_env):
    clock = harness.node.create_publisher(
        Clock, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    def tick(seconds: int) -> None:
        for _ in range(3):  # best effort: the first of three arrives
            msg = Clock()
            msg.clock.sec = seconds
            clock.publish(msg)
            harness.spin_until(lambda: False, 0.05)

    w = np.array([5.0, 1.0, 0.0])
    before = [imu_msg(BASE_NS + k * PERIOD_NS, w * (1 + 0.01 * k)) for k in range(150)]
    # the input stamps go on increasing: only the clock jumps
    after = [imu_msg(BASE_NS + (150 + k) * PERIOD_NS, w * (1 - 0.01 * k)) for k in range(150)]
    with gyro_node(ros_env, '-p', 'use_sim_time:=true') as output:
        harness.wait_matched('imu')
        assert harness.spin_until(lambda: clock.get_subscription_count() > 0, 20.0)
        harness.spin_until(lambda: False, 0.3)
        tick(1000)
        harness.publish('imu', before)
        harness.wait_for_stamp(BASE_NS + 140 * PERIOD_NS)
        tick(500)
        assert output.wait_for('the ROS clock jumped back 500 s', 10.0), output.lines[-5:]
        harness.publish('imu', after)
        harness.wait_for_stamp(BASE_NS + 290 * PERIOD_NS)
        for seconds in range(501, 505):  # the diagnostics timer runs on the ROS clock
            tick(seconds)
        diag = harness.wait_diagnostics(lambda d: int(d['outputs']) == len(harness.imu))
    assert diag['time_jumps'] == '1' and diag['rejected'] == '0'
    stamps, rates = outputs(harness)
    by_stamp = {conversions.stamp_to_ns(m.header.stamp): m for m in before + after}
    split = BASE_NS + 150 * PERIOD_NS
    runs = [[by_stamp[ns] for ns in stamps.tolist() if ns < split],
            [by_stamp[ns] for ns in stamps.tolist() if ns >= split]]
    assert len(runs[0]) >= 120 and len(runs[1]) >= 120
    setup = (load_config('default'), recording.default_parameters(), None)  # the node's
    np.testing.assert_array_equal(rates, _offline(setup, runs))
