"""The scenario schema: one frozen dataclass per TOML table, every key with its default,
its meaning and unit, its check and the kinds it applies to.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from quad_vtol.scenario.checks import (
    LAGGED,
    PERIODIC_PATHS,
    SLIDING,
    FreeTable,
    Vec3,
    _doc,
    file_path,
    file_stem,
    non_negative,
    physics_step,
    positive,
    positive_odd,
    principal_inertia,
    tilt_angle,
)

#: Air density at sea level (ISA), kg/m^3: ``vehicle.aero.air_density``'s default and the
#: density the presets' drag areas are derived at.
RHO_AIR = 1.225

# ----------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class VehicleAeroParams:
    """Aerodynamic drag from the air-relative velocity w - v (sim/aero.py, RotorPy's model)."""

    enabled: bool = field(default=False, metadata=_doc(
        "apply body and rotor drag from the air velocity of [disturbance.wind], in place of "
        "eq. 1's linear drag on the ground velocity (false: eq. 1's linear drag only, as in the "
        "paper)"))
    drag_area: Vec3 | None = field(default=None, metadata=_doc(
        "C_d A per body axis (x, y, z), m^2: body drag 1/2 rho C_d A |v_rel| v_rel",
        non_negative, when={"enabled": (True,)},
        unset="the preset's (docs/scenarios.md): paper [0.018, 0.018, 0.035] and x500 "
              "[0.0171, 0.0171, 0.0342] (RotorPy's Hummingbird scaled by motor span^2), "
              "crazyflie2 0 (RotorPy's)"))
    rotor_drag: float | None = field(default=None, metadata=_doc(
        "k_r, rotor (H-force) drag per unit air speed in the rotor plane at hover thrust, "
        "N s/m", non_negative, when={"enabled": (True,)},
        unset="the preset's (docs/scenarios.md): paper 0.67 (RotorPy's Hummingbird 0.45 1/s "
              "times 1.5 kg), crazyflie2 and x500 4 k_d omega_hover (0.00696, 0.244); with "
              "vehicle.mass set, times sqrt(mass / the preset's): its rotors at that "
              "mass's hover speed"))
    air_density: float = field(default=RHO_AIR, metadata=_doc(
        "rho, kg/m^3 (ISA sea level)", positive, when={"enabled": (True,)}))


@dataclass(frozen=True)
class VehicleParams:
    """The simulated vehicle. Unset values (``None``) take the preset's
    (:mod:`quad_vtol.vehicle.presets`; for ``paper`` the body values are the MJCF's own,
    Table I). ``rotor = "real"`` is read as its new name ``"lagged"``."""

    model: str = field(default="scene.xml", metadata=_doc(
        "MJCF scene file; a bare name (no folder) is looked up in the package's models/ "
        "folder, a relative path (with a folder: mine/scene.xml, ./scene.xml) is relative to "
        "the scenario file's folder. Its body "
        "'quadrotor' (a free joint) carries the names the testbed reads: sites and actuators "
        "rotor1-4, feet foot1-4 (spheres), and for the ground-strike check the discs rotor1-4 "
        "(cylinders), the arms arm1-4 (capsules) and hull_collision (a box), as in "
        "models/quadrotor.xml"))
    preset: Literal["paper", "crazyflie2", "x500"] = field(default="paper", metadata=_doc(
        "the vehicle's numbers and geometry (docs/scenarios.md, Vehicles): paper (Table I, "
        "the MJCF as it is), crazyflie2 (Bitcraze Crazyflie 2.x, 27 g, 92 mm), x500 (PX4's "
        "Gazebo X500, 2 kg); the keys below override its numbers"))
    mass: float | None = field(default=None, metadata=_doc("kg, Table I: 1.5", positive,
        unset="the preset's (paper: the MJCF's)"))
    inertia: Vec3 | None = field(default=None, metadata=_doc(
        "principal inertia (I_x, I_y, I_z), kg m^2, Table I: (0.075, 0.075, 0.13); "
        "I_x + I_y >= I_z and the same for each axis, as for any rigid body",
        principal_inertia,
        unset="the preset's (paper: the MJCF's)"))
    arm: float | None = field(default=None, metadata=_doc(
        "l, moment arm of each rotor about the body x and y axes, m, Table I: 0.33", positive,
        unset="the preset's (paper: the MJCF's)"))
    yaw_moment_coeff: float | None = field(default=None, metadata=_doc(
        "c of eq. 4, reaction torque per unit thrust, m (assumption: 0.016); speed rotors "
        "take km / kf instead", positive, when={"rotor": ("ideal", *LAGGED)},
        unset="the preset's (paper: the MJCF's)"))
    translational_drag: Vec3 | None = field(default=None, metadata=_doc(
        "(K_x, K_y, K_z) of eq. 1, N s/m, Table I: 0.01", non_negative,
        unset="the preset's (paper: the MJCF's)"))
    rotational_drag: Vec3 | None = field(default=None, metadata=_doc(
        "(K_phi, K_theta, K_psi) of eq. 2 (roll/pitch damping is l*K), Table I: 0.012",
        non_negative,
        unset="the preset's (paper: the MJCF's)"))
    rotor: Literal["ideal", "lagged", "speed", "real"] = field(default="ideal", metadata=_doc(
        "ideal: two-sided, unlimited, no lag (the paper); lagged: 0 <= f <= thrust_max with a "
        "first-order thrust lag (real: its former name, still read); speed: rotor speed omega "
        "with first-order spin-up/down, thrust kf omega^2, yaw moment km omega^2"))
    thrust_max: float | None = field(default=None, metadata=_doc(
        "maximum thrust per rotor, N; unset: the preset's (paper: 7.3575, assumption: "
        "thrust-to-weight 2)", positive, when={"rotor": LAGGED},
        unset="the preset's"))
    motor_time_constant: float | None = field(default=None, metadata=_doc(
        "first-order thrust lag, s; unset: the preset's (paper: 0.03, assumption); 0: no lag",
        non_negative, when={"rotor": LAGGED},
        unset="the preset's"))
    kf: float | None = field(default=None, metadata=_doc(
        "thrust coefficient k_f, N/(rad/s)^2: f = kf omega^2; unset: the preset's", positive,
        when={"rotor": ("speed",)},
        unset="the preset's"))
    km: float | None = field(default=None, metadata=_doc(
        "yaw-moment coefficient k_m, N m/(rad/s)^2 (eq. 4's c is km / kf); unset: the "
        "preset's", positive, when={"rotor": ("speed",)},
        unset="the preset's"))
    spin_up: float | None = field(default=None, metadata=_doc(
        "rotor-speed time constant while speeding up, s; unset: the preset's; 0: no lag",
        non_negative, when={"rotor": ("speed",)},
        unset="the preset's"))
    spin_down: float | None = field(default=None, metadata=_doc(
        "rotor-speed time constant while slowing down, s; unset: the preset's; 0: no lag",
        non_negative, when={"rotor": ("speed",)},
        unset="the preset's"))
    omega_min: float | None = field(default=None, metadata=_doc(
        "lowest rotor speed, rad/s (idle); unset: the preset's (0)", non_negative,
        when={"rotor": ("speed",)},
        unset="the preset's"))
    omega_max: float | None = field(default=None, metadata=_doc(
        "highest rotor speed, rad/s (thrust limit kf omega_max^2); unset: the preset's",
        positive, when={"rotor": ("speed",)},
        unset="the preset's"))
    esc_delay: int | None = field(default=None, metadata=_doc(
        "ESC delay, control periods: a speed command acts esc_delay periods after it is "
        "issued; unset: the preset's (0)", non_negative, when={"rotor": ("speed",)},
        unset="the preset's"))
    thrust_scale: tuple[float, float, float, float] = field(
        default=(1.0, 1.0, 1.0, 1.0), metadata=_doc(
            "per-rotor efficiency (f_applied = scale * f), e.g. a weak rotor at 0.7",
            non_negative))
    aero: VehicleAeroParams = field(default_factory=VehicleAeroParams)

    def __post_init__(self) -> None:
        if self.rotor == "real":  # the former name of the lagged rotor
            object.__setattr__(self, "rotor", "lagged")


@dataclass(frozen=True)
class ControllerParams:
    """The controller: its kind, the paper's Table II and the settings the paper leaves open,
    and each other kind's own keys (a key of another kind than ``kind`` is an error)."""

    kind: Literal["intsm", "ntsm", "smc", "pid", "se3", "python"] = field(
        default="intsm", metadata=_doc(
            "intsm: the paper (backstepping + improved NTSM + estimator); ntsm: Feng, Yu & Man "
            "(2002) nonsingular TSM attitude loop; smc: linear sliding surface (the paper's [8]); "
            "pid: the PX4 / Crazyflie cascade; se3: Lee, Leok & McClamroch (2010); python: a "
            "user controller (controller.path)"))
    path: str = field(default="", metadata=_doc(
        "the user controller, \"file.py:Class\" (relative to the scenario file's folder) or "
        "\"package.module:Class\"", kinds=("python",)))
    params: FreeTable = field(default_factory=FreeTable, metadata=_doc(
        "the user controller's own settings, a free-form table (its gains: "
        "[controller.params] kp = 2.0; set, swept and given as a suite's gains like any key, "
        "controller.params.kp; names: letters, digits, _); the class reads them as "
        "params.params (a read-only mapping)", kinds=("python",)))
    k1: Vec3 = field(default=(5.0, 5.0, 5.0), metadata=_doc(
        "backstepping k_{x1}, k_{y1}, k_{z1} of eq. 7, 1/s, Table II: 5", positive, SLIDING))
    k2: Vec3 = field(default=(3.0, 3.0, 3.0), metadata=_doc(
        "backstepping k_{x2}, k_{y2}, k_{z2} of eq. 10, 1/s, Table II: 3", positive, SLIDING))
    alpha: Vec3 = field(default=(2.0, 2.0, 2.0), metadata=_doc(
        "alpha of eq. 24 per (roll, pitch, yaw), Table II: 2", positive, ("intsm",)))
    r: Vec3 = field(default=(4.0, 4.0, 4.0), metadata=_doc(
        "r of eq. 24, Table II: 4", positive, ("intsm",)))
    beta: Vec3 = field(default=(1.0, 1.0, 1.0), metadata=_doc(
        "beta of eq. 24 (intsm, Table II: 1) or of the NTSM surface s = e_1 + sig(e_2)^(p/q) "
        "/ beta (ntsm)", positive, ("intsm", "ntsm")))
    p: int = field(default=5, metadata=_doc("p of eq. 24-25, Table II: 5", positive_odd,
                                            ("intsm", "ntsm")))
    q: int = field(default=3, metadata=_doc("q of eq. 24-25, Table II: 3", positive_odd,
                                            ("intsm", "ntsm")))
    slope: Vec3 = field(default=(10.0, 10.0, 10.0), metadata=_doc(
        "lambda of the linear surface s = e_2 + lambda e_1 per (roll, pitch, yaw), 1/s",
        positive, ("smc",)))
    ks: Vec3 = field(default=(3.0, 3.0, 3.0), metadata=_doc(
        "switching gains K_s of eq. 21, N m, Table II: 3", non_negative, SLIDING))
    switching: Literal["sgn", "sat"] = field(default="sgn", metadata=_doc(
        "switching law of eq. 21: sgn (paper) or sat(s / boundary_layer)", kinds=SLIDING))
    boundary_layer: Vec3 = field(default=(0.05, 0.05, 0.05), metadata=_doc(
        "boundary-layer width of the sat law, in units of s (rad)", positive, SLIDING,
        when={"switching": ("sat",)}))
    estimator: bool = field(default=False, metadata=_doc(
        "use the disturbance estimator of eq. 32 (and subtract D-hat in eq. 21)",
        kinds=("intsm",)))
    estimator_start: float = field(default=0.0, metadata=_doc(
        "time the estimator is switched on, s (Case 1: 40)", non_negative, ("intsm",)))
    adaptation_gain: Vec3 = field(default=(1.0, 1.0, 1.0), metadata=_doc(
        "gamma in dD/dt = gamma s Gamma_3 (eq. 32 has 1)", non_negative, ("intsm",)))
    filter_frequency: float = field(default=40.0, metadata=_doc(
        "natural frequency of the command filter that gives the desired angles' derivatives, "
        "rad/s (assumption; PAPER_NOTES 7)", positive, SLIDING))
    filter_damping: float = field(default=1.0, metadata=_doc(
        "damping ratio of the command filter (assumption)", positive, SLIDING))
    # pid: the PX4 / Crazyflie cascade (control/pid.py). The rate loop at 50 rad/s (tau =
    # I K_p e: K_p is its bandwidth) and the attitude at 10 rad/s, tuned by hand (not
    # scripted) on Case 2 (ideal and realistic) and a 2 m + pi rad step; the lateral outer
    # loop matched in stiffness and damping to the paper's backstepping loop, pos_kp *
    # vel_kp = 16 s^-2 and vel_kp = 8 1/s: e'' + 8 e' + 16 e = 0 is (s + 4)^2, eq. 10 with
    # Table II's k1 = 5, k2 = 3; z (no tilt) at 6 1/s and 15 s^-2. The coupled loops' poles
    # are not those numbers, and on 30 ms rotors the rate loop rings (docs/controllers.md).
    pos_kp: Vec3 = field(default=(2.0, 2.0, 2.5), metadata=_doc(
        "position P gain per (x, y, z), 1/s: v_sp = v_d + pos_kp (p_d - p) (PX4 MPC_XY_P "
        "0.95, MPC_Z_P 1)", positive, ("pid",)))
    vel_kp: Vec3 = field(default=(8.0, 8.0, 6.0), metadata=_doc(
        "velocity P gain per axis, 1/s: m/s^2 per m/s of error (PX4 MPC_XY_VEL_P_ACC 1.8, "
        "MPC_Z_VEL_P_ACC 4)", positive, ("pid",)))
    vel_ki: Vec3 = field(default=(2.0, 2.0, 2.0), metadata=_doc(
        "velocity I gain per axis, 1/s^2 (PX4 MPC_XY_VEL_I_ACC 0.4, MPC_Z_VEL_I_ACC 2)",
        non_negative, ("pid",)))
    vel_kd: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "velocity D gain per axis on the measured acceleration (finite difference over the "
        "period), s * 1/s = dimensionless (PX4 MPC_XY_VEL_D_ACC 0.2)", non_negative,
        ("pid",)))
    vel_int_limit: Vec3 = field(default=(2.0, 2.0, 4.0), metadata=_doc(
        "anti-windup clamp of the velocity integrator (vel_ki times the integral) per axis, "
        "m/s^2 (PX4 clamps z at g)", non_negative, ("pid",)))
    tilt_max: float = field(default=0.6, metadata=_doc(
        "largest tilt of the commanded thrust axis from world z, rad (PX4 MPC_TILTMAX_AIR "
        "45 deg; 0.6 rad = 34 deg leaves thrust margin on 2:1 rotors)", tilt_angle, ("pid",)))
    att_kp: Vec3 = field(default=(10.0, 10.0, 3.0), metadata=_doc(
        "attitude P gain per (roll, pitch, yaw), 1/s: rad/s of rate setpoint per rad of "
        "angle error (PX4 MC_ROLL_P 6.5, MC_YAW_P 2.8)", positive, ("pid",)))
    rate_max: Vec3 = field(default=(3.8, 3.8, 1.5), metadata=_doc(
        "body-rate setpoint limit per (p, q, r), rad/s (PX4 MC_ROLLRATE_MAX 220 deg/s; yaw "
        "lower: the yaw torque is c (4 f_max - T), ~0.24 N m at hover on 2:1 rotors)",
        positive, ("pid",)))
    rate_kp: Vec3 = field(default=(50.0, 50.0, 15.0), metadata=_doc(
        "body-rate P gain per axis, 1/s: tau = I (rate_kp e_omega + ...), so it is the rate "
        "loop's bandwidth in rad/s", positive, ("pid",)))
    rate_ki: Vec3 = field(default=(50.0, 50.0, 15.0), metadata=_doc(
        "body-rate I gain per axis, 1/s^2 (its zero rate_ki / rate_kp = 1 rad/s is well "
        "below the rate loop's bandwidth)", non_negative, ("pid",)))
    rate_kd: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "body-rate D gain per axis on the measured angular acceleration (finite difference), "
        "dimensionless (PX4 MC_ROLLRATE_D)", non_negative, ("pid",)))
    rate_int_limit: Vec3 = field(default=(2.0, 2.0, 1.0), metadata=_doc(
        "anti-windup clamp of the rate integrator per axis, rad/s^2 (2 rad/s^2 = 0.15 N m on "
        "roll, above the Table I disturbance's 0.12 N m)", non_negative, ("pid",)))
    gyroscopic_feedforward: bool = field(default=True, metadata=_doc(
        "add omega x I omega to the rate loop's torque (PX4 and Crazyflie omit it)",
        kinds=("pid",)))
    # se3: Lee, Leok & McClamroch (2010) (control/se3.py). Unset gains come from its design
    # rule at the controller's design model (se3.design_rule): every loop critically
    # damped, position at 4 rad/s ((s + 4)^2, the backstepping loop's with Table II's k1, k2),
    # roll and pitch at 16 rad/s, yaw at 4 rad/s; for the Table I vehicle kx = 24, kv = 12,
    # kr = (19.2, 19.2, 2.08), komega = (2.4, 2.4, 1.04).
    kx: Vec3 | None = field(default=None, metadata=_doc(
        "position gain k_x per (x, y, z), N/m (Lee 2010: 16 m for m = 4.34 kg)", positive,
        ("se3",), unset="m w^2, w = 4 rad/s, m the design model's (controller.plant_model; Table I "
                      "vehicle: 24)"))
    kv: Vec3 | None = field(default=None, metadata=_doc(
        "velocity gain k_v per axis, N s/m (Lee 2010: 5.6 m)", positive, ("se3",),
        unset="2 m w, w = 4 rad/s, m the design model's (Table I vehicle: 12)"))
    kr: Vec3 | None = field(default=None, metadata=_doc(
        "attitude gain k_R per body (x, y, z), N m per unit of e_R (Lee 2010: 8.81)",
        positive, ("se3",),
        unset="I w^2, w = (16, 16, 4) rad/s, I the design model's (Table I vehicle: 19.2, "
              "19.2, 2.08)"))
    komega: Vec3 | None = field(default=None, metadata=_doc(
        "angular-rate gain k_Omega per body axis, N m s/rad (Lee 2010: 2.54)", positive,
        ("se3",), unset="2 I w, w = (16, 16, 4) rad/s, I the design model's (Table I vehicle: "
                           "2.4, 2.4, 1.04)"))
    max_tilt: float | None = field(default=None, metadata=_doc(
        "protection (not in the paper): the outer loop's acceleration command is limited so "
        "the thrust tilts at most this much, rad, with U_z kept >= 0.2 g (none: the paper)",
        tilt_angle, (*SLIDING, "se3"),
        unset="none (off: the paper)"))
    yaw_frame: Literal["reference", "measured"] = field(default="reference", metadata=_doc(
        "protection: rotate eq. 18-19's lateral command by the reference yaw psi_d (the paper) "
        "or by the measured yaw; pid: take R_d's roll and pitch at psi_d (Crazyflie's Euler "
        "errors) or at the measured yaw (tilt first, as PX4's reduced attitude)",
        kinds=(*SLIDING, "pid")))
    reference_filter: float | None = field(default=None, metadata=_doc(
        "protection: natural frequency of a critically damped filter on the reference "
        "position and yaw, rad/s, whose output (with its derivatives as feed-forward) the "
        "controller tracks, so reference steps are smooth (none: the paper)", positive,
        SLIDING,
        unset="none (off: the paper)"))
    reference_filter_yaw: float | None = field(default=None, metadata=_doc(
        "protection: the reference prefilter's natural frequency for the yaw, rad/s (none: "
        "reference_filter's); the yaw has a fraction of the roll/pitch authority, so a yaw "
        "step wants a slower filter", positive, SLIDING,
        unset="reference_filter's"))
    estimator_bound: Vec3 | None = field(default=None, metadata=_doc(
        "protection: D-hat of eq. 32 is projected onto [-bound, bound] per axis, N m, so the "
        "estimate cannot wind up (none: the paper)", positive, ("intsm",),
        unset="none (off: the paper)"))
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
    """Desired trajectory, relative to the initial position (Table III's origin).

    Each key applies to some kinds only (the last column); one given under another kind is
    an error. Trajectories: :mod:`quad_vtol.sim.references`, :mod:`quad_vtol.sim.trajectories`.
    """

    kind: Literal["vtol", "hover", "waypoints", "attitude", "circle", "lemniscate",
                  "polynomial", "python"] = field(default="vtol", metadata=_doc(
        "vtol: Table III; hover: hold a point; waypoints: piecewise steps or ramps; attitude: "
        "constant attitude at the initial altitude (Case 1); circle; lemniscate: a figure-8 "
        "(Gerono); polynomial: minimum snap through the waypoints at their times; python: a "
        "user function of t (reference.path)"))
    climb_rate: float = field(default=0.1, metadata=_doc(
        "vtol: climb and descent speed, m/s, Table III: 0.1", positive, ("vtol",)))
    hover_height: float = field(default=1.0, metadata=_doc(
        "vtol: hover height above the start, m, Table III: 1", positive, ("vtol",)))
    hover_duration: float = field(default=10.0, metadata=_doc(
        "vtol: hover time, s, Table III: 10 (10 < t <= 20)", non_negative, ("vtol",)))
    position: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "hover: position relative to the start, m", kinds=("hover",)))
    psi: float = field(default=0.0, metadata=_doc(
        "desired yaw, rad, Table III: 0", kinds=("vtol", "hover", *PERIODIC_PATHS),
        when={"yaw": ("fixed",)}))
    attitude: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "attitude: desired (phi, theta, psi), rad, Case 1: 0", kinds=("attitude",)))
    times: tuple[float, ...] = field(default=(), metadata=_doc(
        "waypoints: times at which each waypoint becomes active (polynomial: is passed), s "
        "(increasing, first 0)", kinds=("waypoints", "polynomial")))
    waypoints: tuple[tuple[float, float, float, float], ...] = field(default=(), metadata=_doc(
        "waypoints: rows (x, y, z, psi) relative to the start, m and rad",
        kinds=("waypoints", "polynomial")))
    interpolation: Literal["step", "linear"] = field(default="step", metadata=_doc(
        "waypoints: step (hold each) or linear (ramp between them)", kinds=("waypoints",)))
    radius: float = field(default=1.0, metadata=_doc(
        "circle: radius, m", positive, ("circle",)))
    speed: float | None = field(default=None, metadata={**_doc(
        "circle: speed along the circle after the ramp, m/s (give speed or period)", positive,
        ("circle",)), "unset": "1 m/s"})
    period: float | None = field(default=None, metadata={**_doc(
        "time of one lap after the ramp, s (circle: 2 pi radius / speed)", positive,
        PERIODIC_PATHS), "unset": "circle: from speed; lemniscate: 10 s"})
    center: tuple[float, float] | None = field(default=None, metadata={**_doc(
        "(x, y) of the path's centre relative to the start, m; the path starts at its point "
        "nearest the start (circle) or at its crossing point, the centre (lemniscate)",
        kinds=PERIODIC_PATHS), "unset": "through the start: circle (-radius, 0), lemniscate "
                                        "(0, 0)"})
    height: float = field(default=0.0, metadata=_doc(
        "z of the path's plane above the start, m (above 0 from the ground: a step at t = 0; "
        "start in the air with initial.position instead)", kinds=PERIODIC_PATHS))
    size: tuple[float, float] = field(default=(1.0, 0.5), metadata=_doc(
        "lemniscate: half-extents (a, b), m: x = a sin theta, y = b sin 2 theta (Gerono's "
        "figure-8 for b = a / 2)", positive, ("lemniscate",)))
    direction: Literal["ccw", "cw"] = field(default="ccw", metadata=_doc(
        "ccw: theta increases (circle counter-clockwise seen from above; lemniscate: leaves "
        "the crossing towards +x, +y, its x > 0 lobe clockwise); cw: the reverse",
        kinds=PERIODIC_PATHS))
    yaw: Literal["fixed", "tangent"] = field(default="fixed", metadata=_doc(
        "fixed: psi_d = reference.psi; tangent: facing the direction of travel (unwrapped, "
        "continuous)", kinds=PERIODIC_PATHS))
    ramp_time: float = field(default=2.0, metadata=_doc(
        "time over which the angular speed rises from 0 (quintic smoothstep, so velocity, "
        "acceleration and jerk start at 0), s; 0: start at full speed", non_negative,
        PERIODIC_PATHS))
    path: str = field(default="", metadata=_doc(
        "python: the user function f(t) -> (position, velocity, acceleration, psi), "
        "\"file.py:function\" (relative to the scenario file's folder) or "
        "\"package.module:function\"", kinds=("python",)))


