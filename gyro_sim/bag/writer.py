"""
Write recordings in rosbag2's MCAP layout with the ``mcap`` library and rclpy's serialization.

Profile ``ros2``; one schema per message type (encoding ``ros2msg``, rosbag2's concatenated
definition, :mod:`gyro_sim.bag.schema`); one channel per topic (message encoding ``cdr``,
metadata ``offered_qos_profiles`` in rosbag2's version-9 YAML). Messages go into zstd
chunks of about ``chunk_size`` bytes; the file gets every finished chunk at once (no user-space
buffer), so a process killed mid-recording leaves every finished chunk readable.
"""

from pathlib import Path
from types import TracebackType
from typing import Any

from mcap.writer import CompressionType, Writer
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
import yaml

from gyro_sim import __version__
from gyro_sim.bag.schema import message_definition, SCHEMA_ENCODING

PROFILE = 'ros2'
MESSAGE_ENCODING = 'cdr'
CHUNK_SIZE = 256 * 1024  # bytes of uncompressed messages per chunk
# RMW_DURATION_INFINITE as rosbag2 records a publisher that sets no deadline, lifespan or lease.
INFINITE = {'sec': 9223372036, 'nsec': 854775807}


def offered_qos_yaml(qos: QoSProfile) -> str:
    """Return the ``offered_qos_profiles`` channel metadata of one publisher with ``qos``."""
    profile = {
        'history': qos.history.name.lower(),
        'depth': qos.depth,
        'reliability': qos.reliability.name.lower(),
        'durability': qos.durability.name.lower(),
        'deadline': dict(INFINITE),
        'lifespan': dict(INFINITE),
        'liveliness': qos.liveliness.name.lower(),
        'liveliness_lease_duration': dict(INFINITE),
        'avoid_ros_namespace_conventions': False,
    }
    return yaml.safe_dump([profile], sort_keys=False, default_flow_style=False)


class _Unbuffered:
    """A file written straight to the OS, so that a kill loses nothing already written."""

    def __init__(self, path: Path) -> None:
        self._raw = open(path, 'wb', buffering=0)

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            view = view[self._raw.write(view):]
        return len(data)

    def tell(self) -> int:
        return self._raw.tell()

    def close(self) -> None:
        self._raw.close()


class BagWriter:
    """
    An MCAP recording being written; use it as a context manager or call :meth:`close`.

    Register each topic with :meth:`add_topic`, then :meth:`write` messages (rclpy message
    objects) or :meth:`write_serialized` CDR bytes. Times are integer nanoseconds.
    """

    def __init__(self, path: Path, chunk_size: int = CHUNK_SIZE) -> None:
        self.path = Path(path)
        self._file = _Unbuffered(self.path)
        self._mcap = Writer(self._file, chunk_size=chunk_size,
                            compression=CompressionType.ZSTD)
        self._mcap.start(profile=PROFILE, library=f'gyro_sim {__version__}')
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.message_count = 0
        self._closed = False

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record (string keys and values); before the first message."""
        self._mcap.add_metadata(name, data)

    def add_topic(self, topic: str, type_name: str, qos: QoSProfile) -> None:
        """
        Register ``topic`` with its message type (``pkg/msg/Type``) and offered QoS.

        :raises GyroSimError: when the type's definition is not installed
        """
        if type_name not in self._schemas:
            self._schemas[type_name] = self._mcap.register_schema(
                name=type_name, encoding=SCHEMA_ENCODING,
                data=message_definition(type_name).encode())
        self._channels[topic] = self._mcap.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': offered_qos_yaml(qos)})

    def write_serialized(self, topic: str, data: bytes, log_time: int,
                         publish_time: int) -> None:
        """Write CDR bytes on a registered topic: log time = receive, publish = header stamp."""
        self._mcap.add_message(channel_id=self._channels[topic], log_time=log_time, data=data,
                               publish_time=publish_time, sequence=self.message_count)
        self.message_count += 1

    def write(self, topic: str, msg: Any, log_time: int, publish_time: int) -> None:
        """Serialize ``msg`` (an rclpy message) and write it on ``topic``."""
        self.write_serialized(topic, serialize_message(msg), log_time, publish_time)

    def close(self) -> None:
        """Write the last chunk, the indexes and the footer; close the file."""
        if not self._closed:
            self._closed = True
            try:
                self._mcap.finish()
            finally:
                self._file.close()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()
