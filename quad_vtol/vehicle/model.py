"""The MJCF vehicle: load it, apply a scenario's vehicle parameters, read the physics back.

The MJCF (``models/quadrotor.xml``) holds the nominal Table I values. A scenario's
``[vehicle]`` keys change them through ``mujoco.MjSpec`` before compiling, and
:class:`Vehicle` reads every physical value back *from the compiled model*, so the mixer,
the controller and the analytic model can never disagree with what MuJoCo simulates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from quad_vtol.errors import ModelError, ScenarioError
from quad_vtol.scenario.params import SimParams, VehicleParams
from quad_vtol.shipped import models_dir
from quad_vtol.vehicle.presets import Geometry, preset, resolve
from quad_vtol.vehicle.rotors import RotorSpeedModel

BODY = "quadrotor"
ROTORS = ("thrust1", "thrust2", "thrust3", "thrust4")
FEET = ("foot1", "foot2", "foot3", "foot4")
#: Quadrant signs (x, y) of rotor, arm, leg and foot i: eq. 4's X layout.
QUADRANTS = ((1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0))
#: The MJCF numeric that carries the rotor-speed model of ``rotor = "speed"`` (kf, km,
#: spin_up, spin_down, omega_min, omega_max, esc_delay), read back by :func:`read_vehicle`.
ROTOR_SPEED = "rotor_speed"
GROUND = "floor"


def resolve_model_path(name: str) -> Path:
    """A bare file name is looked up in :func:`models_dir`; a path is taken as it is.

    Raises:
        ScenarioError: no such file (key ``vehicle.model``, no source: the caller names the
            scenario file or the ``--set`` that gave it, ``scenario.loading.sourced``).
    """
    path = Path(name)
    if not path.is_absolute() and len(path.parts) == 1:
        path = models_dir() / path
    if not path.is_file():       # bad input: the caller names the file or --set that gave it
        raise ScenarioError("", "vehicle.model", f"no MJCF file at {path}")
    return path


@dataclass(frozen=True)
class Vehicle:
    """Physical values of the compiled model (SI units, body frame FLU at the CoM).

    Attributes:
        mass: total mass m, kg.
        inertia: principal inertia (I_x, I_y, I_z), kg m^2.
        arm: l of eq. 4, m (rotor offset along body x and y).
        yaw_moment_coeff: c of eq. 4, m.
        translational_drag: (K_x, K_y, K_z) of eq. 1, N s/m.
        rotational_drag: (K_phi, K_theta, K_psi) of eq. 2 (roll/pitch torque is l K rate).
        gravity: g, m/s^2 (positive).
        thrust_min, thrust_max: per-rotor force range, N (-inf/inf for ideal rotors).
        motor_time_constant: first-order lag, s (0 for ideal rotors).
        rest_height: CoM height when standing level on the ground, m.
        rotor_speed: the rotor-speed model for ``vehicle.rotor = "speed"`` (the actuators are
            then ideal force actuators, force = ctrl, within [thrust_min, thrust_max], whose
            ctrl the plant sets to ``rotor_speed.thrust(omega)``), else None.
    """

    mass: float
    inertia: np.ndarray
    arm: float
    yaw_moment_coeff: float
    translational_drag: np.ndarray
    rotational_drag: np.ndarray
    gravity: float
    thrust_min: float
    thrust_max: float
    motor_time_constant: float
    rest_height: float
    rotor_speed: RotorSpeedModel | None = None

    @property
    def angular_damping(self) -> np.ndarray:
        """Eq. 2's rate damping (l K_phi, l K_theta, K_psi), N m s/rad."""
        k = self.rotational_drag
        return np.array([self.arm * k[0], self.arm * k[1], k[2]])


@dataclass(frozen=True)
class Handles:
    """Indices into MjModel / MjData arrays, looked up once by name."""

    body: int
    qpos_adr: int
    qvel_adr: int
    actuators: np.ndarray
    sites: np.ndarray


def _find(spec_list, name: str, what: str):
    for element in spec_list:
        if element.name == name:
            return element
    raise ModelError(f"the MJCF has no {what} named '{name}'")


def _quadrant(xyz: tuple[float, float, float], i: int) -> list[float]:
    """The first-quadrant point ``xyz`` moved to rotor i's quadrant (:data:`QUADRANTS`)."""
    sx, sy = QUADRANTS[i]
    return [sx * xyz[0], sy * xyz[1], xyz[2]]


