"""Read a run log back into numpy arrays.

The file is read sequentially with :class:`~quad_vtol.log.scan.RecordScan`,
so finished and unfinished (killed, truncated) logs go through the same code:
reading stops at the first broken record (one that cannot be framed), and
everything before it is returned with ``complete=False``; a damaged chunk or
record whose framing is intact is skipped and named in ``RunLog.damaged``.

Flat messages written by :class:`~quad_vtol.log.writer.RunLogWriter` have a
fixed layout and are decoded in bulk with :func:`numpy.frombuffer`; any other
payload on a known topic falls back to the standard protobuf decoder
(``mcap_protobuf.decoder.DecoderFactory``), so logs written by other protobuf
writers decode too.

A controller's internals topic (``/quad/controller/KIND``) has fields known only to the
file: they are taken from the topic's own protobuf schema record.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap_protobuf.decoder import DecoderFactory

from quad_vtol.paths import non_regular

from .encoding import FlatEncoder
from .errors import LogError
from .fields import MEASURED_TOPIC
from .scan import MCAP_MAGIC, RecordScan
from .schemas import (
    FLAT_SPECS,
    SUMMARY_TOPIC,
    TF_FIELDS,
    TF_TOPIC,
    TOPICS,
    FlatMessageSpec,
    flat_spec_from_schema,
    is_controller_topic,
    schema_numeric_fields,
)


@dataclass
class RunLog:
    """Contents of one run log.

    Attributes:
        topics: topic -> column -> array, for every topic of
            :data:`~quad_vtol.log.schemas.TOPICS` (empty arrays when the topic has
            no messages), then every controller topic (``/quad/controller/KIND``) the
            file declares, with the fields of its own schema. Each topic has
            ``log_time_ns`` (int64 [ns]) plus one array per field: float64, except
            ``saturated`` (and any bool field of a controller topic). ``/tf`` has
            ``x, y, z`` [m] and ``qw, qx, qy, qz``. Rows are in file order.
        summary: the ``/run/summary`` message (``status``, ``metrics``,
            maybe ``reason``), or None when the run did not finish.
        metadata: metadata record name -> key -> value (``scenario`` ...).
        complete: True when the file ends with a valid MCAP footer.
        stop_reason: why reading stopped early (None when complete).
        damaged: one line per damaged chunk or record skipped (its messages are missing;
            the records after it were read), in file order.
    """

    topics: dict[str, dict[str, np.ndarray]]
    summary: dict[str, Any] | None
    metadata: dict[str, dict[str, str]]
    complete: bool
    stop_reason: str | None = None
    damaged: tuple[str, ...] = ()

    @property
    def controller_topic(self) -> str | None:
        """The controller's internals topic (the first ``/quad/controller/KIND`` of
        :attr:`topics`), or None when the log has none."""
        return next((t for t in self.topics if is_controller_topic(t)), None)


@dataclass
class _TopicData:
    log_times: list[int] = field(default_factory=list)
    payloads: list[bytes] = field(default_factory=list)
    channel_ids: list[int] = field(default_factory=list)


def _bulk_dtype(encoder: FlatEncoder) -> np.dtype:
    """Structured dtype matching the encoder's struct layout (tag, value pairs)."""
    fmt = encoder.struct_format.lstrip("<")
    np_code = {"B": "u1", "H": "<u2", "d": "<f8", "?": "u1"}
    return np.dtype([(f"c{i}", np_code[c]) for i, c in enumerate(fmt)])


