"""Command filter giving the desired angles and their first two derivatives (PAPER_NOTES 7).

Eq. 21 needs d(phi_d)/dt and d^2(phi_d)/dt^2, which the paper never defines: phi_d, theta_d
come out of eq. 18-19 every control period. Each commanded angle u drives a critically
damped (by default) second-order low-pass

    y'' = w^2 (u - y) - 2 zeta w y'

discretised exactly for a zero-order-held input over one control period h:
x_{k+1} = A_d x_k + B_d u_k with x = (y, y'), A_d = expm(A h), B_d = integral_0^h expm(A s) B ds.
The filter's (y, y', y'') replaces (phi_d, phi_d', phi_d'') in the inner loop.
"""

from __future__ import annotations

import numpy as np

from quad_vtol.control.elementwise import Value


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a Taylor series (small matrices)."""
    norm = np.abs(a).sum(axis=1).max()
    squarings = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    scaled = a / 2.0**squarings
    result = np.eye(len(a))
    term = np.eye(len(a))
    for k in range(1, 20):
        term = term @ scaled / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


class CommandFilter:
    """Second-order command filter, stepped once per control period; its methods are
    elementwise over channels (floats or arrays)."""

    def __init__(self, frequency: float, damping: float, period: float) -> None:
        """frequency: natural frequency w, rad/s; damping: zeta; period: h, s."""
        a = np.array([[0.0, 1.0], [-frequency**2, -2.0 * damping * frequency]])
        b = np.array([0.0, frequency**2])
        augmented = np.zeros((3, 3))
        augmented[:2, :2] = a * period
        augmented[:2, 2] = b * period
        phi = expm(augmented)                # [[A_d, B_d], [0, 1]]
        # as Python floats: the per-period update is float arithmetic in a single run
        (self._a00, self._a01), (self._a10, self._a11) = phi[:2, :2].tolist()
        self._b0, self._b1 = phi[:2, 2].tolist()
        self._w2 = float(frequency**2)
        self._2zw = float(2.0 * damping * frequency)

    def reset(self, command: Value) -> tuple[Value, Value]:
        """Filter state (y, y') at rest on ``command``."""
        return command, command * 0.0

    def step(self, y: Value, dy: Value, command: Value) -> tuple[Value, Value, Value]:
        """One period from the state (y, y') with ``command`` held: (y'' now, from the filter
        ODE, and the next y, y', exact for the ZOH input). Elementwise: each argument is one
        channel's value (float) or an array of channels."""
        return (self._w2 * (command - y) - self._2zw * dy,
                self._a00 * y + self._a01 * dy + self._b0 * command,
                self._a10 * y + self._a11 * dy + self._b1 * command)
