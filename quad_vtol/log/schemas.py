"""Topic names, field tables and MCAP schemas of the run log.

This module is the single source of truth for what a run log contains. The
protobuf schemas are built programmatically from the field tables below
(``FileDescriptorProto`` -> serialized ``FileDescriptorSet``); there is no
``protoc`` step and no generated code.

Units (SI throughout):

* ``/quad/state``: ``t`` [s], position ``x, y, z`` [m] (world frame), velocity
  ``vx, vy, vz`` [m/s] (world frame), Euler angles ``phi, theta, psi`` [rad]
  (roll, pitch, yaw), body rates ``p, q, r`` [rad/s].
* ``/quad/reference``: position [m], velocity [m/s], acceleration [m/s^2],
  yaw ``psi`` [rad].
* ``/quad/control`` (what every controller has): collective ``thrust`` [N], torques
  ``tau_*`` [N m], filtered attitude setpoints ``*_d`` [rad], rotor forces ``f1..f4``
  (commanded, after the mixer's saturation handling) and ``f*_applied`` (what MuJoCo
  applied: after actuator limits and motor lag) [N], ``saturated`` (bool: the mixer had
  to reduce the request).
* ``/quad/controller/KIND`` (:func:`controller_spec`): the internals of the controller
  that flew, float64 fields named by the controller, e.g. intsm's sliding variables
  ``s_*`` of eq. 24 [rad, the sum of an angle and powers of angles and rates] and
  disturbance estimates ``dhat_*`` of eq. 32 [N m]. Its schema is built at run time and
  stored in the log, so a reader takes the fields from the file.
* ``/quad/disturbance``: force ``fx, fy, fz`` [N], torque ``tx, ty, tz`` [N m].
* ``/tf``: ``foxglove.FrameTransform`` world -> base_link; in
  :class:`~quad_vtol.log.reader.RunLog` it appears as ``x, y, z`` [m] and the
  unit quaternion ``qw, qx, qy, qz``.
* ``/run/summary``: one JSON message (see :data:`SUMMARY_JSON_SCHEMA`).
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType

from google.protobuf import descriptor_pb2, timestamp_pb2

from quad_vtol.log.fields import (  # noqa: F401  (re-exported: the tables live there)
    CONTROL_BOOL_FIELDS,
    CONTROL_FIELDS,
    CONTROL_FLOAT_FIELDS,
    CONTROL_TOPIC,
    CONTROLLER_TOPIC_PREFIX,
    DISTURBANCE_FIELDS,
    DISTURBANCE_TOPIC,
    REFERENCE_FIELDS,
    REFERENCE_TOPIC,
    SCENARIO_METADATA_NAME,
    STATE_FIELDS,
    STATE_TOPIC,
    SUMMARY_FAILURES,
    SUMMARY_STATUSES,
    SUMMARY_TOPIC,
    TF_FIELDS,
    TF_TOPIC,
    TOPICS,
    controller_topic,
    is_controller_topic,
)

TF_PARENT_FRAME = "world"
TF_CHILD_FRAME = "base_link"

PROTOBUF_PACKAGE = "quad_vtol"
FRAME_TRANSFORM_SCHEMA_NAME = "foxglove.FrameTransform"
SUMMARY_SCHEMA_NAME = "quad_vtol.RunSummary"
#: Protobuf package of the controller-internals schemas (``quad_vtol.controller.Intsm``).
CONTROLLER_SCHEMA_PACKAGE = "quad_vtol.controller"


@dataclass(frozen=True)
class FlatMessageSpec:
    """A flat protobuf message: field ``i`` (0-based) has field number ``i + 1``.

    Attributes:
        topic: MCAP topic name.
        schema_name: Fully qualified protobuf message name.
        double_fields: Names of the float64 fields, in field-number order.
        bool_fields: Names of the bool fields; they follow the doubles.
    """

    topic: str
    schema_name: str
    double_fields: tuple[str, ...]
    bool_fields: tuple[str, ...] = ()

    @property
    def fields(self) -> tuple[str, ...]:
        """All field names in field-number order."""
        return self.double_fields + self.bool_fields


FLAT_SPECS: Mapping[str, FlatMessageSpec] = MappingProxyType({
    STATE_TOPIC: FlatMessageSpec(STATE_TOPIC, "quad_vtol.State", STATE_FIELDS),
    REFERENCE_TOPIC: FlatMessageSpec(
        REFERENCE_TOPIC, "quad_vtol.Reference", REFERENCE_FIELDS
    ),
    CONTROL_TOPIC: FlatMessageSpec(
        CONTROL_TOPIC, "quad_vtol.Control", CONTROL_FLOAT_FIELDS, CONTROL_BOOL_FIELDS
    ),
    DISTURBANCE_TOPIC: FlatMessageSpec(
        DISTURBANCE_TOPIC, "quad_vtol.Disturbance", DISTURBANCE_FIELDS
    ),
})

_FDP = descriptor_pb2.FieldDescriptorProto
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: Field numbers above this need a tag of more than 2 bytes (not supported by the encoder).
_MAX_FIELDS = 2047


def controller_message_name(kind: str) -> str:
    """A valid protobuf message name for a controller kind (a user's may be anything).

    Args:
        kind: the controller kind, e.g. ``intsm`` or ``my-ctrl.v2``.

    Returns:
        ``kind`` with every character outside ``[A-Za-z0-9_]`` replaced by ``_``, the first
        letter upper-cased, and ``K`` put in front when it would start with a digit or be
        empty: ``Intsm``, ``My_ctrl_v2``.
    """
    name = re.sub(r"[^A-Za-z0-9_]", "_", kind)
    name = name[:1].upper() + name[1:]
    return name if _IDENTIFIER.fullmatch(name) else "K" + name


def _json_name(field: str) -> str:
    """protobuf's JSON name of a field (lowerCamelCase: ``e_r`` -> ``eR``)."""
    parts = field.split("_")
    return parts[0] + "".join(p[:1].upper() + p[1:] for p in parts[1:])


#: Column names :func:`~quad_vtol.log.reader.read_log` gives every topic besides its fields.
RESERVED_FIELDS = ("log_time_ns",)


def controller_spec(kind: str, fields: Sequence[str]) -> FlatMessageSpec:
    """The flat message of a controller's internals topic.

    Args:
        kind: the controller kind; the topic is ``/quad/controller/KIND``
            (:func:`~quad_vtol.log.fields.controller_topic`), the schema
            ``quad_vtol.controller.Kind`` (:func:`controller_message_name`).
        fields: the internals' names, in order; each becomes a float64 field (units are the
            controller's).

    Returns:
        The spec: ``double_fields = tuple(fields)``, no bool fields.

    Raises:
        ValueError: an empty kind, no fields, too many, a name that is not a protobuf
            identifier (``[A-Za-z_][A-Za-z0-9_]*``), a name the reader gives every topic
            (``log_time_ns``), or two names that are the same or that protobuf would give
            the same JSON name (``e_r`` and ``eR``).
    """
    names = tuple(fields)
    topic = controller_topic(kind)
    if not names:
        raise ValueError(f"controller {kind!r}: no internal fields to log")
    if len(names) > _MAX_FIELDS:
        raise ValueError(f"controller {kind!r}: {len(names)} internal fields, at most "
                         f"{_MAX_FIELDS}")
    seen: dict[str, str] = {}
    for name in names:
        if not isinstance(name, str) or not _IDENTIFIER.fullmatch(name):
            raise ValueError(f"controller {kind!r}: internal field name {name!r} is not a "
                             "protobuf identifier (letters, digits, _; not starting with a "
                             "digit)")
        if name in RESERVED_FIELDS:
            raise ValueError(f"controller {kind!r}: internal field name {name!r} is reserved "
                             "(every topic read back has it: the messages' log times)")
        other = seen.setdefault(_json_name(name), name)
        if other != name or names.count(name) > 1:
            raise ValueError(f"controller {kind!r}: internal field names {other!r} and "
                             f"{name!r} clash (the same, or the same JSON name)")
    return FlatMessageSpec(topic, f"{CONTROLLER_SCHEMA_PACKAGE}."
                           f"{controller_message_name(kind)}", names)


def _scalar_field(name: str, number: int, ftype: int) -> _FDP:
    return _FDP(name=name, number=number, label=_FDP.LABEL_OPTIONAL, type=ftype)


def _flat_file(spec: FlatMessageSpec) -> descriptor_pb2.FileDescriptorProto:
    package, short = spec.schema_name.rsplit(".", 1)
    msg = descriptor_pb2.DescriptorProto(name=short)
    number = 1
    for name in spec.double_fields:
        msg.field.append(_scalar_field(name, number, _FDP.TYPE_DOUBLE))
        number += 1
    for name in spec.bool_fields:
        msg.field.append(_scalar_field(name, number, _FDP.TYPE_BOOL))
        number += 1
    return descriptor_pb2.FileDescriptorProto(
        name=f"{package.replace('.', '/')}/{short}.proto",
        package=package,
        syntax="proto3",
        message_type=[msg],
    )


def _xyz_file(name: str, axes: str) -> descriptor_pb2.FileDescriptorProto:
    msg = descriptor_pb2.DescriptorProto(name=name)
    for i, axis in enumerate(axes, start=1):
        msg.field.append(_scalar_field(axis, i, _FDP.TYPE_DOUBLE))
    return descriptor_pb2.FileDescriptorProto(
        name=f"foxglove/{name}.proto", package="foxglove", syntax="proto3",
        message_type=[msg],
    )


def _frame_transform_files() -> list[descriptor_pb2.FileDescriptorProto]:
    """Files of ``foxglove.FrameTransform`` (identical to the Foxglove schema)."""
    timestamp = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(timestamp)
    msg = descriptor_pb2.DescriptorProto(name="FrameTransform")
    msg.field.extend([
        _FDP(name="timestamp", number=1, label=_FDP.LABEL_OPTIONAL,
             type=_FDP.TYPE_MESSAGE, type_name=".google.protobuf.Timestamp"),
        _scalar_field("parent_frame_id", 2, _FDP.TYPE_STRING),
        _scalar_field("child_frame_id", 3, _FDP.TYPE_STRING),
        _FDP(name="translation", number=4, label=_FDP.LABEL_OPTIONAL,
             type=_FDP.TYPE_MESSAGE, type_name=".foxglove.Vector3"),
        _FDP(name="rotation", number=5, label=_FDP.LABEL_OPTIONAL,
             type=_FDP.TYPE_MESSAGE, type_name=".foxglove.Quaternion"),
    ])
    frame_transform = descriptor_pb2.FileDescriptorProto(
        name="foxglove/FrameTransform.proto",
        package="foxglove",
        syntax="proto3",
        dependency=[
            "foxglove/Quaternion.proto",
            "foxglove/Vector3.proto",
            "google/protobuf/timestamp.proto",
        ],
        message_type=[msg],
    )
    # Dependencies first, as mcap_protobuf's writer orders them.
    return [
        _xyz_file("Quaternion", "xyzw"),
        _xyz_file("Vector3", "xyz"),
        timestamp,
        frame_transform,
    ]


def _serialize(files: list[descriptor_pb2.FileDescriptorProto]) -> bytes:
    fds = descriptor_pb2.FileDescriptorSet(file=files)
    return fds.SerializeToString(deterministic=True)


@cache
def flat_schema_data(spec: str | FlatMessageSpec) -> bytes:
    """Serialized ``FileDescriptorSet`` of a flat message.

    Args:
        spec: the message (e.g. :func:`controller_spec`), or the topic of one of
            :data:`FLAT_SPECS`.

    Returns:
        The schema bytes of an MCAP ``protobuf`` schema record.
    """
    if isinstance(spec, str):
        spec = FLAT_SPECS[spec]
    return _serialize([_flat_file(spec)])


def flat_spec_from_schema(topic: str, schema_name: str, data: bytes) -> FlatMessageSpec | None:
    """The flat spec of a protobuf schema found in a log, when it is one.

    Args:
        topic: the channel's topic.
        schema_name: the schema record's name (the fully qualified message name).
        data: the schema record's data (a serialized ``FileDescriptorSet``).

    Returns:
        The spec when the message is flat as :class:`FlatMessageSpec` lays it out (singular
        double fields, then bool fields, numbered 1, 2, ... in order); None when it is not
        (other types, gaps, nested messages), or the schema does not hold ``schema_name``.

    Raises:
        ValueError: ``data`` is not a ``FileDescriptorSet``.
    """
    message = _find_message(schema_name, data)
    if message is None:
        return None
    doubles: list[str] = []
    bools: list[str] = []
    for number, field in enumerate(message.field, start=1):
        if field.number != number or field.label == _FDP.LABEL_REPEATED:
            return None
        if field.type == _FDP.TYPE_DOUBLE and not bools:
            doubles.append(field.name)
        elif field.type == _FDP.TYPE_BOOL:
            bools.append(field.name)
        else:
            return None
    return FlatMessageSpec(topic, schema_name, tuple(doubles), tuple(bools))


#: Singular protobuf field types read back as numbers: float64, or bool for TYPE_BOOL.
NUMERIC_FIELD_TYPES = frozenset({
    _FDP.TYPE_DOUBLE, _FDP.TYPE_FLOAT, _FDP.TYPE_INT64, _FDP.TYPE_UINT64, _FDP.TYPE_INT32,
    _FDP.TYPE_FIXED64, _FDP.TYPE_FIXED32, _FDP.TYPE_BOOL, _FDP.TYPE_UINT32, _FDP.TYPE_SFIXED32,
    _FDP.TYPE_SFIXED64, _FDP.TYPE_SINT32, _FDP.TYPE_SINT64,
})


def schema_numeric_fields(schema_name: str, data: bytes) -> tuple[tuple[str, bool], ...]:
    """The singular numeric fields of a protobuf schema found in a log.

    Args:
        schema_name: the fully qualified message name.
        data: a serialized ``FileDescriptorSet`` holding it.

    Returns:
        ``(name, is_bool)`` per singular numeric or bool field, in declaration order; ``()``
        when the message is not in ``data``.

    Raises:
        ValueError: ``data`` is not a ``FileDescriptorSet``.
    """
    message = _find_message(schema_name, data)
    if message is None:
        return ()
    return tuple((f.name, f.type == _FDP.TYPE_BOOL) for f in message.field
                 if f.type in NUMERIC_FIELD_TYPES and f.label != _FDP.LABEL_REPEATED)


def _find_message(schema_name: str, data: bytes) -> descriptor_pb2.DescriptorProto | None:
    """The top-level message ``schema_name`` of a serialized ``FileDescriptorSet``."""
    try:
        fds = descriptor_pb2.FileDescriptorSet.FromString(data)
    except Exception as exc:  # protobuf's DecodeError
        raise ValueError(f"schema {schema_name!r}: not a FileDescriptorSet: {exc}") from exc
    package, _, short = schema_name.rpartition(".")
    for file in fds.file:
        if file.package == package:
            for message in file.message_type:
                if message.name == short:
                    return message
    return None


@cache
def frame_transform_schema_data() -> bytes:
    """Serialized ``FileDescriptorSet`` of ``foxglove.FrameTransform``."""
    return _serialize(_frame_transform_files())


_SCALAR_JSON = {"type": ["number", "integer", "string", "boolean", "null"]}

#: JSON schema of the ``/run/summary`` message.
SUMMARY_JSON_SCHEMA: Mapping[str, object] = MappingProxyType({
    "title": SUMMARY_SCHEMA_NAME,
    "type": "object",
    "properties": {
        "status": {"type": "string", "enum": list(SUMMARY_STATUSES)},
        "reason": {"type": ["string", "null"]},
        "failure": {"type": "string", "enum": list(SUMMARY_FAILURES)},
        "metrics": {"type": "object", "additionalProperties": _SCALAR_JSON},
    },
    "required": ["status", "metrics"],
})


@cache
def summary_schema_data() -> bytes:
    """The JSON schema of ``/run/summary``, as UTF-8 bytes."""
    return json.dumps(dict(SUMMARY_JSON_SCHEMA), sort_keys=True).encode()
