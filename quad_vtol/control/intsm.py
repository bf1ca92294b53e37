"""Inner loop: improved nonsingular terminal sliding mode (eq. 21-32), one law for roll,
pitch and yaw.

Arrays have a last axis of length 3 (phi, theta, psi) and broadcast over batch dimensions.
Angles in rad, rates in rad/s, torques in N m, inertia in kg m^2.

Errata applied (PAPER_NOTES): 2 (Gamma_3 = p/(beta q) e_2^(p/q-1), printed beta a),
3 (roll subtracts D-hat like pitch and yaw), 5 (fractional powers of negative errors are
sign-preserving, |e|^(p/q-1) for the even-numerator power, sig(e_1)^(r+1) in eq. 24).
"""

from __future__ import annotations

import numpy as np


def sig(x: np.ndarray, a: np.ndarray | float) -> np.ndarray:
    """sig(x)^a = sign(x) |x|^a, the real odd power of PAPER_NOTES 5."""
    return np.sign(x) * np.abs(x) ** a


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Wrap to [-pi, pi), rad."""
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def sliding_terms(e1: np.ndarray, e2: np.ndarray, alpha: np.ndarray, r: np.ndarray,
                  beta: np.ndarray, p_over_q: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 24's s and the three Gamma terms after eq. 21 (errata 2 and 5), sharing powers:

        s       = e_1 + sig(e_1)^(r+1) / alpha + sig(e_2)^(p/q) / beta    (eq. 24)
        Gamma_1 = 1 + (r+1)/alpha |e_1|^r
        Gamma_2 = (beta q / p) sig(e_2)^(2 - p/q)
        Gamma_3 = p / (beta q) |e_2|^(p/q - 1)

    so that ds/dt = Gamma_1 e_2 + Gamma_3 de_2/dt and Gamma_3 Gamma_2 = e_2 exactly.
    Returns (s, Gamma_1, Gamma_2, Gamma_3).
    """
    abs1, abs2 = np.abs(e1), np.abs(e2)
    sign2 = np.sign(e2)
    abs1_r = abs1**r
    abs2_pq1 = abs2 ** (p_over_q - 1.0)
    s = e1 + e1 * abs1_r / alpha + sign2 * abs2 * abs2_pq1 / beta     # sig(e)^(a+1) = e |e|^a
    gamma1 = 1.0 + (r + 1.0) / alpha * abs1_r
    gamma2 = beta / p_over_q * sign2 * abs2 ** (2.0 - p_over_q)
    gamma3 = p_over_q / beta * abs2_pq1
    return s, gamma1, gamma2, gamma3


def sliding_variable(e1: np.ndarray, e2: np.ndarray, alpha: np.ndarray, r: np.ndarray,
                     beta: np.ndarray, p_over_q: float) -> np.ndarray:
    """Eq. 24: s (see :func:`sliding_terms`)."""
    return sliding_terms(e1, e2, alpha, r, beta, p_over_q)[0]


def gammas(e1: np.ndarray, e2: np.ndarray, alpha: np.ndarray, r: np.ndarray,
           beta: np.ndarray, p_over_q: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Gamma_1, Gamma_2, Gamma_3) after eq. 21 (see :func:`sliding_terms`)."""
    return sliding_terms(e1, e2, alpha, r, beta, p_over_q)[1:]


def switching_term(s: np.ndarray, ks: np.ndarray, law: str, width: np.ndarray) -> np.ndarray:
    """K_s sgn(s) of eq. 21 (law 'sgn'), or K_s sat(s / width) (law 'sat'), N m."""
    if law == "sgn":
        return ks * np.sign(s)
    return ks * np.clip(s / width, -1.0, 1.0)


def torque(rate: np.ndarray, accel_d: np.ndarray, gamma1: np.ndarray, gamma2: np.ndarray,
           switching: np.ndarray, d_hat: np.ndarray, inertia: np.ndarray,
           damping: np.ndarray) -> np.ndarray:
    """Eq. 21 (and its pitch/yaw twins, erratum 3 for roll):

        tau = D rate + I accel_d - Gamma_1 Gamma_2 I - K_s sgn(s) - D_hat

    with D = (l K_phi, l K_theta, K_psi) the rate damping of eq. 2 and ``rate`` the Euler rates.
    """
    return damping * rate + inertia * (accel_d - gamma1 * gamma2) - switching - d_hat


def sliding_lyapunov(s: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """Eq. 26: V_1 = I s^2 / 2."""
    return 0.5 * inertia * s * s


def sliding_lyapunov_rate(s: np.ndarray, gamma3: np.ndarray, ks: np.ndarray) -> np.ndarray:
    """Eq. 28: dV_1/dt = -K_s Gamma_3 |s| on the nominal system (sgn law, no disturbance)."""
    return -ks * gamma3 * np.abs(s)


def estimator_rate(s: np.ndarray, gamma3: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Eq. 32: dD_hat/dt = gamma s Gamma_3 (the paper has gamma = 1), N m/s."""
    return gain * s * gamma3


def sliding_time_bound(e1_0: np.ndarray, beta: np.ndarray, p: int, q: int) -> np.ndarray:
    """Eq. 31: t <= p / (beta^(q/p) (p - q)) |e_1(0)|^(1 - q/p), s."""
    return p / (beta ** (q / p) * (p - q)) * np.abs(e1_0) ** (1.0 - q / p)
