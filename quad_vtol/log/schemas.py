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
* ``/quad/control``: collective ``thrust`` [N], torques ``tau_*`` [N m],
  filtered attitude setpoints ``*_d`` [rad], sliding variables ``s_*`` of eq. 24
  [rad, the sum of an angle and powers of angles and rates], disturbance
  estimates ``dhat_*`` of eq. 32 [N m], rotor forces ``f1..f4`` (commanded, after
  the mixer's saturation handling) and ``f*_applied`` (what MuJoCo applied: after
  actuator limits and motor lag) [N], ``saturated`` (bool: the mixer had to
  reduce the request).
* ``/quad/disturbance``: force ``fx, fy, fz`` [N], torque ``tx, ty, tz`` [N m].
* ``/tf``: ``foxglove.FrameTransform`` world -> base_link; in
  :class:`~quad_vtol.log.reader.RunLog` it appears as ``x, y, z`` [m] and the
  unit quaternion ``qw, qx, qy, qz``.
* ``/run/summary``: one JSON message (see :data:`SUMMARY_JSON_SCHEMA`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType

from google.protobuf import descriptor_pb2, timestamp_pb2

from quad_vtol.log.fields import (  # noqa: F401  (re-exported: the tables live there)
    CONTROL_BOOL_FIELDS,
    CONTROL_FIELDS,
    CONTROL_FLOAT_FIELDS,
    CONTROL_TOPIC,
    DISTURBANCE_FIELDS,
    DISTURBANCE_TOPIC,
    REFERENCE_FIELDS,
    REFERENCE_TOPIC,
    SCENARIO_METADATA_NAME,
    STATE_FIELDS,
    STATE_TOPIC,
    SUMMARY_STATUSES,
    SUMMARY_TOPIC,
    TF_FIELDS,
    TF_TOPIC,
    TOPICS,
)

TF_PARENT_FRAME = "world"
TF_CHILD_FRAME = "base_link"

PROTOBUF_PACKAGE = "quad_vtol"
FRAME_TRANSFORM_SCHEMA_NAME = "foxglove.FrameTransform"
SUMMARY_SCHEMA_NAME = "quad_vtol.RunSummary"



@dataclass(frozen=True)
class FlatMessageSpec:
    """A flat protobuf message: field ``i`` (0-based) has field number ``i + 1``.

    :param topic: MCAP topic name.
    :param schema_name: Fully qualified protobuf message name.
    :param double_fields: Names of the float64 fields, in field-number order.
    :param bool_fields: Names of the bool fields; they follow the doubles.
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


def _scalar_field(name: str, number: int, ftype: int) -> _FDP:
    return _FDP(name=name, number=number, label=_FDP.LABEL_OPTIONAL, type=ftype)


def _flat_file(spec: FlatMessageSpec) -> descriptor_pb2.FileDescriptorProto:
    short = spec.schema_name.rsplit(".", 1)[1]
    msg = descriptor_pb2.DescriptorProto(name=short)
    number = 1
    for name in spec.double_fields:
        msg.field.append(_scalar_field(name, number, _FDP.TYPE_DOUBLE))
        number += 1
    for name in spec.bool_fields:
        msg.field.append(_scalar_field(name, number, _FDP.TYPE_BOOL))
        number += 1
    return descriptor_pb2.FileDescriptorProto(
        name=f"quad_vtol/{short}.proto",
        package=PROTOBUF_PACKAGE,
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
def flat_schema_data(topic: str) -> bytes:
    """Serialized ``FileDescriptorSet`` of the flat message of ``topic``."""
    return _serialize([_flat_file(FLAT_SPECS[topic])])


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
        "metrics": {"type": "object", "additionalProperties": _SCALAR_JSON},
    },
    "required": ["status", "metrics"],
})


@cache
def summary_schema_data() -> bytes:
    """The JSON schema of ``/run/summary``, as UTF-8 bytes."""
    return json.dumps(dict(SUMMARY_JSON_SCHEMA), sort_keys=True).encode()
