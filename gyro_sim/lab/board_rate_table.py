"""
A board's rate table: its 3x3 scale-factor and misalignment matrix (IEEE Std 1431's model).

The board (an assembly of parts, :mod:`gyro_sim.model.assembly`) lies flat (1 g on its z)
on a rate table and turns at constant rates about its x, y and z over the rated range;
at each rate the caller's ``run`` gives the board's readings (its own path, noiseless:
``gyro-sim datasheet`` passes its :class:`~gyro_sim.ros.board.Board`), averaged once
settled. The best-fit slopes make the matrix ``S``:
``reading = S w + offset``, rows the board axes read, columns the axes turned. Its diagonal
is each axis' scale factor; each row's off-diagonal entries over its diagonal are the
cross-axis sensitivities, and the angle of the row from its axis the axis' misalignment
(what the board's misalignment and its parts' mountings and cross-coupling leave).
"""

from collections.abc import Callable
import math
from typing import NamedTuple

import numpy as np

from gyro_sim.lab.bench import settle_time
from gyro_sim.lab.rate_table import DWELL, INPUT_RATE
from gyro_sim.model.assembly import Assembly
from gyro_sim.model.params import STANDARD_GRAVITY


class BoardRateTable(NamedTuple):
    """A board's rate-table results (SI: rad/s, ratios)."""

    rates: np.ndarray          # (n,) rad/s, over the rated range
    readings: np.ndarray       # (3, n, 3) rad/s: [axis turned, rate, board axis read]
    matrix: np.ndarray         # (3, 3) best-fit slopes: board axis read x axis turned
    scale_factor: np.ndarray   # (3,) the diagonal
    cross_axis: np.ndarray     # (3, 3) %, each row over its diagonal (0 on the diagonal)
    misalignment: np.ndarray   # (3,) rad, each row's angle from its board axis
    rated_range: float         # rad/s, the range the table turns over


def _reading(assembly: Assembly, run: Callable, w_board: np.ndarray) -> np.ndarray:
    """
    Return the board's mean readings (3,) turning at the constant ``w_board``, settled.

    The board flat (1 g on its z) at ``INPUT_RATE`` for the slowest part's settling time
    plus ``DWELL`` s; the mean over the dwell.
    """
    settle = max(settle_time(part.config) for part in assembly.parts)
    n = int(math.ceil((settle + DWELL) * INPUT_RATE)) + 1
    t = np.arange(n) / INPUT_RATE
    f = np.zeros((n, 3))
    f[:, 2] = STANDARD_GRAVITY
    readings = run(t, np.tile(np.asarray(w_board, dtype=float), (n, 1)), f)
    return readings[t > settle].mean(axis=0)


def board_rate_table(assembly: Assembly, run: Callable[[np.ndarray, np.ndarray, np.ndarray],
                                                       np.ndarray],
                     rated_range: float, points: int) -> BoardRateTable:
    """
    Run the rate table: ``points`` rates over +-``rated_range`` about each board axis.

    :param run: the board from its initial state, noiseless: its readings (n, 3) for the
        inputs ``t`` (n,) s, ``w`` and ``f`` (n, 3) in the board frame, one per input
    """
    rates = np.linspace(-rated_range, rated_range, points)
    readings = np.array([[_reading(assembly, run, rate * np.eye(3)[axis]) for rate in rates]
                         for axis in range(3)])
    matrix = np.array([[np.polyfit(rates, readings[turned, :, axis], 1)[0]
                        for turned in range(3)] for axis in range(3)])
    scale = np.diag(matrix).copy()
    cross = 100 * (matrix - np.diag(scale)) / scale[:, None]
    off = np.sqrt(np.sum(matrix**2, axis=1) - scale**2)
    misalignment = np.arctan2(off, np.abs(scale))
    return BoardRateTable(rates, readings, matrix, scale, cross, misalignment,
                          float(rated_range))
