"""The records of an MCAP file in file order, each record's framing checked before it is read.

One sequential pass shared by :func:`~quad_vtol.log.reader.read_log`,
:func:`~quad_vtol.log.inspect.inspect_log` and :func:`~quad_vtol.log.recover.recover_log`.
Unlike :class:`mcap.stream_reader.StreamReader`, it

- stops at the first *impossible* record: opcode 0x00 (reserved, never written; a zero-filled
  file is a run of them) or a length longer than what is left of the file. A 100 MB file of
  zeros behind the magic is refused at byte 8 instead of being read as 11 million empty
  records. Where the caller asks, a file whose first record is not an MCAP Header is not an
  MCAP log (:class:`~quad_vtol.log.errors.LogError`);
- can skip a *damaged chunk* (bad CRC, undecodable compression, broken records inside) whose
  framing is intact and go on with the next record: the chunk's time range, its message count
  (from the MessageIndex records that follow it) and the reason are kept in
  :attr:`RecordScan.damaged`; so too a damaged record outside the chunks (a Metadata, Schema
  or Channel record whose bytes do not parse), whose loss it notes the same way;
- does not parse MessageIndex records (the readers here never use them; they rebuild indexes).

Other exceptions end the pass (:class:`BrokenRecordError`, a truncated record, an unparsable one);
the caller keeps what came before it.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import IO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import breakup_chunk

from .errors import LogError

MCAP_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")

_PARSERS = {
    Opcode.ATTACHMENT: Attachment.read, Opcode.ATTACHMENT_INDEX: AttachmentIndex.read,
    Opcode.CHANNEL: Channel.read, Opcode.CHUNK_INDEX: ChunkIndex.read,
    Opcode.DATA_END: DataEnd.read, Opcode.FOOTER: Footer.read, Opcode.HEADER: Header.read,
    Opcode.METADATA: Metadata.read, Opcode.METADATA_INDEX: MetadataIndex.read,
    Opcode.SCHEMA: Schema.read, Opcode.STATISTICS: Statistics.read,
    Opcode.SUMMARY_OFFSET: SummaryOffset.read,
}


class BrokenRecordError(ValueError):
    """A record that cannot be: the pass ends before it (what came before stands)."""


@dataclass
class DamagedChunk:
    """A chunk that was skipped.

    Attributes:
        offset: where its record starts in the file, bytes.
        start_ns, end_ns: the message log-time range its header gives, ns.
        messages: messages it held, from the MessageIndex records after it (None when the
            file has none).
        reason: why it could not be read (CRC mismatch, decompression error, ...).
    """

    offset: int
    start_ns: int
    end_ns: int
    messages: int | None
    reason: str
    #: What was lost: "chunk", or the record outside the chunks ("Channel record", ...;
    #: no time range), which holds no message (``messages`` 0), or one for a "Message
    #: record" (an MCAP file written without chunks).
    kind: str = "chunk"

    def describe(self) -> str:
        """One line: where the chunk is, what it held and why it was lost."""
        if self.kind != "chunk":
            return f"damaged {self.kind} at byte {self.offset} ({self.reason})"
        count = "an unknown number of" if self.messages is None else str(self.messages)
        return (f"damaged chunk at byte {self.offset}: {count} messages, log time "
                f"{self.start_ns / 1e9:.3f} .. {self.end_ns / 1e9:.3f} s ({self.reason})")


class _Strict:
    """Bytes whose ``read`` raises on a short read, for ReadDataStream."""

    def __init__(self, data: bytes) -> None:
        self._io = BytesIO(data)

    def read(self, n: int) -> bytes:
        data = self._io.read(n)
        if len(data) != n:
            raise BrokenRecordError(f"a field runs past the end of its record ({len(data)} of {n} "
                               "bytes)")
        return data


def parse_record(opcode: int, body: bytes) -> McapRecord | None:
    """The record of ``opcode`` in ``body`` (None for an opcode this reader skips)."""
    stream = ReadDataStream(_Strict(body))  # type: ignore[arg-type]
    if opcode == Opcode.MESSAGE:
        return Message.read(stream, len(body))
    parser = _PARSERS.get(opcode)
    return None if parser is None else parser(stream)


def _record_name(opcode: int) -> str:
    """The MCAP name of a record's opcode ("Channel", "MetadataIndex"), or its hex value."""
    try:
        return Opcode(opcode).name.title().replace("_", "")
    except ValueError:                     # an opcode this mcap does not know
        return f"0x{opcode:02x}"


