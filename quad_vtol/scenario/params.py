"""Scenario parameters: frozen dataclasses, loaded from TOML and validated.

Every section of a scenario file is one dataclass below; every key is one field. A field's
``metadata`` carries its unit/meaning (``doc``) and an optional range check. Unknown keys,
wrong types, non-finite numbers and values out of range raise :class:`ScenarioError` naming
the file and the dotted key. ``docs/scenarios.md`` documents the same keys.

Paper values (Tables I-III) are the defaults where the paper gives them; values the paper
does not give are marked "assumption" and explained in ``docs/assumptions.md``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import stat
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from quad_vtol.errors import ScenarioError

Vec3 = tuple[float, float, float]
Check = typing.Callable[[Any], str | None]


# ----------------------------------------------------------------------------- limits
#: Largest magnitude of any number in a scenario. No physical value of this testbed comes near
#: it, and products of a few such numbers stay far from float overflow (1.8e308).
MAX_MAGNITUDE = 1e12

#: Shortest physics step, s (1 MHz). The vehicle's fastest time constants (motor lag, ground
#: contact) are milliseconds; a shorter step resolves nothing more and only multiplies the
#: steps (``sim.timestep = 1e-300`` would never finish).
MIN_TIMESTEP = 1e-6

#: Most physics steps of one run (sim.duration / sim.timestep): 1e8 is 27 h of flight at the
#: default 1 ms step, or about an hour of wall time on one core.
MAX_PHYSICS_STEPS = 100_000_000

#: Largest scenario or sweep file read, bytes (1 MiB; the shipped ones are under 4 KiB).
MAX_INPUT_BYTES = 1 << 20


# ----------------------------------------------------------------------------- checks
def positive(value: Any) -> str | None:
    """Every component strictly positive."""
    values = value if isinstance(value, tuple) else (value,)
    return None if all(v > 0 for v in values) else "expected a positive value"


def non_negative(value: Any) -> str | None:
    """Every component zero or positive."""
    values = value if isinstance(value, tuple) else (value,)
    return None if all(v >= 0 for v in values) else "expected a value >= 0"


def positive_odd(value: Any) -> str | None:
    """A positive odd integer (eq. 25: p and q positive odd, so e^(p/q) is real)."""
    return None if value > 0 and value % 2 == 1 else "expected a positive odd integer (eq. 25)"


def tilt_angle(value: Any) -> str | None:
    """An angle from the vertical in (0, pi] rad (beyond pi every attitude is within it)."""
    return None if 0 < value <= math.pi else "expected an angle in (0, pi] rad"


def physics_step(value: Any) -> str | None:
    """A physics step of at least :data:`MIN_TIMESTEP` s."""
    if value >= MIN_TIMESTEP:
        return None
    return (f"expected a positive physics step of at least {MIN_TIMESTEP:g} s (1 MHz; the "
            "vehicle's fastest time constants are milliseconds, so a shorter step resolves "
            "nothing more and only multiplies the steps)")


def within_magnitude(value: Any) -> str | None:
    """Every number (of a value, a list or a table of rows) within +-:data:`MAX_MAGNITUDE`."""
    if isinstance(value, tuple):
        return next((p for p in map(within_magnitude, value) if p), None)
    if isinstance(value, (int, float)) and not isinstance(value, bool) \
            and abs(value) > MAX_MAGNITUDE:
        return (f"expected a number within +-{MAX_MAGNITUDE:g} (larger ones overflow the "
                "arithmetic; no physical value here comes near)")
    return None


#: Longest run name, bytes of UTF-8: it becomes a file name with a suffix added
#: (``-<8 hex digits>.mcap``, ``.mcap.<random>.partial``) and file names stop at 255 bytes.
NAME_MAX_BYTES = 200


def file_stem(value: Any) -> str | None:
    """A name usable as one file name (the default log is runs/<name>.mcap): not empty, no
    path separator, NUL or other control character, not '.' or '..', at most
    :data:`NAME_MAX_BYTES` bytes."""
    if not value:
        return "expected a non-empty name (it names the log file)"
    if value in (".", ".."):
        return "expected a file name, not '.' or '..'"
    if "/" in value or "\\" in value:
        return "expected a file name without '/' or '\\' (it names runs/<name>.mcap)"
    if not value.isprintable():
        return "expected a file name without NUL or other control characters"
    size = len(value.encode("utf-8", "surrogateescape"))
    if size > NAME_MAX_BYTES:
        return f"expected at most {NAME_MAX_BYTES} bytes (a file name), this one has {size}"
    return None


def file_path(value: Any) -> str | None:
    """A path the system can name (no NUL, no component over 255 bytes); empty is allowed."""
    from quad_vtol.paths import path_problem

    problem = path_problem(value) if value else None
    return None if problem is None else f"expected a file path: {problem}"


def _doc(text: str, check: Check | None = None) -> dict[str, Any]:
    return {"doc": text, "check": check}


# ----------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class VehicleParams:
    """The simulated vehicle. Unset values (``None``) keep the MJCF's (Table I) value."""

    model: str = field(default="scene.xml", metadata=_doc(
        "MJCF scene file; a bare name is looked up in the package's models/ folder"))
    mass: float | None = field(default=None, metadata=_doc("kg, Table I: 1.5", positive))
    inertia: Vec3 | None = field(default=None, metadata=_doc(
        "principal inertia (I_x, I_y, I_z), kg m^2, Table I: (0.075, 0.075, 0.13)", positive))
    arm: float | None = field(default=None, metadata=_doc(
        "l, moment arm of each rotor about the body x and y axes, m, Table I: 0.33", positive))
    yaw_moment_coeff: float | None = field(default=None, metadata=_doc(
        "c of eq. 4, reaction torque per unit thrust, m (assumption: 0.016)", positive))
    translational_drag: Vec3 | None = field(default=None, metadata=_doc(
        "(K_x, K_y, K_z) of eq. 1, N s/m, Table I: 0.01", non_negative))
    rotational_drag: Vec3 | None = field(default=None, metadata=_doc(
        "(K_phi, K_theta, K_psi) of eq. 2 (roll/pitch damping is l*K), Table I: 0.012",
        non_negative))
    rotor: Literal["ideal", "real"] = field(default="ideal", metadata=_doc(
        "ideal: two-sided, unlimited, no lag (the paper); real: 0 <= f <= thrust_max with a "
        "first-order motor lag"))
    thrust_max: float = field(default=7.3575, metadata=_doc(
        "maximum thrust per rotor, N, real rotors only (assumption: thrust-to-weight 2)",
        positive))
    motor_time_constant: float = field(default=0.03, metadata=_doc(
        "first-order thrust lag, s, real rotors only (assumption); 0: no lag", non_negative))
    thrust_scale: tuple[float, float, float, float] = field(
        default=(1.0, 1.0, 1.0, 1.0), metadata=_doc(
            "per-rotor efficiency (f_applied = scale * f), e.g. a weak rotor at 0.7",
            non_negative))


