"""MCAP run log of a simulation run: writer, reader and the topic field tables.

See :mod:`quad_vtol.log.fields` for topics and fields, :mod:`quad_vtol.log.schemas` for units.
The writer and the reader (and protobuf) are imported on first use of ``RunLogWriter``,
``RunLog`` or ``read_log``: the field tables alone import no protobuf.
"""

from typing import Any

from .errors import LogError
from .fields import (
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
    SUMMARY_FAILURES,
    SUMMARY_STATUSES,
    SUMMARY_TOPIC,
    TF_FIELDS,
    TF_TOPIC,
    TOPICS,
)

__all__ = [
    "CONTROL_FIELDS",
    "CONTROL_FLOAT_FIELDS",
    "CONTROL_TOPIC",
    "DISTURBANCE_FIELDS",
    "DISTURBANCE_TOPIC",
    "REFERENCE_FIELDS",
    "REFERENCE_TOPIC",
    "SCENARIO_METADATA_NAME",
    "STATE_FIELDS",
    "STATE_TOPIC",
    "SUMMARY_FAILURES",
    "SUMMARY_STATUSES",
    "SUMMARY_TOPIC",
    "TF_FIELDS",
    "TF_TOPIC",
    "TOPICS",
    "LogError",
    "RunLog",
    "RunLogWriter",
    "read_log",
    "sim_time_to_ns",
]


def __getattr__(name: str) -> Any:
    if name in ("RunLog", "read_log"):
        from . import reader

        return getattr(reader, name)
    if name in ("RunLogWriter", "sim_time_to_ns"):
        from . import writer

        return getattr(writer, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