class RecordScan:
    """Iterate over the records of an open MCAP file (positioned at its start).

    Args:
        file: the file, binary, positioned at byte 0.
        size: its size, bytes.
        path: its name, for messages.
        skip_damaged_chunks: skip a chunk, or a record outside the chunks, that cannot be
            read and go on (else the pass ends there, as for any broken record).
        require_header: a file whose first record is not a Header is not an MCAP log
            (LogError); else the pass just ends there, with nothing read.

    After the pass: ``complete`` (a footer and the closing magic were read), ``bytes_read``
    (where the last whole record ends) and ``damaged`` (the chunks skipped).

    Raises:
        LogError: (when iterated) the file does not start with the MCAP magic (and, with
            ``require_header``, a Header record).
        BrokenRecordError, EOFError and the ``mcap`` parsers' errors: the pass ends at a broken
            record.
    """

    def __init__(self, file: IO[bytes], size: int, path: Path, *,
                 skip_damaged_chunks: bool = False, require_header: bool = False) -> None:
        self._file, self._size, self._path = file, size, path
        self._skip, self._require_header = skip_damaged_chunks, require_header
        self.complete = False
        self.bytes_read = 0
        self.damaged: list[DamagedChunk] = []

    def _read(self, n: int, what: str) -> bytes:
        data = self._file.read(n)
        if len(data) != n:
            raise EOFError(f"file ends inside {what} at byte {self.bytes_read} "
                           f"({len(data)} of {n} bytes)")
        return data

    def __iter__(self) -> Iterator[McapRecord]:
        magic = self._file.read(len(MCAP_MAGIC))
        if magic != MCAP_MAGIC:
            raise LogError(f"{str(self._path)!r} is not an MCAP file (bad magic {magic[:8]!r})")
        position = self.bytes_read = len(MCAP_MAGIC)
        last_damaged: DamagedChunk | None = None
        while True:
            opcode, length = _RECORD_HEAD.unpack(self._read(_RECORD_HEAD.size, "a record header"))
            left = self._size - position - _RECORD_HEAD.size
            problem = None
            if opcode == 0:
                problem = "opcode 0x00 (reserved, never written)"
            elif length > left:
                problem = f"opcode 0x{opcode:02x}, length {length} bytes but {left} left"
            if (self._require_header and position == len(MCAP_MAGIC)
                    and (problem or opcode != Opcode.HEADER)):
                raise LogError(f"{str(self._path)!r} is not an MCAP log: its first record "
                               "is not an MCAP Header ("
                               f"{problem or f'opcode 0x{opcode:02x}'})")
            if problem:
                raise BrokenRecordError(f"impossible record at byte {position}: {problem}")
            body = self._read(length, f"a record of {length} bytes")
            end = position + _RECORD_HEAD.size + length
            if opcode == Opcode.MESSAGE_INDEX:
                if last_damaged is not None and length >= 6:
                    entries = struct.unpack_from("<I", body, 2)[0] // 16
                    last_damaged.messages = (last_damaged.messages or 0) + entries
                position = self.bytes_read = end
                continue
            last_damaged = None
            if opcode == Opcode.CHUNK:
                chunk = None
                try:
                    chunk = Chunk.read(ReadDataStream(_Strict(body)))  # type: ignore[arg-type]
                    records = breakup_chunk(chunk, validate_crc=True)
                except Exception as exc:
                    if not self._skip:
                        raise
                    start, stop = struct.unpack_from("<QQ", body) if length >= 16 else (0, 0)
                    last_damaged = DamagedChunk(position, start, stop, None,
                                                f"{type(exc).__name__}: {exc}")
                    self.damaged.append(last_damaged)
                    position = self.bytes_read = end
                    continue
                position = self.bytes_read = end
                yield from records
                continue
            try:
                record = parse_record(opcode, body)
            except Exception as exc:
                if not self._skip or opcode == Opcode.FOOTER:
                    raise
                held = 1 if opcode == Opcode.MESSAGE else 0   # a message outside the chunks
                self.damaged.append(DamagedChunk(position, 0, 0, held,
                                                 f"{type(exc).__name__}: {exc}",
                                                 kind=f"{_record_name(opcode)} record"))
                position = self.bytes_read = end
                continue
            position = self.bytes_read = end
            if record is None:
                continue
            if isinstance(record, Footer):
                if self._file.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                    raise BrokenRecordError(f"no closing magic after the footer at byte {end}")
                self.complete = True
                self.bytes_read = self._size
                yield record
                return
            yield record
