"""
A progress report on stderr for long computations, fed with the fraction done.

On a terminal it redraws one line (bar, percent, elapsed time, estimated time left); in a
pipe or a log it prints a plain line at each tenth done, ``simulate: 40% (1.2 s)``. Nothing
is shown before ``delay`` seconds have passed, so short runs stay quiet. Use it as a context
manager: leaving the block always ends a drawn line, even when the computation fails.
"""

from collections.abc import Callable
import sys
import time
from types import TracebackType
from typing import TextIO

BAR_WIDTH = 30
#: Least time between two redraws of the terminal line (s).
REDRAW_INTERVAL = 0.1


def _seconds(value: float) -> str:
    return f'{value:.1f} s' if value < 60 else f'{int(value // 60)} min {value % 60:02.0f} s'


class Progress:
    """Report the fraction done of a task on a stream; call it with the fraction (0 to 1)."""

    def __init__(self, label: str, stream: TextIO | None = None, *, tty: bool | None = None,
                 delay: float = 0.5, clock: Callable[[], float] = time.monotonic) -> None:
        """
        Start the clock.

        :param label: what is being done, printed at the start of each report
        :param stream: where to report (default ``sys.stderr``)
        :param tty: redraw one line (True) or print plain lines (False); default: whether
            ``stream`` is a terminal
        :param delay: seconds before anything is shown
        :param clock: the time source (seconds), replaceable in tests
        """
        self._stream = sys.stderr if stream is None else stream
        self._tty = self._stream.isatty() if tty is None else tty
        self._label = label
        self._delay = delay
        self._clock = clock
        self._start = clock()
        self._fraction = 0.0
        self._next_tenth = 1        # plain mode: the next tenth to print
        self._last_draw = -REDRAW_INTERVAL
        self._line_open = False     # terminal mode: a line was drawn and not yet ended

    def __call__(self, fraction: float) -> None:
        """Report ``fraction`` done (clipped to [0, 1])."""
        self._fraction = min(max(float(fraction), 0.0), 1.0)
        elapsed = self._clock() - self._start
        if elapsed < self._delay:
            return
        if self._tty:
            if elapsed - self._last_draw >= REDRAW_INTERVAL or self._fraction >= 1.0:
                self._draw(elapsed)
        elif self._fraction * 10 >= self._next_tenth:
            self._next_tenth = int(self._fraction * 10) + 1
            self._stream.write(f'{self._label}: {self._fraction:.0%} ({_seconds(elapsed)})\n')
            self._stream.flush()

    def _draw(self, elapsed: float) -> None:
        f = self._fraction
        filled = round(f * BAR_WIDTH)
        bar = '#' * filled + '.' * (BAR_WIDTH - filled)
        eta = f'ETA {_seconds(elapsed * (1 - f) / f)}' if f > 0 else 'ETA ?'
        self._stream.write(f'\r{self._label}: [{bar}] {f:4.0%}  {_seconds(elapsed)} elapsed, '
                           f'{eta}\x1b[K')
        self._stream.flush()
        self._last_draw = elapsed
        self._line_open = True

    def close(self) -> None:
        """End the terminal line, showing the final state, if one was drawn."""
        if self._line_open:
            self._draw(self._clock() - self._start)
            self._stream.write('\n')
            self._stream.flush()
            self._line_open = False

    def __enter__(self) -> 'Progress':
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()