@dataclass(frozen=True)
class ControllerParams:
    """The paper's controller (Table II) and the settings the paper leaves open."""

    k1: Vec3 = field(default=(5.0, 5.0, 5.0), metadata=_doc(
        "backstepping k_{x1}, k_{y1}, k_{z1} of eq. 7, 1/s, Table II: 5", positive))
    k2: Vec3 = field(default=(3.0, 3.0, 3.0), metadata=_doc(
        "backstepping k_{x2}, k_{y2}, k_{z2} of eq. 10, 1/s, Table II: 3", positive))
    alpha: Vec3 = field(default=(2.0, 2.0, 2.0), metadata=_doc(
        "alpha of eq. 24 per (roll, pitch, yaw), Table II: 2", positive))
    r: Vec3 = field(default=(4.0, 4.0, 4.0), metadata=_doc(
        "r of eq. 24, Table II: 4", positive))
    beta: Vec3 = field(default=(1.0, 1.0, 1.0), metadata=_doc(
        "beta of eq. 24, Table II: 1", positive))
    p: int = field(default=5, metadata=_doc("p of eq. 24-25, Table II: 5", positive_odd))
    q: int = field(default=3, metadata=_doc("q of eq. 24-25, Table II: 3", positive_odd))
    ks: Vec3 = field(default=(3.0, 3.0, 3.0), metadata=_doc(
        "switching gains K_s of eq. 21, N m, Table II: 3", non_negative))
    switching: Literal["sgn", "sat"] = field(default="sgn", metadata=_doc(
        "switching law of eq. 21: sgn (paper) or sat(s / boundary_layer)"))
    boundary_layer: Vec3 = field(default=(0.05, 0.05, 0.05), metadata=_doc(
        "boundary-layer width of the sat law, in units of s (rad)", positive))
    estimator: bool = field(default=False, metadata=_doc(
        "use the disturbance estimator of eq. 32 (and subtract D-hat in eq. 21)"))
    estimator_start: float = field(default=0.0, metadata=_doc(
        "time the estimator is switched on, s (Case 1: 40)", non_negative))
    adaptation_gain: Vec3 = field(default=(1.0, 1.0, 1.0), metadata=_doc(
        "gamma in dD/dt = gamma s Gamma_3 (eq. 32 has 1)", non_negative))
    filter_frequency: float = field(default=40.0, metadata=_doc(
        "natural frequency of the command filter that gives the desired angles' derivatives, "
        "rad/s (assumption; PAPER_NOTES 7)", positive))
    filter_damping: float = field(default=1.0, metadata=_doc(
        "damping ratio of the command filter (assumption)", positive))
    position_loop: Literal["xyz", "z"] = field(default="xyz", metadata=_doc(
        "xyz: eq. 6-10 on all axes and eq. 17-19; z: altitude only, attitude from the "
        "reference (Case 1)"))
    plant_model: Literal["nominal", "exact"] = field(default="nominal", metadata=_doc(
        "what the controller (and its mixer) knows of the vehicle: nominal = the MJCF's values "
        "(Table I), so [vehicle] changes of mass, inertia, arm, c or drag are model "
        "uncertainty; exact = the simulated vehicle's own values"))
    rate: float = field(default=1000.0, metadata=_doc(
        "control rate, Hz (assumption); its period must be a whole number of physics steps",
        positive))


