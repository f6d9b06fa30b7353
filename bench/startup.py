"""
Start-up rows: ``gyro-sim simulate builtin:default`` (slow model) as a whole process.

Each figure is the shortest wall time of a few fresh processes (the interpreter's start-up
included), with the on-disk set-up cache warm (``~/.cache/gyro_sim/setup``, as a user's
second run finds it) and cold (an empty ``GYRO_SIM_CACHE_DIR``: calibration, slow flow and
the stability analysis computed), also as CPU time (user + system), which a busy machine
inflates far less than wall time. A child that times its own stages says where a warm start
goes: the interpreter, numpy, numba's import, gyro_sim's modules, the first call of a
compiled kernel (numba's target initialisation, which imports scipy.linalg) and the rest.
"""

import json
import os
from pathlib import Path
import resource
import subprocess
import sys
import tempfile
import time

from table import Row, target_row

REPO_ROOT = Path(__file__).resolve().parent.parent
SIMULATE = [sys.executable, '-m', 'gyro_sim.cli', 'simulate', 'builtin:default']
REPEATS = 5

_STAGES_CHILD = """
import json, time
t0 = time.perf_counter()
import numpy
t1 = time.perf_counter()
import numba
t2 = time.perf_counter()
from gyro_sim.cli import simulate
from gyro_sim.model import coeffs
t3 = time.perf_counter()
from gyro_sim.resources import load_config
config = load_config('default')   # validation calls the first compiled kernel
t4 = time.perf_counter()
print(json.dumps({'numpy': t1 - t0, 'numba import': t2 - t1, 'gyro_sim modules': t3 - t2,
                  'first compiled call': t4 - t3}))
"""


def _run(command: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Run ``command``; return its wall time and its CPU time (user + system), s."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, env=env, cwd=REPO_ROOT, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def _best(command: list[str], env: dict[str, str], repeats: int = REPEATS) -> tuple[float, float]:
    """Return the shortest wall time and the smallest CPU time of ``repeats`` runs."""
    runs = [_run(command, env) for _ in range(repeats)]
    return min(w for w, _ in runs), min(c for _, c in runs)


def rows(node_ready: float | None = None) -> list[Row]:
    """Return the start-up rows; ``node_ready``: gyro_node's start to ready (s), if measured."""
    section = 'start-up (whole process)'
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    _run(SIMULATE, env)  # fills the set-up cache (and the numba cache) if empty
    warm, warm_cpu = _best(SIMULATE, env)
    with tempfile.TemporaryDirectory() as empty:  # a new empty cache folder for each run
        runs = [_run(SIMULATE, dict(env, GYRO_SIM_CACHE_DIR=f'{empty}/{k}')) for k in range(3)]
    cold, cold_cpu = min(w for w, _ in runs), min(c for _, c in runs)
    bare, _ = _best([sys.executable, '-c', 'pass'], env)
    stages = min((json.loads(subprocess.run(
        [sys.executable, '-c', _STAGES_CHILD], env=env, cwd=REPO_ROOT, check=True,
        capture_output=True, text=True).stdout) for _ in range(REPEATS)),
        key=lambda s: sum(s.values()))
    parts = ', '.join(f'{name} {seconds:.2f} s' for name, seconds in
                      {'interpreter': bare, **stages}.items())
    out = [target_row(section, 'gyro-sim simulate builtin:default (slow, 0.5 s at 1 kHz), '
                      'set-up cache warm: wall', warm, 's', 0.6, higher_is_better=False),
           Row(section, 'the same: CPU time (user + system; what wall is on an idle core)',
               f'{warm_cpu:.2f} s'),
           Row(section, 'the same, set-up cache cold (calibration, slow flow computed)',
               f'{cold:.2f} s wall, {cold_cpu:.2f} s CPU', '',
               f'the cache saves {cold_cpu - warm_cpu:.2f} s of CPU'),
           Row(section, 'where a warm start goes (shortest of each)', parts, '',
               f'rest (scenario, run, output) {warm - bare - sum(stages.values()):.2f} s')]
    if node_ready is not None:
        out.append(target_row(section, 'gyro_node: process start to "gyro_node ready" '
                              '(shortest of the node runs)', node_ready, 's', 0.8,
                              higher_is_better=False))
    return out
