"""
A recording of the node: the metadata that lets it re-run, its topics, its outputs.

:func:`open_recording` starts an MCAP file in rosbag2's layout with the records
``gyro_sim/parameters`` and ``gyro_sim/config``; :func:`recorded_setup` reads them back;
:func:`write_outputs` writes the outputs of one reading; :func:`feed_samples` gives a
:class:`~gyro_sim.ros.processor.Processor` (or an assembly's
:class:`~gyro_sim.ros.board.Board`) samples as Imu inputs (and, with a temperature
history, Temperature inputs) and returns what it publishes, recording both if asked (what
``gyro-sim simulate`` runs, to a CSV or a recording); :class:`Recorder` is the live node's
recording, which stops, rather than the node, when the disk is full. The MCAP I/O itself is
:mod:`gyro_sim.bag`.
"""

from __future__ import annotations

from collections.abc import Callable
import json
from typing import Any, TYPE_CHECKING

import numpy as np
import yaml

from gyro_sim import __version__
from gyro_sim.bag import topics
from gyro_sim.errors import ConfigError
from gyro_sim.model.assembly import Assembly, assembly_from_dict
from gyro_sim.model.emulator import Readings
from gyro_sim.model.params import Config, config_from_dict
from gyro_sim.ros import parameters
from gyro_sim.ros.board import Board, BoardPublished, BoardReadings
from gyro_sim.ros.processor import as_readings, Processor, Published, stack

if TYPE_CHECKING:  # rclpy, the messages and the MCAP I/O load where a message or file is made
    from sensor_msgs.msg import Imu, Temperature

    from gyro_sim.bag.reader import BagReader
    from gyro_sim.bag.writer import BagWriter

INPUT_FRAME = 'base_link'  # frame_id of the substrate inputs offline recordings write


def device_defaults(device: Config | Assembly) -> Config:
    """
    Return the configuration the node parameters of ``FROM_CONFIG`` default to.

    An assembly's: its first part's temperature (the board has one), noise seed 0 (each
    part's seed is its own, in the assembly).
    """
    if isinstance(device, Config):
        return device
    return device.parts[0].config.with_seed(0)


def default_parameters(config: Config | Assembly | None = None) -> dict[str, Any]:
    """Return the node's parameters that decide its outputs, at their defaults (``config``'s)."""
    params = {name: parameters.SPECS[name][0] for name in parameters.RECORDED}
    if config is not None:
        params.update(parameters.config_defaults(device_defaults(config)))
    return params


def output_topics(device: Config | Assembly) -> dict[str, str]:
    """Return the outputs of a part or of an assembly as recorded: topic -> type, in order."""
    if isinstance(device, Config):
        return topics.OUTPUT_TOPICS
    return topics.board_output_topics([part.name for part in device.parts])


def open_recording(path, config: Config | Assembly, params: dict[str, Any],
                   initial: np.ndarray, recorded_by: str,
                   input_topics: dict[str, str] = topics.INPUT_TOPICS) -> BagWriter:
    """
    Start a recording: the metadata records that let it re-run, and the node's topics.

    Record ``gyro_sim/parameters`` holds each node parameter of ``parameters.RECORDED``
    (``record`` itself is not) as JSON; ``gyro_sim/config``
    the configuration as YAML (``config``; an assembly's as ``assembly``, its parts'
    configurations inline), its ``source``, the ``initial`` state (JSON),
    the gyro_sim version and ``recorded_by``.

    :param path: the ``.mcap`` file to write
    :param config: the configuration simulated (drive included), or the assembly
    :param params: the node's parameters
    :param initial: the SI initial state (alpha, alpha_rate, beta, beta_rate, z, z_rate)
    :param recorded_by: what made the recording (e.g. the command line)
    :param input_topics: the input topics to register (topic -> type)
    :returns: the open writer
    """
    from rclpy.qos import qos_profile_sensor_data

    from gyro_sim.bag.writer import BagWriter
    from gyro_sim.ros import conversions
    writer = BagWriter(path)
    try:
        writer.add_metadata(topics.PARAMETERS_RECORD, {
            name: json.dumps(params[name]) for name in parameters.RECORDED})
        writer.add_metadata(topics.CONFIG_RECORD, {
            'config' if isinstance(config, Config) else 'assembly':
                yaml.safe_dump(config.to_dict(), sort_keys=False),
            'source': config.source,
            'initial': json.dumps([float(x) for x in initial]),
            'gyro_sim_version': __version__,
            'recorded_by': recorded_by,
        })
        for topic, type_name in input_topics.items():
            writer.add_topic(topic, type_name, qos_profile_sensor_data)
        for topic, type_name in output_topics(config).items():
            writer.add_topic(topic, type_name, conversions.OUTPUT_QOS)
    except BaseException:
        writer.close()
        raise
    return writer


