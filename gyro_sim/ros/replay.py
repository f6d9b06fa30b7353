"""
The offline replay: a recording's inputs through the node's processor again, with no DDS.

:func:`replay` sets up a :class:`~gyro_sim.ros.processor.Processor` from the bag's metadata
records (configuration, node parameters, initial state), feeds it every recorded input with
its stamp and receive time as fast as the CPU allows (``BATCH`` inputs at a time: the Imu
records decoded as one array, the model through ``Processor.process_many``), can write the
outputs as a new recording, and pairs them with the recorded ones in a
:class:`~gyro_sim.bag.compare.Check`.
:func:`check_message` is the rule for what a node topic in a bag must be (also for
``replay --ros``). Topics other than the node's are skipped with one warning each.
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
import time

from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu

from gyro_sim.bag import topics
from gyro_sim.bag.compare import Check, output_values, quantities
from gyro_sim.bag.reader import BagError, BagMessage, BagReader
from gyro_sim.bag.writer import BagWriter
from gyro_sim.model.assembly import Assembly
from gyro_sim.model.emulator import Reading
from gyro_sim.ros import cdr, conversions, recording
from gyro_sim.ros.board import Board, BoardSample
from gyro_sim.ros.processor import Processor

#: Inputs run through the model at once (``Processor.process_many``).
BATCH = 4096


def check_message(reader: BagReader, message: BagMessage,
                  replayed: dict[str, str] = topics.REPLAYED_TOPICS) -> None:
    """
    Raise BagError for a message replay cannot use: no schema, another type or encoding.

    ``replayed``: the node's topics (topic -> type; an assembly's outputs differ).
    """
    expected = replayed[message.topic]
    if message.type_name is None:
        raise BagError(f'{reader.path}: topic {message.topic} has no schema (expected '
                       f'{expected})')
    if message.type_name != expected:
        raise BagError(f'{reader.path}: topic {message.topic} has type {message.type_name}, '
                       f'expected {expected}')
    if message.message_encoding != 'cdr':
        raise BagError(f'{reader.path}: topic {message.topic} has message encoding '
                       f'{message.message_encoding!r}, expected cdr')


def _undecodable(reader: BagReader, message: BagMessage, error) -> BagError:
    return BagError(f'{reader.path}: a {message.topic} message at log time '
                    f'{message.log_time} ns does not decode as {message.type_name} ({error})')


def _decode(reader: BagReader, message: BagMessage):
    """Return the input fields of an input message's CDR (``conversions.decode_input``)."""
    try:
        return conversions.decode_input(topics.INPUT_SOURCES[message.topic], message.data)
    except conversions.UndecodableError as error:
        raise _undecodable(reader, message, error) from None


def _output_values(reader: BagReader | None, message: BagMessage | None, data: bytes,
                   is_imu: bool):
    """Return the compared values of an output's CDR (read in place, else by rclpy)."""
    try:
        return cdr.imu_rate_values(data) if is_imu else cdr.vector3_stamped_values(data)
    except cdr.UnsupportedError:
        try:
            return output_values(deserialize_message(data, Imu if is_imu else Vector3Stamped))
        except Exception as error:  # noqa: BLE001 -- rclpy raises plain exceptions on bad CDR
            raise _undecodable(reader, message, error) from None


def _decode_many(reader: BagReader, messages: list[BagMessage]) -> list[tuple]:
    """:func:`_decode` of many inputs, the Imu records read as one array where they can be."""
    imu = [k for k, m in enumerate(messages) if m.topic == topics.INPUT_IMU]
    fields: list = [None] * len(messages)
    try:
        t_ns, w, f, frame_ids = cdr.imu_many([messages[k].data for k in imu])
    except cdr.UnsupportedError:  # another encoding among them: one by one, through rclpy
        imu = []
    for row, k in enumerate(imu):
        fields[k] = (int(t_ns[row]), w[row], f[row], frame_ids[row])
    return [fields[k] if fields[k] is not None else _decode(reader, m)
            for k, m in enumerate(messages)]


