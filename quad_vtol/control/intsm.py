"""Inner loop: improved nonsingular terminal sliding mode (eq. 21-32), one law for roll,
pitch and yaw.

All functions are elementwise: each argument is one axis's value (roll, pitch or yaw) as a
Python float, or a numpy array of several axes or runs (see :mod:`.elementwise`). Angles in
rad, rates in rad/s, torques in N m, inertia in kg m^2.

Errata applied (PAPER_NOTES): 2 (Gamma_3 = p/(beta q) e_2^(p/q-1), printed beta a),
3 (roll subtracts D-hat like pitch and yaw), 5 (fractional powers of negative errors are
sign-preserving, |e|^(p/q-1) for the even-numerator power, sig(e_1)^(r+1) in eq. 24).
"""

from __future__ import annotations

import math

from quad_vtol.control.elementwise import Value, ops


def sig(x: Value, a: Value) -> Value:
    """sig(x)^a = sign(x) |x|^a, the real odd power of PAPER_NOTES 5."""
    xp = ops(x)
    return xp.sign(x) * xp.power(abs(x), a)


def wrap_angle(x: Value) -> Value:
    """Wrap to [-pi, pi), rad."""
    return (x + math.pi) % (2.0 * math.pi) - math.pi


def nearest_turn(angle: Value, near: Value) -> Value:
    """``angle`` moved by whole turns to within pi of ``near`` (rad): the same heading, the
    nearer way round. Exactly ``angle`` when it already is within pi (the turn count is
    then 0), so a reference that never wraps keeps its bits. Elementwise."""
    turns = ops(angle).floor((angle - near) / (2.0 * math.pi) + 0.5)
    return angle - 2.0 * math.pi * turns


def sliding_terms(e1: Value, e2: Value, alpha: Value, r: Value,
                  beta: Value, p_over_q: float
                  ) -> tuple[Value, Value, Value, Value]:
    """Eq. 24's s and the three Gamma terms after eq. 21 (errata 2 and 5), sharing powers:

        s       = e_1 + sig(e_1)^(r+1) / alpha + sig(e_2)^(p/q) / beta    (eq. 24)
        Gamma_1 = 1 + (r+1)/alpha |e_1|^r
        Gamma_2 = (beta q / p) sig(e_2)^(2 - p/q)
        Gamma_3 = p / (beta q) |e_2|^(p/q - 1)

    so that ds/dt = Gamma_1 e_2 + Gamma_3 de_2/dt and Gamma_3 Gamma_2 = e_2 exactly.
    Returns (s, Gamma_1, Gamma_2, Gamma_3).
    """
    xp = ops(e2)
    abs1, abs2 = abs(e1), abs(e2)
    sign2 = xp.sign(e2)
    abs1_r = xp.power(abs1, r)
    abs2_pq1 = xp.power(abs2, p_over_q - 1.0)
    s = e1 + e1 * abs1_r / alpha + sign2 * abs2 * abs2_pq1 / beta     # sig(e)^(a+1) = e |e|^a
    gamma1 = 1.0 + (r + 1.0) / alpha * abs1_r
    gamma2 = beta / p_over_q * sign2 * xp.power(abs2, 2.0 - p_over_q)
    gamma3 = p_over_q / beta * abs2_pq1
    return s, gamma1, gamma2, gamma3


def sliding_variable(e1: Value, e2: Value, alpha: Value, r: Value,
                     beta: Value, p_over_q: float) -> Value:
    """Eq. 24: s (see :func:`sliding_terms`)."""
    return sliding_terms(e1, e2, alpha, r, beta, p_over_q)[0]


def gammas(e1: Value, e2: Value, alpha: Value, r: Value,
           beta: Value, p_over_q: float
           ) -> tuple[Value, Value, Value]:
    """(Gamma_1, Gamma_2, Gamma_3) after eq. 21 (see :func:`sliding_terms`)."""
    return sliding_terms(e1, e2, alpha, r, beta, p_over_q)[1:]


def switching_term(s: Value, ks: Value, law: str, width: Value) -> Value:
    """K_s sgn(s) of eq. 21 (law 'sgn'), or K_s sat(s / width) (law 'sat'), N m."""
    if law == "sgn":
        return ks * ops(s).sign(s)
    return ks * ops(s).clip(s / width, -1.0, 1.0)


def torque(rate: Value, accel_d: Value, gamma1: Value, gamma2: Value,
           switching: Value, d_hat: Value, inertia: Value,
           damping: Value) -> Value:
    """Eq. 21 (and its pitch/yaw twins, erratum 3 for roll):

        tau = D rate + I accel_d - Gamma_1 Gamma_2 I - K_s sgn(s) - D_hat

    with D = (l K_phi, l K_theta, K_psi) the rate damping of eq. 2 and ``rate`` the Euler rates.
    """
    return damping * rate + inertia * (accel_d - gamma1 * gamma2) - switching - d_hat


def sliding_lyapunov(s: Value, inertia: Value) -> Value:
    """Eq. 26: V_1 = I s^2 / 2."""
    return 0.5 * inertia * s * s


def sliding_lyapunov_rate(s: Value, gamma3: Value, ks: Value) -> Value:
    """Eq. 28: dV_1/dt = -K_s Gamma_3 |s| on the nominal system (sgn law, no disturbance)."""
    return -ks * gamma3 * abs(s)


def estimator_rate(s: Value, gamma3: Value, gain: Value) -> Value:
    """Eq. 32: dD_hat/dt = gamma s Gamma_3 (the paper has gamma = 1), N m/s."""
    return gain * s * gamma3


def sliding_time_bound(e1_0: Value, beta: Value, p: int, q: int) -> Value:
    """Eq. 31: t <= p / (beta^(q/p) (p - q)) |e_1(0)|^(1 - q/p), s."""
    return p / (beta ** (q / p) * (p - q)) * abs(e1_0) ** (1.0 - q / p)
