"""
The topics of ``gyro_node`` and of its recordings: the one place their names are written.

The node uses the relative names (``NODE_*``: a namespace or a remapping applies to them);
a recording holds them resolved in the root namespace, as rosbag2 records them
(:func:`resolved`). ``/diagnostics`` is not recorded: it reports wall-clock latencies, not the
model. Main names: ``INPUT_TOPICS``/``OUTPUT_TOPICS`` (topic -> type), ``NODE_INPUTS``
(source -> topic, type), the metadata record names.
"""

IMU_TYPE = 'sensor_msgs/msg/Imu'
VECTOR3_STAMPED_TYPE = 'geometry_msgs/msg/Vector3Stamped'
TWIST_TYPE = 'geometry_msgs/msg/Twist'
TWIST_STAMPED_TYPE = 'geometry_msgs/msg/TwistStamped'
TEMPERATURE_TYPE = 'sensor_msgs/msg/Temperature'

#: The node's input topics by source name (``Processor.process``), relative.
NODE_INPUT_NAMES: dict[str, str] = {
    'imu': 'substrate/imu',
    'twist': 'substrate/twist',
    'twist_stamped': 'substrate/twist_stamped',
    'temperature': 'substrate/temperature',
}
#: The node's outputs in the order of ``OutputMessages.fill``, relative.
NODE_OUTPUT_NAMES: tuple[str, ...] = ('gyro/imu', 'gyro/tilt', 'gyro/quadrature',
                                      'gyro/rate_error')
DIAGNOSTICS = '/diagnostics'


def part_output_names(name: str) -> tuple[str, ...]:
    """Return the outputs of an assembly's part ``name``: the node's, under ``gyro/<name>/``."""
    return tuple(output.replace('gyro/', f'gyro/{name}/', 1) for output in NODE_OUTPUT_NAMES)


def board_output_names(part_names: list[str]) -> tuple[str, ...]:
    """Return an assembly's outputs, relative: the board's ``gyro/imu``, then each part's."""
    return (NODE_OUTPUT_NAMES[0], *(topic for name in part_names
                                    for topic in part_output_names(name)))


def resolved(name: str) -> str:
    """Return a relative topic name resolved in the root namespace, as recorded."""
    return '/' + name


INPUT_IMU = resolved(NODE_INPUT_NAMES['imu'])
INPUT_TEMPERATURE = resolved(NODE_INPUT_NAMES['temperature'])
OUTPUT_GYRO_IMU, OUTPUT_TILT, OUTPUT_QUADRATURE, OUTPUT_RATE_ERROR = map(resolved,
                                                                        NODE_OUTPUT_NAMES)
#: Inputs offline recordings (``gyro-sim simulate --out``) write: topic -> message type.
INPUT_TOPICS: dict[str, str] = {INPUT_IMU: IMU_TYPE}
#: Outputs in the order of ``OutputMessages.fill``: topic -> message type.
OUTPUT_TOPICS: dict[str, str] = {
    OUTPUT_GYRO_IMU: IMU_TYPE,
    OUTPUT_TILT: VECTOR3_STAMPED_TYPE,
    OUTPUT_QUADRATURE: VECTOR3_STAMPED_TYPE,
    OUTPUT_RATE_ERROR: VECTOR3_STAMPED_TYPE,
}
ALL_TOPICS: dict[str, str] = {**INPUT_TOPICS, **OUTPUT_TOPICS}


def board_output_topics(part_names: list[str]) -> dict[str, str]:
    """Return an assembly's outputs as recorded, in the order of its outputs: topic -> type."""
    kinds = [IMU_TYPE] + list(OUTPUT_TOPICS.values()) * len(part_names)
    return dict(zip(map(resolved, board_output_names(part_names)), kinds))

#: The inputs of an offline recording whose scenario has a temperature table.
TEMPERATURE_INPUT_TOPICS: dict[str, str] = {**INPUT_TOPICS, INPUT_TEMPERATURE: TEMPERATURE_TYPE}
#: Every input ``gyro_node`` records and replay re-runs, by source name: (topic, type).
NODE_INPUTS: dict[str, tuple[str, str]] = {
    'imu': (INPUT_IMU, IMU_TYPE),
    'twist': (resolved(NODE_INPUT_NAMES['twist']), TWIST_TYPE),
    'twist_stamped': (resolved(NODE_INPUT_NAMES['twist_stamped']), TWIST_STAMPED_TYPE),
    'temperature': (INPUT_TEMPERATURE, TEMPERATURE_TYPE),
}

#: Topic -> source name (``Processor.process``) of every input replay re-runs.
INPUT_SOURCES: dict[str, str] = {topic: source for source, (topic, _) in NODE_INPUTS.items()}
#: Topic -> type of everything replay reads.
REPLAYED_TOPICS: dict[str, str] = {**dict(NODE_INPUTS.values()), **OUTPUT_TOPICS}

#: Names of the MCAP metadata records a recording carries.
PARAMETERS_RECORD = 'gyro_sim/parameters'
CONFIG_RECORD = 'gyro_sim/config'