def _flush(reader: BagReader, node: Processor | Board, batch: list[BagMessage],
           writer: BagWriter | None, check: Check | None, readings: list) -> None:
    """
    Run a batch of inputs through the node's processor; write and compare what they give.

    The node's receive time is the log time (plain Twist: also its stamp); the inputs and
    their outputs are written in the order the per-message replay wrote them.
    """
    fields = _decode_many(reader, batch)
    steps = node.process_many([(topics.INPUT_SOURCES[m.topic], values, m.log_time)
                               for m, values in zip(batch, fields)])
    outputs = _output_topics(node)
    for message, step in zip(batch, steps):
        if writer is not None:
            writer.write_serialized(message.topic, message.data, message.log_time,
                                    message.publish_time)
        for sample in step.published_samples:  # none, one or (the output stage) several
            readings.append(sample if isinstance(node, Board) else sample.reading)
            if writer is not None:
                recording.write_outputs(writer, sample.outputs, message.log_time, sample.t_ns,
                                        outputs)
            if check is not None:
                for (topic, kind), output in zip(outputs.items(), sample.outputs):
                    check.add(topic, 1, sample.t_ns,
                              _output_values(None, None, output, kind == topics.IMU_TYPE))
    batch.clear()


def _output_topics(node: Processor | Board) -> dict[str, str]:
    """Return the outputs of ``node`` as recorded, in order: topic -> type."""
    return node.output_topics if isinstance(node, Board) else topics.OUTPUT_TOPICS


@dataclass
class Replayed:
    """What a replay did."""

    reader: BagReader           # the bag read (message_count, complete)
    processor: Processor | Board  # the node's state after the last input (rejected counts)
    inputs: int                 # input messages fed
    readings: list              # the reading of every output (a board's: its BoardSample)
    wall_s: float               # wall time of the replay
    duration_s: float           # stamps of the last input minus the first
    check: Check = field(default_factory=Check)  # filled when asked to compare


def replay(bag: Path, warn: Callable[[str], None], out_mcap: Path | None = None,
           compare: bool = False, progress: Callable[[float], None] | None = None,
           recorded_by: str = 'gyro-sim replay') -> Replayed:
    """
    Replay ``bag``; write ``out_mcap`` (inputs and outputs) and compare if asked.

    :raises BagError: for a bag that is no gyro_sim recording or has an unusable node topic
    """
    start = time.perf_counter()
    reader = BagReader(bag, warn)
    node = writer = None
    check = Check()
    replayed = topics.REPLAYED_TOPICS
    readings: list[Reading | BoardSample] = []
    skipped: set[str] = set()
    inputs = 0
    first_ns = last_ns = None
    batch: list[BagMessage] = []  # inputs read, waiting for the model
    try:
        position = None
        for message in reader.messages():
            if progress is not None and reader.position != position:  # a new chunk
                position = reader.position
                progress(position / max(reader.size, 1))
            # an assembly's part outputs are under /gyro/<name>/: set up at them too
            if node is None and (message.topic in replayed
                                 or message.topic.startswith('/gyro/')):
                if message.topic in replayed:  # its type before the metadata: the node's
                    check_message(reader, message, replayed)
                config, params, initial = recording.recorded_setup(reader)
                node = (Board if isinstance(config, Assembly) else Processor)(
                    config, params, initial, cdr=True)
                replayed = {**dict(topics.NODE_INPUTS.values()), **_output_topics(node)}
                check = Check(quantities(_output_topics(node)))
                if out_mcap is not None:
                    writer = recording.open_recording(out_mcap, config, params, initial,
                                                      recorded_by,
                                                      dict(topics.NODE_INPUTS.values()))
            if message.topic not in replayed:
                if message.topic not in skipped:
                    skipped.add(message.topic)
                    warn(f'{bag}: skipping topic {message.topic} ({message.type_name}): not '
                         'an input or output of gyro_node')
                continue
            check_message(reader, message, replayed)
            if message.topic not in topics.INPUT_SOURCES:
                if compare:
                    check.add(message.topic, 0, message.publish_time, _output_values(
                        reader, message, message.data, message.type_name == topics.IMU_TYPE))
                continue
            inputs += 1
            first_ns = message.publish_time if first_ns is None else first_ns
            last_ns = message.publish_time
            batch.append(message)
            if len(batch) == BATCH:
                _flush(reader, node, batch, writer, check if compare else None, readings)
        if batch:
            _flush(reader, node, batch, writer, check if compare else None, readings)
    finally:
        if writer is not None:
            writer.close()
    if node is None:
        raise BagError(f'{bag}: no gyro_node input or output to replay')
    duration = (last_ns - first_ns) * 1e-9 if first_ns is not None else 0.0
    return Replayed(reader, node, inputs, readings, time.perf_counter() - start, duration,
                    check)
