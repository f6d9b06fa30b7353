"""The physics core imports no ROS: gyro_sim.model and the offline CLI load without rclpy."""

import json
import subprocess
import sys


def _modules_after(code: str) -> list[str]:
    probe = f'{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))'
    out = subprocess.run([sys.executable, '-c', probe], check=True, capture_output=True,
                         text=True, timeout=120).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_model_and_offline_tools_load_no_ros():
    loaded = _modules_after(
        'import gyro_sim.model.simulate, gyro_sim.model.electronics, gyro_sim.model.slow\n'
        'import gyro_sim.scenario.scenario')
    assert 'gyro_sim.model.full' in loaded  # the probe really imported the core
    ros = [m for m in loaded if m.startswith(('rclpy', 'rosidl')) or m.endswith('_msgs')
           or '_msgs.' in m]
    assert ros == []
