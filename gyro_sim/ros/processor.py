"""
What ``gyro_node`` does with each input message: the node's core, with no transport.

:class:`Processor` applies the node's rules to its inputs in the order given (the
rejections, the mounting, the time origin at the first accepted stamp, the time jumps, the
output decimation, the covariances), runs one :class:`~gyro_sim.model.emulator.Emulator`
step per accepted motion input and returns the output messages the node publishes, built by
:mod:`gyro_sim.ros.conversions`. A temperature input only sets the temperature the next
motion input runs at (``Processor.temperature_c``, from the ``temperature_c`` parameter on).
The live node (:mod:`gyro_sim.ros.node`), ``gyro-sim simulate --out`` and the offline replay
(:mod:`gyro_sim.ros.replay`) all run it, which is why a replay reproduces a recording made on
the same machine bit for bit.

Time jumps (:meth:`Processor.restart`, docs/node.md): a stamp more than
``JUMP_BACK_TOLERANCE_NS`` back restarts the emulation, one within it is rejected; a forward
gap beyond ``max_gap`` restarts with ``reset_on_gap``, always beyond
``MAX_INTEGRATED_GAP_NS``.
"""

from collections import Counter
import math
from typing import Any, NamedTuple

import numpy as np
from sensor_msgs.msg import Imu

from gyro_sim.model import noise
from gyro_sim.model.emulator import Emulator, FAULTS, Reading
from gyro_sim.model.params import Config
from gyro_sim.ros import conversions

#: How far back a stamp may go and still be a reordered message (rejected) rather than a
#: jump back in time (a restart): 0.1 s, the 100 inputs the input queue holds at 1 kHz,
#: and shorter than any recording one would loop.
JUMP_BACK_TOLERANCE_NS = 100_000_000
#: The longest gap ever integrated through: 10 s. Integrating costs CPU per simulated second
#: (the slow model about 2 ms, the full model about 2 s), so a stamp years ahead (a bad
#: clock) would stall the node for days; the rotor settles within 0.1 s, so a restart there
#: loses nothing.
MAX_INTEGRATED_GAP_NS = 10 * 10**9


class Step(NamedTuple):
    """What one input message did: rejected (``reason``) or accepted (``reading``)."""

    reason: str | None          # why it was rejected, None if accepted
    t_ns: int                   # its time: header stamp, or receive time for plain Twist
    gap_s: float | None         # time since the previous accepted input, None for the first
    reading: Reading | None     # the sensor reading, None if rejected
    outputs: tuple | None       # (imu, tilt, quadrature, rate_error), messages or their CDR
                                # (``cdr=True``); None if rejected or
                                # decimated; refilled on the next call: use them first
    jump_s: float | None = None  # the time jump (s, < 0 back) this input restarted at


