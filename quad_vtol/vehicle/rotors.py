"""Rotor-speed motors: omega with first-order dynamics, thrust k_f omega^2, yaw k_m omega^2.

A rotor's speed omega (rad/s) follows its speed command omega_c as a first-order lag, with a
spin-up time constant when omega_c > omega and a spin-down one otherwise (Aerial Gym's and
PX4 Gazebo's ``MulticopterMotorModel``, ``timeConstantUp`` / ``timeConstantDown``):

    d omega / dt = (omega_c - omega) / tau,   tau = tau_up if omega_c > omega else tau_down

Over a step h with omega_c held the exact solution is
``omega(h) = omega_c + (omega - omega_c) exp(-h / tau)``. The rotor pushes
``f = k_f omega^2`` (N) along its axis and reacts with a yaw moment ``k_m omega^2`` (N m), so
eq. 4's yaw coefficient is ``c = k_m / k_f`` (m). The mixer's force commands become speed
commands through :meth:`RotorSpeedModel.speed_command` (``f = k_f omega^2`` inverted and
clipped to the speed limits).

Every method is elementwise: Python floats for one rotor of one run, or numpy arrays (four
rotors, a batch of runs), with the same arithmetic (:func:`quad_vtol.control.elementwise.ops`),
so an array entry equals the float computation bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quad_vtol.control.elementwise import Value, ops


@dataclass(frozen=True)
class RotorSpeedModel:
    """One rotor's speed dynamics and aerodynamics (the same for all four rotors).

    Attributes:
        kf: thrust coefficient k_f, N/(rad/s)^2: f = k_f omega^2.
        km: yaw-moment coefficient k_m, N m/(rad/s)^2: reaction moment k_m omega^2
            (c = k_m / k_f, m, is eq. 4's yaw coefficient).
        spin_up: time constant while speeding up (omega_c > omega), s; 0: no lag.
        spin_down: time constant while slowing down (omega_c <= omega), s; 0: no lag.
        omega_min: lowest rotor speed, rad/s (an armed motor's idle; 0 allowed).
        omega_max: highest rotor speed, rad/s.
        esc_delay: ESC delay, control periods: the speed command issued at period k is the
            motor's command from period k + esc_delay on (0: none). The plant applies it;
            this model only carries the number.
    """

    kf: float
    km: float
    spin_up: float
    spin_down: float
    omega_min: float
    omega_max: float
    esc_delay: int = 0

    def __post_init__(self) -> None:
        if not (self.kf > 0 and self.km > 0):
            raise ValueError(f"kf and km must be positive, found {self.kf!r}, {self.km!r}")
        if not (self.spin_up >= 0 and self.spin_down >= 0):
            raise ValueError("spin_up and spin_down must be >= 0 s")
        if not 0 <= self.omega_min < self.omega_max:
            raise ValueError("expected 0 <= omega_min < omega_max (rad/s), found "
                             f"{self.omega_min!r}, {self.omega_max!r}")
        if self.esc_delay < 0:
            raise ValueError(f"esc_delay must be >= 0 periods, found {self.esc_delay!r}")

    @property
    def yaw_moment_coeff(self) -> float:
        """c = k_m / k_f of eq. 4, m."""
        return self.km / self.kf

    @property
    def thrust_min(self) -> float:
        """k_f omega_min^2, N: the least force a rotor gives."""
        return self.kf * self.omega_min * self.omega_min

    @property
    def thrust_max(self) -> float:
        """k_f omega_max^2, N: the most force a rotor gives."""
        return self.kf * self.omega_max * self.omega_max

    def speed_command(self, force_command: Value) -> Value:
        """The speed command for a force command: f = k_f omega^2 inverted, clipped.

        Args:
            force_command: commanded rotor force f (N), a float or an array (negative
                forces ask for the lowest speed).

        Returns:
            omega_c = sqrt(max(f, 0) / k_f) limited to [omega_min, omega_max], rad/s, of the
            kind of ``force_command``.
        """
        xp = ops(force_command)
        omega = xp.sqrt(xp.maximum(force_command, 0.0) / self.kf)
        return xp.clip(omega, self.omega_min, self.omega_max)

    def decay(self, h: float) -> tuple[float, float]:
        """(exp(-h / spin_up), exp(-h / spin_down)): the share of the speed error left after
        a step of h s, speeding up and slowing down (0 for a zero time constant)."""
        up = math.exp(-h / self.spin_up) if self.spin_up > 0 else 0.0
        down = math.exp(-h / self.spin_down) if self.spin_down > 0 else 0.0
        return up, down

    def step(self, omega: Value, omega_command: Value, h: float) -> Value:
        """The rotor speed after h s with ``omega_command`` held: the exact first-order
        response, with the spin-up time constant where omega_command > omega and the
        spin-down one elsewhere (elementwise).

        Args:
            omega: rotor speed now, rad/s (float or array).
            omega_command: speed command held over the step, rad/s (clipped to
                [omega_min, omega_max] here too, so any command is safe).
            h: step, s (a float shared by every element).

        Returns:
            omega_c + (omega - omega_c) exp(-h / tau), rad/s, of the kind of the operands.
        """
        xp = ops(omega if isinstance(omega, np.ndarray) else omega_command)
        command = xp.clip(omega_command, self.omega_min, self.omega_max)
        up, down = self.decay(h)
        left = xp.where(command > omega, up, down)
        return command + (omega - command) * left

    def thrust(self, omega: Value) -> Value:
        """f = k_f omega^2, N, for rotor speed omega (rad/s)."""
        return self.kf * (omega * omega)

    def yaw_moment(self, omega: Value) -> Value:
        """Reaction moment magnitude k_m omega^2, N m, for rotor speed omega (rad/s); its sign
        is the rotor's spin direction (eq. 4: rotors 1 and 3 negative, 2 and 4 positive)."""
        return self.km * (omega * omega)