def write_outputs(writer: BagWriter, outputs: tuple, log_time: int, stamp: int,
                  output_names: dict[str, str] = topics.OUTPUT_TOPICS) -> None:
    """
    Write the outputs of one reading (messages or CDR), published at their ``stamp``.

    ``output_names``: their topics, in order (an assembly's: :func:`output_topics`).
    """
    for topic, msg in zip(output_names, outputs):
        writer.write(topic, msg, log_time, stamp)


def recorded_setup(reader: BagReader) -> tuple[Config | Assembly, dict[str, Any], np.ndarray]:
    """
    Return the configuration (or assembly), node parameters and SI initial state recorded.

    Call it once the reader has passed the metadata records (after the first message).

    :raises BagError: when a record is missing or unusable
    """
    from gyro_sim.bag.reader import BagError
    meta = reader.metadata
    for name in (topics.CONFIG_RECORD, topics.PARAMETERS_RECORD):
        if name not in meta:
            raise BagError(f'{reader.path}: no {name} metadata record before the first message'
                           ' (not a gyro_sim recording, or its start is damaged)')
    try:
        record = meta[topics.CONFIG_RECORD]
        source = f'{reader.path} ({record.get("source", "recorded")})'
        config = (assembly_from_dict(yaml.safe_load(record['assembly']), source)
                  if 'assembly' in record else
                  config_from_dict(yaml.safe_load(record['config']), source=source))
        initial = np.array(json.loads(record['initial']), dtype=float)
        params = {k: json.loads(v) for k, v in meta[topics.PARAMETERS_RECORD].items()}
        defaults = default_parameters(config)
        for name in parameters.ADDED_LATER:
            params.setdefault(name, defaults[name])
    except (KeyError, ValueError, TypeError, yaml.YAMLError, ConfigError) as error:
        reason = ' '.join(str(error).split())  # yaml's errors span lines: one line here
        raise BagError(f'{reader.path}: unusable gyro_sim metadata ({reason})') from None
    missing = sorted(set(default_parameters()) - set(params))
    if missing or initial.shape != (6,):
        raise BagError(f'{reader.path}: gyro_sim metadata lacks '
                       + (f'parameters {", ".join(missing)}' if missing else 'the initial state'))
    return config, params, initial


def input_message(t_ns: int, w: np.ndarray, f: np.ndarray, frame_id: str = INPUT_FRAME) -> Imu:
    """Return the substrate Imu input at ``t_ns``: rate and specific force, no orientation."""
    from sensor_msgs.msg import Imu

    from gyro_sim.ros import conversions
    msg = Imu()
    conversions.ns_to_stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.orientation_covariance[0] = -1.0
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, w)
    (msg.linear_acceleration.x, msg.linear_acceleration.y,
     msg.linear_acceleration.z) = map(float, f)
    return msg


def temperature_message(t_ns: int, temperature_c: float,
                        frame_id: str = INPUT_FRAME) -> Temperature:
    """Return the substrate Temperature input at ``t_ns`` (deg C, variance unknown)."""
    from sensor_msgs.msg import Temperature

    from gyro_sim.ros import conversions
    msg = Temperature()
    conversions.ns_to_stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.temperature = float(temperature_c)
    return msg


#: Inputs :func:`feed_samples` gives the node at once (the model in batches between them).
FEED_BATCH = 4096


