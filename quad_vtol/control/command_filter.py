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
    """Second-order command filter for n channels, stepped once per control period."""

    def __init__(self, frequency: float, damping: float, period: float) -> None:
        """frequency: natural frequency w, rad/s; damping: zeta; period: h, s."""
        self.frequency = frequency
        self.damping = damping
        a = np.array([[0.0, 1.0], [-frequency**2, -2.0 * damping * frequency]])
        b = np.array([0.0, frequency**2])
        augmented = np.zeros((3, 3))
        augmented[:2, :2] = a * period
        augmented[:2, 2] = b * period
        phi = expm(augmented)
        self.a_d = phi[:2, :2]
        self.b_d = phi[:2, 2]

    def reset(self, command: np.ndarray) -> np.ndarray:
        """Filter state at rest on ``command``: shape (..., n, 2) holding (y, y')."""
        return np.stack([command, np.zeros_like(command)], axis=-1)

    def outputs(self, state: np.ndarray, command: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, y', y'') of the current state, with y'' from the filter ODE at input ``command``."""
        y, dy = state[..., 0], state[..., 1]
        ddy = self.frequency**2 * (command - y) - 2.0 * self.damping * self.frequency * dy
        return y, dy, ddy

    def advance(self, state: np.ndarray, command: np.ndarray) -> np.ndarray:
        """State after one period with ``command`` held (exact for the ZOH input).

        Written out elementwise (not as a matrix product) so that one run and a batch of
        runs get bit-identical results."""
        (a00, a01), (a10, a11) = self.a_d
        b0, b1 = self.b_d
        y, dy = state[..., 0], state[..., 1]
        return np.stack([a00 * y + a01 * dy + b0 * command,
                         a10 * y + a11 * dy + b1 * command], axis=-1)