@dataclass(frozen=True)
class TorqueDisturbanceParams:
    """Table I torque disturbance d(t), applied in the body frame."""

    kind: Literal["paper", "none"] = field(default="paper", metadata=_doc(
        "paper: d = 0.05 sin(20 t) + 0.05 cos(10 t) + 0.02 N m on each axis (Table I)"))
    scale: Vec3 = field(default=(1.0, 1.0, 1.0), metadata=_doc(
        "factor on d per body axis (roll, pitch, yaw)"))
    scale_to_weight: bool = field(default=False, metadata=_doc(
        "true: d is also multiplied by m g l / (m g l of Table I) = m g l / 4.85595 N m, the "
        "vehicle's weight moment over the paper vehicle's, so it is the same share of the roll "
        "and pitch authority on any vehicle (1 on Table I's)", kinds=("paper",)))


def nonzero_vector(value: Any) -> str | None:
    """A vector that is not (0, 0, 0) (a direction, normalised where it is used)."""
    return None if any(v != 0 for v in value) else "expected a non-zero direction vector"


def low_altitude(value: Any) -> str | None:
    """A height in [0, 1000 ft) m: MIL-F-8785C's low-altitude turbulence model."""
    return None if 0 <= value < 304.8 else ("expected a height from 0 to 304.8 m (1000 ft, "
                                            "the low-altitude Dryden model)")


