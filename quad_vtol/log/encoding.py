"""Hand-packed protobuf encoders for the run-log messages.

Every flat message (see :data:`~quad_vtol.log.schemas.FLAT_SPECS`) is encoded
with one precompiled :class:`struct.Struct`: each field is written as its
constant tag followed by a little-endian float64 (wire type 1) or a one-byte
bool (wire type 0). Fields are always written, zeros included, in field-number
order. That is valid protobuf wire format (any decoder reads it), it is
deterministic (same values -> same bytes), and it is several times cheaper
than building protobuf message objects; see ``benchmarks/bench_log_encoding.py``.

``foxglove.FrameTransform`` is encoded the same way, with the
``google.protobuf.Timestamp`` as a short varint prefix.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .schemas import (
    SUMMARY_STATUSES,
    TF_CHILD_FRAME,
    TF_PARENT_FRAME,
    FlatMessageSpec,
)

_WIRE_VARINT = 0
_WIRE_FIXED64 = 1
_WIRE_LEN = 2


def encode_varint(value: int) -> bytes:
    """Protobuf base-128 varint of a non-negative integer."""
    if value < 0:
        raise ValueError(f"varint value must be non-negative, got {value}")
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _tag(number: int, wire_type: int) -> tuple[str, int]:
    """Struct format code and integer value that pack to the tag's varint bytes."""
    raw = encode_varint((number << 3) | wire_type)
    if len(raw) == 1:
        return "B", raw[0]
    if len(raw) == 2:
        return "H", int.from_bytes(raw, "little")
    raise ValueError(f"field number {number} too large for a <=2-byte tag")


class FlatEncoder:
    """Encoder of one flat message type (float64 fields, then bool fields).

    :param spec: The message layout; field ``i`` has protobuf number ``i + 1``.
    """

    __slots__ = ("_n_bool", "_n_double", "_struct", "_template", "size", "spec")

    def __init__(self, spec: FlatMessageSpec) -> None:
        self.spec = spec
        fmt = ["<"]
        template: list[Any] = []
        number = 1
        for _ in spec.double_fields:
            code, tag = _tag(number, _WIRE_FIXED64)
            fmt += [code, "d"]
            template += [tag, 0.0]
            number += 1
        for _ in spec.bool_fields:
            code, tag = _tag(number, _WIRE_VARINT)
            fmt += [code, "?"]
            template += [tag, False]
            number += 1
        self._struct = struct.Struct("".join(fmt))
        self._template = template
        self._n_double = len(spec.double_fields)
        self._n_bool = len(spec.bool_fields)
        #: Size of every encoded message [bytes].
        self.size = self._struct.size

    @property
    def struct_format(self) -> str:
        """The :mod:`struct` format: alternating tag and value codes, little-endian."""
        return self._struct.format

    @property
    def tags(self) -> tuple[int, ...]:
        """Integer value of each field's tag, as packed by :attr:`struct_format`."""
        return tuple(self._template[0::2])

    def encode(self, values: Sequence[float], flags: Sequence[bool] = ()) -> bytes:
        """Encode the float64 ``values`` and bool ``flags`` (field order).

        :raises ValueError: wrong number of values or flags.
        :raises TypeError: a value that is not a real number.
        """
        if isinstance(values, np.ndarray):
            values = values.tolist()  # list slicing is much faster than ndarray
        args = self._template.copy()
        n2 = 2 * self._n_double
        try:
            args[1:n2:2] = values
            if self._n_bool:
                args[n2 + 1::2] = flags
        except ValueError:
            raise ValueError(
                f"{self.spec.schema_name} takes {self._n_double} values and "
                f"{self._n_bool} flags, got {len(values)} and {len(flags)}"
            ) from None
        try:
            return self._struct.pack(*args)
        except struct.error as exc:
            raise TypeError(f"{self.spec.schema_name}: {exc}") from None


_TF_FRAMES = (
    bytes([(2 << 3) | _WIRE_LEN, len(TF_PARENT_FRAME)]) + TF_PARENT_FRAME.encode()
    + bytes([(3 << 3) | _WIRE_LEN, len(TF_CHILD_FRAME)]) + TF_CHILD_FRAME.encode()
)
# translation (field 4, Vector3 x y z) and rotation (field 5, Quaternion x y z w)
_TF_POSE = struct.Struct("<BB" + "Bd" * 3 + "BB" + "Bd" * 4)
_TS_FIELD = (1 << 3) | _WIRE_LEN
_SECONDS_TAG = bytes([(1 << 3) | _WIRE_VARINT])
_NANOS_TAG = bytes([(2 << 3) | _WIRE_VARINT])


def encode_frame_transform(
    t_ns: int, position_xyz: Sequence[float], quat_wxyz: Sequence[float]
) -> bytes:
    """Encode a ``foxglove.FrameTransform`` world -> base_link.

    :param t_ns: Timestamp [ns], non-negative.
    :param position_xyz: Translation of base_link in world [m].
    :param quat_wxyz: Rotation world <- base_link as a unit quaternion, scalar first.
    """
    seconds, nanos = divmod(t_ns, 1_000_000_000)
    ts = _SECONDS_TAG + encode_varint(seconds) + _NANOS_TAG + encode_varint(nanos)
    x, y, z = position_xyz
    qw, qx, qy, qz = quat_wxyz
    try:
        pose = _TF_POSE.pack(
            0x22, 27, 0x09, x, 0x11, y, 0x19, z,
            0x2A, 36, 0x09, qx, 0x11, qy, 0x19, qz, 0x21, qw,
        )
    except struct.error as exc:
        raise TypeError(f"foxglove.FrameTransform: {exc}") from None
    return bytes([_TS_FIELD, len(ts)]) + ts + _TF_FRAMES + pose


