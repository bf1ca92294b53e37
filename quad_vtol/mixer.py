"""Eq. 4: rotor forces <-> collective thrust and body torques, and saturation handling.

Eq. 4 (with T = m u)::

    T     =      f1 + f2 + f3 + f4
    tau_1 = l (-f1 - f2 + f3 + f4)
    tau_2 = l (-f1 + f2 + f3 - f4)
    tau_3 = c (-f1 + f2 - f3 + f4)

The rows of the matrix are orthogonal (M M^T = diag(4, 4 l^2, 4 l^2, 4 c^2)), so the
inverse is exact in closed form: M^-1 = M^T diag(1/4, 1/(4 l^2), 1/(4 l^2), 1/(4 c^2)).
"""

from __future__ import annotations

import numpy as np

_SIGNS = np.array([
    [1.0, 1.0, 1.0, 1.0],
    [-1.0, -1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0, 1.0],
])


def allocation_matrix(arm: float, yaw_moment_coeff: float) -> np.ndarray:
    """Eq. 4 as M with [T, tau_1, tau_2, tau_3] = M f (N, N m; f in N)."""
    return _SIGNS * np.array([1.0, arm, arm, yaw_moment_coeff])[:, None]


def inverse_allocation_matrix(arm: float, yaw_moment_coeff: float) -> np.ndarray:
    """The exact inverse of eq. 4: f = M^-1 [T, tau_1, tau_2, tau_3]."""
    scale = 1.0 / (4.0 * np.array([1.0, arm**2, arm**2, yaw_moment_coeff**2]))
    return allocation_matrix(arm, yaw_moment_coeff).T * scale[None, :]


class Mixer:
    """Maps (T, tau) to rotor forces through eq. 4, respecting rotor limits if finite.

    Saturation priority (stated, not from the paper): collective thrust first, then roll
    and pitch torque, then yaw torque. With limits [f_min, f_max]:

    1. T is clipped to [4 f_min, 4 f_max] (then T/4 on each rotor is feasible);
    2. the roll/pitch part is scaled by the largest lambda in [0, 1] that keeps
       T/4 + lambda * f_rp feasible on every rotor;
    3. the yaw part is scaled by the largest kappa in [0, 1] that keeps the sum feasible.

    Each scale is found in closed form per rotor (all parts are linear in it), so the result
    equals the plain inverse whenever the plain inverse is feasible.
    """

    def __init__(self, arm: float, yaw_moment_coeff: float,
                 thrust_min: float = -np.inf, thrust_max: float = np.inf) -> None:
        self.arm = arm
        self.yaw_moment_coeff = yaw_moment_coeff
        self.thrust_min = thrust_min
        self.thrust_max = thrust_max
        self.limited = bool(np.isfinite(thrust_min) or np.isfinite(thrust_max))
        self.inverse = inverse_allocation_matrix(arm, yaw_moment_coeff)

    def forces(self, wrench: np.ndarray) -> tuple[np.ndarray, bool]:
        """Rotor forces f (N, shape (4,)) for [T, tau_1, tau_2, tau_3]; and whether the
        limits changed the request (saturated)."""
        f = _apply(self.inverse, wrench)
        if not self.limited:
            return f, False
        lo, hi = self.thrust_min, self.thrust_max
        if np.all(f >= lo) and np.all(f <= hi):
            return f, False
        thrust = min(max(wrench[0], 4.0 * lo), 4.0 * hi)
        base = np.full(4, thrust / 4.0)
        f_rp = self.inverse[:, 1:3] @ wrench[1:3]
        lam = _largest_feasible_scale(base, f_rp, lo, hi)
        base = base + lam * f_rp
        f_yaw = self.inverse[:, 3] * wrench[3]
        kappa = _largest_feasible_scale(base, f_yaw, lo, hi)
        return np.clip(base + kappa * f_yaw, lo, hi), True

    def forces_batch(self, wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`forces` for a batch of requests, shape (n, 4): forces (n, 4) and the
        saturated flag per row. Rows inside the limits take the same arithmetic as
        :meth:`forces`; the (rare) saturated rows go through it one by one."""
        f = _apply(self.inverse, wrench)
        saturated = np.zeros(len(wrench), dtype=bool)
        if self.limited:
            bad = np.any((f < self.thrust_min) | (f > self.thrust_max), axis=-1)
            for i in np.nonzero(bad)[0]:
                f[i], saturated[i] = self.forces(wrench[i])
        return f, saturated

    def wrench(self, forces: np.ndarray) -> np.ndarray:
        """Eq. 4 forward: [T, tau_1, tau_2, tau_3] for rotor forces f."""
        return allocation_matrix(self.arm, self.yaw_moment_coeff) @ forces


def _apply(matrix: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """matrix @ v for v of shape (4,) or each row of (n, 4), summed column by column so that
    one request and a batch of requests give bit-identical forces."""
    out = matrix[:, 0] * vectors[..., 0:1]
    for j in range(1, matrix.shape[1]):
        out = out + matrix[:, j] * vectors[..., j:j + 1]
    return out


def _largest_feasible_scale(base: np.ndarray, delta: np.ndarray, lo: float, hi: float) -> float:
    """Largest k in [0, 1] with lo <= base + k delta <= hi, for base already feasible."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(delta > 0, (hi - base) / delta, np.inf)
        down = np.where(delta < 0, (lo - base) / delta, np.inf)
    return float(np.clip(min(up.min(), down.min(), 1.0), 0.0, 1.0))