def feed_samples(node: Processor | Board, times_ns: np.ndarray, rates: np.ndarray,
                 forces: np.ndarray, temperatures: np.ndarray | None = None,
                 writer: BagWriter | None = None,
                 progress: Callable[[float], None] | None = None) -> Readings | BoardReadings:
    """
    Give the node samples as Imu inputs received at their stamps; return what it publishes.

    What ``gyro-sim simulate`` runs, to a CSV or (``writer``) a recording: the inputs
    through :meth:`Processor.process_samples` in batches, a Temperature input before each
    Imu input whose temperature differs from the last one the node had. With ``writer``,
    each input message and then its outputs (the node's CDR: ``cdr=True``) are written at
    its stamp, in the order the node would receive and publish them.

    :param times_ns: the input stamps (integer ns, increasing)
    :param rates: (n, 3) rad/s, input frame
    :param forces: (n, 3) m/s^2, input frame
    :param temperatures: (n,) deg C or None
    :param writer: the recording to write, None for none
    :param progress: called with the fraction done
    :returns: the readings of the published outputs, in order (a board's: BoardReadings)
    """
    n = len(times_ns)
    pieces = []
    start = 0
    while start < n:
        stop = min(start + FEED_BATCH, n)
        heat = None
        if temperatures is not None:  # a temperature change starts a batch of its own
            if temperatures[start] != node.temperature_c:
                heat = temperature_message(int(times_ns[start]), temperatures[start])
                node.process('temperature', heat, int(times_ns[start]))
            moves = np.flatnonzero(temperatures[start + 1:stop] != temperatures[start])
            stop = start + 1 + int(moves[0]) if moves.size else stop
        published = node.process_samples(times_ns[start:stop], rates[start:stop],
                                         forces[start:stop], INPUT_FRAME)
        if writer is not None:
            _write_samples(writer, heat, times_ns[start:stop], rates[start:stop],
                           forces[start:stop], published,
                           node.output_topics if isinstance(node, Board)
                           else topics.OUTPUT_TOPICS)
        pieces.append(published.readings)
        start = stop
        if progress is not None:
            progress(start / n)
    if isinstance(node, Board):
        return node.stack(pieces)
    return stack(pieces) if pieces else as_readings([])


def _write_samples(writer: BagWriter, heat: Temperature | None, times_ns: np.ndarray,
                   rates: np.ndarray, forces: np.ndarray, published: Published | BoardPublished,
                   output_names: dict[str, str]) -> None:
    """Write a batch of :func:`feed_samples`: its Temperature input, each input, its outputs."""
    if heat is not None:
        t_ns = int(times_ns[0])
        writer.write(topics.INPUT_TEMPERATURE, heat, t_ns, t_ns)
    outputs: dict[int, list] = {}  # the input each output is published at (several: the stage)
    for k, stamp, out in zip(published.index.tolist(), published.t_ns.tolist(),
                             published.outputs):
        outputs.setdefault(k, []).append((stamp, out))
    for k, t_ns in enumerate(times_ns.tolist()):
        writer.write(topics.INPUT_IMU, input_message(t_ns, rates[k], forces[k]), t_ns, t_ns)
        for stamp, out in outputs.get(k, ()):
            write_outputs(writer, out, t_ns, stamp, output_names)


class Recorder:
    """
    The live node's recording: each accepted input and its outputs, until a write fails.

    A write that fails (a full disk, a file size limit, an I/O error: ``OSError``) ends the
    recording, not the node: the file keeps every chunk finished before the failure (it
    replays as a truncated bag), nothing more is written and ``error`` says why.
    """

    def __init__(self, writer: BagWriter,
                 output_names: dict[str, str] = topics.OUTPUT_TOPICS) -> None:
        self.writer = writer
        self.output_names = output_names  # the outputs' topics, in order
        self.error: str | None = None

    def record(self, topic: str, msg: Any, published: list[tuple[int, tuple]], log_time: int,
               stamp: int) -> str | None:
        """
        Write an input (and its outputs, if any); return the error if this write failed.

        :param topic: the input's topic
        :param msg: the input message as received, or its CDR
        :param published: ``(stamp, outputs)`` of each output it published (``Step.published``:
            none when decimated, several with the output stage), the messages or CDR
        :param log_time: the receive time (ns)
        :param stamp: the input's time (ns)
        """
        if self.error is not None:
            return None
        try:
            self.writer.write(topic, msg, log_time, stamp)
            for out_stamp, outputs in published:
                write_outputs(self.writer, outputs, log_time, out_stamp, self.output_names)
        except OSError as error:
            self.error = (f'recording to {self.writer.path} stopped after '
                          f'{self.writer.message_count} messages: {error.strerror or error}')
            self.writer.abandon()
            return self.error
        return None

    def close(self) -> str:
        """Finish the recording (unless it stopped already); return what it recorded."""
        if self.error is None:
            try:
                self.writer.close()
            except OSError as error:
                self.error = (f'recording to {self.writer.path} could not be finished: '
                              f'{error.strerror or error}')
                self.writer.abandon()
        return self.error or (f'recorded {self.writer.message_count} messages to '
                              f'{self.writer.path}')