def _apply_geometry(spec: mujoco.MjSpec, g: Geometry, arm: float) -> None:
    """Shape the MJCF as a preset's vehicle (:class:`Geometry`): hull and its collision box,
    arms to the rotors at ``arm`` (m, along x and y), thrust sites, rotor discs, legs, feet,
    the chase camera's offset."""
    rotor = (arm, arm, 0.0)
    _find(spec.geoms, "hull", "geom").size = list(g.hull)
    _find(spec.geoms, "hull_collision", "geom").size = list(g.hull_collision)
    for i in range(4):
        n = i + 1
        site = _quadrant(rotor, i)
        _find(spec.sites, ROTORS[i], "site").pos = site
        arm_geom = _find(spec.geoms, f"arm{n}", "geom")
        arm_geom.fromto = [0.0, 0.0, 0.0, *site]
        arm_geom.size = [g.arm_radius, 0.0, 0.0]
        disc = _find(spec.geoms, f"rotor{n}", "geom")
        disc.pos = [site[0], site[1], g.rotor_height]
        disc.size = [g.rotor_radius, g.rotor_half_height, 0.0]
        leg = _find(spec.geoms, f"leg{n}", "geom")
        leg.fromto = [*_quadrant(g.leg_top, i), *_quadrant(g.foot, i)]
        leg.size = [g.leg_radius, 0.0, 0.0]
        foot = _find(spec.geoms, FEET[i], "geom")
        foot.pos = _quadrant(g.foot, i)
        foot.size = [g.foot_radius, 0.0, 0.0]
    for camera in spec.cameras:
        if camera.name == "chase":
            camera.pos = [c * g.camera_scale for c in camera.pos]


def lag_dynamics(integrator: str) -> mujoco.mjtDyn:
    """MuJoCo's actuator dynamics that integrate a first-order lag act' = (u - act) / tau
    exactly (to rounding) under ``integrator`` (``sim.integrator``).

    Euler and the implicit integrators advance act by one explicit step, h act'; ``filterexact``
    replaces h by tau (1 - e^(-h/tau)), which makes the step exact. RK4 already integrates act
    with its four stages (for this linear equation its decay per step is e^(-x) to O(x^5),
    x = h/tau), and MuJoCo 4.2 still applies filterexact's factor to RK4's averaged act'
    (measured: decay 1 - (1 - e^(-x)) (1 - x/2 + x^2/6 - x^3/24) per step, an effective
    tau + h/2, 30.5 ms for 30 ms at 1 ms steps). So RK4 takes plain ``filter``.
    """
    return mujoco.mjtDyn.mjDYN_FILTER if integrator == "RK4" else mujoco.mjtDyn.mjDYN_FILTEREXACT


