"""What a run log holds, finished or not: topics, message counts, duration, status, metrics,
and the controller that flew (kind and gains from the metadata, its internals topic and fields).

One sequential pass with :class:`~quad_vtol.log.scan.RecordScan` (CRCs checked), so an
unfinished file (killed run: ``<path>.partial``) or a truncated one is described up to its
first broken record instead of failing; a damaged chunk is skipped and reported.
:class:`RecordStream` is that pass, shared with :mod:`quad_vtol.log.recover`.
"""

from __future__ import annotations

import json
import os
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.records import Channel, McapRecord, Message, Metadata, Schema

from quad_vtol.paths import non_regular

from .errors import LogError
from .identity import run_identity
from .reader import _open_mcap
from .scan import DamagedChunk, RecordScan
from .schemas import (
    SCENARIO_METADATA_NAME,
    SUMMARY_TOPIC,
    is_controller_topic,
    schema_numeric_fields,
)
from .writer import partial_files, partial_path


def require_log_file(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path if it is a file; otherwise a LogError that points at
    ``<path>.partial`` when a run writing ``path`` did not finish."""
    p = Path(path)
    if p.is_file():
        return p
    kind = non_regular(p)
    if kind is not None:
        raise LogError(f"{str(p)!r} is {kind}, expected an MCAP run log")
    partial = partial_path(p)
    if not partial.is_file():
        partial = next(iter(partial_files(p)[::-1]), partial)  # the newest
    if partial.is_file():
        raise LogError(f"no run log {str(p)!r}, but {str(partial)!r} exists: the run writing "
                       "it did not finish (killed?); inspect or recover that file")
    raise LogError(f"no run log {str(p)!r}: no such file")


class RecordStream:
    """The records of an MCAP file in file order (:class:`~quad_vtol.log.scan.RecordScan`),
    up to the first broken one.

    Iterate once; afterwards ``complete`` (a valid footer was read), ``stop_reason`` (why
    reading stopped early, None when complete), ``bytes_read`` and ``size_bytes`` describe
    how far it got, and ``damaged`` lists the chunks skipped.

    Args:
        path: the MCAP file.
        skip_damaged_chunks: skip a chunk that cannot be read (bad CRC, ...) and go on with
            the next record, instead of stopping there.

    Raises:
        LogError: (when iterated) the file cannot be opened or read, or is not MCAP.
    """

    def __init__(self, path: str | os.PathLike[str], *,
                 skip_damaged_chunks: bool = False) -> None:
        self.path = require_log_file(path)
        self.complete = False
        self.stop_reason: str | None = None
        self.bytes_read = 0
        self.size_bytes = 0
        self.damaged: list[DamagedChunk] = []
        self._skip = skip_damaged_chunks

    def __iter__(self) -> Iterator[McapRecord]:
        with _open_mcap(self.path) as file:
            self.size_bytes = os.fstat(file.fileno()).st_size
            scan = RecordScan(file, self.size_bytes, self.path,
                              skip_damaged_chunks=self._skip, require_header=True)
            self.damaged = scan.damaged
            try:
                yield from scan
            except OSError as exc:
                raise LogError(f"cannot read run log {str(self.path)!r}: {exc}") from exc
            except LogError:
                raise
            except Exception as exc:  # broken record: what came before it stands
                self.stop_reason = f"{type(exc).__name__}: {exc}"
            finally:
                self.complete, self.bytes_read = scan.complete, scan.bytes_read


@dataclass
class TopicInfo:
    """One channel: its messages and their time span (log times, ns); ``fields``: the field
    names of a controller's internals topic, from its schema (``()`` for other topics)."""

    topic: str
    schema_name: str
    message_encoding: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    fields: tuple[str, ...] = ()


@dataclass
class LogInfo:
    """What :func:`inspect_log` found.

    Attributes:
        topics: one entry per channel, in channel-id order.
        summary: the last ``/run/summary`` message (status, reason, metrics), or None.
        complete: the file ends with a valid MCAP footer.
        stop_reason: why reading stopped before a footer (None when complete).
        bytes_read: where the last whole record (or chunk) ends, bytes (== size when
            complete).
        partial: ``<path>.partial`` when such a file lies next to ``path`` (a later run
            writing ``path`` did not finish), else None.
        problems: other oddities (an undecodable summary, messages of unknown channels).
    """

    path: Path
    size_bytes: int
    bytes_read: int
    complete: bool
    stop_reason: str | None
    topics: list[TopicInfo]
    metadata: dict[str, dict[str, str]]
    summary: dict[str, Any] | None
    partial: Path | None = None
    problems: list[str] = field(default_factory=list)

    @property
    def status(self) -> str:
        """The summary's status, or ``unfinished`` when the log has no summary."""
        return str(self.summary.get("status", "?")) if self.summary else "unfinished"

    @property
    def controller_topics(self) -> list[TopicInfo]:
        """The controllers' internals topics (``/quad/controller/KIND``), channel order."""
        return [t for t in self.topics if is_controller_topic(t.topic)]

    @property
    def time_span_ns(self) -> tuple[int, int] | None:
        """(first, last) log time over all messages, ns; None without messages."""
        firsts = [t.first_ns for t in self.topics if t.first_ns is not None]
        lasts = [t.last_ns for t in self.topics if t.last_ns is not None]
        return (min(firsts), max(lasts)) if firsts else None


def inspect_log(path: str | os.PathLike[str]) -> LogInfo:
    """Describe a run log (any MCAP file); never fails on a truncated or unfinished one.

    Raises:
        LogError: the file is missing (pointing at ``<path>.partial`` if that exists),
            cannot be read, or is not MCAP.
    """
    stream = RecordStream(path, skip_damaged_chunks=True)
    schemas: dict[int, Schema] = {}
    channels: dict[int, TopicInfo] = {}
    metadata: dict[str, dict[str, str]] = {}
    summary_data: bytes | None = None
    unknown = 0
    problems: list[str] = []
    for record in stream:
        if isinstance(record, Message):
            info = channels.get(record.channel_id)
            if info is None:
                unknown += 1
                continue
            info.count += 1
            t = record.log_time
            info.first_ns = t if info.first_ns is None else min(info.first_ns, t)
            info.last_ns = t if info.last_ns is None else max(info.last_ns, t)
            if info.topic == SUMMARY_TOPIC:
                summary_data = record.data
        elif isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        elif isinstance(record, Channel) and record.id not in channels:
            schema = schemas.get(record.schema_id)
            channels[record.id] = TopicInfo(record.topic, schema.name if schema else "",
                                            record.message_encoding,
                                            fields=_controller_fields(record, schema, problems))
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
    info = LogInfo(path=stream.path, size_bytes=stream.size_bytes, bytes_read=stream.bytes_read,
                   complete=stream.complete, stop_reason=stream.stop_reason,
                   topics=[channels[k] for k in sorted(channels)], metadata=metadata,
                   summary=None, problems=problems)
    if summary_data is not None:
        try:
            info.summary = json.loads(summary_data)
        except ValueError as exc:
            info.problems.append(f"undecodable {SUMMARY_TOPIC}: {exc}")
    if unknown:
        info.problems.append(f"{unknown} messages on channels never declared (skipped)")
    info.problems.extend(f"{chunk.describe()}: skipped (quad-vtol recover writes a copy "
                         "without it)" for chunk in stream.damaged)
    partial = partial_path(stream.path)
    if partial.is_file():
        info.partial = partial
    return info


def _controller_fields(channel: Channel, schema: Schema | None,
                       problems: list[str]) -> tuple[str, ...]:
    """The field names of a controller topic's protobuf schema (``()`` for another topic;
    an unreadable schema is added to ``problems``)."""
    if not is_controller_topic(channel.topic) or schema is None or schema.encoding != "protobuf":
        return ()
    try:
        return tuple(name for name, _ in schema_numeric_fields(schema.name, schema.data))
    except ValueError as exc:
        problems.append(f"{channel.topic}: {exc}")
        return ()


def controller_gains(metadata: dict[str, dict[str, str]]) -> dict[str, Any] | None:
    """The ``[controller]`` table of the resolved scenario in the log's metadata (kind and
    gains as they flew), or None when the log has none (or its TOML does not parse)."""
    text = (metadata.get(SCENARIO_METADATA_NAME) or {}).get("toml")
    if not text:
        return None
    try:
        table = tomllib.loads(text).get("controller")
    except tomllib.TOMLDecodeError:
        return None
    return table if isinstance(table, dict) else None


def _seconds(t_ns: int | None) -> str:
    return "-" if t_ns is None else f"{t_ns / 1e9:.3f}"


def _value(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def format_info(info: LogInfo) -> str:
    """The report ``quad-vtol inspect`` prints (plain text, one fact per line)."""
    name = str(info.path)
    lines = []
    if info.complete:
        lines.append(f"{name}: finished MCAP file, {info.size_bytes} bytes")
    else:
        lines.append(f"{name}: UNFINISHED: no MCAP footer; complete records end at byte "
                     f"{info.bytes_read} of {info.size_bytes} ({info.stop_reason}). Everything "
                     "below was read from complete records; 'quad-vtol recover "
                     f"{name} --out FIXED.mcap' writes a finished copy.")
    if info.partial is not None:
        lines.append(f"note: {str(info.partial)!r} exists too: a later run writing this log "
                     "did not finish (killed?); inspect or recover that file")
    run = run_identity(info.metadata)
    if run.name is not None:
        lines.append(f"scenario: {run.name}")
        lines.append(f"overrides: {run.overrides_text}")
    if run.controller is not None:
        lines.append(f"controller: {run.controller}")
    gains = [f"{key} = {_value(value)}"
             for key, value in (controller_gains(info.metadata) or {}).items() if key != "kind"]
    if gains:
        lines.append("controller gains: " + ", ".join(gains))
    reason = (info.summary or {}).get("reason")
    lines.append(f"status: {info.status}" + (f" ({reason})" if reason else "")
                 + ("" if info.summary else " (no /run/summary)"))
    span = info.time_span_ns
    if span is not None:
        lines.append(f"duration: {(span[1] - span[0]) / 1e9:.3f} s "
                     f"(log time {_seconds(span[0])} .. {_seconds(span[1])} s)")
    lines.append("topics:" if info.topics else "topics: none readable")
    width = max((len(t.topic) for t in info.topics), default=0)
    swidth = max((len(t.schema_name) for t in info.topics), default=0)
    for t in info.topics:
        lines.append(f"  {t.topic:<{width}}  {t.schema_name:<{swidth}}  {t.count:>8} messages  "
                     f"{_seconds(t.first_ns)} .. {_seconds(t.last_ns)} s")
    for t in info.controller_topics:
        lines.append(f"controller topic: {t.topic} ({t.schema_name}): "
                     + (", ".join(t.fields) or "no readable fields"))
    for record, values in info.metadata.items():
        lines.append(f"metadata {record}: " + ", ".join(values))
    metrics = (info.summary or {}).get("metrics") or {}
    if metrics:
        lines.append("metrics:")
        mwidth = max(len(k) for k in metrics)
        lines.extend(f"  {k:<{mwidth}}  {_value(v)}" for k, v in metrics.items())
    lines.extend(f"problem: {p}" for p in info.problems)
    return "\n".join(lines)
