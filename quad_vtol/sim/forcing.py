"""What the MuJoCo plants write besides the rotor commands, and what the rotors apply.

:class:`Forcing` is everything written before each physics step (elementwise, so one object
serves a single run on floats and a batch on arrays): the scenario's disturbances as
``xfrc_applied`` (force world, torque rotated body -> world), plus the paper-model switches of
``[sim]``: eq. 2's drag on the Euler rates instead of the body rates (a body torque) and the
cancelled gyroscopic torque (``qfrc_applied`` = omega x I omega on the rotational dofs).

:func:`start_forces` is the force each rotor applies for the state at the start of a control
period: MuJoCo's actuator model (mj_fwdActuation) for the actuators of models/quadrotor.xml,
evaluated at that state with the period's command. It is what ``/quad/control`` logs as
``f*_applied``: after mj_step, MjData's ``actuator_force`` holds the last integrator stage's
(under RK4 about one step ahead of the activation the state has).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from quad_vtol.control.elementwise import Value, ops
from quad_vtol.sim.aero import aero_force
from quad_vtol.vehicle.kinematics import euler_rates, quat_to_euler, rotate
from quad_vtol.vehicle.model import Handles


@dataclass(frozen=True)
class Forcing:
    """The inputs written before each physics step.

    Args:
        disturbance: t (s) -> (force world N, torque body N m), elementwise.
        wind: t (s) -> air velocity (world, m/s) (:mod:`quad_vtol.sim.wind`), or None.
        aero: the drag coefficients (:class:`quad_vtol.sim.aero.AeroParams`), or None: the
            air-relative velocity's body and rotor drag is added to the force.
        euler_damping: (l K_phi, l K_theta, K_psi), N m s, when eq. 2's drag acts on the
            Euler rates (``sim.rotational_drag_frame = "euler"``), else None.
        inertia: (I_x, I_y, I_z), kg m^2, when the gyroscopic torque is cancelled
            (``sim.gyroscopic = false``), else None.
    """

    disturbance: Any
    euler_damping: Sequence[Value] | None = None
    inertia: Sequence[Value] | None = None
    wind: Any = None
    aero: Any = None

    @property
    def moving(self) -> bool:
        """Whether the forcing depends on the motion (velocity, body rates): drag, the
        Euler-rate damping or the gyroscopic cancellation."""
        return not (self.aero is None and self.euler_damping is None and self.inertia is None)

    def __call__(self, t: float, quat: Sequence[Value], omega: Sequence[Value],
                 velocity: Sequence[Value] = (0.0, 0.0, 0.0),
                 rotor_forces: Sequence[Value] | None = None
                 ) -> tuple[tuple, tuple, tuple | None]:
        """At time t (s), attitude ``quat`` (w, x, y, z), body rates ``omega`` (rad/s), world
        velocity ``velocity`` (m/s) and rotor forces (N, for the rotor drag): (disturbance:
        force world N (with the drag) + torque body N m + air velocity world m/s;
        xfrc_applied: force and torque, world; qfrc_applied on the rotational dofs, N m, or
        None)."""
        force, torque = self.disturbance(t)
        air = self.wind(t) if self.wind is not None else (0.0, 0.0, 0.0)
        if self.aero is not None:
            relative = tuple(w - v for w, v in zip(air, velocity, strict=True))
            drag = aero_force(self.aero, relative, quat, rotor_forces)
            force = tuple(f + d for f, d in zip(force, drag, strict=True))
        dist = (*force, *torque, *air)
        if self.euler_damping is not None:
            phi, theta, _ = quat_to_euler(*quat)
            rates = euler_rates(phi, theta, *omega)
            torque = tuple(a - d * rate for a, d, rate in
                           zip(torque, self.euler_damping, rates, strict=True))
        xfrc = (*force, *rotate(quat, torque))            # torque body -> world
        gyro = None
        if self.inertia is not None:                      # omega x (I omega)
            (p, q, r), (ix, iy, iz) = omega, self.inertia
            gyro = (q * (iz * r) - r * (iy * q), r * (ix * p) - p * (iz * r),
                    p * (iy * q) - q * (ix * p))
        return dist, xfrc, gyro


@dataclass(frozen=True)
class RotorModel:
    """MuJoCo's model of the rotor actuators: force = gain * (act' if lagged else ctrl),
    ctrl and force clamped where limited; act' is the first-order lag's activation one step
    on (``actearly``), as mj_fwdActuation computes it: act + act_dot tau (1 - e^(-h/tau))
    for ``dyntype = filterexact`` (Euler, implicit), act + act_dot h for ``filter`` (RK4;
    :func:`quad_vtol.vehicle.model.lag_dynamics`).

    Args:
        gain: gainprm[0] per rotor (thrust_scale). ctrl_range, force_range: (lo, hi), N, or
        None when not limited. tau: motor time constant, s (None: no lag). timestep: h, s.
        exact_lag: the lag is ``filterexact`` (else ``filter``).
    """

    gain: tuple[float, ...]
    ctrl_range: tuple[float, float] | None
    force_range: tuple[float, float] | None
    tau: float | None
    timestep: float
    exact_lag: bool = True

    @property
    def ideal(self) -> bool:
        """No limits and no lag: the force is gain * ctrl."""
        return self.ctrl_range is None and self.force_range is None and self.tau is None

    @classmethod
    def of(cls, model: mujoco.MjModel, handles: Handles) -> RotorModel:
        acts = [int(a) for a in handles.actuators]
        lagged = {int(model.actuator_dyntype[a]) for a in acts}
        lags = {int(mujoco.mjtDyn.mjDYN_FILTER), int(mujoco.mjtDyn.mjDYN_FILTEREXACT)}
        supported = {int(mujoco.mjtDyn.mjDYN_NONE), *lags}
        if not lagged <= supported or len(lagged) != 1 or any(
                int(model.actuator_gaintype[a]) != int(mujoco.mjtGain.mjGAIN_FIXED)
                or int(model.actuator_biastype[a]) != int(mujoco.mjtBias.mjBIAS_NONE)
                for a in acts):
            raise ValueError("rotor actuators must be fixed-gain, unbiased, with no dynamics "
                             "or a first-order filter")
        a0 = acts[0]
        tau = None
        dyntype = int(model.actuator_dyntype[a0])
        if dyntype in lags:
            tau = float(max(mujoco.mjMINVAL, model.actuator_dynprm[a0, 0]))
        ctrl = tuple(model.actuator_ctrlrange[a0]) if model.actuator_ctrllimited[a0] else None
        force = (tuple(model.actuator_forcerange[a0]) if model.actuator_forcelimited[a0]
                 else None)
        return cls(gain=tuple(float(model.actuator_gainprm[a, 0]) for a in acts),
                   ctrl_range=None if ctrl is None else (float(ctrl[0]), float(ctrl[1])),
                   force_range=None if force is None else (float(force[0]), float(force[1])),
                   tau=tau, timestep=float(model.opt.timestep),
                   exact_lag=dyntype != int(mujoco.mjtDyn.mjDYN_FILTER))


def start_forces(rotors: RotorModel, ctrl: Sequence[Value], act: Sequence[Value] | None
                 ) -> tuple[Value, ...]:
    """Force of each rotor (N) for commands ``ctrl`` and activations ``act`` (the state's,
    None without lag), as mj_fwdActuation gives it. Elementwise."""
    if rotors.ideal:                            # force = gain ctrl (the paper's rotors)
        return tuple(gain * u for gain, u in zip(rotors.gain, ctrl, strict=True))
    xp = ops(ctrl[0])
    out = []
    for j, (gain, u) in enumerate(zip(rotors.gain, ctrl, strict=True)):
        if rotors.ctrl_range is not None:
            u = xp.clip(u, *rotors.ctrl_range)
        if rotors.tau is not None:                 # mj_nextActivation
            a = act[j]
            act_dot = (u - a) / rotors.tau
            if rotors.exact_lag:                   # filterexact
                u = a + act_dot * rotors.tau * (1.0 - math.exp(-rotors.timestep / rotors.tau))
            else:                                  # filter
                u = a + act_dot * rotors.timestep
        force = gain * u
        if rotors.force_range is not None:
            force = xp.clip(force, *rotors.force_range)
        out.append(force)
    return tuple(out)


def member_values(values: Sequence[Value], n: int) -> np.ndarray:
    """(n, len(values)) array of per-member values (floats broadcast)."""
    out = np.empty((n, len(values)))
    for c, v in enumerate(values):
        out[:, c] = v
    return out