def _decode_flat_bulk(spec: FlatMessageSpec, payloads: list[bytes]) -> dict | None:
    """Decode fixed-layout payloads at once; None if any payload differs in layout."""
    encoder = FlatEncoder(spec)
    if any(len(p) != encoder.size for p in payloads):
        return None
    dtype = _bulk_dtype(encoder)
    rows = np.frombuffer(b"".join(payloads), dtype=dtype)
    for k, tag in enumerate(encoder.tags):
        if not np.all(rows[f"c{2 * k}"] == tag):
            return None
    columns: dict[str, np.ndarray] = {}
    for k, name in enumerate(spec.fields):
        col = rows[f"c{2 * k + 1}"]
        if name in spec.bool_fields:
            if np.any(col > 1):
                return None
            columns[name] = col.astype(bool)
        else:
            columns[name] = col.astype(np.float64)  # contiguous copy
    return columns


class _Decoders:
    """Standard protobuf decoders, one per channel."""

    def __init__(self, path: Path, schemas: dict[int, Schema], channels: dict[int, Channel]):
        self.path = path
        self._path = path
        self._schemas = schemas
        self._channels = channels
        self._factory = DecoderFactory()
        self._cache: dict[int, Callable[[bytes], Any]] = {}

    def __call__(self, channel_id: int, data: bytes) -> Any:
        decoder = self._cache.get(channel_id)
        if decoder is None:
            channel = self._channels[channel_id]
            schema = self._schemas.get(channel.schema_id)
            decoder = self._factory.decoder_for(channel.message_encoding, schema)
            if decoder is None:
                raise LogError(
                    f"{str(self._path)!r}: no protobuf decoder for topic {channel.topic!r}"
                )
            self._cache[channel_id] = decoder
        try:
            return decoder(data)
        except Exception as exc:
            raise LogError(f"{str(self._path)!r}: undecodable message: {exc}") from exc


def _decode_flat(spec: FlatMessageSpec, data: _TopicData, decoders: _Decoders) -> dict:
    columns = _decode_flat_bulk(spec, data.payloads)
    if columns is not None:
        return columns
    msgs = [decoders(c, p) for c, p in zip(data.channel_ids, data.payloads, strict=True)]
    return {
        name: np.array(
            [getattr(m, name) for m in msgs],
            dtype=bool if name in spec.bool_fields else np.float64,
        )
        for name in spec.fields
    }


def _decode_fields(fields: tuple[tuple[str, bool], ...], data: _TopicData,
                   decoders: _Decoders) -> dict:
    """Columns of the ``(name, is_bool)`` fields, each message through the protobuf decoder."""
    msgs = [decoders(c, p) for c, p in zip(data.channel_ids, data.payloads, strict=True)]
    return {name: np.array([getattr(m, name) for m in msgs],
                           dtype=bool if is_bool else np.float64)
            for name, is_bool in fields}


def _decode_controller(topic: str, schema: Schema, data: _TopicData,
                       decoders: _Decoders) -> dict | None:
    """The columns of a controller topic, in the field order of its own schema; None when
    the schema is not protobuf (the topic is left out)."""
    if schema.encoding != "protobuf":
        return None
    try:
        spec = flat_spec_from_schema(topic, schema.name, schema.data)
        fields = schema_numeric_fields(schema.name, schema.data)
    except ValueError as exc:
        raise LogError(f"{str(decoders.path)!r}: topic {topic!r}: {exc}") from exc
    if spec is not None:
        return _decode_flat(spec, data, decoders)
    return _decode_fields(fields, data, decoders)


def _decode_tf(data: _TopicData, decoders: _Decoders) -> dict:
    msgs = [decoders(c, p) for c, p in zip(data.channel_ids, data.payloads, strict=True)]
    values = np.array(
        [
            (m.translation.x, m.translation.y, m.translation.z,
             m.rotation.w, m.rotation.x, m.rotation.y, m.rotation.z)
            for m in msgs
        ],
        dtype=np.float64,
    ).reshape(len(msgs), len(TF_FIELDS))
    return {name: values[:, i].copy() for i, name in enumerate(TF_FIELDS)}