def _apply_vehicle(spec: mujoco.MjSpec, vehicle: VehicleParams, actuator_limits: bool = True,
                   integrator: str = "RK4") -> None:
    """Write a resolved scenario vehicle (:func:`quad_vtol.vehicle.presets.resolve`) into the
    spec: the preset's geometry, the body values, the rotors' actuators (a lag as
    :func:`lag_dynamics` integrates it under ``integrator``), the hover key."""
    body = _find(spec.bodies, BODY, "body")
    geometry = preset(vehicle.preset).geometry
    if geometry is not None:
        _apply_geometry(spec, geometry, preset(vehicle.preset).arm)
    if vehicle.mass is not None:
        body.mass = vehicle.mass
    if vehicle.inertia is not None:
        body.inertia = np.asarray(vehicle.inertia)
    if vehicle.arm is not None:
        nominal = abs(_find(spec.sites, ROTORS[0], "site").pos[0])
        scale = vehicle.arm / nominal
        for name in ROTORS:
            site = _find(spec.sites, name, "site")
            site.pos = [site.pos[0] * scale, site.pos[1] * scale, site.pos[2]]
        for geom in spec.geoms:
            if geom.name.startswith("rotor"):  # discs keep their share of the arm
                geom.pos = [geom.pos[0] * scale, geom.pos[1] * scale, geom.pos[2]]
                geom.size = [geom.size[0] * scale, geom.size[1], geom.size[2]]
            elif geom.name.startswith("arm"):
                ft = np.array(geom.fromto)
                geom.fromto = [ft[0], ft[1], ft[2], ft[3] * scale, ft[4] * scale, ft[5]]
    speed = _rotor_speed(vehicle)
    c = speed.yaw_moment_coeff if speed is not None else vehicle.yaw_moment_coeff
    for name, scale in zip(ROTORS, vehicle.thrust_scale, strict=True):
        act = _find(spec.actuators, name, "actuator")
        gain = np.array(act.gainprm)
        gain[0] = scale
        act.gainprm = gain
        if c is not None:
            gear = np.array(act.gear)
            gear[5] = np.sign(gear[5]) * c
            act.gear = gear
        if speed is not None:
            # ideal force actuators (force = ctrl); the plant sets ctrl = kf omega^2, so the
            # range recorded (the mixer reads it) is [kf omega_min^2, kf omega_max^2]
            act.ctrllimited = 1 if actuator_limits else 0
            act.ctrlrange = [speed.thrust_min, speed.thrust_max]
            act.forcelimited = 1 if actuator_limits else 0
            act.forcerange = [speed.thrust_min, speed.thrust_max]
        elif vehicle.rotor == "lagged":
            # the range is always recorded (the mixer reads it); MuJoCo clamps only if asked
            act.ctrllimited = 1 if actuator_limits else 0
            act.ctrlrange = [0.0, vehicle.thrust_max]
            act.forcelimited = 1 if actuator_limits else 0
            act.forcerange = [0.0, vehicle.thrust_max]
            if vehicle.motor_time_constant > 0:
                act.dyntype = lag_dynamics(integrator)
                dynprm = np.zeros(len(act.dynprm))
                dynprm[0] = vehicle.motor_time_constant
                act.dynprm = dynprm
                act.actearly = 1
    for key, value in (("translational_drag", vehicle.translational_drag),
                       ("rotational_drag", vehicle.rotational_drag)):
        if value is not None:
            _find(spec.numerics, key, "numeric").data = list(value)
    if speed is not None:
        spec.add_numeric(name=ROTOR_SPEED, data=[
            speed.kf, speed.km, speed.spin_up, speed.spin_down, speed.omega_min,
            speed.omega_max, float(speed.esc_delay)])
    _set_hover_key(spec, body.mass)


def _rotor_speed(vehicle: VehicleParams) -> RotorSpeedModel | None:
    """The rotor-speed model of a resolved ``rotor = "speed"`` vehicle, else None."""
    if vehicle.rotor != "speed":
        return None
    return RotorSpeedModel(kf=vehicle.kf, km=vehicle.km, spin_up=vehicle.spin_up,
                           spin_down=vehicle.spin_down, omega_min=vehicle.omega_min,
                           omega_max=vehicle.omega_max, esc_delay=vehicle.esc_delay)


def _set_hover_key(spec: mujoco.MjSpec, mass: float) -> None:
    """The ``hover`` keyframe's ctrl: m g / 4 per rotor (N) for the vehicle's mass (kg)."""
    g = -float(spec.option.gravity[2])
    for key in spec.keys:
        if key.name == "hover":
            key.ctrl = [mass * g / 4.0] * len(ROTORS)


def _set_options(spec: mujoco.MjSpec, sim: SimParams) -> None:
    spec.option.timestep = sim.timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{sim.integrator.upper()}")
    if not sim.contacts:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT


def build(vehicle: VehicleParams | None = None, sim: SimParams | None = None
          ) -> tuple[mujoco.MjModel, Vehicle, Handles]:
    """Compile the scene with the scenario's vehicle and physics options applied
    (defaults: the MJCF as it is, RK4 at 1 ms)."""
    vehicle = resolve(vehicle or VehicleParams())
    sim = sim or SimParams()
    path = resolve_model_path(vehicle.model)
    try:
        try:
            spec = mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:
            raise ModelError(f"cannot read it as MJCF ({exc})") from None
        _apply_vehicle(spec, vehicle, sim.actuator_limits, sim.integrator)
        _set_options(spec, sim)
        try:
            model = spec.compile()
        except ValueError as exc:
            raise ModelError(str(exc)) from None
        handles = _handles(model)
        _apply_drag(model, handles)
        vehicle_values = read_vehicle(model, handles)
    except ModelError as exc:      # which file, and the key that named it, on one line
        raise ModelError(f"vehicle.model: {path}: {' '.join(str(exc).split())}") from None
    if sim.rotational_drag_frame == "euler":  # the runner applies eq. 2's Euler-rate drag
        model.dof_damping[handles.qvel_adr + 3:handles.qvel_adr + 6] = 0.0
    if vehicle.aero.enabled:   # [vehicle.aero]'s body and rotor drag on the air-relative
        # velocity replace eq. 1's linear drag on the ground velocity (a preset's is its rotor
        # drag at hover: both would count the rotor H-force twice); the vehicle's values, and
        # so a controller's design model, keep K
        model.dof_damping[handles.qvel_adr:handles.qvel_adr + 3] = 0.0
    return model, vehicle_values, handles