def _json_scalar(key: str, value: Any) -> Any:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None  # JSON has no NaN/inf
    if isinstance(value, str):
        return value
    raise TypeError(
        f"summary metric {key!r} must be float, int, str or bool, "
        f"got {type(value).__name__}"
    )


def normalize_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a run summary and return its JSON-ready form.

    :param summary: ``{"status": str, "metrics": {str: float|int|str|bool},
        "reason": str | None}``; ``metrics`` and ``reason`` are optional.
        Non-finite float metrics become ``None`` (JSON ``null``).
    :raises ValueError: unknown key or status.
    :raises TypeError: a metric of an unsupported type.
    """
    unknown = set(summary) - {"status", "metrics", "reason"}
    if unknown:
        raise ValueError(f"unknown summary keys: {sorted(unknown)}")
    status = summary.get("status")
    if status not in SUMMARY_STATUSES:
        raise ValueError(f"summary status must be one of {SUMMARY_STATUSES}, got {status!r}")
    reason = summary.get("reason")
    if reason is not None and not isinstance(reason, str):
        raise TypeError(f"summary reason must be a str or None, got {type(reason).__name__}")
    metrics = summary.get("metrics") or {}
    out: dict[str, Any] = {
        "status": status,
        "metrics": {str(k): _json_scalar(str(k), v) for k, v in metrics.items()},
    }
    if reason is not None:
        out["reason"] = reason
    return out


def encode_summary(summary: Mapping[str, Any]) -> bytes:
    """Deterministic compact JSON of :func:`normalize_summary` (UTF-8 bytes)."""
    return json.dumps(
        normalize_summary(summary), sort_keys=True, separators=(",", ":"),
        allow_nan=False, ensure_ascii=False,
    ).encode()


_STRUCT_TO_DTYPE = {"B": "u1", "H": "<u2", "d": "<f8", "?": "u1"}


class FlatRecordBlock:
    """Many flat messages of several topics per row, encoded at once with numpy.

    Each row of the block holds, for every topic in ``specs`` order, one complete MCAP
    Message record (header + the :class:`FlatEncoder` bytes of the message), so one
    ``tobytes()`` of a filled block is the records of ``rows`` periods, interleaved by
    period. The bytes equal :func:`quad_vtol.log.container.message_record` of
    :meth:`FlatEncoder.encode` for every message (a test checks it).

    :param specs: The topics of a row, in record order.
    :param channel_ids: Their MCAP channel ids.
    """

    def __init__(self, specs: Sequence[FlatMessageSpec], channel_ids: Sequence[int]) -> None:
        from .container import MESSAGE_FIXED_LENGTH  # the record header layout

        fields: list[tuple[str, str]] = []
        self._constants: list[tuple[str, int]] = []
        self._values: list[list[str]] = []
        self._flags: list[list[str]] = []
        self._times: list[tuple[str, str]] = []
        self.offsets: list[int] = []   # record start of each topic within a row, bytes
        size = 0
        for i, (spec, channel_id) in enumerate(zip(specs, channel_ids, strict=True)):
            encoder = FlatEncoder(spec)
            self.offsets.append(size)
            p = f"m{i}_"
            fields += [(p + "op", "u1"), (p + "len", "<u8"), (p + "ch", "<u2"),
                       (p + "seq", "<u4"), (p + "log", "<u8"), (p + "pub", "<u8")]
            self._constants += [(p + "op", 0x05), (p + "len", MESSAGE_FIXED_LENGTH + encoder.size),
                                (p + "ch", channel_id), (p + "seq", 0)]
            self._times.append((p + "log", p + "pub"))
            codes = encoder.struct_format.lstrip("<")
            values, flags = [], []
            for j, (tag_code, value_code, tag) in enumerate(
                    zip(codes[0::2], codes[1::2], encoder.tags, strict=True)):
                fields += [(f"{p}t{j}", _STRUCT_TO_DTYPE[tag_code]),
                           (f"{p}v{j}", _STRUCT_TO_DTYPE[value_code])]
                self._constants.append((f"{p}t{j}", tag))
                (flags if value_code == "?" else values).append(f"{p}v{j}")
            self._values.append(values)
            self._flags.append(flags)
            size += MESSAGE_FIXED_LENGTH + 9 + encoder.size
        self.dtype = np.dtype(fields)
        #: Bytes of one row (all topics' records of one period).
        self.row_size = self.dtype.itemsize
        if self.row_size != size:
            raise AssertionError("record layout mismatch")  # packed dtype: no padding

    def encode(self, t_ns: np.ndarray, columns: Sequence[np.ndarray],
               flags: Sequence[np.ndarray | None]) -> bytes:
        """Records of len(t_ns) rows: ``columns[i]`` (rows, n_doubles) and ``flags[i]``
        (rows, n_bools) or None are topic i's values; t_ns (uint64, ns) every timestamp."""
        block = np.empty(len(t_ns), self.dtype)
        for name, value in self._constants:
            block[name] = value
        for (log, pub), names, bools, values, flag_values in zip(
                self._times, self._values, self._flags, columns, flags, strict=True):
            block[log] = t_ns
            block[pub] = t_ns
            for j, name in enumerate(names):
                block[name] = values[:, j]
            for j, name in enumerate(bools):
                block[name] = flag_values[:, j]
        return block.tobytes()
