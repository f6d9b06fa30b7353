"""Rows of the benchmark table, their Markdown form, and the timing rule every bench uses."""

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
import os
import tempfile
import time


@dataclass(frozen=True)
class Row:
    """One line of the table: what was measured, its target if any, and the ratio to it."""

    section: str
    quantity: str
    measured: str
    target: str = ''
    ratio: str = ''   # measured over target (or the comparison the row is about)
    status: str = ''  # 'met', 'NOT met' or '' when the row has no target


def target_row(section: str, quantity: str, value: float, unit: str, target: float,
               higher_is_better: bool = True) -> Row:
    """Return a row with a numeric target; the ratio is >= 1 exactly when the target is met."""
    ratio = value / target if higher_is_better else target / value
    sign = '>=' if higher_is_better else '<'
    return Row(section, quantity, f'{value:.3g} {unit}', f'{sign} {target:g} {unit}',
               f'{ratio:.2f}', 'met' if ratio >= 1 else 'NOT met')


def best_time(func: Callable[[], object], repeat: int = 3) -> float:
    """Return the shortest wall time (s) of ``repeat`` calls: the least disturbed one."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


@contextmanager
def empty_setup_cache() -> Iterator[str]:
    """
    Run the block with an empty ``GYRO_SIM_CACHE_DIR`` (children and workers inherit it).

    So that a bench measures the set-ups it prices, not what an earlier bench run left in
    the user's cache.
    """
    saved = os.environ.get('GYRO_SIM_CACHE_DIR')
    with tempfile.TemporaryDirectory() as empty:
        os.environ['GYRO_SIM_CACHE_DIR'] = empty
        try:
            yield empty
        finally:
            if saved is None:
                del os.environ['GYRO_SIM_CACHE_DIR']
            else:
                os.environ['GYRO_SIM_CACHE_DIR'] = saved


def markdown(rows: list[Row]) -> str:
    """Return the rows as a Markdown table, the section repeated only when it changes."""
    lines = ['| section | quantity | measured | target | ratio | status |',
             '|---|---|---|---|---|---|']
    previous = None
    for row in rows:
        section = row.section if row.section != previous else ''
        previous = row.section
        lines.append(f'| {section} | {row.quantity} | {row.measured} | {row.target} | '
                     f'{row.ratio} | {row.status} |')
    return '\n'.join(lines)
