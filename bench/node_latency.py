"""
Latency, drops and CPU of gyro_node at a fixed input rate (not run by ``make test``).

Usage: ``.venv/bin/python bench/node_latency.py [--rates 1000 2000] [--seconds 5]``.
Starts ``gyro_node`` (slow model, source tree) on loopback in a domain of its own, publishes
``substrate/imu`` at each rate for the given time with wall-clock stamps, and subscribes to
``gyro/imu`` only (so the node publishes one topic; see node.py). Prints per rate:
end-to-end latency (input publish to output receive, from the stamp, p50/p99/max), the
node's own callback latency (receive to publish, from its diagnostics, p50/p99/max), drops
(inputs without an output) and the node's CPU % (from /proc over the run).
"""

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))

from gyro_sim.ros.conversions import ns_to_stamp, stamp_to_ns  # noqa: E402
from gyro_sim.ros.dds_env import loopback_test_env  # noqa: E402


def cpu_seconds(pid: int) -> float:
    """Return the user + system CPU seconds of a process."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_rate(node, executor, pub, received, diagnostics, pid, rate, seconds):
    """Publish at ``rate`` Hz for ``seconds``; return the figures of the run."""
    received.clear()
    period = 1.0 / rate
    count = int(rate * seconds)
    msg = Imu()
    msg.header.frame_id = 'substrate'
    msg.angular_velocity.x = 5.0
    msg.linear_acceleration.z = 9.80665
    cpu0, wall0 = cpu_seconds(pid), time.monotonic()
    for index in range(count):
        due = wall0 + index * period
        while (now := time.monotonic()) < due:
            executor.spin_once(timeout_sec=due - now)
        ns_to_stamp(time.time_ns(), msg.header.stamp)
        pub.publish(msg)
    cpu1, wall1 = cpu_seconds(pid), time.monotonic()
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    diagnostics.clear()
    deadline = time.monotonic() + 3.0
    while not diagnostics and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    latency = np.array(received, dtype=float) if received else np.full(1, np.nan)
    diag = diagnostics[-1] if diagnostics else {}
    return {
        'rate': rate, 'sent': count, 'outputs': len(received),
        'e2e': [np.percentile(latency, q) for q in (50, 99)] + [latency.max()],
        'node': [diag.get(f'callback latency {q} (us)', '?') for q in ('p50', 'p99', 'max')],
        'cpu': 100.0 * (cpu1 - cpu0) / (wall1 - wall0),
    }


def main() -> int:
    """Run the benchmark; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--rates', type=float, nargs='+', default=[1000.0, 2000.0])
    parser.add_argument('--seconds', type=float, default=5.0)
    options = parser.parse_args()
    env = loopback_test_env(log_dir=str(REPO_ROOT / 'build' / 'ros_log'))
    os.environ.update(env)
    process = subprocess.Popen([sys.executable, '-m', 'gyro_sim.ros.node'], env=env,
                               cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('node_latency_bench', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    received: list[int] = []
    diagnostics: list[dict] = []

    def on_output(msg: Imu) -> None:
        received.append((time.time_ns() - stamp_to_ns(msg.header.stamp)) // 1000)

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            diagnostics.append({kv.key: kv.value for kv in status.values})

    try:
        for line in process.stdout:
            if 'gyro_node ready' in line:
                break
        else:
            print('gyro_node did not start', file=sys.stderr)
            return 1
        pub = node.create_publisher(Imu, 'substrate/imu', qos_profile_sensor_data)
        sub = node.create_subscription(
            Imu, 'gyro/imu', on_output, QoSProfile(depth=1000,
                                                   reliability=ReliabilityPolicy.RELIABLE))
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
        while pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0:
            executor.spin_once(timeout_sec=0.05)
        executor.spin_once(timeout_sec=0.5)
        print(f'{"rate Hz":>8} {"sent":>6} {"out":>6} {"drop %":>7} '
              f'{"e2e p50/p99/max us":>22} {"node p50/p99/max us":>22} {"node CPU %":>10}')
        for rate in options.rates:
            r = run_rate(node, executor, pub, received, diagnostics, process.pid, rate,
                         options.seconds)
            drop = 100.0 * (r['sent'] - r['outputs']) / r['sent']
            e2e = '/'.join(f'{x:.0f}' for x in r['e2e'])
            print(f'{rate:8.0f} {r["sent"]:6d} {r["outputs"]:6d} {drop:7.2f} {e2e:>22} '
                  f'{"/".join(r["node"]):>22} {r["cpu"]:10.1f}', flush=True)
            # the node's latency window spans runs: restart it for the next rate
            process.send_signal(signal.SIGINT)
            process.wait(timeout=10)
            process = subprocess.Popen([sys.executable, '-m', 'gyro_sim.ros.node'], env=env,
                                       cwd=REPO_ROOT, stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, text=True)
            for line in process.stdout:
                if 'gyro_node ready' in line:
                    break
            while pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0:
                executor.spin_once(timeout_sec=0.05)
            executor.spin_once(timeout_sec=0.5)
        return 0
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


if __name__ == '__main__':
    sys.exit(main())