@dataclass(frozen=True)
class ReferenceParams:
    """Desired trajectory, relative to the initial position (Table III's origin)."""

    kind: Literal["vtol", "hover", "waypoints", "attitude"] = field(default="vtol", metadata=_doc(
        "vtol: Table III; hover: hold a point; waypoints: piecewise steps or ramps; attitude: "
        "constant attitude at the initial altitude (Case 1)"))
    climb_rate: float = field(default=0.1, metadata=_doc(
        "vtol: climb and descent speed, m/s, Table III: 0.1", positive))
    hover_height: float = field(default=1.0, metadata=_doc(
        "vtol: hover height above the start, m, Table III: 1", positive))
    hover_duration: float = field(default=10.0, metadata=_doc(
        "vtol: hover time, s, Table III: 10 (10 < t <= 20)", non_negative))
    position: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "hover: position relative to the start, m"))
    psi: float = field(default=0.0, metadata=_doc("desired yaw, rad, Table III: 0"))
    attitude: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "attitude: desired (phi, theta, psi), rad, Case 1: 0"))
    times: tuple[float, ...] = field(default=(), metadata=_doc(
        "waypoints: times at which each waypoint becomes active, s (increasing, first 0)"))
    waypoints: tuple[tuple[float, float, float, float], ...] = field(default=(), metadata=_doc(
        "waypoints: rows (x, y, z, psi) relative to the start, m and rad"))
    interpolation: Literal["step", "linear"] = field(default="step", metadata=_doc(
        "waypoints: step (hold each) or linear (ramp between them)"))


@dataclass(frozen=True)
class TorqueDisturbanceParams:
    """Table I torque disturbance d(t), applied in the body frame."""

    kind: Literal["paper", "none"] = field(default="paper", metadata=_doc(
        "paper: d = 0.05 sin(20 t) + 0.05 cos(10 t) + 0.02 N m on each axis (Table I)"))
    scale: Vec3 = field(default=(1.0, 1.0, 1.0), metadata=_doc(
        "factor on d per body axis (roll, pitch, yaw)"))