def _open_mcap(path: Path) -> IO[bytes]:
    kind = non_regular(path)             # a FIFO would block the open; a device never ends
    if kind is not None:
        raise LogError(f"{str(path)!r} is {kind}, expected an MCAP run log")
    try:
        file = open(path, "rb")  # noqa: SIM115 - closed by read_log
    except OSError as exc:
        raise LogError(f"cannot open run log {str(path)!r}: {exc}") from exc
    try:
        magic = file.read(len(MCAP_MAGIC))
        file.seek(0)
    except OSError as exc:
        file.close()
        raise LogError(f"cannot read run log {str(path)!r}: {exc}") from exc
    if magic != MCAP_MAGIC:
        file.close()
        raise LogError(f"{str(path)!r} is not an MCAP file (bad magic {magic[:8]!r})")
    return file


def read_log(path: str | os.PathLike[str]) -> RunLog:
    """Read a run log written by :class:`~quad_vtol.log.writer.RunLogWriter`.

    A truncated or unfinished file does not raise: what precedes the first
    broken record is returned with ``complete=False``.

    Raises:
        LogError: the file cannot be opened or read, is not MCAP, or holds
            a message that cannot be decoded.
    """
    path = Path(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    metadata: dict[str, dict[str, str]] = {}
    by_channel: dict[int, _TopicData] = {}
    footer = False
    stop_reason: str | None = None
    with _open_mcap(path) as file:
        size = os.fstat(file.fileno()).st_size
        scan = RecordScan(file, size, path, skip_damaged_chunks=True)
        try:
            for record in scan:
                if isinstance(record, Message):
                    d = by_channel.get(record.channel_id)
                    if d is None:
                        d = by_channel[record.channel_id] = _TopicData()
                    d.log_times.append(record.log_time)
                    d.payloads.append(record.data)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    footer = True
        except OSError as exc:
            raise LogError(f"cannot read run log {str(path)!r}: {exc}") from exc
        except LogError:
            raise
        except Exception as exc:  # broken record: keep what was read so far
            stop_reason = f"{type(exc).__name__}: {exc}"
            footer = False

    by_topic: dict[str, _TopicData] = {}
    for channel_id, d in by_channel.items():
        channel = channels.get(channel_id)
        if channel is None:
            continue
        t = by_topic.setdefault(channel.topic, _TopicData())
        t.log_times += d.log_times
        t.payloads += d.payloads
        t.channel_ids += [channel_id] * len(d.payloads)

    decoders = _Decoders(path, schemas, channels)
    topics: dict[str, dict[str, np.ndarray]] = {}
    for topic, names in TOPICS.items():
        data = by_topic.get(topic, _TopicData())
        if topic == TF_TOPIC:
            columns = _decode_tf(data, decoders)
        else:
            columns = _decode_flat(FLAT_SPECS[topic], data, decoders)
        topics[topic] = {
            "log_time_ns": np.array(data.log_times, dtype=np.int64),
            **{name: columns[name] for name in names},
        }
    for channel_id in sorted(channels):
        channel = channels[channel_id]
        schema = schemas.get(channel.schema_id)
        known = is_controller_topic(channel.topic) or channel.topic == MEASURED_TOPIC
        if not known or channel.topic in topics or schema is None:
            continue
        data = by_topic.get(channel.topic, _TopicData())
        columns = _decode_controller(channel.topic, schema, data, decoders)
        if columns is not None:
            topics[channel.topic] = {
                "log_time_ns": np.array(data.log_times, dtype=np.int64), **columns}

    summary = None
    summary_data = by_topic.get(SUMMARY_TOPIC)
    if summary_data is not None and summary_data.payloads:
        try:
            summary = json.loads(summary_data.payloads[-1])
        except ValueError as exc:
            raise LogError(f"{str(path)!r}: undecodable /run/summary: {exc}") from exc
    return RunLog(
        topics=topics, summary=summary, metadata=metadata,
        complete=footer, stop_reason=stop_reason,
        damaged=tuple(chunk.describe() for chunk in scan.damaged),
    )