#: Wind kinds that give an air velocity (sim/wind.py), not a force.
AIR_VELOCITY_WINDS = ("steady", "one_minus_cosine", "dryden", "csv")


@dataclass(frozen=True)
class WindParams:
    """Wind: a world-frame force (gusts, constant: the paper's) or an air velocity that
    [vehicle.aero] turns into a force (steady, one_minus_cosine, dryden, csv)."""

    kind: Literal["gusts", "constant", "steady", "one_minus_cosine", "dryden", "csv", "none"] = (
        field(default="gusts", metadata=_doc(
            "gusts: square force pulses (Case 2); constant: a steady force; steady: a steady "
            "air velocity; one_minus_cosine: MIL-F-8785C discrete gusts of air; dryden: "
            "MIL-F-8785C low-altitude turbulence on a mean wind; csv: a measured air velocity "
            "series; none (the air-velocity kinds act through [vehicle.aero])")))
    force: Vec3 = field(default=(1.0, 1.0, 0.0), metadata=_doc(
        "gust or constant force in the world frame, N (assumption: 1 N along +x and +y); in "
        "units of the weight m g with scale_to_weight", kinds=("gusts", "constant")))
    scale_to_weight: bool = field(default=False, metadata=_doc(
        "true: force is given in units of the vehicle's weight m g (force = [0.068, 0.068, "
        "0] is Case 2's 1 N on the 1.5 kg Table I vehicle), i.e. multiplied by m g",
        kinds=("gusts", "constant")))
    scale: float = field(default=1.0, metadata=_doc(
        "factor on force, or on the air velocity (its amplitude; one number to vary in a "
        "sweep)", non_negative))
    gust_times: tuple[float, ...] = field(default=(5.0, 12.0, 24.0), metadata=_doc(
        "gust start times, s (Case 2: 5, 12, 24)", non_negative,
        ("gusts", "one_minus_cosine")))
    gust_duration: float = field(default=1.0, metadata=_doc(
        "length of each gust, s (assumption)", positive, ("gusts",)))
    speed: float = field(default=5.0, metadata=_doc(
        "steady: the wind speed; dryden: the mean wind speed, m/s (assumption: 5)",
        non_negative, ("steady", "dryden")))
    direction: Vec3 = field(default=(1.0, 0.0, 0.0), metadata=_doc(
        "where the air moves to, world frame, normalised (dryden: horizontal, z = 0; its "
        "turbulence u is along it, v across, w vertical)", nonzero_vector,
        ("steady", "one_minus_cosine", "dryden")))
    amplitude: float = field(default=5.0, metadata=_doc(
        "V_m, the gust's peak air speed, m/s (assumption)", non_negative,
        ("one_minus_cosine",)))
    gust_length: float = field(default=10.0, metadata=_doc(
        "d_m, distance from the gust's start to its peak, m (MIL-F-8785C; the whole gust is "
        "2 d_m, crossed at airspeed: it lasts 2 d_m / V) (assumption)", positive,
        ("one_minus_cosine",)))
    airspeed: float | None = field(default=None, metadata={**_doc(
        "V, the speed at which the air passes the vehicle (Taylor's frozen turbulence), m/s: "
        "one_minus_cosine: crosses gust_length; dryden: the forming filters' V, at least 1 "
        "m/s", positive, ("one_minus_cosine", "dryden")),
        "unset": "dryden: max(speed, 1 m/s); one_minus_cosine: 5 m/s (assumption)"})
    intensity: Literal["light", "moderate", "severe", "explicit"] = field(
        default="light", metadata=_doc(
            "W20 (wind speed at 20 ft) 15, 30, 45 kt: sigma_w = 0.1 W20, sigma_u = sigma_v = "
            "sigma_w / (0.177 + 0.000823 h)^0.4, lengths from altitude; explicit: sigma and "
            "length_scale", kinds=("dryden",)))
    altitude: float = field(default=1.0, metadata=_doc(
        "h, height above the ground for the intensities and length scales, m, below 1000 ft; "
        "floored at 10 ft = 3.048 m (the model's lower end) (assumption: 1, the hover "
        "height)", low_altitude, when={"kind": ("dryden",),
                                       "intensity": ("light", "moderate", "severe")}))
    sigma: Vec3 = field(default=(1.5, 1.5, 0.75), metadata=_doc(
        "(sigma_u, sigma_v, sigma_w), m/s: along the mean wind, across it, vertical (default: "
        "light at 10 ft)", non_negative, when={"kind": ("dryden",),
                                                "intensity": ("explicit",)}))
    length_scale: Vec3 = field(default=(23.0, 23.0, 3.048), metadata=_doc(
        "(L_u, L_v, L_w), m (default: MIL-F-8785C at 10 ft: L_u = L_v = h / (0.177 + "
        "0.000823 h)^1.2, L_w = h, h in ft)", positive, when={"kind": ("dryden",),
                                                              "intensity": ("explicit",)}))
    path: str = field(default="", metadata=_doc(
        "CSV file of the air velocity: rows t (s, increasing), wx, wy, wz (m/s, world), an "
        "optional header t,wx,wy,wz; interpolated linearly, held before the first and after "
        "the last row; relative to the scenario file's folder", file_path, ("csv",)))