@dataclass(frozen=True)
class WindParams:
    """Wind as a world-frame force on the centre of mass."""

    kind: Literal["gusts", "constant", "none"] = field(default="gusts", metadata=_doc(
        "gusts: square pulses (Case 2); constant: a steady force; none"))
    force: Vec3 = field(default=(1.0, 1.0, 0.0), metadata=_doc(
        "gust or constant force in the world frame, N (assumption: 1 N along +x and +y)"))
    scale: float = field(default=1.0, metadata=_doc(
        "factor on force (its amplitude; one number to vary in a sweep)", non_negative))
    gust_times: tuple[float, ...] = field(default=(5.0, 12.0, 24.0), metadata=_doc(
        "gust start times, s (Case 2: 5, 12, 24)", non_negative))
    gust_duration: float = field(default=1.0, metadata=_doc(
        "length of each gust, s (assumption)", positive))


@dataclass(frozen=True)
class DisturbanceParams:
    """Disturbances; they enter MuJoCo only through xfrc_applied."""

    torque: TorqueDisturbanceParams = field(default_factory=TorqueDisturbanceParams)
    wind: WindParams = field(default_factory=WindParams)


@dataclass(frozen=True)
class InitialParams:
    """Initial state; the vehicle starts at rest."""

    position: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "start position, m: x, y in the world and z as the height of the landing gear above "
        "the ground (0: standing on the ground)"))
    attitude: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "start (phi, theta, psi), ZYX Euler angles, rad (Cases 1, 2: 0.01 each)"))


@dataclass(frozen=True)
class SimParams:
    """Physics and run settings."""

    integrator: Literal["RK4", "Euler", "implicitfast", "implicit"] = field(
        default="RK4", metadata=_doc("MuJoCo integrator"))
    timestep: float = field(default=0.001, metadata=_doc(
        "physics step, s (at least 1e-6; at most 1e8 steps a run)", physics_step))
    duration: float = field(default=30.0, metadata=_doc(
        "simulated time, s (Case 2: 30, Table III)", positive))
    seed: int = field(default=0, metadata=_doc("seed of every random draw", non_negative))
    tilt_limit: float = field(default=1.4, metadata=_doc(
        "tilt (angle of body z from world z) beyond which the run has diverged, rad",
        tilt_angle))
    contacts: bool = field(default=True, metadata=_doc(
        "MuJoCo: ground contact (false: the paper's model, which has no ground)"))
    rotational_drag_frame: Literal["body", "euler"] = field(default="body", metadata=_doc(
        "MuJoCo: damp body rates (rigid body) or Euler-angle rates (eq. 2, applied as a body "
        "torque)"))
    actuator_limits: bool = field(default=True, metadata=_doc(
        "MuJoCo: real rotors' actuators clamp force to [0, thrust_max] (false: they apply what "
        "the mixer commands; the mixer still keeps to the range)"))
    gyroscopic: bool = field(default=True, metadata=_doc(
        "MuJoCo: keep the gyroscopic torque omega x I omega (false: cancel it, as eq. 2 "
        "omits it)"))


@dataclass(frozen=True)
class LogParams:
    """The MCAP run log."""

    enabled: bool = field(default=True, metadata=_doc("write the MCAP log"))
    path: str = field(default="", metadata=_doc(
        "MCAP path; empty: runs/<scenario name>.mcap, or runs/<scenario name>-<8 hex "
        "digits>.mcap for a run with --set or --duration (the CLI's --out wins)", file_path))
    flush_interval: float = field(default=1.0, metadata=_doc(
        "longest wall time between flushes of the log to disk, s", positive))


@dataclass(frozen=True)
class Scenario:
    """A whole scenario: one flight of one vehicle."""

    name: str = field(default="scenario", metadata=_doc(
        "run name, a file name (no '/', at most 200 bytes): the default log is runs/<name>.mcap",
        file_stem))
    description: str = field(default="", metadata=_doc("free text"))
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    initial: InitialParams = field(default_factory=InitialParams)
    sim: SimParams = field(default_factory=SimParams)
    log: LogParams = field(default_factory=LogParams)


# ----------------------------------------------------------------------------- conversion
def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            element = _type_name(args[0])
            plural = {"a number": "numbers", "an integer": "integers", "a string": "strings"}
            return "a list of " + plural.get(element, element.replace("a list", "lists"))
        return f"a list of {len(args)} numbers"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp) if a is not type(None))
    return str(tp)


