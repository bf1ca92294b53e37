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

from collections.abc import Sequence

import numpy as np

from quad_vtol.control.elementwise import Value, ops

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


def split(thrust: Value, tau_1: Value, tau_2: Value, tau_3: Value, arm: float,
          yaw_moment_coeff: float) -> tuple[Value, Value, Value, Value]:
    """Eq. 4 inverted, elementwise: (f1, f2, f3, f4) in N for (T, tau_1, tau_2, tau_3).

    With a = T/4, b = tau_1/(4 l), c = tau_2/(4 l), d = tau_3/(4 c) (the rows of
    M^-1 = M^T diag(1/4, 1/(4 l^2), 1/(4 l^2), 1/(4 c^2))):
    f1 = a - b - c - d, f2 = a - b + c + d, f3 = a + b + c - d, f4 = a + b - c + d.
    """
    a = 0.25 * thrust
    b = tau_1 / (4.0 * arm)
    c = tau_2 / (4.0 * arm)
    d = tau_3 / (4.0 * yaw_moment_coeff)
    return a - b - c - d, a - b + c + d, a + b + c - d, a + b - c + d


def combine(f1: Value, f2: Value, f3: Value, f4: Value, arm: float, yaw_moment_coeff: float
            ) -> tuple[Value, Value, Value, Value]:
    """Eq. 4 forward, elementwise: (T, tau_1, tau_2, tau_3) for rotor forces f1..f4 (N)."""
    return (f1 + f2 + f3 + f4, arm * (-f1 - f2 + f3 + f4), arm * (-f1 + f2 + f3 - f4),
            yaw_moment_coeff * (-f1 + f2 - f3 + f4))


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
        self.arm = float(arm)
        self.yaw_moment_coeff = float(yaw_moment_coeff)
        self.thrust_min = float(thrust_min)
        self.thrust_max = float(thrust_max)
        self.limited = bool(np.isfinite(thrust_min) or np.isfinite(thrust_max))

    def forces(self, wrench: Sequence[Value]) -> tuple[tuple[Value, Value, Value, Value],
                                                       Value]:
        """Rotor forces (f1..f4, N) for (T, tau_1, tau_2, tau_3), and whether the limits
        changed the request (saturated). Elementwise: floats for one request, or arrays of n
        requests (forces then (n,) arrays, saturated an (n,) bool array), with the same
        arithmetic, so every member of a batch gets the bits of its own request."""
        thrust, tau_1, tau_2, tau_3 = wrench
        arm, c = self.arm, self.yaw_moment_coeff
        f = split(thrust, tau_1, tau_2, tau_3, arm, c)
        batched = isinstance(f[0], np.ndarray)
        if not self.limited:
            return f, np.zeros(np.shape(f[0]), bool) if batched else False
        lo, hi = self.thrust_min, self.thrust_max
        xp = ops(f[0])
        saturated = (xp.minimum(xp.minimum(f[0], f[1]), xp.minimum(f[2], f[3])) < lo) | (
            xp.maximum(xp.maximum(f[0], f[1]), xp.maximum(f[2], f[3])) > hi)
        if not (saturated.any() if isinstance(saturated, np.ndarray) else saturated):
            return f, saturated
        base = xp.minimum(xp.maximum(thrust, 4.0 * lo), 4.0 * hi) / 4.0
        f_rp = split(0.0, tau_1, tau_2, 0.0, arm, c)
        lam = _largest_feasible_scale((base,) * 4, f_rp, lo, hi)
        with_rp = tuple(base + lam * df for df in f_rp)
        f_yaw = split(0.0, 0.0, 0.0, tau_3, arm, c)
        kappa = _largest_feasible_scale(with_rp, f_yaw, lo, hi)
        limited = tuple(xp.minimum(xp.maximum(b + kappa * df, lo), hi)
                        for b, df in zip(with_rp, f_yaw, strict=True))
        if not batched:
            return limited, True
        f1, f2, f3, f4 = (np.where(saturated, a, b) for a, b in zip(limited, f, strict=True))
        return (f1, f2, f3, f4), saturated

    def wrench(self, forces: Sequence[float]) -> np.ndarray:
        """Eq. 4 forward: [T, tau_1, tau_2, tau_3] for rotor forces f."""
        return np.array(combine(*forces, self.arm, self.yaw_moment_coeff))


def _largest_feasible_scale(base: Sequence[Value], delta: Sequence[Value], lo: float,
                            hi: float) -> Value:
    """Largest k in [0, 1] with lo <= base + k delta <= hi, for base already feasible
    (elementwise; a rotor with delta = 0 sets no bound)."""
    xp = ops(next((v for v in (*base, *delta) if isinstance(v, np.ndarray)), base[0]))
    k = 1.0
    for b, d in zip(base, delta, strict=True):
        safe = xp.where(d == 0.0, 1.0, d)                  # the bound is not used then
        k = xp.minimum(k, xp.where(d > 0.0, (hi - b) / safe,
                                   xp.where(d < 0.0, (lo - b) / safe, 1.0)))
    return xp.minimum(xp.maximum(k, 0.0), 1.0)
