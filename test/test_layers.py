"""
The layer contracts (pyproject.toml, ``[tool.importlinter]``) hold, and catch a violation.

``make test`` runs ``lint-imports`` on the tree itself; here the same contracts run on a copy
of the package, once as it is and once with an upward import planted in the bag layer.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
LINT_IMPORTS = Path(sys.executable).parent / 'lint-imports'


def _lint(tree: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, 'PYTHONPATH': str(tree)}
    return subprocess.run([str(LINT_IMPORTS), '--no-cache', '--config',
                           str(tree / 'pyproject.toml')], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture
def tree(tmp_path) -> Path:
    shutil.copytree(REPO_ROOT / 'gyro_sim', tmp_path / 'gyro_sim',
                    ignore=shutil.ignore_patterns('__pycache__'))
    shutil.copy(REPO_ROOT / 'pyproject.toml', tmp_path)
    return tmp_path


def test_the_package_keeps_its_layer_contracts(tree):
    result = _lint(tree)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'Contracts: 4 kept, 0 broken.' in result.stdout


@pytest.mark.parametrize(('module', 'planted', 'broken'), [
    # the ROS adapter in the bag layer breaks the layers
    ('bag/reader.py', 'gyro_sim.ros.node', 'gyro_sim.bag.reader -> gyro_sim.ros.node'),
    # rclpy in the physics breaks the ROS-free contract
    ('model/slow.py', 'rclpy', 'gyro_sim.model.slow -> rclpy'),
    # bag I/O in the lot breaks its contract
    ('lot/spread.py', 'gyro_sim.bag.reader', 'gyro_sim.lot.spread -> gyro_sim.bag.reader'),
])
def test_a_planted_import_breaks_its_contract(tree, module, planted, broken):
    path = tree / 'gyro_sim' / module
    path.write_text(path.read_text() + f'\nimport {planted}  # noqa\n')
    result = _lint(tree)
    assert result.returncode == 1, result.stdout
    assert 'BROKEN' in result.stdout
    assert broken in result.stdout


@pytest.mark.parametrize('modules', [
    ('gyro_sim.cli.simulate', 'gyro_sim.ros.processor'),  # an offline run
    ('gyro_sim.ros.node',),                               # gyro_node
])
def test_the_node_and_simulate_load_no_scipy_signal_or_stats(modules):
    # scipy.signal imports scipy.stats: about 1 s of every start, for a filter design that
    # the modules make where they need it (readout_chain, output.Stage)
    code = (f'import sys; import {", ".join(modules)}; '
            "print([m for m in ('scipy.signal', 'scipy.stats') if m in sys.modules])")
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          check=True, cwd=REPO_ROOT)
    assert done.stdout.strip() == '[]'
