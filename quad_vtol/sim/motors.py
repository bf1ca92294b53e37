"""Rotor-speed motors in the plants: the state of ``vehicle.rotor = "speed"``.

:class:`~quad_vtol.vehicle.rotors.RotorSpeedModel` is the law (f = k_f omega^2, first-order
speed response with spin-up and spin-down time constants); :class:`MotorState` is what a
plant keeps between physics steps: the four rotor speeds and, with an ESC delay, the speed
commands still on their way. Elementwise: Python floats for one run, (m,) arrays per rotor for
a batch. Each physics step the plant writes ``forces()`` into ctrl (the actuators are then
ideal force actuators) and calls ``advance(h)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from quad_vtol.control.elementwise import Value
from quad_vtol.vehicle.rotors import RotorSpeedModel


class MotorState:
    """The rotors' speeds (rad/s) and pending speed commands.

    Args:
        motor: the rotor-speed model (the same for every member of a batch).
        members: None for one run (floats), else the number of members (arrays).
    """

    def __init__(self, motor: RotorSpeedModel, members: int | None = None) -> None:
        self.motor = motor
        self.members = members
        self.reset()

    def _idle(self) -> Value:
        idle = self.motor.omega_min
        return idle if self.members is None else np.full(self.members, idle)

    def reset(self) -> None:
        """Every rotor at its idle speed omega_min (armed, on the ground), no command yet."""
        self.omega: list[Value] = [self._idle() for _ in range(4)]
        self.command: list[Value] = list(self.omega)
        self._pending: list[list[Value]] = []

    def order(self, forces: Sequence[Value]) -> None:
        """The mixer's rotor forces (N) of this control period, as speed commands that reach
        the motors ``esc_delay`` periods later."""
        command = [self.motor.speed_command(f) for f in forces]
        self._pending.append(command)
        if len(self._pending) > self.motor.esc_delay:
            self.command = self._pending.pop(0)

    def forces(self) -> tuple[Value, ...]:
        """The rotors' thrusts now, k_f omega^2, N."""
        return tuple(self.motor.thrust(w) for w in self.omega)

    def advance(self, h: float) -> None:
        """The speeds after one physics step of h s under the current commands."""
        self.omega = [self.motor.step(w, c, h) for w, c in zip(self.omega, self.command,
                                                               strict=True)]

    def keep(self, live: np.ndarray) -> None:
        """A batch's live members only (positions among the current ones)."""
        self.omega = [w[live] for w in self.omega]
        self.command = [c[live] for c in self.command]
        self._pending = [[c[live] for c in p] for p in self._pending]
        self.members = len(live)
