"""
Read an MCAP recording record by record, recovering what a damaged file still holds (no ROS).

:class:`BagReader` walks the file front to back with its own record loop, so that each
record is read whole or not at all: a record claiming more bytes than the file has left ends
the walk as a truncation (the file of a killed recorder), a chunk whose data does not
decompress or fails its CRC is skipped with a warning, and the walk always advances, so a
damaged file can neither loop nor make it allocate more than the file's size. Warnings and
the recovery report go to a callback, each one line naming the file; a file that is not
MCAP at all raises :class:`BagError`.
"""

from collections.abc import Callable, Iterator
from dataclasses import dataclass
import io
import os
from pathlib import Path
import struct

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk
import zstandard

from gyro_sim.errors import GyroSimError

MAGIC = b'\x89MCAP0\r\n'
_RECORD_HEAD = struct.Struct('<BQ')
# What a damaged record raises while parsed or decompressed (lz4 raises RuntimeError).
_CORRUPT = (McapError, ValueError, struct.error, zstandard.ZstdError, RuntimeError)


class BagError(GyroSimError):
    """A recording that cannot be read at all, or whose content replay cannot use."""


@dataclass(frozen=True)
class BagMessage:
    """One message: its topic, schema name (None when the channel has none) and CDR bytes."""

    topic: str
    type_name: str | None
    message_encoding: str
    log_time: int
    publish_time: int
    data: bytes


class BagReader:
    """
    The records of one MCAP file, front to back; see the module docstring.

    Iterate :meth:`messages`; the metadata records read so far are in :attr:`metadata`, and
    after the walk :attr:`complete` says whether the file ended properly.
    """

    def __init__(self, path: Path, warn: Callable[[str], None]) -> None:
        self.path = Path(path)
        self._warn = warn
        try:
            self.size = os.path.getsize(self.path)
        except OSError as error:
            raise BagError(f'{self.path}: cannot read ({error.strerror or error})') from None
        self.position = 0
        self.profile: str | None = None
        self.metadata: dict[str, dict[str, str]] = {}
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.chunks = 0
        self.corrupt_chunks = 0
        self.message_count = 0
        self.complete = False

    def _say(self, text: str) -> None:
        self._warn(f'{self.path}: {text}')

    def messages(self) -> Iterator[BagMessage]:
        """Yield the messages in file order; warn about what is skipped or lost."""
        try:
            stream = open(self.path, 'rb')
        except OSError as error:
            raise BagError(f'{self.path}: cannot read ({error.strerror or error})') from None
        with stream:
            if stream.read(len(MAGIC)) != MAGIC:
                raise BagError(f'{self.path}: not an MCAP file (no MCAP magic at the start)')
            self.position = len(MAGIC)
            yield from self._walk(stream)
        if not self.complete:
            self._say(f'truncated at byte {self.position} of {self.size} (no end of data): '
                      f'recovered {self.message_count} messages from {self.chunks} chunks')

    def _walk(self, stream: io.BufferedReader) -> Iterator[BagMessage]:
        while True:
            head = stream.read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                return
            opcode, length = _RECORD_HEAD.unpack(head)
            if length > self.size - self.position - _RECORD_HEAD.size:
                return  # a record cut off by the end of the file
            body = stream.read(length)
            start, self.position = self.position, self.position + _RECORD_HEAD.size + length
            if opcode in (Opcode.DATA_END, Opcode.FOOTER):
                self.complete = True  # the summary that may follow repeats the data section
                return
            try:
                records = self._records(opcode, body)
            except _CORRUPT as error:
                if opcode != Opcode.CHUNK:
                    self._say(f'corrupt record at byte {start} ({error or type(error).__name__});'
                              ' stopped reading there')
                    return
                self.corrupt_chunks += 1
                self._say(f'corrupt chunk at byte {start} ({error or type(error).__name__}); '
                          'its messages are skipped')
                continue
            for record in records:
                message = self._take(record)
                if message is not None:
                    yield message

    def _records(self, opcode: int, body: bytes) -> list:
        data = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.CHUNK:
            records = breakup_chunk(Chunk.read(data), validate_crc=True)
            self.chunks += 1
            return records
        readers = {Opcode.HEADER: Header.read, Opcode.SCHEMA: Schema.read,
                   Opcode.CHANNEL: Channel.read, Opcode.METADATA: Metadata.read}
        if opcode == Opcode.MESSAGE:
            return [Message.read(data, len(body))]
        if opcode in readers:
            return [readers[opcode](data)]
        return []  # indexes and records of other kinds carry nothing replay needs

    def _take(self, record) -> BagMessage | None:
        if isinstance(record, Header):
            self.profile = record.profile
        elif isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
        elif isinstance(record, Metadata):
            self.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Message):
            channel = self.channels.get(record.channel_id)
            if channel is None:
                raise BagError(f'{self.path}: a message on channel {record.channel_id}, '
                               'which no channel record defines')
            schema = self.schemas.get(channel.schema_id)
            self.message_count += 1
            return BagMessage(topic=channel.topic,
                              type_name=schema.name if schema is not None else None,
                              message_encoding=channel.message_encoding,
                              log_time=record.log_time, publish_time=record.publish_time,
                              data=record.data)
        return None
