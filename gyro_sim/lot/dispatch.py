"""
A lot split into batches of devices, run in-process or on a Dask cluster, into one table.

:func:`run_batch` draws and measures devices ``start .. stop - 1`` (one task: a batch runs
the vectorized ensemble path once); :func:`run_lot` submits every batch to a
``distributed.Client`` (or runs them in this process without one), collects the results as
they complete, keyed by device index, and returns the table sorted by device, checked
complete and unique. Dask retries a batch whose worker died (``RETRIES``), and a device's
figures depend on ``(seed, index)`` alone, so a retried batch gives the same rows.
:func:`cluster` opens the client: a ``LocalCluster`` of worker processes on loopback, or an
existing scheduler's address.
"""

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
import json

import numpy as np
import pyarrow as pa

from gyro_sim.lot.figures import figures_of, measure
from gyro_sim.lot.spread import draw, Spread
from gyro_sim.model.params import Config, DEVICE_UNITS

#: Attempts Dask makes again for a batch whose task failed (its worker killed included).
RETRIES = 3
#: Devices per task when not told.
BATCH_SIZE = 16
_IMPERFECTION_UNITS = {'mass_offset': 'm', 'tilt_stiffness_angle': 'rad',
                       'tilt_damping_angle': 'rad', 'pickoff_angle': 'rad',
                       'demodulation_phase_error': 'rad'}


@dataclass(frozen=True)
class Lot:
    """What to run: ``devices`` parts of ``spread`` around ``config``, measured by ``tests``."""

    config: Config
    spread: Spread
    devices: int
    tests: tuple[str, ...]
    batch_size: int = BATCH_SIZE

    def batches(self) -> list[tuple[int, int]]:
        """Return the batches' device ranges ``(start, stop)``, in order."""
        size = max(1, self.batch_size)
        return [(start, min(start + size, self.devices))
                for start in range(0, self.devices, size)]


def _unit(column: str) -> str:
    if column.startswith('factor_'):
        return '1 (relative)'
    if column in DEVICE_UNITS:
        return DEVICE_UNITS[column]
    return next((unit for key, unit in _IMPERFECTION_UNITS.items() if column.startswith(key)),
                '1')


def run_batch(lot: Lot, start: int, stop: int) -> dict[str, np.ndarray]:
    """Draw and measure devices ``start .. stop - 1``: column name -> array, ``device`` first."""
    drawn = [draw(lot.config, lot.spread, i) for i in range(start, stop)]
    columns = {'device': np.arange(start, stop, dtype=np.int64)}
    columns.update({name: np.array([record[name] for _, record in drawn])
                    for name in drawn[0][1]})
    columns.update(measure([config for config, _ in drawn], lot.tests))
    return columns


def _table(lot: Lot, parts: Sequence[dict[str, np.ndarray]]) -> pa.Table:
    columns = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    order = np.argsort(columns['device'], kind='stable')
    index = columns['device'][order]
    if len(index) != lot.devices or np.any(index != np.arange(lot.devices)):
        missing = sorted(set(range(lot.devices)) - set(index.tolist()))
        duplicated = sorted(set(index[np.flatnonzero(np.diff(index) == 0)].tolist()))
        raise RuntimeError(f'lot table: {len(index)} rows for {lot.devices} devices '
                           f'(missing {missing[:5]}, duplicated {duplicated[:5]})')
    units = {f.name: (f.unit, f.description) for f in figures_of(lot.tests)}
    fields = []
    for name in columns:
        unit, description = units.get(name, (_unit(name), 'drawn'))
        if name == 'device':
            unit, description = '', 'device index: drawn from (seed, index) alone'
        fields.append(pa.field(name, pa.from_numpy_dtype(columns[name].dtype),
                               metadata={'unit': unit, 'description': description}))
    meta = {'config': json.dumps(lot.config.to_dict()), 'config_source': lot.config.source,
            'spread_source': lot.spread.source, 'seed': str(lot.spread.seed),
            'tests': ','.join(lot.tests)}
    return pa.table([columns[name][order] for name in columns],
                    schema=pa.schema(fields, metadata=meta))


def run_lot(lot: Lot, client=None,
            progress: Callable[[int], None] | None = None) -> pa.Table:
    """
    Run every batch of ``lot`` and return its table, one row per device, sorted by index.

    :param client: a ``distributed.Client``; None runs the batches here, one after another
    :param progress: called with the number of devices done after each batch
    :raises RuntimeError: when the results do not hold each device exactly once
    """
    parts = {}
    done = 0
    if client is None:
        for start, stop in lot.batches():
            parts[start] = run_batch(lot, start, stop)
            done += stop - start
            if progress is not None:
                progress(done)
        return _table(lot, list(parts.values()))
    from distributed import as_completed

    futures = {client.submit(run_batch, lot, start, stop, retries=RETRIES,
                             pure=False): (start, stop) for start, stop in lot.batches()}
    for future, result in as_completed(futures, with_results=True):
        start, stop = futures[future]
        if start not in parts:  # a batch recomputed after a lost result arrives once
            parts[start] = result
            done += stop - start
        if progress is not None:
            progress(done)
        future.release()
    return _table(lot, list(parts.values()))


#: Dask settings of the local cluster. Without a dashboard nobody sees the workers'
#: statistical profiles, and taking them (a stack sample every 10 ms) cost a tenth of each
#: worker's time here; the event loops' and the memory's health checks poll less often (0.03
#: of a core in the lot's own process). An existing cluster keeps its own settings.
LOCAL_SETTINGS = {'distributed.worker.profile.enabled': False,
                  'distributed.admin.tick.interval': '200ms',
                  'distributed.worker.memory.monitor-interval': '1s',
                  'distributed.admin.system-monitor.interval': '2s'}


@contextmanager
def cluster(scheduler: str | None = None, workers: int = 2) -> Iterator:
    """
    Open a ``distributed.Client`` on ``scheduler`` (an address), else on a ``LocalCluster``.

    The local cluster: ``workers`` processes of one thread each, on 127.0.0.1, no dashboard,
    ``LOCAL_SETTINGS``. Its scheduler's HTTP server (health, metrics) takes a free port: by
    default it takes 8787 even without a dashboard, which a second cluster found taken.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    with dask.config.set(LOCAL_SETTINGS), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                         host='127.0.0.1', dashboard_address=None,
                         scheduler_kwargs={'dashboard': False,
                                           'dashboard_address': '127.0.0.1:0'}) as local, \
            Client(local) as client:
        yield client
