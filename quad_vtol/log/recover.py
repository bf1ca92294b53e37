"""A finished copy of an unfinished run log (a killed run's ``<path>.partial``).

Every complete record is re-written, in file order, into a new MCAP file with the same
header, schemas, channels, metadata and attachments (new, dense ids) and the same message
bytes, times and sequence numbers; a ``/run/summary`` with status ``interrupted`` is added
when the original has none. A damaged chunk is skipped (and listed in a ``recovery``
metadata record), every intact one kept. The copy is written next to the output and renamed
over it only when finished, so a failed recovery never leaves a half-written output.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from quad_vtol.paths import create_exclusive

from .encoding import encode_summary
from .errors import LogError
from .inspect import RecordStream
from .scan import DamagedChunk
from .schemas import STATE_TOPIC, SUMMARY_SCHEMA_NAME, SUMMARY_TOPIC, summary_schema_data
from .writer import DEFAULT_CHUNK_SIZE

#: The reason of the summary added to a log that had none.
RECOVERED_REASON = "recovered from an unfinished log"
#: The metadata record that lists what a recovery skipped (only when it skipped something).
RECOVERY_METADATA_NAME = "recovery"


@dataclass(frozen=True)
class RecoverResult:
    """What :func:`recover_log` wrote.

    Attributes:
        messages: messages copied (the added summary not counted).
        source_complete: the source already had a footer (the copy is then just a copy).
        stop_reason: why reading the source stopped early (None when complete).
        summary_added: the source had no ``/run/summary`` and one was added.
        last_time_ns: the latest log time copied, ns (0 without messages).
        damaged: the chunks and records skipped (bad CRC, undecodable), with what they held.
        orphaned: messages left out because their channel was never declared (its Channel
            record damaged, and no copy of it in the file's summary).
    """

    source: Path
    out: Path
    messages: int
    source_complete: bool
    stop_reason: str | None
    summary_added: bool
    last_time_ns: int
    damaged: tuple[DamagedChunk, ...] = ()
    orphaned: int = 0

    @property
    def messages_lost(self) -> int | None:
        """Messages in the skipped chunks and without a channel (None when a chunk's count
        is unknown)."""
        return _lost(self.damaged, self.orphaned)


def _lost(damaged: Sequence[DamagedChunk], orphaned: int) -> int | None:
    counts = [c.messages for c in damaged]
    return None if None in counts else sum(counts) + orphaned  # type: ignore[arg-type]


class _Copier:
    """Re-writes records of one MCAP file into a Writer, mapping schema and channel ids."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.started = False
        self.schemas: dict[int, int] = {0: 0}  # source id -> output id (0: no schema)
        self.channels: dict[int, int] = {}
        self.topics: dict[int, str] = {}
        self.messages = 0
        self.state_messages = 0
        self.has_summary = False
        self.last_time_ns = 0
        #: Messages whose channel is not declared yet (source channel id -> messages, in
        #: order): copied when a Channel record of that id comes (the summary repeats every
        #: channel, so a damaged one in the data section is declared again there).
        self.orphans: dict[int, list[Message]] = {}
        #: Channels whose schema is not declared yet (source schema id -> their records):
        #: registered when that Schema record comes (the summary repeats it), or without a
        #: schema at the end (:meth:`declare_the_rest`).
        self.waiting: dict[int, list[Channel]] = {}

    def start(self, header: Header | None = None) -> None:
        if not self.started:
            self.started = True
            if header is None:
                self.writer.start()
            else:
                self.writer.start(profile=header.profile, library=header.library)

    def copy(self, record: object) -> None:
        """Copy one record; the summary section's repeats of schemas and channels are
        skipped by id, index and statistics records are rebuilt by the writer."""
        if isinstance(record, Header):
            self.start(record)
            return
        self.start()
        w = self.writer
        if isinstance(record, Message):
            if record.channel_id in self.channels:
                self._message(record)
            else:
                self.orphans.setdefault(record.channel_id, []).append(record)
        elif isinstance(record, Schema) and record.id not in self.schemas:
            self.schemas[record.id] = w.register_schema(record.name, record.encoding,
                                                        record.data)
            for channel in self.waiting.pop(record.id, []):
                self._declare(channel)
        elif isinstance(record, Channel) and record.id not in self.channels:
            if record.schema_id in self.schemas:
                self._declare(record)
            elif all(c.id != record.id for c in self.waiting.get(record.schema_id, [])):
                self.waiting.setdefault(record.schema_id, []).append(record)
        elif isinstance(record, Metadata):
            w.add_metadata(record.name, dict(record.metadata))
        elif isinstance(record, Attachment):
            w.add_attachment(record.create_time, record.log_time, record.name,
                             record.media_type, record.data)

    def _declare(self, record: Channel) -> None:
        """Register a channel (its schema declared) and copy the messages that waited."""
        self.channels[record.id] = self.writer.register_channel(
            record.topic, record.message_encoding, self.schemas.get(record.schema_id, 0),
            dict(record.metadata))
        self.topics[record.id] = record.topic
        for message in self.orphans.pop(record.id, []):
            self._message(message)

    def declare_the_rest(self) -> None:
        """At the end: the channels whose Schema record was lost everywhere, registered
        without a schema (their messages are kept; a reader that needs the schema cannot
        decode them)."""
        for channels in self.waiting.values():
            for channel in channels:
                self._declare(channel)      # an unknown schema id is registered as 0
        self.waiting = {}

    def _message(self, record: Message) -> None:
        """Copy one message of a declared channel."""
        self.writer.add_message(self.channels[record.channel_id], record.log_time,
                                record.data, record.publish_time, record.sequence)
        self.messages += 1
        self.last_time_ns = max(self.last_time_ns, record.log_time)
        topic = self.topics[record.channel_id]
        self.has_summary |= topic == SUMMARY_TOPIC
        self.state_messages += topic == STATE_TOPIC

    @property
    def orphaned(self) -> int:
        """Messages whose channel was never declared (left out of the copy)."""
        return sum(len(messages) for messages in self.orphans.values())

    def add_summary(self) -> None:
        """Add ``/run/summary`` (status interrupted) on the first channel of that topic, or
        on a new one."""
        channel = next((out for src, out in self.channels.items()
                        if self.topics[src] == SUMMARY_TOPIC), None)
        if channel is None:
            schema = self.writer.register_schema(SUMMARY_SCHEMA_NAME, "jsonschema",
                                                 summary_schema_data())
            channel = self.writer.register_channel(SUMMARY_TOPIC, "json", schema)
        data = encode_summary({
            "status": "interrupted", "reason": RECOVERED_REASON, "failure": "",
            "metrics": {"samples": self.state_messages,
                        "last_log_time_s": self.last_time_ns / 1e9}})
        self.writer.add_message(channel, self.last_time_ns, data, self.last_time_ns)


def _check_output(out: Path, source: Path) -> None:
    """``out`` may be neither the source nor an existing non-regular file (a device, a
    FIFO, a folder): both would be destroyed by the rename."""
    try:
        mode = os.stat(out).st_mode
    except FileNotFoundError:
        return
    except (OSError, ValueError) as exc:
        raise LogError(f"recover: cannot write {str(out)!r}: {exc}") from None
    if not stat.S_ISREG(mode):
        raise LogError(f"recover: the output {str(out)!r} exists and is not a regular file; "
                       "it is never replaced: choose another path")
    if os.path.samefile(out, source):
        raise LogError(f"recover: the output {str(out)!r} is the input file; choose "
                       "another path")


def recover_log(source: str | os.PathLike[str], out: str | os.PathLike[str], *,
                chunk_size: int = DEFAULT_CHUNK_SIZE) -> RecoverResult:
    """Write a finished, indexed copy of run log ``source`` (finished or not) to ``out``.

    Every intact record is copied; a damaged chunk (bad CRC, undecodable data) whose framing
    is intact is skipped and reported (:attr:`RecoverResult.damaged`, and a ``recovery``
    metadata record in the copy), and the records after it are kept. Reading stops at the
    first record that cannot be framed (a truncated or overwritten tail). Missing folders of
    ``out`` are created; the copy is written to ``<out>.<random>.partial`` (created
    exclusively, mode 0666 less the umask, as ``quad-vtol run`` writes) and renamed over
    ``out`` only when finished.

    Args:
        source: the MCAP file, usually a killed run's ``RUN.mcap.partial``.
        out: the file to write.
        chunk_size: uncompressed chunk size of the copy, bytes (zstd).

    Returns:
        What was copied, skipped and lost.

    Raises:
        LogError: ``source`` is missing, unreadable or not MCAP; ``out`` is ``source`` or an
            existing non-regular file; or ``out`` cannot be written.
    """
    out = Path(out)
    stream = RecordStream(source, skip_damaged_chunks=True)
    _check_output(out, stream.path)
    records = iter(stream)
    first = next(records, None)  # not MCAP: refused before anything is created
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = create_exclusive(out.parent, out.name + ".", ".partial")
    except OSError as exc:
        raise LogError(f"cannot create {str(out)!r}: {exc}") from exc
    try:
        with os.fdopen(fd, "wb") as file:
            copier = _Copier(Writer(file, chunk_size=chunk_size,
                                    compression=CompressionType.ZSTD))
            if first is not None:
                copier.copy(first)
            for record in records:
                copier.copy(record)
            copier.start()
            copier.declare_the_rest()
            if stream.damaged or copier.orphaned:
                copier.writer.add_metadata(RECOVERY_METADATA_NAME,
                                           _recovery_record(stream, copier.orphaned))
            if not copier.has_summary:
                copier.add_summary()
            copier.writer.finish()
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, out)
    except OSError as exc:
        raise LogError(f"cannot write {str(out)!r}: {exc}") from exc
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)  # gone already after os.replace
    return RecoverResult(source=stream.path, out=out, messages=copier.messages,
                         source_complete=stream.complete, stop_reason=stream.stop_reason,
                         summary_added=not copier.has_summary, last_time_ns=copier.last_time_ns,
                         damaged=tuple(stream.damaged), orphaned=copier.orphaned)


def _recovery_record(stream: RecordStream, orphaned: int) -> dict[str, str]:
    """The ``recovery`` metadata record: what was lost, as strings (MCAP metadata)."""
    lost = _lost(stream.damaged, orphaned)
    chunks = [c for c in stream.damaged if c.kind == "chunk"]
    return {
        "source": str(stream.path),
        "damaged_chunks": str(len(chunks)),
        "damaged_records": str(len(stream.damaged) - len(chunks)),
        "messages_without_channel": str(orphaned),
        "messages_lost": "unknown" if lost is None else str(lost),
        "lost": json.dumps([{"kind": c.kind, "byte": c.offset, "messages": c.messages,
                             "start_s": c.start_ns / 1e9, "end_s": c.end_ns / 1e9,
                             "reason": c.reason} for c in stream.damaged]),
    }
