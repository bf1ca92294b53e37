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

from .container import MESSAGE_FIXED_LENGTH
from .schemas import (
    SUMMARY_FAILURES,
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

    Args:
        spec: The message layout; field ``i`` has protobuf number ``i + 1``.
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

        Raises:
            ValueError: wrong number of values or flags.
            TypeError: a value that is not a real number.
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

    Args:
        t_ns: Timestamp [ns], non-negative.
        position_xyz: Translation of base_link in world [m].
        quat_wxyz: Rotation world <- base_link as a unit quaternion, scalar first.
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

    Args:
        summary: ``{"status": str, "metrics": {str: float|int|str|bool},
            "reason": str | None, "failure": str}``; ``metrics``, ``reason`` and
            ``failure`` (one of SUMMARY_FAILURES) are optional. Non-finite float metrics
            become ``None`` (JSON ``null``).

    Raises:
        ValueError: unknown key, status or failure.
        TypeError: a metric of an unsupported type.
    """
    unknown = set(summary) - {"status", "metrics", "reason", "failure"}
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
    if "failure" in summary:
        if summary["failure"] not in SUMMARY_FAILURES:
            raise ValueError(f"summary failure must be one of {SUMMARY_FAILURES}, got "
                             f"{summary['failure']!r}")
        out["failure"] = summary["failure"]
    return out


def encode_summary(summary: Mapping[str, Any]) -> bytes:
    """Deterministic compact JSON of :func:`normalize_summary` (UTF-8 bytes)."""
    return json.dumps(
        normalize_summary(summary), sort_keys=True, separators=(",", ":"),
        allow_nan=False, ensure_ascii=False,
    ).encode()


_STRUCT_TO_DTYPE = {"B": "u1", "H": "<u2", "d": "<f8", "?": "u1"}
_MAX_SECONDS_VARINT = 10   # bytes of a uint64 varint
_MAX_NANOS_VARINT = 5      # nanos < 1e9 < 2**35


def _varint_bytes(values: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Protobuf varints of uint64 ``values``, left-aligned in (n, width) uint8, and the mask of
    the bytes that belong to each varint (the rest is padding)."""
    shifts = (7 * np.arange(width, dtype=np.uint64))[None, :]
    rest = values[:, None] >> shifts                       # value >> 7i
    more = (rest >> np.uint64(7)) > 0                      # another byte follows
    data = ((rest & np.uint64(0x7F)) | (more * np.uint64(0x80))).astype(np.uint8)
    valid = rest > 0
    valid[:, 0] = True                                     # 0 is one byte, 0x00
    return data, valid


class PeriodRecords:
    """The MCAP Message records of whole control periods, encoded with numpy.

    One period is the records of the flat topics ``specs`` (in that order, each the header of
    :func:`quad_vtol.log.container.message_record` + :meth:`FlatEncoder.encode`), then the
    ``/tf`` record (:func:`encode_frame_transform`): the bytes are those of the per-message
    encoders (a test checks it). Every field sits at a fixed place in one numpy record per
    period except the /tf timestamp's two varints, which are written padded to their longest
    form; the padding is dropped with a mask when the rows are joined.

    Args:
        specs: The flat topics of a period, in record order.
        channel_ids: Their MCAP channel ids.
        tf_channel_id: The channel of ``/tf``.
    """

    def __init__(self, specs: Sequence[FlatMessageSpec], channel_ids: Sequence[int],
                 tf_channel_id: int) -> None:
        fields: list[tuple] = []
        self._constants: list[tuple[str, int]] = []
        self._values: list[list[str]] = []
        self._flags: list[list[str]] = []
        self._times: list[str] = []
        #: Byte offset of each flat topic's record within a period.
        self.offsets: list[int] = []

        def header(prefix: str, channel_id: int, data_size: int | None) -> None:
            fields.extend([(prefix + "op", "u1"), (prefix + "len", "<u8"),
                           (prefix + "ch", "<u2"), (prefix + "seq", "<u4"),
                           (prefix + "log", "<u8"), (prefix + "pub", "<u8")])
            self._constants.extend([(prefix + "op", 0x05), (prefix + "ch", channel_id),
                                    (prefix + "seq", 0)])
            if data_size is not None:
                self._constants.append((prefix + "len", MESSAGE_FIXED_LENGTH + data_size))
            self._times.extend([prefix + "log", prefix + "pub"])

        size = 0
        for i, (spec, channel_id) in enumerate(zip(specs, channel_ids, strict=True)):
            encoder = FlatEncoder(spec)
            self.offsets.append(size)
            p = f"m{i}_"
            header(p, channel_id, encoder.size)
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
            size += 9 + MESSAGE_FIXED_LENGTH + encoder.size
        #: Byte offset of the /tf record within a period.
        self.tf_offset = size
        header("tf_", tf_channel_id, None)
        fields += [("tf_ts", "u1"), ("tf_tslen", "u1"), ("tf_sectag", "u1"),
                   ("tf_sec", "u1", (_MAX_SECONDS_VARINT,)), ("tf_nanotag", "u1"),
                   ("tf_nanos", "u1", (_MAX_NANOS_VARINT,)),
                   ("tf_frames", "u1", (len(_TF_FRAMES),))]
        self._constants += [("tf_ts", _TS_FIELD), ("tf_sectag", _SECONDS_TAG[0]),
                            ("tf_nanotag", _NANOS_TAG[0])]
        pose_codes = _TF_POSE.format.lstrip("<")
        self._pose: list[str] = []
        pose_constants = (0x22, 27, 0x09, None, 0x11, None, 0x19, None,
                          0x2A, 36, 0x09, None, 0x11, None, 0x19, None, 0x21, None)
        for j, (code, constant) in enumerate(zip(pose_codes, pose_constants, strict=True)):
            fields.append((f"tf_p{j}", _STRUCT_TO_DTYPE[code]))
            if constant is None:
                self._pose.append(f"tf_p{j}")
            else:
                self._constants.append((f"tf_p{j}", constant))
        self.dtype = np.dtype(fields)
        # TF data without the varints: 3 timestamp bytes + nanos tag + frames + pose
        self._tf_fixed_data = 4 + len(_TF_FRAMES) + _TF_POSE.size
        self._frames = np.frombuffer(_TF_FRAMES, dtype=np.uint8)
        start = self.dtype.fields["tf_sec"][1]
        self._sec_columns = slice(start, start + _MAX_SECONDS_VARINT)
        start = self.dtype.fields["tf_nanos"][1]
        self._nanos_columns = slice(start, start + _MAX_NANOS_VARINT)

    def encode(self, t_ns: np.ndarray, columns: Sequence[np.ndarray],
               flags: Sequence[np.ndarray | None], position: np.ndarray, quat_wxyz: np.ndarray
               ) -> tuple[bytes, np.ndarray]:
        """Records of len(t_ns) periods and each period's start offset (uint64) in them.

        t_ns: uint64 timestamps [ns]; ``columns[i]`` (n, n_doubles) and ``flags[i]``
        (n, n_bools) or None: flat topic i's values; position (n, 3) m and quat_wxyz (n, 4):
        the /tf pose."""
        n = len(t_ns)
        block = np.empty(n, self.dtype)
        for name, value in self._constants:
            block[name] = value
        for name in self._times:
            block[name] = t_ns
        for names, bools, values, flag_values in zip(self._values, self._flags, columns, flags,
                                                     strict=True):
            for j, name in enumerate(names):
                block[name] = values[:, j]
            for j, name in enumerate(bools):
                block[name] = flag_values[:, j]
        seconds, nanos = np.divmod(t_ns, np.uint64(1_000_000_000))
        sec_bytes, sec_valid = _varint_bytes(seconds, _MAX_SECONDS_VARINT)
        nano_bytes, nano_valid = _varint_bytes(nanos, _MAX_NANOS_VARINT)
        block["tf_sec"] = sec_bytes
        block["tf_nanos"] = nano_bytes
        varint_size = sec_valid.sum(axis=1) + nano_valid.sum(axis=1)
        block["tf_tslen"] = 2 + varint_size
        block["tf_len"] = MESSAGE_FIXED_LENGTH + self._tf_fixed_data + varint_size
        block["tf_frames"] = self._frames
        x, y, z = position.T
        qw, qx, qy, qz = quat_wxyz.T
        for name, value in zip(self._pose, (x, y, z, qx, qy, qz, qw), strict=True):
            block[name] = value
        rows = block.view(np.uint8).reshape(n, self.dtype.itemsize)
        keep = np.ones(rows.shape, dtype=bool)
        keep[:, self._sec_columns] = sec_valid
        keep[:, self._nanos_columns] = nano_valid
        period_size = keep.sum(axis=1).astype(np.uint64)
        starts = np.zeros(n, dtype=np.uint64)
        np.cumsum(period_size[:-1], out=starts[1:])
        return rows[keep].tobytes(), starts
