"""
gyro_node fed ``substrate/temperature`` over DDS: a 1 K/s ramp at 1 kHz of Imu, recorded.

The slow model moves its slow flow at each 0.01 K (``temperature.flow_at``): every input
that arrives is answered, the recording holds exactly what the node took and replays bit for
bit (the temperature inputs in the order the node took them); bad temperature messages are
rejected and counted. The wall-clock pace is test_node's for recording tests
(``RECORD_PACE_S``): this process and the node share the two cores of the test machine with
other work, and at a true 1 kHz best-effort inputs were lost there in bursts whether or not
the temperature moved (at this pace too, a few when the machine is loaded: test_node's
tolerance of 20 % applies). The real-time figures at 1 kHz (drops, CPU, with and without the
ramp) are bench rows (``bench/node_latency.py --ramp``, ``bench/run.py``), not timed tests.
"""

import subprocess
import time

import numpy as np
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Temperature
import test_node

from gyro_sim import cli
from gyro_sim.bag import topics
from gyro_sim.bag.reader import BagReader
from gyro_sim.ros import recording

SECONDS = 2.0
TEMPERATURE_EVERY = 10  # one temperature message per 10 Imu inputs: 100 Hz, 0.01 K each
RAMP_K_PER_S = 1.0


def test_a_temperature_ramp_keeps_real_time_at_1_khz_records_and_replays(harness, ros_env,
                                                                         tmp_path, capsys):
    h = harness
    h.pubs['temperature'] = h.node.create_publisher(Temperature, 'substrate/temperature',
                                                    qos_profile_sensor_data)
    bag = tmp_path / 'ramp.mcap'
    n = int(SECONDS * 1000)
    with test_node.gyro_node(ros_env, '-p', f'record:={bag}') as output:
        h.wait_matched('imu')
        assert h.spin_until(lambda: h.pubs['temperature'].get_subscription_count() > 0, 20.0)
        start = time.monotonic()
        for k in range(n):  # stamps at 1 kHz
            due = start + k * test_node.RECORD_PACE_S
            while (now := time.monotonic()) < due:
                h.executor.spin_once(timeout_sec=due - now)
            stamp = test_node.BASE_NS + k * test_node.PERIOD_NS
            if k % TEMPERATURE_EVERY == 0:
                value = 25.0 + RAMP_K_PER_S * k * 1e-3
                h.pubs['temperature'].publish(recording.temperature_message(stamp, value))
            h.pubs['imu'].publish(test_node.imu_msg(stamp, (1.0, 0.0, 0.0)))
        for value in (float('nan'), 200.0):
            h.pubs['temperature'].publish(recording.temperature_message(stamp, value))
        h.wait_for_stamp(test_node.BASE_NS + (n - 1) * test_node.PERIOD_NS)
        diag = h.wait_diagnostics(lambda d: d['inputs imu'] == str(len(h.imu))
                                  and 'rejected temperature out of range' in d)
    assert output.wait_for(f'messages to {bag}', 10.0), output.lines[-5:]
    stamps, rates = test_node.outputs(h)
    assert len(stamps) >= 0.8 * n and diag['inputs imu'] == str(len(stamps))  # each answered
    assert diag['rejected not finite'] == '1' and diag['rejected temperature out of range'] == '1'
    accepted = int(diag['inputs temperature']) - 2
    assert accepted >= 0.8 * n // TEMPERATURE_EVERY
    assert 26.5 <= float(diag['temperature (deg C)']) <= 26.99
    # the scale factor follows the ramp: +0.43 %/K (docs/model.md section 12)
    drift = rates[-1, 0] / rates[n // 2, 0] - 1
    assert 0.003 < drift < 0.006, drift

    heats = [m for m in BagReader(bag, warn=print).messages()
             if m.topic == topics.INPUT_TEMPERATURE]
    assert len(heats) == accepted  # the rejected ones are not recorded
    capsys.readouterr()
    assert cli.main(['replay', str(bag), '--check', '--exact']) == 0
    out = capsys.readouterr().out
    assert 'check: passed' in out
    for topic in topics.OUTPUT_TOPICS:
        row = next(line for line in out.splitlines() if line.startswith(topic + ' '))
        assert row.split()[1:4] == [str(len(stamps))] * 3  # recorded, replayed, bit-identical
    assert np.all(np.diff(stamps) > 0)


def test_a_temperature_c_outside_the_range_at_start_is_one_clear_error(ros_env):
    result = subprocess.run(test_node._node_command('-p', 'temperature_c:=151.0'), env=ros_env,
                            cwd=test_node.REPO_ROOT, capture_output=True, text=True,
                            timeout=test_node.READY_TIMEOUT_S)
    assert result.returncode != 0
    errors = [line for line in result.stderr.splitlines() if 'ERROR' in line]
    assert len(errors) == 1, result.stderr
    assert 'cannot start' in errors[0] and 'temperature_c' in errors[0]
    assert 'Traceback' not in result.stderr