@dataclass(frozen=True)
class DisturbanceParams:
    """Disturbances; they enter MuJoCo only through xfrc_applied."""

    torque: TorqueDisturbanceParams = field(default_factory=TorqueDisturbanceParams)
    wind: WindParams = field(default_factory=WindParams)


#: Most control periods of sensor latency: the pending measurements are a tuple copied every
#: period (1 s at the default 1 kHz; a quadrotor is unflyable far below that).
MAX_LATENCY_PERIODS = 1000


def latency(value: Any) -> str | None:
    """A whole number of control periods from 0 to :data:`MAX_LATENCY_PERIODS`."""
    if 0 <= value <= MAX_LATENCY_PERIODS:
        return None
    return f"expected 0 to {MAX_LATENCY_PERIODS} control periods"


#: Where the [sensors] keys apply: with the sensor model on.
SENSING = {"enabled": (True,)}


@dataclass(frozen=True)
class SensorParams:
    """What the controller measures: noise, bias random walks, latency, a slower position loop.

    Off by default (the paper's perfect state feedback). Per-axis values are (x, y, z) in the
    world frame, (phi, theta, psi) for the attitude and (p, q, r) in the body frame for the
    rates; one number stands for all three. Seeded from sim.seed (quad_vtol.sim.sensors).
    """

    enabled: bool = field(default=False, metadata=_doc(
        "measure the state through this model (false: the controller sees the truth; the "
        "other [sensors] keys apply only when it is true)"))
    position_noise: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "standard deviation of the white noise on the position, m", non_negative, when=SENSING))
    velocity_noise: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "standard deviation of the white noise on the velocity, m/s", non_negative,
        when=SENSING))
    attitude_noise: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "standard deviation of the white noise on (phi, theta, psi), rad", non_negative,
        when=SENSING))
    rate_noise: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "standard deviation of the white noise on the body rates (p, q, r), rad/s",
        non_negative, when=SENSING))
    position_bias_walk: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "position bias random walk: standard deviation of its increments per sqrt(s), "
        "m/sqrt(s) (variance sigma^2 t)", non_negative, when=SENSING))
    velocity_bias_walk: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "velocity bias random walk, m/s/sqrt(s)", non_negative, when=SENSING))
    attitude_bias_walk: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "attitude bias random walk, rad/sqrt(s)", non_negative, when=SENSING))
    rate_bias_walk: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "body-rate (gyro) bias random walk, rad/s/sqrt(s)", non_negative, when=SENSING))
    position_bias: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "initial position bias, m", when=SENSING))
    velocity_bias: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "initial velocity bias, m/s", when=SENSING))
    attitude_bias: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "initial attitude bias, rad", when=SENSING))
    rate_bias: Vec3 = field(default=(0.0, 0.0, 0.0), metadata=_doc(
        "initial body-rate bias, rad/s", when=SENSING))
    latency_periods: int = field(default=0, metadata=_doc(
        "latency N, control periods: the controller sees at period k the measurement of the "
        f"truth at k - N (the first N periods: of the initial state); at most "
        f"{MAX_LATENCY_PERIODS}", latency, when=SENSING))
    position_rate: float = field(default=0.0, metadata=_doc(
        "rate of the position and velocity measurements, Hz, held in between (e.g. 100 at a "
        "1 kHz controller.rate, which it must divide); 0: every control period",
        non_negative, when=SENSING))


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
        "MuJoCo: ground contact (false: the paper's model, which has no ground). Either way "
        "a rotor disc, an arm or the hull below z = 0 ends the run as diverged (a ground "
        "strike: only the landing gear may touch the ground)"))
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
        "MCAP path, relative to the current directory (an output, like --out); empty: "
        "runs/<scenario name>.mcap, or runs/<scenario name>-<8 hex digits>.mcap for a run "
        "with --set or --duration (the CLI's --out wins)", file_path))
    flush_interval: float = field(default=1.0, metadata=_doc(
        "longest wall time between flushes of the log to disk, s", positive))


@dataclass(frozen=True)
class Scenario:
    """A whole scenario: one flight of one vehicle."""

    name: str = field(default="scenario", metadata=_doc(
        "run name, a file name (no '/', at most 200 bytes): the default log is runs/<name>.mcap; "
        "a file without it is named after its stem (\"scenario\" is the name of a Scenario "
        "built in Python without one)",
        file_stem))
    description: str = field(default="", metadata=_doc("free text"))
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    initial: InitialParams = field(default_factory=InitialParams)
    sim: SimParams = field(default_factory=SimParams)
    log: LogParams = field(default_factory=LogParams)


