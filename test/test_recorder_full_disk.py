"""
A recording that hits a full disk stops; gyro_node goes on emulating and says so (ERROR).

The disk is made full for the node alone: its process runs under a file size limit
(``RLIMIT_FSIZE``, as ``ulimit -f``) with ``SIGXFSZ`` ignored, so that a write past the limit
fails with ``EFBIG`` instead of killing the process, just as a write to a full disk fails
with ``ENOSPC``. The bag up to that point must replay.
"""

import resource
import signal

from test_node import BASE_NS, gyro_node, imu_msg, outputs, PERIOD_NS, RECORD_PACE_S

from gyro_sim import cli
from gyro_sim.bag.reader import BagReader

LIMIT_BYTES = 100_000  # about two chunks: some 1000 inputs with their outputs
INPUTS = 1800


def _disk_full_after_limit() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT_BYTES, LIMIT_BYTES))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def test_a_full_disk_stops_the_recording_not_the_node_and_the_bag_replays(
        harness, ros_env, tmp_path, capsys):
    bag = tmp_path / 'full.mcap'
    inputs = [imu_msg(BASE_NS + k * PERIOD_NS, [5.0, 0.01 * (k % 200), 0.0])
              for k in range(INPUTS)]
    with gyro_node(ros_env, '-p', f'record:={bag}', preexec_fn=_disk_full_after_limit) as out:
        harness.wait_matched('imu')
        harness.publish('imu', inputs, RECORD_PACE_S)
        harness.wait_for_stamp(BASE_NS + (INPUTS - 10) * PERIOD_NS)
        diag = harness.wait_diagnostics(lambda d: int(d['outputs']) == len(harness.imu))
        assert out.wait_for('File too large', 5.0) or any(
            'File too large' in line for line in out.lines), out.lines[-10:]
    errors = [line for line in out.lines if 'ERROR' in line and 'recording to' in line]
    assert errors and 'stopped after' in errors[0] and 'the emulation goes on' in errors[0]
    assert diag['level'] == 2 and 'stopped after' in diag['message']
    assert 'File too large' in diag['recording']
    # it went on emulating and publishing: outputs long after the recording stopped
    stamps, _ = outputs(harness)
    assert len(stamps) >= 0.8 * INPUTS and stamps[-1] >= BASE_NS + (INPUTS - 10) * PERIOD_NS
    assert bag.stat().st_size <= LIMIT_BYTES
    # what was written before the disk filled up replays: finished chunks, bit for bit
    walk = BagReader(bag, warn=lambda text: None)
    recovered = sum(1 for m in walk.messages() if m.topic == '/substrate/imu')
    assert not walk.complete and 0 < recovered < INPUTS
    capsys.readouterr()
    assert cli.main(['replay', str(bag), '--check', '--exact']) == 0
    replayed = capsys.readouterr()
    assert 'check: passed' in replayed.out and 'truncated' in replayed.err
    assert f'{recovered} inputs' in replayed.out
