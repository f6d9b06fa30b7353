"""
The CSV that ``gyro-sim simulate`` and ``gyro-sim replay --out run.csv`` write: one row per output.

A row is what ``gyro_node`` publishes for one input (:data:`SENSED`: the rates of
``gyro/imu``, the quadrature of ``gyro/quadrature``; the faults its diagnostics report), then
the model's own quantities beside them (:data:`MODEL`: the tilts and bounce, the true rate).
A model-only run (``simulate --model-only``: no noise, no readout filter, no LSB) names its
sensed columns ``ideal_*`` (:func:`header`), so that it cannot pass for the part's output.
:func:`reading_table` arranges the readings, :func:`write_csv` writes them. An assembly's CSV
(:func:`board_header`, :func:`board_table`) has the board's rates after ``t``, then each
part's columns with its name as a prefix (``xy.rate_1``).
"""

from pathlib import Path

import numpy as np

from gyro_sim.errors import GyroSimError
from gyro_sim.model.emulator import FAULTS, Readings
from gyro_sim.ros.board import BoardReadings

#: What the node publishes, as read: (name, unit, meaning).
SENSED = (
    ('rate_1', 'rad/s', 'gyro/imu angular_velocity.x: the rate about E1 the part reads'),
    ('rate_2', 'rad/s', 'gyro/imu angular_velocity.y: the rate about E2'),
    ('quadrature_1', 'rad', 'gyro/quadrature vector.x: axis 1 (beta) quadrature, as read'),
    ('quadrature_2', 'rad', 'gyro/quadrature vector.y: axis 2 (alpha) quadrature, as read'),
    ('in_phase_1', 'rad', 'axis 1 in-phase amplitude as read, before the range and LSB'),
    ('in_phase_2', 'rad', 'axis 2 in-phase amplitude as read, before the range and LSB'),
)
#: The faults of each reading, as gyro_node's diagnostics report them: (name, unit, meaning).
FAULT_CODES = ('faults', '', "the reading's faults: " + ', '.join(
    f'{code} {" and ".join(names) or "none"}' for code, names in enumerate(FAULTS)))
#: The model's own quantities: (name, unit, meaning).
MODEL = (
    ('model_alpha', 'rad', "the model's tilt alpha (gyro/tilt vector.x)"),
    ('model_beta', 'rad', "the model's tilt beta (gyro/tilt vector.y)"),
    ('model_z', 'm', "the model's bounce (gyro/tilt vector.z)"),
    ('model_in_phase_1', 'rad', 'axis 1 in-phase amplitude of the model, before the readout '
     'chain (its filter, noise, bias, range and LSB)'),
    ('model_in_phase_2', 'rad', 'axis 2 in-phase amplitude of the model, likewise'),
    ('model_quadrature_1', 'rad', 'axis 1 quadrature amplitude of the model, likewise'),
    ('model_quadrature_2', 'rad', 'axis 2 quadrature amplitude of the model, likewise'),
    ('true_rate_1', 'rad/s', 'the input rate about E1 (what gyro/rate_error subtracts)'),
    ('true_rate_2', 'rad/s', 'the input rate about E2'),
    ('true_rate_3', 'rad/s', 'the input rate about E3 (not sensed)'),
)
#: Every column: (name, unit, meaning); ``t`` is the output's time, s since the first input
#: (again from 0 after a restart of the emulation, docs/node.md).
COLUMNS = (('t', 's', 'the output time: its stamp since the time origin'), *SENSED,
           FAULT_CODES, *MODEL)
#: Prefix of the sensed columns of a model-only run.
IDEAL = 'ideal_'


def header(model_only: bool = False) -> tuple[str, ...]:
    """Return the column names; a model-only run's sensed columns read ``ideal_*``."""
    sensed = {name for name, _, _ in SENSED}
    return tuple(IDEAL + name if model_only and name in sensed else name
                 for name, _, _ in COLUMNS)


#: An assembly's own columns after ``t``: (name, unit, meaning).
BOARD = tuple((f'rate_{axis}', 'rad/s', f"gyro/imu angular_velocity.{axis}: the board's {axis} "
               'rate, as the part channel that reads it reads it') for axis in 'xyz')


def board_header(part_names: list[str], model_only: bool = False) -> tuple[str, ...]:
    """Return an assembly's column names: t, the board's rates, each part's prefixed."""
    board = tuple(IDEAL + name if model_only else name for name, _, _ in BOARD)
    return ('t', *board, *(f'{part}.{name}' for part in part_names
                           for name in header(model_only)[1:]))


def board_table(readings: BoardReadings) -> np.ndarray:
    """Arrange an assembly's readings as the rows of its CSV (:func:`board_header`)."""
    parts = [reading_table(part)[:, 1:] for part in readings.parts]
    return np.column_stack([readings.parts[0].t, readings.rates, *parts])


def reading_table(readings: Readings) -> np.ndarray:
    """
    Arrange readings as the rows of the CSV (the columns of :data:`COLUMNS`).

    :param readings: the readings of the outputs, in order (``Processor.process_samples``'s,
        or ``processor.as_readings`` of a replay's)
    :returns: an array of shape (outputs, len(COLUMNS))
    """
    return np.column_stack([readings.t, readings.rate, readings.quadrature,
                            readings.in_phase, readings.faults, readings.tilt,
                            readings.model_in_phase, readings.model_quadrature,
                            readings.true_rate])


def write_csv(path: Path, table: np.ndarray, model_only: bool = False,
              names: tuple[str, ...] | None = None) -> None:
    """
    Write the rows with a header line of column names, each number exact.

    Exact (the shortest decimal that reads back to the same double), so that the CSV holds
    the published numbers bit for bit; NaN is written ``nan``. Arrow's writer formats the
    numbers in C, four times as fast as numpy's ``savetxt`` with ``%.17g``.

    :param path: the file to write
    :param table: rows as from :func:`reading_table`
    :param model_only: the rows are a model-only run's (:func:`header`)
    :param names: the column names, if not :func:`header`'s (an assembly's)
    :raises GyroSimError: when the file cannot be written
    """
    import pyarrow
    from pyarrow import csv

    names = header(model_only) if names is None else names
    faults = FAULT_CODES[0]
    columns = {name: table[:, k].astype(np.int8)
               if name == faults or name.endswith('.' + faults) else table[:, k]
               for k, name in enumerate(names)}
    try:
        with open(path, 'wb') as stream:
            stream.write((','.join(names) + '\n').encode())
            csv.write_csv(pyarrow.table(columns), stream,
                          csv.WriteOptions(include_header=False, quoting_style='none'))
    except OSError as error:
        raise GyroSimError(f'--out {path}: cannot write ({error.strerror or error})') from None
