"""The MCAP file around the run-log messages, written a chunk at a time.

:class:`mcap.writer.Writer` takes one message per call and spends about 6 us of Python on
each (a ``Message`` object, statistics, the chunk builder's index); a run log has five
messages per control period, which made logging cost more than the physics
(``benchmarks/bench_log_encoding.py``). This module writes the same file layout from the
``mcap`` package's own record types, but takes the messages of a whole chunk at once, already
serialized as MCAP Message records by the caller (:mod:`quad_vtol.log.writer` builds them
with numpy, a block of control periods at a time):

    magic, Header, Schema and Channel records, Metadata,
    Chunk + its MessageIndex records, ..., DataEnd,
    summary: Schema, Channel, Statistics, ChunkIndex, MetadataIndex groups, SummaryOffsets,
    Footer, magic

which is what ``mcap.writer.Writer`` writes (schemas and channels sit in the data section
instead of inside the first chunk; both are valid MCAP and every reader takes either).
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from collections.abc import Mapping
from typing import IO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import LIBRARY_IDENTIFIER, MCAP0_MAGIC

try:
    import lz4.frame as _lz4
except ImportError:  # optional, as in mcap itself
    _lz4 = None

#: Bytes before the data of a Message record: opcode, record length, channel id,
#: sequence, log time, publish time.
MESSAGE_HEADER = struct.Struct("<BQHIQQ")
#: The record length counts everything after opcode and length.
MESSAGE_FIXED_LENGTH = MESSAGE_HEADER.size - 9

#: zstd level of the chunks. Measured on a Case 2 log (21.3 MB of records): level 1 takes
#: 84 ms and gives 10.9 MB, level 3 (zstd's default) 129 ms and 10.4 MB.
ZSTD_LEVEL = 1

_MESSAGE_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


def message_record(channel_id: int, t_ns: int, data: bytes) -> bytes:
    """One serialized MCAP Message record (log_time = publish_time = t_ns, sequence 0)."""
    return MESSAGE_HEADER.pack(Opcode.MESSAGE, MESSAGE_FIXED_LENGTH + len(data), channel_id,
                               0, t_ns, t_ns) + data


class McapContainer:
    """Writes an MCAP file whose messages arrive a chunk at a time.

    Args:
        stream: A binary stream positioned at its start (``tell`` must work).
        compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
    """

    def __init__(self, stream: IO[bytes], compression: str = "zstd") -> None:
        if compression == "lz4" and _lz4 is None:
            raise ValueError("lz4 compression needs the lz4 package")
        self._stream = stream
        self._compression = "" if compression == "none" else compression
        self._zstd = (zstandard.ZstdCompressor(level=ZSTD_LEVEL) if compression == "zstd"
                      else None)
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: defaultdict[int, int] = defaultdict(int)
        self._message_count = 0
        self._start_time: int | None = None
        self._end_time = 0
        stream.write(MCAP0_MAGIC)
        self._write(Header(profile="", library=LIBRARY_IDENTIFIER))

    def _write(self, record: object) -> int:
        """Serialize one record to the stream; returns its length in bytes."""
        builder = RecordBuilder()
        record.write(builder)  # type: ignore[attr-defined]
        data = builder.end()
        self._stream.write(data)
        return len(data)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema; returns its id (1, 2, ...)."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._write(schema)
        return schema.id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        """Register a channel; returns its id (1, 2, ...)."""
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata={})
        self._channels.append(channel)
        self._write(channel)
        return channel.id

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """A Metadata record (indexed in the summary)."""
        offset = self._stream.tell()
        length = self._write(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def add_chunk(self, records: bytes, index: Mapping[int, tuple[np.ndarray, np.ndarray]]
                  ) -> None:
        """Write one Chunk of serialized Message records and its MessageIndex records.

        Args:
            records: The Message records (see :func:`message_record`), concatenated.
            index: channel id -> (log times [ns], offsets of the records within
                ``records``), both uint64 arrays, in record order.
        """
        if not records:
            return
        times = [t for t, _ in index.values() if len(t)]
        start, end = int(min(t.min() for t in times)), int(max(t.max() for t in times))
        if self._compression == "zstd":
            data = self._zstd.compress(records)
        elif self._compression == "lz4":
            data = _lz4.compress(records)
        else:
            data = records
        chunk = Chunk(compression=self._compression, data=data, message_start_time=start,
                      message_end_time=end, uncompressed_crc=zlib.crc32(records),
                      uncompressed_size=len(records))
        chunk_start = self._stream.tell()
        chunk_length = self._write(chunk)
        offsets: dict[int, int] = {}
        position = chunk_start + chunk_length
        pieces = []
        for channel_id, (log_times, record_offsets) in index.items():
            if not len(log_times):
                continue
            entries = np.empty(len(log_times), _MESSAGE_INDEX_ENTRY)
            entries["log_time"] = log_times
            entries["offset"] = record_offsets
            body = entries.tobytes()
            piece = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id,
                                len(body)) + body
            offsets[channel_id] = position
            position += len(piece)
            pieces.append(piece)
            self._counts[channel_id] += len(log_times)
            self._message_count += len(log_times)
        self._stream.write(b"".join(pieces))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=chunk_length, message_index_offsets=offsets,
            message_index_length=position - chunk_start - chunk_length,
            compression=self._compression, compressed_size=len(data),
            uncompressed_size=len(records)))
        self._start_time = start if self._start_time is None else min(self._start_time, start)
        self._end_time = max(self._end_time, end)

    def finish(self) -> None:
        """DataEnd, the summary section, the Footer and the closing magic (as
        ``mcap.writer.Writer.finish``); the stream is left open."""
        self._write(DataEnd(data_section_crc=0))
        summary_start = self._stream.tell()
        builder = RecordBuilder()
        groups: list[SummaryOffset] = []

        def group(opcode: int, records: list) -> None:
            begin = builder.count
            for record in records:
                record.write(builder)
            groups.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                        group_length=builder.count - begin))

        stats = Statistics(
            message_count=self._message_count, schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0,
            metadata_count=len(self._metadata_indexes), chunk_count=len(self._chunk_indexes),
            message_start_time=self._start_time or 0, message_end_time=self._end_time,
            channel_message_counts=dict(self._counts))
        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in groups:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start,
                                     summary_offset_start), crc)
        self._stream.write(summary)
        self._write(Footer(summary_start=summary_start,
                           summary_offset_start=summary_offset_start, summary_crc=crc))
        self._stream.write(MCAP0_MAGIC)
