"""The PID cascade's lateral poles about hover, with and without the rotor lag, and the
retune of docs/controllers.md ("Tried and kept out": a rate loop below the lag's 1/T).

    python benchmarks/pid_lag_poles.py [--lag 0.03]

One lateral axis of control/pid.py linearised about hover (small angles, continuous time,
the gyroscopic term zero at rest), states (x, v, v_int, theta, q, q_int, u):

    v_sp  = -pos_kp x                       e_v = v_sp - v,   v_int' = e_v
    a_sp  = vel_kp e_v + vel_ki v_int       theta_d = a_sp / g
    q_sp  = att_kp (theta_d - theta)        e_q = q_sp - q,   q_int' = e_q
    u_cmd = rate_kp e_q + rate_ki q_int     (the torque over the inertia, rad/s^2)
    x' = v,  v' = g theta,  theta' = q,  q' = u,  u' = (u_cmd - u) / T   (T = 0: u = u_cmd)

Prints the closed loop's poles for the defaults, the earlier defaults (vel_kp 4, before the
outer loop was matched to the backstepping loop's (s + 4)^2) and the retune of those on ideal
and lagged rotors, and the grid search that chose the retune (the largest least damping ratio
on both, with the earlier outer loop, as it was run).
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from quad_vtol.scenario.schema import ControllerParams

G = 9.81  # m/s^2
_PID = ControllerParams()
#: (pos_kp, vel_kp, vel_ki, att_kp, rate_kp, rate_ki) of x: the scenario's PID defaults.
DEFAULTS = tuple(float(getattr(_PID, key)[0]) for key in (
    "pos_kp", "vel_kp", "vel_ki", "att_kp", "rate_kp", "rate_ki"))
#: The defaults before 2026-12-25: vel_kp 4 (an outer-loop stiffness of 8 s^-2, not 16).
EARLIER = (2.0, 4.0, 2.0, 10.0, 50.0, 50.0)
#: The retune flown beside the earlier defaults (docs/controllers.md): att_kp 8,
#: rate_kp = rate_ki 15.
RETUNE = (*EARLIER[:3], 8.0, 15.0, 15.0)


def closed_loop(gains: tuple[float, ...], lag: float) -> np.ndarray:
    """The lateral chain's closed-loop matrix, (7, 7) with the lag (s), (6, 6) without."""
    pos_kp, vel_kp, vel_ki, att_kp, rate_kp, rate_ki = gains
    n = 7 if lag > 0.0 else 6
    e_v = np.zeros(n)
    e_v[:2] = -pos_kp, -1.0
    theta_d = (vel_kp * e_v + vel_ki * np.eye(n)[2]) / G
    e_q = att_kp * (theta_d - np.eye(n)[3]) - np.eye(n)[4]
    u_cmd = rate_kp * e_q + rate_ki * np.eye(n)[5]
    a = np.zeros((n, n))
    a[0, 1], a[1, 3], a[3, 4] = 1.0, G, 1.0
    a[2], a[5] = e_v, e_q
    if lag > 0.0:
        a[4, 6] = 1.0
        a[6] = u_cmd / lag
        a[6, 6] -= 1.0 / lag
    else:
        a[4] = u_cmd
    return a


def least_damping(poles: np.ndarray) -> float:
    """The smallest damping ratio -Re/|p| over the complex poles (1 when all are real)."""
    pairs = poles[np.abs(poles.imag) > 1e-9]
    return float(np.min(-pairs.real / np.abs(pairs))) if len(pairs) else 1.0


def describe(poles: np.ndarray) -> str:
    """Real poles as values, each complex pair as its frequency (rad/s) and damping ratio."""
    parts = []
    for p in sorted(poles[poles.imag >= -1e-9], key=lambda z: z.real):
        parts.append(f"{p.real:.2f}" if abs(p.imag) < 1e-9
                     else f"{abs(p):.1f} rad/s zeta {-p.real / abs(p):.2f}")
    return ", ".join(parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lag", type=float, default=0.03, help="motor time constant, s")
    args = parser.parse_args()
    for label, gains in (("defaults", DEFAULTS), ("earlier", EARLIER), ("retune", RETUNE)):
        for lag in (0.0, args.lag):
            poles = np.linalg.eigvals(closed_loop(gains, lag))
            print(f"{label:8s} T = {lag:.3f} s: {describe(poles)}")
    grid = []
    for att_kp, rate_kp, ratio in itertools.product((6, 7, 8, 9, 10, 12),
                                                    (10, 12, 15, 18, 20, 22, 25, 30), (0.5, 1.0)):
        gains = (*EARLIER[:3], float(att_kp), float(rate_kp), rate_kp * ratio)
        poles = [np.linalg.eigvals(closed_loop(gains, lag)) for lag in (0.0, args.lag)]
        if all(np.max(p.real) < 0.0 for p in poles):
            grid.append((min(least_damping(p) for p in poles), att_kp, rate_kp, rate_kp * ratio))
    print("largest least damping over both rotors (zeta, att_kp, rate_kp, rate_ki):")
    for row in sorted(grid, reverse=True)[:5]:
        print(f"  {row[0]:.3f}  {row[1]:g}  {row[2]:g}  {row[3]:g}")


if __name__ == "__main__":
    main()
