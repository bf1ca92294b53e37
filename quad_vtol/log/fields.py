"""Topic names and field tables of the run log: plain tuples, no protobuf.

The run table of :mod:`quad_vtol.sim.table` takes its named columns from these tables, and the
protobuf schemas of :mod:`quad_vtol.log.schemas` are built from them, so a log topic and the
columns it is written from cannot drift apart. Units: see :mod:`quad_vtol.log.schemas`.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

STATE_TOPIC = "/quad/state"
#: What the controller saw (same fields as /quad/state), when [sensors] is on.
MEASURED_TOPIC = "/quad/measured"
REFERENCE_TOPIC = "/quad/reference"
CONTROL_TOPIC = "/quad/control"
DISTURBANCE_TOPIC = "/quad/disturbance"
TF_TOPIC = "/tf"
SUMMARY_TOPIC = "/run/summary"
#: Every controller's internals go to ``CONTROLLER_TOPIC_PREFIX + kind`` (see
#: :func:`controller_topic`); their fields are the controller's own, known only at run time.
CONTROLLER_TOPIC_PREFIX = "/quad/controller/"

#: Name of the MCAP metadata record holding the scenario description.
SCENARIO_METADATA_NAME = "scenario"

STATE_FIELDS: tuple[str, ...] = (
    "t", "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
)
REFERENCE_FIELDS: tuple[str, ...] = (
    "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "psi",
)
#: All ``/quad/control`` fields: what every controller has (its internals go to
#: :func:`controller_topic`); the last one (``saturated``) is a bool, the others are float64.
CONTROL_FIELDS: tuple[str, ...] = (
    "thrust", "tau_phi", "tau_theta", "tau_psi",
    "phi_d", "theta_d", "psi_d",
    "f1", "f2", "f3", "f4",
    "f1_applied", "f2_applied", "f3_applied", "f4_applied",
    "saturated",
)
#: The float64 part of :data:`CONTROL_FIELDS` (what ``write_control`` takes as values).
CONTROL_FLOAT_FIELDS: tuple[str, ...] = CONTROL_FIELDS[:-1]
CONTROL_BOOL_FIELDS: tuple[str, ...] = CONTROL_FIELDS[-1:]
DISTURBANCE_FIELDS: tuple[str, ...] = ("fx", "fy", "fz", "tx", "ty", "tz",
                                       "wind_x", "wind_y", "wind_z")
#: Columns of ``/tf`` as returned by the reader (translation, then w-first quaternion).
TF_FIELDS: tuple[str, ...] = ("x", "y", "z", "qw", "qx", "qy", "qz")

#: Topic -> ordered column names, as found in ``RunLog.topics[topic]`` (each
#: topic there additionally has ``log_time_ns``).
TOPICS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    STATE_TOPIC: STATE_FIELDS,
    REFERENCE_TOPIC: REFERENCE_FIELDS,
    CONTROL_TOPIC: CONTROL_FIELDS,
    DISTURBANCE_TOPIC: DISTURBANCE_FIELDS,
    TF_TOPIC: TF_FIELDS,
})



def controller_topic(kind: str) -> str:
    """The topic of a controller's internals.

    Args:
        kind: the controller kind (``intsm``, ``pid``, ... or a user's name), used as it is.

    Returns:
        ``/quad/controller/KIND``.

    Raises:
        ValueError: ``kind`` is empty.
    """
    if not kind:
        raise ValueError("a controller kind must not be empty")
    return CONTROLLER_TOPIC_PREFIX + kind


def is_controller_topic(topic: str) -> bool:
    """Whether ``topic`` is a controller's internals topic (``/quad/controller/KIND``)."""
    return topic.startswith(CONTROLLER_TOPIC_PREFIX) and len(topic) > len(
        CONTROLLER_TOPIC_PREFIX)


#: Allowed values of the ``status`` field of ``/run/summary``.
SUMMARY_STATUSES: tuple[str, ...] = ("completed", "diverged", "interrupted", "error")

#: Allowed values of the ``failure`` field of ``/run/summary``: '' (the run did not fail),
#: then the kinds of :func:`quad_vtol.sim.plant.failure_kind`.
SUMMARY_FAILURES: tuple[str, ...] = ("", "tilt_limit", "ground_strike", "diverged", "error")
