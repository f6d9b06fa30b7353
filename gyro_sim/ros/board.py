"""
An assembly of parts on one board, as the node runs it: one Processor per part.

:class:`Board` gives every input to each part's :class:`~gyro_sim.ros.processor.Processor`
(the node's rules and model, unchanged), each part's own ``mounting_rpy`` and ``lever_arm``
being the board's in the input frame composed with the part's on the board
(:meth:`gyro_sim.model.assembly.Assembly.mounting`) and its ``noise_seed`` the part's own.
Then it pairs the parts' published outputs by stamp (all parts of a board publish at the same
instants) and, for each instant every part published, makes the board's output: its three
rates and their 3x3 covariance (:class:`~gyro_sim.model.assembly.Assembly`), from the rates
and variances each part published. The board publishes ``gyro/imu`` and, beside it, each
part's four outputs under ``gyro/<name>/`` (:func:`gyro_sim.bag.topics.board_output_names`).
The node (:mod:`gyro_sim.ros.node`), ``gyro-sim simulate`` and ``gyro-sim replay`` run it
where they run a Processor for a single part; docs/assembly.md has the conventions.
"""

from collections.abc import Sequence
from functools import reduce
from typing import Any, NamedTuple

import numpy as np

from gyro_sim.bag import topics
from gyro_sim.errors import ConfigError
from gyro_sim.model.assembly import Assembly
from gyro_sim.model.emulator import Reading, Readings
from gyro_sim.ros import cdr
from gyro_sim.ros.processor import as_readings, Processor, stack, Step


class BoardSample(NamedTuple):
    """One output of the board: each part's sample at one stamp, and what the board sends."""

    t_ns: int                    # its stamp (ns)
    readings: tuple[Reading, ...]  # each part's published reading at that stamp
    outputs: tuple               # CDR: the board's gyro/imu, then each part's four outputs


class BoardStep(NamedTuple):
    """What one input did to the board: :class:`~gyro_sim.ros.processor.Step`'s fields."""

    reason: str | None           # why it was rejected (every part rejects alike), or None
    t_ns: int                    # its time
    gap_s: float | None          # s since the previous accepted input, None for the first
    readings: tuple[Reading, ...] | None  # each part's reading, None if rejected
    outputs: tuple | None        # CDR: the board's gyro/imu, then each part's four outputs;
                                 # None unless every part published at this stamp (no stage)
    jump_s: float | None = None  # the time jump (s) this input restarted at
    samples: tuple[BoardSample, ...] = ()  # with the parts' output stage: those published here

    @property
    def published_samples(self) -> list[BoardSample]:
        """The board's outputs published at this input (without the stage: at its stamp)."""
        if self.outputs is not None:
            return [BoardSample(self.t_ns, self.readings, self.outputs)]
        return list(self.samples)

    @property
    def published(self) -> list[tuple[int, tuple]]:
        """The outputs published at this input: ``(stamp_ns, outputs)`` in order."""
        return [(sample.t_ns, sample.outputs) for sample in self.published_samples]


class BoardReadings(NamedTuple):
    """The board's published outputs as arrays, one row each (m rows)."""

    t_ns: np.ndarray                 # (m,) their stamps (ns)
    rates: np.ndarray                # (m, 3) rad/s: the board's x, y, z readings
    parts: tuple[Readings, ...]      # each part's m readings at those stamps


class BoardPublished(NamedTuple):
    """What :meth:`Board.process_samples` published: one row per board output, in order."""

    index: np.ndarray                # (m,) the input row of each output
    readings: BoardReadings
    outputs: list | None             # the CDR of each output (``cdr=True``), else None

    @property
    def t_ns(self) -> np.ndarray:
        """(m,) the outputs' stamps (ns)."""
        return self.readings.t_ns


def pair_by_stamp(stamps: Sequence[np.ndarray]) -> list[np.ndarray]:
    """
    Return, per part, the rows of its outputs that every part published at the same stamp.

    Stamps increase within a run of the emulation; one that does not (a restart at a jump
    back) starts the next run, and the parts' k-th runs are paired (every part restarts at
    the same input: the same rules). An output some part lacks (dropped) is left out.
    """
    runs = [np.split(np.arange(len(s)), np.flatnonzero(np.diff(s) <= 0) + 1) for s in stamps]
    rows: list[list[np.ndarray]] = [[] for _ in stamps]
    for k in range(min(len(r) for r in runs)):
        segments = [s[r[k]] for s, r in zip(stamps, runs)]
        common = reduce(np.intersect1d, segments)
        for part, (segment, run) in enumerate(zip(segments, runs)):
            rows[part].append(run[k][np.searchsorted(segment, common)])
    return [np.concatenate(r) if r else np.zeros(0, np.int64) for r in rows]


