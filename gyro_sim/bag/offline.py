"""
What ``gyro_node`` does with each input message, without ROS transport: the offline node.

:class:`OfflineNode` applies the node's rules to its inputs in the order
given (the rejections, the mounting, the time origin at the first accepted stamp, the output
decimation, the covariances) and returns the output messages the node would publish, built
by the node's own conversions. ``gyro-sim simulate --out run.mcap`` and ``gyro-sim replay``
both run it, which is why a replay of a recording made with the same configuration
reproduces the recorded outputs bit for bit.
"""

from collections import Counter
from collections.abc import Callable
import json
import math
from typing import Any, NamedTuple

import numpy as np
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu
import yaml

from gyro_sim import __version__
from gyro_sim.bag import topics
from gyro_sim.bag.reader import BagError, BagReader
from gyro_sim.bag.writer import BagWriter
from gyro_sim.errors import ConfigError
from gyro_sim.model.emulator import Emulator, Reading
from gyro_sim.model.params import Config, config_from_dict
from gyro_sim.ros import conversions, parameters

INPUT_FRAME = 'base_link'  # frame_id of the substrate inputs offline recordings write


def default_parameters() -> dict[str, Any]:
    """Return the node's parameters that decide its outputs, at their defaults."""
    return {name: parameters.SPECS[name][0] for name in parameters.RECORDED}


class Step(NamedTuple):
    """What one input message did: rejected (``reason``) or accepted (``reading``)."""

    reason: str | None          # why it was rejected, None if accepted
    t_ns: int                   # its time: header stamp, or receive time for plain Twist
    gap_s: float | None         # time since the previous accepted input, None for the first
    reading: Reading | None     # the sensor reading, None if rejected
    outputs: tuple | None       # (imu, tilt, quadrature, rate_error), None if rejected or
                                # decimated; refilled on the next call: use them first


