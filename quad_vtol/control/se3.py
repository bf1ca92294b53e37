"""Geometric tracking control on SE(3) (Lee, Leok & McClamroch, IEEE CDC 2010), pure and
batchable.

Lee's frames are z down: world e3 points down, thrust acts along -b3, so
m x'' = m g e3 - f R e3 and the paper's desired force is -(-k_x e_x - k_v e_v - m g e3 +
m x_d''). Here the world is z up and the body FLU with thrust along +b3, so eq. 1 reads
m x'' = f R e3 - m g e3 (- K x', rejected as a disturbance, as Lee's model has no drag).
Setting f R e3 = F_d makes the translational error dynamics
m e_v' = -k_x e_x - k_v e_v + (f R e3 - F_d), Lee's exactly, with

    F_d = -k_x e_x - k_v e_v + m g e3 + m x_d''           (gravity now compensated upward)
    f   = F_d . R e3                                       (Lee eq. 15, sign flipped twice)
    b3d = F_d / |F_d|                                      (Lee: -(...)/|...|, same vector)
    b2d = b3d x b1c / |b3d x b1c|, b1d = b2d x b3d, b1c = (cos psi_d, sin psi_d, 0)

with e_x = x - x_d, e_v = v - v_d (world frame, m, m/s). The rotational dynamics
J Omega' + Omega x J Omega = M are the same in both conventions (body rates, body frame),
so the attitude law keeps Lee's signs:

    e_R     = 1/2 vee(R_d^T R - R^T R_d)                   (Lee eq. 11)
    e_Omega = Omega - R^T R_d Omega_d                      (Lee eq. 12)
    M       = -k_R e_R - k_Omega e_Omega + Omega x J Omega (Lee eq. 16, with Omega_d = 0)

**Omega_d = 0** (and Omega_d' = 0, so the last term of Lee's eq. 16 drops): R_d is not
differentiated. Lee's Omega_d needs x_d''' and the derivative of F_d, i.e. of the measured
acceleration; a finite difference of R_d would turn every reference step (a yaw step of 1
rad is a 1000 rad/s spike at 1 kHz) into a torque impulse. The cost is a lag of order
|Omega_d| k_Omega / k_R behind a moving R_d, small for Case 2, whose R_d moves only with the
gusts. The gains are diagonal (one per axis); Lee's proof takes scalars, and a diagonal
positive definite k_R keeps the attitude error function's properties for a diagonal J.

With an attitude reference (Case 1) or ``position_loop = "z"``, R_d comes from the
reference angles and only the z channel of F_d is used: f = F_d,z / (R e3)_z, the thrust
that meets the vertical demand at the measured attitude (the paper's altitude loop).

**Default gains, by a design rule at the design model** (m, J; each gain the scenario leaves
unset): every loop critically damped, one loop at a time, k_x = m w_x^2 and k_v = 2 m w_x
with w_x = 4 rad/s, so that e'' + 8 e' + 16 e = 0 is (s + 4)^2, the paper's backstepping
position loop with Table II's k1 = 5, k2 = 3 (eq. 10: e'' + (k1 + k2) e' + (1 + k1 k2) e);
k_R = J w_R^2 and k_Omega = 2 J w_R with w_R = 16 rad/s on roll and pitch (4x the position
loop) and 4 rad/s on yaw (its torque is ~0.24 N m at hover on 2:1 rotors). Per unit of
mass and inertia, the gains carry to any vehicle (the Crazyflie preset) as the other kinds'
do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from quad_vtol.control import frames
from quad_vtol.control.cascade import limit_tilt
from quad_vtol.control.design import DesignModel, NumericController, three
from quad_vtol.control.signals import (
    Axes,
    ControlOutput,
    Observation,
    ReferenceSample,
    reference_axes,
)
from quad_vtol.scenario.params import ControllerParams

__all__ = ["Se3Controller", "Se3Gains", "Se3Settings", "Se3State", "attitude_errors",
           "design_rule", "desired_force"]


POSITION_FREQUENCY = 4.0                  # w_x, rad/s: (s + 4)^2, the backstepping loop's
ATTITUDE_FREQUENCY = (16.0, 16.0, 4.0)    # w_R per body axis, rad/s


def design_rule(mass: float, inertia: Axes) -> dict[str, Axes]:
    """The default gains (module docstring): critically damped loops at POSITION_FREQUENCY
    and ATTITUDE_FREQUENCY for a vehicle of mass (kg) and inertia (I_x, I_y, I_z), kg m^2.
    Returns kx (N/m), kv (N s/m), kr (N m), komega (N m s/rad), three floats each."""
    w_x = POSITION_FREQUENCY
    return {"kx": three(mass * w_x * w_x), "kv": three(2.0 * mass * w_x),
            "kr": three([inertia[i] * w * w for i, w in enumerate(ATTITUDE_FREQUENCY)]),
            "komega": three([2.0 * inertia[i] * w for i, w in enumerate(ATTITUDE_FREQUENCY)])}


@dataclass(frozen=True)
class Se3Gains:
    """Lee's gains, diagonal: kx (k_x) per (x, y, z), N/m; kv (k_v), N s/m; kr (k_R) per body
    axis, N m per unit of e_R (sin of the angle for a single-axis error); komega (k_Omega),
    N m s/rad."""

    kx: Axes
    kv: Axes
    kr: Axes
    komega: Axes

    @classmethod
    def from_params(cls, params: ControllerParams, model: DesignModel) -> Se3Gains:
        """The [controller] table's se3 keys, each broadcast to three axes; a key left unset
        is :func:`design_rule`'s at the design model's mass and inertia."""
        rule = design_rule(float(model.mass), model.inertia)
        given = {name: getattr(params, name) for name in rule}
        return cls(**{name: rule[name] if value is None else three(value)
                      for name, value in given.items()})


@dataclass(frozen=True)
class Se3Settings:
    """What a batch shares: the control period h (s; the law is static, h is kept for the
    record), the position loop ('xyz' or 'z' for an attitude reference) and the tilt limit
    of the desired force (rad; None: Lee's law as published)."""

    period: float
    position_loop: str
    max_tilt: float | None = None

    @classmethod
    def from_params(cls, params: ControllerParams) -> Se3Settings:
        return cls(period=1.0 / params.rate, position_loop=params.position_loop,
                   max_tilt=params.max_tilt)


class Se3State(NamedTuple):
    """The law is static (Omega_d = 0): no state."""


# ----------------------------------------------------------------------------- the laws
def desired_force(e_x: frames.Vec, e_v: frames.Vec, a_d: frames.Vec, kx: Axes, kv: Axes,
                  mass: Any, g: Any) -> frames.Vec:
    """F_d = -k_x e_x - k_v e_v + m g e3 + m a_d, world frame (z up), N.

    Args:
        e_x: x - x_d, m; e_v: v - v_d, m/s; a_d: x_d'', m/s^2 (world frame).
        kx, kv: per-axis gains, N/m and N s/m; mass: kg; g: gravity, m/s^2 (positive).
    """
    up = (0.0, 0.0, mass * g)
    return tuple(-kx[i] * e_x[i] - kv[i] * e_v[i] + up[i] + mass * a_d[i]
                 for i in range(3))  # type: ignore[return-value]


def attitude_errors(rot: frames.Mat, rot_d: frames.Mat, omega: frames.Vec
                    ) -> tuple[frames.Vec, frames.Vec]:
    """Lee eq. 11-12 with Omega_d = 0: e_R = 1/2 vee(R_d^T R - R^T R_d) and
    e_Omega = Omega (body frame, rad/s). ``rot``, ``rot_d`` map body to world."""
    rel = frames.transpose_times(rot_d, rot)        # R_d^T R; its transpose is R^T R_d
    e_r = frames.scale(frames.vee_antisymmetric(rel), 0.5)
    return e_r, omega


def moment(e_r: frames.Vec, e_omega: frames.Vec, omega: frames.Vec, kr: Axes,
           komega: Axes, inertia: Axes) -> frames.Vec:
    """Lee eq. 16 with Omega_d = 0: M = -k_R e_R - k_Omega e_Omega + Omega x J Omega, body
    frame, N m (J = diag(inertia), kg m^2; kr = k_R, komega = k_Omega)."""
    j_omega = tuple(inertia[i] * omega[i] for i in range(3))
    gyro = frames.cross(omega, j_omega)  # type: ignore[arg-type]
    return tuple(-kr[i] * e_r[i] - komega[i] * e_omega[i] + gyro[i]
                 for i in range(3))  # type: ignore[return-value]


class Se3Controller(NumericController):
    """Lee, Leok & McClamroch (2010) on SE(3) (module docstring) with the scenario's gains.

    Args:
        settings: what a batch shares (:class:`Se3Settings`).
        gains: :class:`Se3Gains`, per-axis floats or stacked arrays.
        model: the design model (:class:`~quad_vtol.control.design.DesignModel`): mass,
            inertia (J) and g are used; drag and damping are not (Lee's model has none).
    """

    kind = "se3"
    internal_names = ("e_R_x", "e_R_y", "e_R_z", "e_Omega_x", "e_Omega_y", "e_Omega_z")

    Settings = Se3Settings
    Gains = Se3Gains

    @classmethod
    def from_params(cls, params: ControllerParams, **model: Any) -> Se3Controller:
        """As every built-in kind's, with the unset gains by :func:`design_rule` at the
        design model (mass, inertia)."""
        design = DesignModel.of(**model)
        return cls(cls.Settings.from_params(params), cls.Gains.from_params(params, design),
                   design)

    # ------------------------------------------------------------------ the protocol
    def initial_state(self, obs: Observation, ref: ReferenceSample) -> Se3State:
        """No state: the law is static."""
        return Se3State()

    def step(self, t: float, state: Se3State, obs: Observation, ref: ReferenceSample
             ) -> tuple[ControlOutput, Se3State]:
        """One control period at time t (s): f and M to hold (the state stays empty)."""
        g, m = self.gains, self.model
        like = obs.position
        p_d = reference_axes(ref.position, like)
        v_d = reference_axes(ref.velocity, like)
        a_d = reference_axes(ref.acceleration, like)
        e_x = tuple(obs.position[i] - p_d[i] for i in range(3))
        e_v = tuple(obs.velocity[i] - v_d[i] for i in range(3))
        force = desired_force(e_x, e_v, tuple(a_d[i] for i in range(3)), g.kx, g.kv,
                              m.mass, m.gravity_up[2])
        if self.settings.max_tilt is not None:       # the cascade's protection, on F_d
            force = limit_tilt(*force, self.settings.max_tilt, m.mass * m.gravity_up[2])
        phi, theta, psi = obs.euler
        rot = frames.euler_matrix(phi, theta, psi)
        b3 = frames.column(rot, 2)
        if ref.attitude is not None or self._attitude_only:
            att = ref.attitude if ref.attitude is not None else (0.0, 0.0, ref.psi)
            rot_d = frames.euler_matrix(*(a + 0.0 * phi for a in att))
            thrust = force[2] / b3[2]
        else:
            thrust = frames.dot(force, b3)
            rot_d = frames.attitude_from_thrust_axis(frames.normalized(force),
                                                     ref.psi + 0.0 * phi)
        omega = frames.body_rates(phi, theta, *obs.euler_rate)
        e_r, e_omega = attitude_errors(rot, rot_d, omega)
        torque = moment(e_r, e_omega, omega, g.kr, g.komega, m.inertia)
        angle_d = frames.matrix_euler(rot_d)
        internals = {"e_R_x": e_r[0], "e_R_y": e_r[1], "e_R_z": e_r[2],
                     "e_Omega_x": e_omega[0], "e_Omega_y": e_omega[1], "e_Omega_z": e_omega[2]}
        attitude_d: Axes = np.array(angle_d) if isinstance(like, np.ndarray) else angle_d
        out = ControlOutput(wrench=(thrust, torque[0], torque[1], torque[2]),
                            attitude_d=attitude_d, internals=internals)
        return out, state