def _found(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _MismatchError(Exception):
    pass


def _convert(value: Any, tp: Any) -> Any:
    """Convert a TOML value to the annotated type, or raise _MismatchError."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            if arg is type(None):
                continue
            try:
                return _convert(value, arg)
            except _MismatchError:
                continue
        raise _MismatchError
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise _MismatchError
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise _MismatchError
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                number = float(value)  # an integer beyond 1.8e308 overflows
            except OverflowError:
                raise _MismatchError from None
            if not math.isfinite(number):
                raise _MismatchError
            return number
        raise _MismatchError
    if tp is str:
        if isinstance(value, str):
            return value
        raise _MismatchError
    if origin is Literal:
        if isinstance(value, str) and value in typing.get_args(tp):
            return value
        raise _MismatchError
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list):
            raise _MismatchError
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0]) for v in value)
        if len(value) != len(args):
            raise _MismatchError
        return tuple(_convert(v, a) for v, a in zip(value, args, strict=True))
    raise TypeError(f"unsupported annotation {tp!r}")


def _broadcast_vec3(value: Any, tp: Any) -> Any:
    """Let a scalar stand for the same value on all three axes of a Vec3 field."""
    candidates = [tp, *typing.get_args(tp)]
    if Vec3 in candidates and isinstance(value, (int, float)) and not isinstance(value, bool):
        return [value, value, value]
    return value


def _int_type(tp: Any) -> bool:
    """``tp`` takes integers and no other numbers (``int`` or ``int | None``)."""
    args = typing.get_args(tp) if typing.get_origin(tp) in (typing.Union,
                                                             types.UnionType) else (tp,)
    return int in args and float not in args


def did_you_mean(word: str, choices: typing.Sequence[str], prefix: str = "",
                 suffix: str = "") -> str:
    """`` (did you mean 'PREFIX<closest choice>SUFFIX'?)`` when a choice is close to ``word``
    (:func:`difflib.get_close_matches`), else ``""``."""
    near = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean '{prefix}{near[0]}{suffix}'?)" if near else ""


def from_mapping(cls: type, data: Any, source: str, prefix: str = "") -> Any:
    """Build dataclass ``cls`` from a TOML table, validating every key."""
    if not isinstance(data, dict):
        raise ScenarioError(source, prefix.rstrip("."), f"expected a table, found {_found(data)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            hint = did_you_mean(key, list(fields), prefix)
            valid = ", ".join(fields)
            raise ScenarioError(source, prefix + key,
                                f"unknown key{hint}; valid keys here: {valid}")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        tp = hints[name]
        key = prefix + name
        if dataclasses.is_dataclass(tp):
            kwargs[name] = from_mapping(tp, value, source, key + ".")
            continue
        try:
            converted = _convert(_broadcast_vec3(value, tp), tp)
        except _MismatchError:
            finite_float = isinstance(value, float) and math.isfinite(value)
            if _int_type(tp) and finite_float and value.is_integer() and abs(value) < 2**63:
                raise ScenarioError(source, key, f"{value!r} is not an integer; write "
                                    f"{int(value)}") from None
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            extra = " (finite numbers only)" if number and not (
                _int_type(tp) and finite_float) else ""
            raise ScenarioError(source, key, f"expected {_type_name(tp)}{extra}, "
                                f"found {_found(value)}") from None
        check = fields[name].metadata.get("check")
        problem = within_magnitude(converted) if isinstance(converted, (float, tuple)) else None
        if not problem and check is not None and converted is not None:
            problem = check(converted)
        if problem:
            raise ScenarioError(source, key, f"{problem}, found {_found(value)}")
        kwargs[name] = converted
    return cls(**kwargs)


def validate(scenario: Scenario, source: str) -> Scenario:
    """Checks that join several keys (eq. 25, rates, reference tables)."""
    c = scenario.controller
    if not c.q < c.p < 2 * c.q:  # 1 < p/q < 2 in integers: no float overflow
        ratio = f" = {c.p / c.q:.4g}" if max(c.p, c.q) < 2**53 else ""
        raise ScenarioError(source, "controller.p", "eq. 25 needs 1 < p/q < 2, found p/q = "
                            f"{_found(c.p)}/{_found(c.q)}{ratio}")
    period = 1.0 / c.rate  # s
    steps = period / scenario.sim.timestep
    if steps < 1.0 - 1e-9:
        raise ScenarioError(source, "sim.timestep",
                            f"the physics step {scenario.sim.timestep:g} s is longer than the "
                            f"control period 1/controller.rate = {period:g} s")
    if not math.isfinite(steps) or abs(steps - round(steps)) > 1e-9 * steps:
        raise ScenarioError(source, "controller.rate",
                            f"the control period 1/{c.rate:g} s must be a whole multiple of "
                            f"sim.timestep = {scenario.sim.timestep:g} s")
    check_physics_steps(scenario, scenario.sim.duration, source, "sim.duration")
    nyquist = math.pi * c.rate  # rad/s
    if c.filter_frequency > nyquist:
        raise ScenarioError(source, "controller.filter_frequency",
                            f"expected at most the Nyquist frequency pi * controller.rate = "
                            f"{nyquist:.6g} rad/s (the filter is stepped at the control rate), "
                            f"found {c.filter_frequency:g}")
    ref = scenario.reference
    if ref.kind == "waypoints":
        if not ref.times or len(ref.times) != len(ref.waypoints):
            raise ScenarioError(source, "reference.waypoints",
                                "expected one (x, y, z, psi) row per entry of reference.times, "
                                f"found {len(ref.waypoints)} rows for {len(ref.times)} times")
        pairs = zip(ref.times, ref.times[1:], strict=False)
        if ref.times[0] != 0.0 or any(b <= a for a, b in pairs):
            raise ScenarioError(source, "reference.times",
                                f"expected increasing times starting at 0, found {ref.times}")
    if scenario.initial.position[2] < 0:
        raise ScenarioError(source, "initial.position",
                            "z is the height above the ground and must be >= 0")
    return scenario


def check_physics_steps(scenario: Scenario, duration: float, source: str, key: str) -> None:
    """ScenarioError (naming ``key``) if ``duration`` s of ``scenario`` take more than
    :data:`MAX_PHYSICS_STEPS` physics steps (at least one control period is flown)."""
    period = 1.0 / scenario.controller.rate  # s
    steps = max(duration, period) / scenario.sim.timestep
    if steps > MAX_PHYSICS_STEPS:
        raise ScenarioError(source, key, f"{duration:g} s at sim.timestep = "
                            f"{scenario.sim.timestep:g} s is {steps:.3g} physics steps; a run "
                            f"may take at most {MAX_PHYSICS_STEPS:.0e} (docs/scenarios.md)")


# ----------------------------------------------------------------------------- overrides
def parse_override(text: str, source: str = "--set") -> tuple[str, Any]:
    """Parse ``KEY=VALUE``; VALUE is a TOML value, or a bare string if it is not one."""
    if "=" not in text:
        raise ScenarioError(source, text, "expected KEY=VALUE, e.g. controller.ks=[0.5,0.5,0.1]")
    key, raw = (part.strip() for part in text.split("=", 1))
    if not key or any(not part for part in key.split(".")):
        raise ScenarioError(source, key, f"expected a dotted key before '=', found {text!r}")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    except RecursionError:
        raise ScenarioError(source, key, "the value is nested too deeply") from None
    return key, value


def apply_override(data: dict[str, Any], key: str, value: Any, source: str = "--set") -> None:
    """Set dotted ``key`` in a nested TOML table (validation happens when it is loaded)."""
    node = data
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ScenarioError(source, ".".join(parts[: i + 1]), "is a value, not a table")
        node = child
    node[parts[-1]] = value


# ----------------------------------------------------------------------------- loading
def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; every failure is a one-line ScenarioError naming the file.

    Only a regular file of at most :data:`MAX_INPUT_BYTES` is read (a device such as
    /dev/zero would fill the memory, a FIFO could block for ever).
    """
    p = Path(path)
    if p.is_dir():
        raise ScenarioError(str(p), "", "is a directory, expected a TOML file")
    try:
        with open(p, "rb", opener=_open_nonblocking) as fh:
            info = os.fstat(fh.fileno())
            if not stat.S_ISREG(info.st_mode):
                raise ScenarioError(str(p), "", "is not a regular file (a device, FIFO or "
                                    "socket); expected a TOML file")
            raw = fh.read(MAX_INPUT_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError(str(p), "", "no such file") from None
    except OSError as exc:
        raise ScenarioError(str(p), "", f"cannot be read ({exc.strerror})") from None
    if len(raw) > MAX_INPUT_BYTES:
        raise ScenarioError(str(p), "", f"is larger than {MAX_INPUT_BYTES >> 20} MiB, the "
                            "limit for scenario and sweep files")
    if not raw.strip():
        raise ScenarioError(str(p), "", "is empty, expected a TOML scenario")
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark is tolerated
    except UnicodeDecodeError as exc:
        raise ScenarioError(str(p), "", f"is not UTF-8 text (byte {exc.start})") from None
    if "\x00" in text:
        raise ScenarioError(str(p), "", "is binary, expected a TOML text file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:  # tomllib's message ends "(at line L, column C)"
        raise ScenarioError(str(p), "", f"TOML syntax error: {exc}") from None
    except RecursionError:
        raise ScenarioError(str(p), "", "TOML syntax error: arrays or tables nested too "
                            "deeply") from None


def _open_nonblocking(path: str, flags: int) -> int:
    """``os.open`` that does not wait for a FIFO's writer (the file is checked after)."""
    return os.open(path, flags | getattr(os, "O_NONBLOCK", 0))


def load_scenario(path: str | Path, overrides: typing.Sequence[str] = ()) -> Scenario:
    """Load and validate a scenario file, applying ``--set KEY=VALUE`` overrides."""
    source = str(path)
    data = read_toml(path)
    given: list[tuple[str, str]] = []
    for text in overrides:
        key, value = parse_override(text)
        apply_override(data, key, value)
        given.append((key, text))
    data.setdefault("name", Path(path).stem)
    try:
        return scenario_from_dict(data, source)
    except ScenarioError as exc:
        culprit = override_source(exc.key, given)
        if culprit is None:
            raise
        raise ScenarioError(culprit, exc.key, exc.problem) from None


def override_source(key: str, given: typing.Sequence[tuple[str, str]]) -> str | None:
    """The source to name for a problem at dotted ``key``: ``--set KEY=VALUE`` of the last
    override (``(key, text)`` pairs in order) that set ``key``, a table above it or a key
    below it; None when the key came from the file."""
    for set_key, text in reversed(given):
        if key == set_key or key.startswith(set_key + ".") or set_key.startswith(key + "."):
            shown = text.strip()
            return "--set " + (shown if len(shown) <= 60 else shown[:57] + "...")
    return None


def scenario_from_dict(data: dict[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate a scenario given as nested dicts (the parsed TOML)."""
    return validate(from_mapping(Scenario, data, source), source)


def to_dict(obj: Any) -> dict[str, Any]:
    """The scenario as plain nested dicts and lists (``None`` entries dropped), for TOML."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            continue
        if dataclasses.is_dataclass(value):
            out[f.name] = to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = [list(v) if isinstance(v, tuple) else v for v in value]
        else:
            out[f.name] = value
    return out


# ----------------------------------------------------------------------------- docs
def _default_text(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        return ""
    else:
        return ""
    if value is None:
        return "from the MJCF"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return "[" + ", ".join(str(list(v)) if isinstance(v, tuple) else f"{v:g}"
                               for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def scenario_key_table() -> str:
    """Markdown tables of every scenario key (the body of docs/scenarios.md)."""
    lines: list[str] = []

    def walk(cls: type, prefix: str) -> None:
        hints = typing.get_type_hints(cls)
        rows = []
        nested = []
        for f in dataclasses.fields(cls):
            if dataclasses.is_dataclass(hints[f.name]):
                nested.append((hints[f.name], f"{prefix}{f.name}."))
                continue
            rows.append(f"| `{prefix}{f.name}` | {_type_name(hints[f.name])} | "
                        f"{_default_text(f)} | {f.metadata.get('doc', '')} |")
        if rows:
            title = prefix.rstrip(".") or "top level"
            lines.extend([f"### `[{title}]`" if prefix else "### top level", "",
                          (cls.__doc__ or "").strip().splitlines()[0],
                          "", "| key | type | default | meaning |", "|---|---|---|---|",
                          *rows, ""])
        for sub, sub_prefix in nested:
            walk(sub, sub_prefix)

    walk(Scenario, "")
    return "\n".join(lines)
