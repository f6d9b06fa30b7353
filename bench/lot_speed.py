"""
Lot rows: devices per second on a local Dask cluster of 1 and 2 workers; cost per device.

Each cluster is warmed first (a lot of other devices: imports, compiled kernels loaded), so
the rate is the steady one of a long lot (long enough that the last batch, when one worker
may wait for the other, is a few percent of it), every set-up computed (an empty set-up
cache: a bench run does not find the parts of the last one); beside it, the cores the
workers got (their CPU seconds per wall second): on a shared machine, what limits the
speed-up. The cost per device in a batch (all four tests; the 1-worker rate, one BLAS
thread per worker) is set against one ``gyro-sim datasheet --quick`` process per device
(its configuration file written out), the issue's comparison: the datasheet measures more
than the lot's tests (an Allan record, a frequency response); ``gyro-sim calibrate`` per
device, which measures less (no temperature, no record), and the same batches in this
process (BLAS threads as the machine gives them) are shown beside.
"""

from dataclasses import replace
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from table import empty_setup_cache, Row, target_row
import yaml

from gyro_sim.lot import dispatch, figures
from gyro_sim.lot.spread import draw, read_spread
from gyro_sim.resources import config_path, load_config

DEVICES = 120
REPEAT = 2  # alternated runs of each cluster
BATCH = 4
PROCESSES = 2  # processes per command run to price one


def _lot(seed_offset: int, devices: int = DEVICES) -> dispatch.Lot:
    spread = read_spread(config_path('lot_spread'))
    return dispatch.Lot(load_config('fabricated'), replace(spread, seed=spread.seed + seed_offset),
                        devices, figures.TESTS, BATCH)


def _cpu(client) -> float:
    return sum(client.run(time.process_time).values())


def _rate(workers: int, seed_offset: int) -> tuple[float, float]:
    """Return the devices per second and the cores the workers got (their CPU s per s)."""
    with dispatch.cluster(workers=workers) as client:
        dispatch.run_lot(_lot(1000 + seed_offset, devices=2 * workers), client)  # warm
        cpu = _cpu(client)
        start = time.perf_counter()
        dispatch.run_lot(_lot(seed_offset), client)
        wall = time.perf_counter() - start
        return DEVICES / wall, (_cpu(client) - cpu) / wall


def _best_rates() -> dict[int, list[tuple[float, float]]]:
    """
    :func:`_rate` of 1 and 2 workers, alternated ``REPEAT`` times, the best of each first.

    Other parts each time; the best, because a shared machine's speed drifts by tens of
    percent from one run to the next.
    """
    runs = {1: [], 2: []}
    for repeat in range(REPEAT):
        for workers in runs:
            runs[workers].append(_rate(workers, 10 * repeat + workers))
    return {workers: sorted(rates, reverse=True) for workers, rates in runs.items()}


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
               f'best of {REPEAT} alternated runs)')
    runs = _best_rates()
    (one, one_cores), (two, two_cores) = runs[1][0], runs[2][0]
    others = {workers: ', '.join(f'{rate:.3g}' for rate, _ in rates[1:])
              for workers, rates in runs.items()}
    dispatch.run_lot(_lot(3000, devices=2))  # this process warm
    start = time.perf_counter()
    dispatch.run_lot(_lot(3001, devices=2 * BATCH))
    in_batch = (time.perf_counter() - start) / (2 * BATCH)
    datasheet = _process_per_device(['datasheet', '--quick', '--no-plot', '--out', 'sheet'],
                                    2000)
    calibrate = _process_per_device(['calibrate'], 2100)
    return [
        Row(section, 'local cluster, 1 worker', f'{one:.3g} devices/s',
            ratio=f'the worker got {one_cores:.2f} cores; other runs {others[1]}'),
        Row(section, 'local cluster, 2 workers', f'{two:.3g} devices/s',
            ratio=f'the workers got {two_cores:.2f} cores; other runs {others[2]}'),
        target_row(section, '2 workers over 1 (devices per second)', two / one, 'x', 1.7),
        Row(section, 'per device in a batch, 1 worker', f'{1e3 / one:.4g} ms'),
        Row(section, 'per device in a batch, in this process', f'{in_batch * 1e3:.4g} ms'),
        Row(section, 'one gyro-sim datasheet --quick process per device',
            f'{datasheet * 1e3:.4g} ms'),
        target_row(section, 'datasheet process per device over a device in a batch (1 worker)',
                   datasheet * one, 'x', 5.0),
        Row(section, 'one gyro-sim calibrate process per device (measures less)',
            f'{calibrate * 1e3:.4g} ms', ratio=f'{calibrate * one:.3g}x a device in a batch'),
    ]