class Processor:
    """The node's processing of its inputs; see the module docstring."""

    def __init__(self, config: Config, params: dict[str, Any],
                 initial: np.ndarray | None = None, cdr: bool = False) -> None:
        #: The substrate's temperature (deg C): the part's at start, then the last accepted
        #: temperature input's; it survives a restart (it is the world's, not the model's).
        self.temperature_c = float(params['temperature_c'])
        if self.temperature_c != config.temperature.initial_c:
            config = config.at_temperature(self.temperature_c)
        if params['noise_seed'] != config.noise.seed:
            config = config.with_seed(int(params['noise_seed']))
        self._config = config
        self._initial = initial
        self.emulator = Emulator(config, params['model'],
                                 rate_range=params['rate_range'] or math.inf, initial=initial)
        self.apply(params)
        # the outputs as message objects, or as their CDR (what the node publishes)
        self._messages = conversions.OutputBytes() if cdr else conversions.OutputMessages()
        self._t0_ns: int | None = None
        self._last_ns: int | None = None
        self._last_out_ns: int | None = None
        self.rejected: Counter[str] = Counter()
        self.time_jumps = 0
        self.last_reading: Reading | None = None

    def restart(self) -> None:
        """
        Start the emulation again after a time jump; the next accepted input is the origin.

        The emulator goes back to the initial state, the mounting forgets its differences,
        the output decimation starts afresh; ``time_jumps`` counts the restart. The counts
        of inputs and rejections stay. A noisy part runs again with the seed of this restart
        (:func:`noise.restart_seed`): a new turn-on bias and new noise, not the first run's.
        """
        config = self._config
        if config.noise.any:
            config = config.with_seed(noise.restart_seed(config.noise.seed, self.time_jumps + 1))
        self.emulator = Emulator(config, self.params['model'],
                                 rate_range=self.params['rate_range'] or math.inf,
                                 initial=self._initial)
        self.mounting.reset_history()
        self._t0_ns = self._last_ns = self._last_out_ns = None
        self.time_jumps += 1

    def _jump(self, t_ns: int) -> int | None:
        """Return the jump (ns) from the last accepted stamp to ``t_ns`` that restarts."""
        if self._last_ns is None:
            return None
        delta = t_ns - self._last_ns
        if delta < -JUMP_BACK_TOLERANCE_NS:
            return delta
        if delta > MAX_INTEGRATED_GAP_NS or (self.params['reset_on_gap']
                                             and delta > self.params['max_gap'] * 1e9):
            return delta
        return None

    def apply(self, params: dict[str, Any]) -> None:
        """Take (new) parameter values: mounting, range, output rate, frame, covariance."""
        self.params = params
        self.mounting = conversions.Mounting(params['mounting_rpy'], params['lever_arm'],
                                             params['up_axis'], params['twist_linear'])
        self.emulator.rate_range = params['rate_range'] or math.inf
        rate = params['output_rate']
        self._out_period_ns = round(1e9 / rate) if rate > 0 else 0

    def process(self, source: str, msg, received_ns: int) -> Step:
        """
        Apply the node's rules to one input of ``source`` (``imu``, ``twist_stamped``, ...).

        ``msg``: the message, or its CDR bytes (a raw subscription, a bag record; raises
        :class:`~gyro_sim.ros.conversions.UndecodableError` when they are no such message).
        ``temperature``: unless rejected (non-finite, outside the model's range), it sets the
        temperature of the next motion inputs; its stamp orders nothing (a slow signal from
        another sensor). Motion: rejected for non-finite or absurd values, an empty frame_id,
        a time that does not increase (by up to ``JUMP_BACK_TOLERANCE_NS``); the state is
        then unchanged. A larger jump back, a gap over ``MAX_INTEGRATED_GAP_NS`` or with
        ``reset_on_gap`` one over ``max_gap`` restarts the emulation at this input
        (``Step.jump_s``). Plain Twist has no stamp: ``received_ns`` is its time.
        """
        fields = (conversions.decode_input(source, msg) if isinstance(msg, bytes)
                  else conversions.message_input(source, msg))
        return self.process_fields(source, fields, received_ns)

    def process_fields(self, source: str, fields: tuple, received_ns: int) -> Step:
        """:meth:`process` of an input's fields (``conversions.message_input``)."""
        if source == 'temperature':
            return self._temperature(fields)
        admitted = self._admit(source, fields, received_ns)
        if isinstance(admitted, Step):
            return admitted
        t_ns, t, w_e, f_e, gap, jump, due, temperature = admitted
        return self._step(t_ns, gap, jump, due,
                          self.emulator.update(t, w_e, f_e, temperature_c=temperature))

    def process_many(self, inputs: list[tuple[str, tuple, int]]) -> list[Step]:
        """
        :meth:`process_fields` of many ``(source, fields, received_ns)``, the model in batches.

        The rules run input by input as in :meth:`process_fields` (:meth:`_admit`); the
        accepted inputs between two restarts or temperature changes go through one
        ``Emulator.run``, whose rows are bit for bit what ``update`` returns: the same
        Steps, fewer calls.
        """
        steps: list[Step | None] = [None] * len(inputs)
        pending: list[tuple] = []  # (index, admitted) for the current emulator
        emulator = self.emulator
        for index, (source, fields, received_ns) in enumerate(inputs):
            if source == 'temperature':
                steps[index] = self._temperature(fields)
                continue
            admitted = self._admit(source, fields, received_ns)
            if isinstance(admitted, Step):
                steps[index] = admitted
                continue
            if self.emulator is not emulator or (pending and pending[0][1][7] != admitted[7]):
                self._run(emulator, pending, steps)  # restarted, or another temperature
                emulator = self.emulator
            pending.append((index, admitted))
        self._run(emulator, pending, steps)
        return steps

    def _run(self, emulator: Emulator, pending: list[tuple], steps: list) -> None:
        """
        Run the ``pending`` admitted inputs (one temperature) through ``emulator`` at once.

        The first goes through ``update`` with the temperature, exactly as one by one; the
        rest, at the temperature that leaves, through ``Emulator.run``. Fills their Steps.
        """
        if not pending:
            return
        index, (t_ns, t, w_e, f_e, gap, jump, due, temperature) = pending[0]
        steps[index] = self._step(t_ns, gap, jump, due,
                                  emulator.update(t, w_e, f_e, temperature_c=temperature))
        rest = pending[1:]
        pending.clear()
        if not rest:
            return
        t, w, f = (np.array([a[k] for _, a in rest]) for k in (1, 2, 3))
        out = emulator.run(t, w, f)
        readings = [Reading(out.t[row], out.rate[row], out.in_phase[row], out.quadrature[row],
                            out.tilt[row], out.true_rate[row], FAULTS[out.faults[row]])
                    for row in range(len(rest))]
        outputs: list = [None] * len(rest)
        if isinstance(self._messages, conversions.OutputBytes):  # encoded at once
            variances = [conversions.rate_variance(
                self.params['rate_stddev'], reading, emulator.noise_variance(a[4]))
                for reading, (_, a) in zip(readings, rest)]
            outputs = self._messages.fill_many(out, np.array([a[0] for _, a in rest]),
                                               self.params['frame_id'], np.array(variances))
        for row, (index, (t_ns, _, _, _, gap, jump, is_due, _)) in enumerate(rest):
            steps[index] = self._step(t_ns, gap, jump, is_due, readings[row], outputs[row])

    def _admit(self, source: str, fields: tuple, received_ns: int) -> Step | tuple:
        """
        Apply the node's rules to one motion input, up to the model step.

        Returns a rejected Step, or the admitted ``(t_ns, t s since the origin, w_e, f_e,
        gap s, jump ns, due, temperature deg C)`` (``due``: not decimated). Updates the
        rules' state (last stamp, restart, mounting, decimation).
        """
        t_ns, w, other, frame_id = fields
        if source == 'twist':
            t_ns = received_ns
        reason = conversions.input_problem(w, other, conversions.MAX_INPUT_FORCE
                                           if source == 'imu' else conversions.MAX_INPUT_SPEED)
        if reason is None and frame_id == '':
            reason = 'empty frame_id'
        jump = self._jump(t_ns) if reason is None else None
        if reason is None and jump is None and self._last_ns is not None and t_ns <= self._last_ns:
            reason = 'stamp not increasing'
        if reason:
            self.rejected[reason] += 1
            return Step(reason, t_ns, None, None, None)
        if jump is not None:
            self.restart()
        f = other if source == 'imu' else self.mounting.twist_force(t_ns, w, other)
        w_e, f_e = self.mounting.to_sensor(t_ns, w, f)
        if self._t0_ns is None:
            self._t0_ns = t_ns
        gap = None if self._last_ns is None else (t_ns - self._last_ns) * 1e-9
        self._last_ns = t_ns
        due = not (self._out_period_ns and self._last_out_ns is not None
                   and t_ns - self._last_out_ns < self._out_period_ns)
        if due:
            self._last_out_ns = t_ns
        return t_ns, (t_ns - self._t0_ns) * 1e-9, w_e, f_e, gap, jump, due, self.temperature_c

    def _step(self, t_ns: int, gap: float | None, jump: int | None, due: bool,
              reading: Reading, outputs: tuple | None = None) -> Step:
        """Return the Step of an admitted input and its reading: outputs unless decimated."""
        self.last_reading = reading
        if not due:
            return Step(None, t_ns, gap, reading, None)
        if outputs is None:  # not encoded with others (process_many)
            outputs = self._messages.fill(reading, t_ns, self.params['frame_id'],
                                          conversions.rate_variance(
                                              self.params['rate_stddev'], reading,
                                              self.emulator.noise_variance(gap)))
        return Step(None, t_ns, gap, reading, outputs, None if jump is None else jump * 1e-9)

    def _temperature(self, fields: tuple) -> Step:
        t_ns, value, reason = fields  # conversions.temperature_input's
        if reason:
            self.rejected[reason] += 1
            return Step(reason, t_ns, None, None, None)
        self.temperature_c = value
        return Step(None, t_ns, None, None, None)

    def imu(self, msg: Imu) -> tuple | None:
        """Process one Imu input; return its output messages, None if rejected or decimated."""
        return self.process('imu', msg, 0).outputs