def part_parameters(assembly: Assembly, k: int, params: dict[str, Any]) -> dict[str, Any]:
    """
    Return the node parameters part ``k`` runs with: the board's, its mounting and seed.

    Its frame is ``<frame_id>_<name>``: its outputs are in its own sensor frame E.
    """
    part = assembly.parts[k]
    rpy, lever_arm = assembly.mounting(k, params['mounting_rpy'], params['lever_arm'])
    return {**params, 'mounting_rpy': rpy, 'lever_arm': lever_arm, 'noise_seed': part.seed,
            'frame_id': f'{params["frame_id"]}_{part.name}'}


class Board:
    """The parts of an assembly and the board's outputs; see the module docstring."""

    def __init__(self, assembly: Assembly, params: dict[str, Any],
                 initial: np.ndarray | None = None, cdr: bool = False) -> None:
        if params['noise_seed'] != 0:
            raise ConfigError("parameter noise_seed: an assembly takes each part's seed from "
                              f'its file ({assembly.source}); leave noise_seed at 0, got '
                              f'{params["noise_seed"]}')
        self.assembly = assembly
        self.params = params
        self.parts = [Processor(part.config, part_parameters(assembly, k, params), initial,
                                cdr) for k, part in enumerate(assembly.parts)]
        #: The outputs as recorded, in the order of ``BoardStep.outputs``: topic -> type.
        self.output_topics = topics.board_output_topics([p.name for p in assembly.parts])
        self._cdr = cdr
        self._board_bytes = None  # made on first use (rclpy and the messages load there)

    # what the node reads of a Processor: the parts agree on these (the same rules)
    @property
    def rejected(self):
        """The rejections by reason (every part rejects the same inputs)."""
        return self.parts[0].rejected

    @property
    def time_jumps(self) -> int:
        """The restarts of the emulation so far."""
        return self.parts[0].time_jumps

    @property
    def stage(self):
        """The first part's output stage, None without one (the parts share one section)."""
        return self.parts[0].stage

    @property
    def temperature_c(self) -> float:
        """The substrate's temperature (deg C) the next motion input runs at."""
        return self.parts[0].temperature_c

    def warm_up(self, batch: bool = False) -> None:
        """Load every part's compiled steps (:meth:`Processor.warm_up`)."""
        for part in self.parts:
            part.warm_up(batch)

    def restart(self) -> None:
        """Restart every part's emulation (:meth:`Processor.restart`)."""
        for part in self.parts:
            part.restart()

    def apply(self, params: dict[str, Any]) -> None:
        """Take (new) parameter values: each part the board's, with its own mounting."""
        self.params = params
        for k, part in enumerate(self.parts):
            part.apply(part_parameters(self.assembly, k, params))

    def process(self, source: str, msg, received_ns: int) -> BoardStep:
        """:meth:`Processor.process` of one input by every part; the board's output."""
        return self._combine([part.process(source, msg, received_ns) for part in self.parts])

    def process_fields(self, source: str, fields: tuple, received_ns: int) -> BoardStep:
        """:meth:`Processor.process_fields` of one input's fields by every part."""
        return self._combine([part.process_fields(source, fields, received_ns)
                              for part in self.parts])

    def process_many(self, inputs: list[tuple[str, tuple, int]]) -> list[BoardStep]:
        """:meth:`Processor.process_many` by every part; the board's outputs, a step each."""
        steps = [part.process_many(inputs) for part in self.parts]
        return [self._combine(list(each)) for each in zip(*steps)]

    def process_samples(self, t_ns: np.ndarray, w: np.ndarray, f: np.ndarray,
                        frame_id: str) -> BoardPublished:
        """:meth:`Processor.process_samples` by every part; the outputs paired by stamp."""
        published = [part.process_samples(t_ns, w, f, frame_id) for part in self.parts]
        rows = pair_by_stamp([p.t_ns for p in published])
        parts = tuple(p.readings.take(r) for p, r in zip(published, rows))
        stamps = published[0].t_ns[rows[0]]
        rates = self.assembly.board_rates([r.rate for r in parts])
        outputs = None
        if self._cdr:
            part_outputs = [[p.outputs[i] for i in r.tolist()] for p, r in zip(published, rows)]
            outputs = self._encode(stamps, rates, part_outputs)
        return BoardPublished(published[0].index[rows[0]],
                              BoardReadings(stamps, rates, parts), outputs)

    def stack(self, pieces: Sequence[BoardReadings]) -> BoardReadings:
        """Return the rows of ``pieces``, in order, as one BoardReadings."""
        if not pieces:
            return BoardReadings(np.zeros(0, np.int64), np.zeros((0, 3)),
                                 tuple(as_readings([]) for _ in self.parts))
        return BoardReadings(np.concatenate([p.t_ns for p in pieces]),
                             np.concatenate([p.rates for p in pieces]),
                             tuple(stack([p.parts[k] for p in pieces])
                                   for k in range(len(self.parts))))

    def collect(self, steps: Sequence[BoardSample]) -> BoardReadings:
        """Return the readings of published outputs (a replay's) as one BoardReadings."""
        if not steps:
            return self.stack([])
        parts = tuple(as_readings([s.readings[k] for s in steps])
                      for k in range(len(self.parts)))
        return BoardReadings(np.array([s.t_ns for s in steps], dtype=np.int64),
                             self.assembly.board_rates([p.rate for p in parts]), parts)

    def _combine(self, steps: list[Step]) -> BoardStep:
        """Return the board's step of each part's step of one input."""
        first = steps[0]
        if first.reason is not None or first.reading is None:  # rejected, or a temperature
            return BoardStep(first.reason, first.t_ns, first.gap_s, None, None)
        readings = tuple(s.reading for s in steps)
        if not self._cdr:
            return BoardStep(None, first.t_ns, first.gap_s, readings, None, first.jump_s)
        each = [s.published_samples for s in steps]
        stamps = [[sample.t_ns for sample in samples] for samples in each]
        if all(other == stamps[0] for other in stamps[1:]):
            # every part kept the same samples (the usual case): pair_by_stamp's pairs, each
            # sample with itself, without its arrays (about 100 us an input)
            paired = tuple(self._sample(list(group)) for group in zip(*each))
        else:
            rows = pair_by_stamp([np.array(s, dtype=np.int64) for s in stamps])
            paired = tuple(self._sample([samples[i] for samples, i in zip(each, row)])
                           for row in zip(*(r.tolist() for r in rows)))
        if first.samples or first.outputs is None:  # the output stage, or decimated
            return BoardStep(None, first.t_ns, first.gap_s, readings, None, first.jump_s, paired)
        outputs = paired[0].outputs if paired else None
        return BoardStep(None, first.t_ns, first.gap_s, readings, outputs, first.jump_s)

    def _sample(self, samples: list) -> BoardSample:
        """Return the board's output of each part's sample (``Sample``) at one stamp."""
        # one message: Python floats (numpy's per-call cost is the board's, for 3 values)
        board = self._bytes().fill(
            samples[0].t_ns, self.params['frame_id'],
            self.assembly.channel_values([s.reading.rate.tolist() for s in samples]),
            self.assembly.channel_values([cdr.imu_rate_variances(s.outputs[0])
                                          for s in samples]))
        return BoardSample(samples[0].t_ns, tuple(s.reading for s in samples),
                           (board, *(output for s in samples for output in s.outputs)))

    def _bytes(self):
        """Return the board's ``gyro/imu`` encoder (rclpy and the messages load with it)."""
        if self._board_bytes is None:
            from gyro_sim.ros import conversions
            self._board_bytes = conversions.BoardBytes()
        return self._board_bytes

    def _encode(self, stamps: np.ndarray, rates: np.ndarray,
                part_outputs: list[list[tuple]]) -> list[tuple]:
        """
        Return each board output's CDR: its ``gyro/imu``, then each part's four outputs.

        The covariance is from the variances each part published in its ``gyro/imu``.
        """
        variances = [np.array([cdr.imu_rate_variances(out[0]) for out in outs]
                              ).reshape(-1, 2) for outs in part_outputs]
        board = self._bytes().fill_many(stamps, self.params['frame_id'], rates,
                                        self.assembly.board_covariance(variances))
        return [(imu, *(output for outs in part_outputs for output in outs[row]))
                for row, imu in enumerate(board)]

