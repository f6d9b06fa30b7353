"""
Assembly rows: a board of two parts against two single-part processors, CPU per input.

The board (:class:`gyro_sim.ros.board.Board`, ``config/board3.yaml``) runs one Processor per
part and pairs their outputs; its cost over the same two parts run alone is the pairing, the
board's ``gyro/imu`` and its covariance. Measured at 1 kHz (1 s of a turning, vibrating
input) in one process, as the calling thread's CPU time (``time.thread_time``), in ``PAIRS`` pairs
of runs: the
board, then the two parts alone, back to back; the ratio is the median of the pairs' (a
shared host's speed drifts within a minute, a pair sees one speed). Two paths: the node's
(one CDR input at a time, :meth:`Board.process`, outputs as CDR) and the offline one
(:meth:`Board.process_samples` of the whole second, outputs as CDR: ``simulate --out
run.mcap``).
"""

import time

import numpy as np
from rclpy.serialization import serialize_message
from table import Row, target_row

from gyro_sim.resources import load_device
from gyro_sim.ros import recording
from gyro_sim.ros.board import Board, part_parameters
from gyro_sim.ros.processor import Processor

PAIRS = 15
INPUT_RATE = 1000.0  # Hz
SECONDS = 1.0


def _inputs() -> tuple[np.ndarray, np.ndarray, np.ndarray, list[bytes]]:
    t = np.arange(int(SECONDS * INPUT_RATE)) / INPUT_RATE
    t_ns = np.round(t * 1e9).astype(np.int64) + 10**9
    w = np.column_stack([0.5 * np.sin(2 * np.pi * 3 * t), 0.3 * np.cos(2 * np.pi * 2 * t),
                         0.8 + 0.0 * t])
    f = np.column_stack([0.2 * np.sin(2 * np.pi * 40 * t), 0.0 * t, 9.80665 + 0.0 * t])
    messages = [serialize_message(recording.input_message(int(s), a, b))
                for s, a, b in zip(t_ns, w, f)]
    return t_ns, w, f, messages


def _cpu(run) -> float:
    """CPU seconds of ``run()`` on this thread (not OpenBLAS's workers spinning after a set-up)."""
    start = time.thread_time()
    run()
    return time.thread_time() - start


def rows() -> list[Row]:
    """Return the assembly rows: the node's path and the offline path."""
    assembly = load_device('board3')
    params = recording.default_parameters(assembly)
    t_ns, w, f, messages = _inputs()

    def board() -> Board:
        made = Board(assembly, params, cdr=True)
        made.warm_up(batch=True)
        return made

    def alone() -> list[Processor]:
        made = [Processor(p.config, part_parameters(assembly, k, params), cdr=True)
                for k, p in enumerate(assembly.parts)]
        for processor in made:
            processor.warm_up(batch=True)
        return made

    def per_input(nodes) -> float:
        return _cpu(lambda: [node.process('imu', m, 0) for node in nodes for m in messages])

    def batch(nodes) -> float:
        return _cpu(lambda: [node.process_samples(t_ns, w, f, recording.INPUT_FRAME)
                             for node in nodes])

    out = []
    section = 'assembly (board3: two adxrs290 parts), slow model, 1 kHz input'
    for name, measure in (("the node's path, an input at a time", per_input),
                          ('offline, a second at once (simulate --out run.mcap)', batch)):
        measure([board()])  # everything loaded and compiled before the first timed run
        pairs = [(measure([board()]), measure(alone())) for _ in range(PAIRS)]
        ratio = float(np.median([b / a for b, a in pairs]))
        n = len(t_ns)
        out.append(Row(section, f'{name}: board / two parts alone, CPU per input (best run)',
                       f'{min(b for b, _ in pairs) / n * 1e6:.3g} / '
                       f'{min(a for _, a in pairs) / n * 1e6:.3g} us'))
        out.append(target_row(section, f'{name}: board over two parts alone (median of '
                              f'{PAIRS} pairs)', ratio, 'x', 1.3, higher_is_better=False))
    return out


if __name__ == '__main__':
    from table import markdown
    print(markdown(rows()))