def _handles(model: mujoco.MjModel) -> Handles:
    try:
        body = model.body(BODY).id
        acts = np.array([model.actuator(n).id for n in ROTORS])
        sites = np.array([model.site(n).id for n in ROTORS])
    except KeyError as exc:
        raise ModelError(f"the MJCF lacks a named element the testbed needs: {exc}") from None
    jnt = model.body_jntadr[body]
    if jnt < 0 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
        raise ModelError(f"body '{BODY}' needs a free joint")
    return Handles(body=body, qpos_adr=int(model.jnt_qposadr[jnt]),
                   qvel_adr=int(model.jnt_dofadr[jnt]), actuators=acts, sites=sites)


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray:
    n = model.numeric(name)
    return np.array(n.data, dtype=float)


def _apply_drag(model: mujoco.MjModel, h: Handles) -> None:
    """Table I drag per dof: free-joint dofs are world linear velocity, then body rates."""
    trans = _numeric(model, "translational_drag")
    rot = _numeric(model, "rotational_drag")
    arm = abs(model.site_pos[h.sites[0], 0])
    dofs = slice(h.qvel_adr, h.qvel_adr + 6)
    model.dof_damping[dofs] = np.concatenate([trans, [arm * rot[0], arm * rot[1], rot[2]]])


def read_vehicle(model: mujoco.MjModel, h: Handles) -> Vehicle:
    """Read the physical values of :class:`Vehicle` from a compiled model."""
    pos = model.site_pos[h.sites]
    arm = float(abs(pos[0, 0]))
    expected = arm * np.array([[1, -1], [-1, -1], [-1, 1], [1, 1]])
    if not np.allclose(pos[:, :2], expected, atol=1e-12):
        raise ModelError("thrust sites are not the X layout of eq. 4 "
                         f"(expected {expected.tolist()}, found {pos[:, :2].tolist()})")
    c = float(abs(model.actuator_gear[h.actuators[0], 5]))
    acts = h.actuators
    lo, hi = model.actuator_ctrlrange[acts[0]]
    if not hi > lo:  # no range given: the paper's ideal, unlimited rotor
        lo, hi = -np.inf, np.inf
    tau = float(model.actuator_dynprm[acts[0], 0]) if model.actuator_dyntype[acts[0]] else 0.0
    feet = [model.geom(n) for n in FEET]
    rest = max(-(model.geom_pos[f.id][2]) + model.geom_size[f.id][0] for f in feet)
    speed = _read_rotor_speed(model)
    if speed is not None and not np.isclose(c, speed.yaw_moment_coeff, rtol=1e-12, atol=0):
        raise ModelError(f"the yaw gear {c!r} m is not km / kf = {speed.yaw_moment_coeff!r} m "
                         f"of the rotor-speed model")
    return Vehicle(
        mass=float(model.body_mass[h.body]),
        inertia=model.body_inertia[h.body].copy(),
        arm=arm,
        yaw_moment_coeff=c,
        translational_drag=_numeric(model, "translational_drag"),
        rotational_drag=_numeric(model, "rotational_drag"),
        gravity=float(-model.opt.gravity[2]),
        thrust_min=float(lo),
        thrust_max=float(hi),
        motor_time_constant=tau,
        rest_height=float(rest),
        rotor_speed=speed,
    )


def _read_rotor_speed(model: mujoco.MjModel) -> RotorSpeedModel | None:
    """The rotor-speed model from the :data:`ROTOR_SPEED` numeric, or None without one."""
    try:
        data = _numeric(model, ROTOR_SPEED)
    except KeyError:
        return None
    kf, km, up, down, lo, hi, delay = (float(v) for v in data)
    return RotorSpeedModel(kf=kf, km=km, spin_up=up, spin_down=down, omega_min=lo,
                           omega_max=hi, esc_delay=int(delay))
