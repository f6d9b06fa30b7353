"""The concatenated definitions of gyro_sim.bag.schema against rosbags and mcap-ros2-support."""

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.serialization import serialize_message
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from sensor_msgs.msg import Imu

from gyro_sim.bag.schema import DELIMITER, message_definition, msg_text, SCHEMA_ENCODING
from gyro_sim.errors import GyroSimError

JAZZY = get_typestore(Stores.ROS2_JAZZY)


def _sections(definition: str) -> dict[str, str]:
    # The root definition, then 'MSG: pkg/Type' sections, as readers split them.
    root, *rest = definition.split('\n' + DELIMITER)
    sections = {'': root}
    for part in rest:
        head, body = part.split('\n', 1)
        assert head.startswith('MSG: ')
        sections[head[len('MSG: '):]] = body
    return sections


def test_imu_is_its_msg_file_then_dependencies_depth_first_in_sorted_order():
    sections = _sections(message_definition('sensor_msgs/msg/Imu'))
    assert sections[''] == msg_text('sensor_msgs/msg/Imu')
    assert list(sections)[1:] == ['geometry_msgs/Quaternion', 'geometry_msgs/Vector3',
                                  'std_msgs/Header', 'builtin_interfaces/Time']
    assert sections['builtin_interfaces/Time'] == msg_text('builtin_interfaces/msg/Time')


@pytest.mark.parametrize('type_name', ['sensor_msgs/msg/Imu', 'geometry_msgs/msg/Vector3Stamped'])
def test_every_section_parses_to_the_jazzy_field_definitions_rosbags_knows(type_name):
    sections = _sections(message_definition(type_name))
    parsed = get_types_from_msg(sections.pop(''), type_name)
    for name, body in sections.items():
        package, short = name.split('/')
        parsed.update(get_types_from_msg(body, f'{package}/msg/{short}'))
    assert len(parsed) == len(sections) + 1
    for name, fields in parsed.items():
        assert fields == JAZZY.fielddefs[name], name


def test_mcap_ros2_decodes_an_rclpy_message_with_the_definition():
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
    msg.header.frame_id = 'gyro'
    msg.angular_velocity.x, msg.linear_acceleration.z = 1.25, -9.5
    msg.angular_velocity_covariance[8] = 1e6
    schema = Schema(id=1, name='sensor_msgs/msg/Imu', encoding=SCHEMA_ENCODING,
                    data=message_definition('sensor_msgs/msg/Imu').encode())
    decoded = DecoderFactory().decoder_for('cdr', schema)(serialize_message(msg))
    assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (12, 345)
    assert decoded.header.frame_id == 'gyro'
    assert (decoded.angular_velocity.x, decoded.linear_acceleration.z) == (1.25, -9.5)
    assert list(decoded.angular_velocity_covariance) == list(msg.angular_velocity_covariance)


def test_a_type_that_is_not_installed_is_a_one_line_error():
    with pytest.raises(GyroSimError, match='no definition nosuch_msgs/msg/Thing.msg'):
        message_definition('nosuch_msgs/msg/Thing')
    with pytest.raises(GyroSimError, match='not of the form'):
        message_definition('Imu')
