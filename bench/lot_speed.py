"""
Lot rows: devices per second on a local Dask cluster of 1 and 2 workers; cost per device.

Both clusters are open together, each warmed first (a lot of other devices: imports,
compiled kernels loaded), so the rate is the steady one of a long lot (long enough that the
last batch, when one worker may wait for the other, is a few percent of it), every set-up
computed (an empty set-up cache: a bench run does not find the parts of the last one). The
speed-up is the median of ``REPEAT`` pairs of lots run back to back, one on each cluster;
beside it, the cores the workers got (their CPU seconds per wall second): on a shared
machine, what limits the speed-up. The cost per device in a batch (all four tests; the best
1-worker rate, one BLAS thread per worker) is set against one ``gyro-sim datasheet --quick``
process per device (its configuration file written out), the issue's comparison: the
datasheet measures more than the lot's tests (an Allan record, a frequency response);
``gyro-sim calibrate`` per device, which measures less (no temperature, no record), and the
same batches in this process (BLAS threads as the machine gives them) are shown beside.
"""

from dataclasses import replace
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np
from table import empty_setup_cache, Row, target_row
import yaml

from gyro_sim.lot import dispatch, figures
from gyro_sim.lot.spread import draw, read_spread
from gyro_sim.resources import config_path, load_config

DEVICES = 120
REPEAT = 3  # pairs of runs, one on each cluster
BATCH = 4
PROCESSES = 2  # processes per command run to price one


def _lot(seed_offset: int, devices: int = DEVICES) -> dispatch.Lot:
    spread = read_spread(config_path('lot_spread'))
    return dispatch.Lot(load_config('fabricated'), replace(spread, seed=spread.seed + seed_offset),
                        devices, figures.TESTS, BATCH)


def _cpu(client) -> float:
    return sum(client.run(time.process_time).values())


def _rate(client, seed_offset: int) -> tuple[float, float]:
    """Return the devices per second of a lot on ``client`` and the cores its workers got."""
    cpu = _cpu(client)
    start = time.perf_counter()
    dispatch.run_lot(_lot(seed_offset), client)
    wall = time.perf_counter() - start
    return DEVICES / wall, (_cpu(client) - cpu) / wall


def _paired_rates() -> list[dict[int, tuple[float, float]]]:
    """
    :func:`_rate` of a 1-worker and a 2-worker cluster, open together, in ``REPEAT`` pairs.

    Each pair runs one lot on each cluster back to back (other parts each time), so that the
    ratio within a pair sees the same machine: a shared one's speed drifts by tens of percent
    from one run to the next, more than the difference measured.
    """
    with dispatch.cluster(workers=1) as one, dispatch.cluster(workers=2) as two:
        clients = {1: one, 2: two}
        for workers, client in clients.items():  # warm: imports, compiled kernels loaded
            dispatch.run_lot(_lot(1000 + workers, devices=2 * workers), client)
        return [{workers: _rate(client, 10 * repeat + workers)
                 for workers, client in clients.items()} for repeat in range(REPEAT)]


def _process_per_device(command: list[str], seed_offset: int) -> float:
    """Wall time of one ``gyro-sim`` process per device: ``command`` with ``--config`` added."""
    lot = _lot(seed_offset)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    with tempfile.TemporaryDirectory() as folder:
        paths = []
        for i in range(PROCESSES):
            path = Path(folder) / f'device_{i}.yaml'
            path.write_text(yaml.safe_dump(draw(lot.config, lot.spread, i)[0].to_dict()))
            paths.append(path)
        start = time.perf_counter()
        for path in paths:
            subprocess.run([sys.executable, '-m', 'gyro_sim.cli', *command, '--config',
                            str(path)], env=env, check=True, capture_output=True, cwd=folder)
        return (time.perf_counter() - start) / PROCESSES


def rows() -> list[Row]:
    """Return the lot rows: the speed-up of 2 workers, the batch against a process per part."""
    with empty_setup_cache():
        return _rows()


def _rows() -> list[Row]:
    section = (f'lot ({DEVICES} devices of config/lot_spread.yaml, all tests, batches of {BATCH}, '
               f'{REPEAT} pairs of runs)')
    pairs = _paired_rates()
    ratios = sorted(pair[2][0] / pair[1][0] for pair in pairs)
    (one, one_cores), (two, two_cores) = (max(pair[w] for pair in pairs) for w in (1, 2))
    runs = {w: ', '.join(f'{pair[w][0]:.3g}' for pair in pairs) for w in (1, 2)}
    per_core = float(np.median([(pair[2][0] / pair[2][1]) / (pair[1][0] / pair[1][1])
                                for pair in pairs]))
    dispatch.run_lot(_lot(3000, devices=2))  # this process warm
    start = time.perf_counter()
    dispatch.run_lot(_lot(3001, devices=2 * BATCH))
    in_batch = (time.perf_counter() - start) / (2 * BATCH)
    datasheet = _process_per_device(['datasheet', '--quick', '--no-plot', '--out', 'sheet'],
                                    2000)
    calibrate = _process_per_device(['calibrate'], 2100)
    return [
        Row(section, 'local cluster, 1 worker (best run)', f'{one:.3g} devices/s',
            ratio=f'the worker got {one_cores:.2f} cores; runs {runs[1]}'),
        Row(section, 'local cluster, 2 workers (best run)', f'{two:.3g} devices/s',
            ratio=f'the workers got {two_cores:.2f} cores; runs {runs[2]}'),
        target_row(section, '2 workers over 1 (devices per second, median of the pairs)',
                   ratios[len(ratios) // 2], 'x', 1.7),
        Row(section, 'ratio in each pair', ', '.join(f'{r:.3g}' for r in ratios)),
        Row(section, 'per worker CPU second, 2 workers over 1 (median of the pairs)',
            f'{per_core:.3g} x', '', 'below 1: each core slower with both busy (the host)'),
        Row(section, 'per device in a batch, 1 worker', f'{1e3 / one:.4g} ms'),
        Row(section, 'per device in a batch, in this process', f'{in_batch * 1e3:.4g} ms'),
        Row(section, 'one gyro-sim datasheet --quick process per device',
            f'{datasheet * 1e3:.4g} ms'),
        target_row(section, 'datasheet process per device over a device in a batch (1 worker)',
                   datasheet * one, 'x', 5.0),
        Row(section, 'one gyro-sim calibrate process per device (measures less)',
            f'{calibrate * 1e3:.4g} ms', ratio=f'{calibrate * one:.3g}x a device in a batch'),
    ]