class OfflineNode:
    """The node's processing of its inputs; see the module docstring."""

    def __init__(self, config: Config, params: dict[str, Any],
                 initial: np.ndarray | None = None) -> None:
        self.emulator = Emulator(config, params['model'],
                                 rate_range=params['rate_range'] or math.inf, initial=initial)
        self.apply(params)
        self._messages = conversions.OutputMessages()
        self._t0_ns: int | None = None
        self._last_ns: int | None = None
        self._last_out_ns: int | None = None
        self.rejected: Counter[str] = Counter()
        self.last_reading: Reading | None = None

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
        Apply the node's rules to one input of ``source`` (``imu``, ``twist_stamped``, ``twist``).

        Rejected: non-finite or absurd values, an empty frame_id, a time that does not
        increase; the state is then unchanged. Plain Twist has no stamp: ``received_ns`` is
        its time.
        """
        frame_id = None
        if source == 'imu':
            t_ns, w, f = conversions.imu_input(msg)
            reason = conversions.input_problem(w, f, conversions.MAX_INPUT_FORCE)
            frame_id = msg.header.frame_id
        else:
            if source == 'twist_stamped':
                t_ns, w, v = conversions.twist_stamped_input(msg)
                frame_id = msg.header.frame_id
            else:
                (w, v), t_ns = conversions.twist_input(msg), received_ns
            reason = conversions.input_problem(w, v, conversions.MAX_INPUT_SPEED)
        if reason is None and frame_id == '':
            reason = 'empty frame_id'
        if reason is None and self._last_ns is not None and t_ns <= self._last_ns:
            reason = 'stamp not increasing'
        if reason:
            self.rejected[reason] += 1
            return Step(reason, t_ns, None, None, None)
        if source != 'imu':
            f = self.mounting.twist_force(t_ns, w, v)
        w_e, f_e = self.mounting.to_sensor(t_ns, w, f)
        if self._t0_ns is None:
            self._t0_ns = t_ns
        reading = self.emulator.update((t_ns - self._t0_ns) * 1e-9, w_e, f_e)
        gap = None if self._last_ns is None else (t_ns - self._last_ns) * 1e-9
        self._last_ns = t_ns
        self.last_reading = reading
        if (self._out_period_ns and self._last_out_ns is not None
                and t_ns - self._last_out_ns < self._out_period_ns):
            return Step(None, t_ns, gap, reading, None)
        self._last_out_ns = t_ns
        outputs = self._messages.fill(reading, t_ns, self.params['frame_id'],
                                      conversions.rate_variance(self.params['rate_stddev'],
                                                                reading))
        return Step(None, t_ns, gap, reading, outputs)

    def imu(self, msg: Imu) -> tuple | None:
        """Process one Imu input; return its output messages, None if rejected or decimated."""
        return self.process('imu', msg, 0).outputs


def open_recording(path, config: Config, params: dict[str, Any], initial: np.ndarray,
                   recorded_by: str,
                   input_topics: dict[str, str] = topics.INPUT_TOPICS) -> BagWriter:
    """
    Start a recording: the metadata records that let it re-run, and the node's topics.

    Record ``gyro_sim/parameters`` holds each node parameter of ``parameters.RECORDED``
    (``record`` itself is not) as JSON; ``gyro_sim/config``
    the configuration as YAML (``config``), its ``source``, the ``initial`` state (JSON),
    the gyro_sim version and ``recorded_by``.

    :param path: the ``.mcap`` file to write
    :param config: the configuration simulated (drive included)
    :param params: the node's parameters
    :param initial: the SI initial state (alpha, alpha_rate, beta, beta_rate, z, z_rate)
    :param recorded_by: what made the recording (e.g. the command line)
    :param input_topics: the input topics to register (topic -> type)
    :returns: the open writer
    """
    writer = BagWriter(path)
    try:
        writer.add_metadata(topics.PARAMETERS_RECORD, {
            name: json.dumps(params[name]) for name in parameters.RECORDED})
        writer.add_metadata(topics.CONFIG_RECORD, {
            'config': yaml.safe_dump(config.to_dict(), sort_keys=False),
            'source': config.source,
            'initial': json.dumps([float(x) for x in initial]),
            'gyro_sim_version': __version__,
            'recorded_by': recorded_by,
        })
        for topic, type_name in input_topics.items():
            writer.add_topic(topic, type_name, qos_profile_sensor_data)
        for topic, type_name in topics.OUTPUT_TOPICS.items():
            writer.add_topic(topic, type_name, conversions.OUTPUT_QOS)
    except BaseException:
        writer.close()
        raise
    return writer


def write_outputs(writer: BagWriter, outputs: tuple, log_time: int) -> None:
    """Write the four output messages of one reading, published at their header stamp."""
    stamp = conversions.stamp_to_ns(outputs[0].header.stamp)
    for topic, msg in zip(topics.OUTPUT_TOPICS, outputs):
        writer.write(topic, msg, log_time, stamp)


def recorded_setup(reader: BagReader) -> tuple[Config, dict[str, Any], np.ndarray]:
    """
    Return the configuration, node parameters and SI initial state a recording holds.

    Call it once the reader has passed the metadata records (after the first message).

    :raises BagError: when a record is missing or unusable
    """
    meta = reader.metadata
    for name in (topics.CONFIG_RECORD, topics.PARAMETERS_RECORD):
        if name not in meta:
            raise BagError(f'{reader.path}: no {name} metadata record before the first message'
                           ' (not a gyro_sim recording, or its start is damaged)')
    try:
        record = meta[topics.CONFIG_RECORD]
        config = config_from_dict(yaml.safe_load(record['config']),
                                  source=f'{reader.path} ({record.get("source", "recorded")})')
        initial = np.array(json.loads(record['initial']), dtype=float)
        params = {k: json.loads(v) for k, v in meta[topics.PARAMETERS_RECORD].items()}
    except (KeyError, ValueError, TypeError, yaml.YAMLError, ConfigError) as error:
        raise BagError(f'{reader.path}: unusable gyro_sim metadata ({error})') from None
    missing = sorted(set(default_parameters()) - set(params))
    if missing or initial.shape != (6,):
        raise BagError(f'{reader.path}: gyro_sim metadata lacks '
                       + (f'parameters {", ".join(missing)}' if missing else 'the initial state'))
    return config, params, initial


def input_message(t_ns: int, w: np.ndarray, f: np.ndarray, frame_id: str = INPUT_FRAME) -> Imu:
    """Return the substrate Imu input at ``t_ns``: rate and specific force, no orientation."""
    msg = Imu()
    conversions.ns_to_stamp(t_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    msg.orientation_covariance[0] = -1.0
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, w)
    (msg.linear_acceleration.x, msg.linear_acceleration.y,
     msg.linear_acceleration.z) = map(float, f)
    return msg


def record_samples(writer: BagWriter, node: OfflineNode, times_ns: np.ndarray,
                   rates: np.ndarray, forces: np.ndarray,
                   progress: Callable[[float], None] | None = None) -> list[Reading]:
    """
    Record Imu inputs and the node's outputs for them, received at their stamps.

    :param times_ns: the input stamps (integer ns, increasing)
    :param rates: (n, 3) rad/s, input frame
    :param forces: (n, 3) m/s^2, input frame
    :param progress: called with the fraction done
    :returns: the reading of each accepted input
    """
    readings = []
    n = len(times_ns)
    for k in range(n):
        t_ns = int(times_ns[k])
        msg = input_message(t_ns, rates[k], forces[k])
        writer.write(topics.INPUT_IMU, msg, t_ns, t_ns)
        outputs = node.imu(msg)
        if outputs is not None:
            write_outputs(writer, outputs, t_ns)
            readings.append(node.last_reading)
        if progress is not None and k % 256 == 0:
            progress(k / n)
    return readings
