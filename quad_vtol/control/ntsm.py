"""Feng, Yu & Man (2002) nonsingular terminal sliding mode, on the paper's cascade (kind
``ntsm``): the paper's predecessor [12], without the INTSM's extra e_1 power and estimator.

Per attitude axis, with e_1 = phi - phi_d (wrapped) and e_2 = phi' - phi_d' (rad, rad/s) and
the error dynamics of eq. 2, e_1' = e_2, e_2' = (tau - D phi' + d) / I - phi_d'':

    s   = e_1 + sig(e_2)^(p/q) / beta                            (Feng et al. 2002, eq. 6)
    tau = D phi' + I (phi_d'' - beta (q/p) sig(e_2)^(2 - p/q)) - K_s sgn(s)

with 1 < p/q < 2, so that the control has no negative power of e_2 (nonsingular). Then

    s' = (p / (beta q)) |e_2|^(p/q - 1) (d - K_s sgn(s)) / I,

so s s' <= -(p / (beta q)) |e_2|^(p/q - 1) (K_s - |d|) |s| / I <= 0 for K_s >= |d|, and s
reaches 0 in finite time and e_1 then in finite time along s = 0. K_s is a torque (N m) as
in the paper's eq. 21 (Feng writes it as an acceleration times the inertia matrix). It is
:func:`quad_vtol.control.intsm.sliding_terms` with alpha -> infinity (Gamma_1 = 1): the test
checks that identity and the Lyapunov inequality.
"""

from __future__ import annotations

from dataclasses import dataclass

from quad_vtol.control import intsm
from quad_vtol.control.cascade import SlidingCascade
from quad_vtol.control.design import three
from quad_vtol.control.elementwise import Value, ops
from quad_vtol.control.signals import Axes
from quad_vtol.scenario.params import ControllerParams


def sliding_terms(e1: Value, e2: Value, beta: Value, p_over_q: float
                  ) -> tuple[Value, Value]:
    """(s, Gamma_2) of the NTSM: s = e_1 + sig(e_2)^(p/q) / beta and
    Gamma_2 = beta (q/p) sig(e_2)^(2 - p/q), the rate term of the torque (rad/s^2)."""
    xp = ops(e2)
    abs2 = abs(e2)
    sign2 = xp.sign(e2)
    s = e1 + sign2 * abs2 * xp.power(abs2, p_over_q - 1.0) / beta
    return s, beta / p_over_q * sign2 * xp.power(abs2, 2.0 - p_over_q)


def torque(rate: Value, accel_d: Value, gamma2: Value, switching: Value, inertia: Value,
           damping: Value) -> Value:
    """tau = D phi' + I (phi_d'' - Gamma_2) - K_s sgn(s), N m."""
    return damping * rate + inertia * (accel_d - gamma2) - switching


@dataclass(frozen=True)
class NtsmGains:
    """k1, k2: the backstepping gains (1/s); beta: the surface's beta; ks: K_s, N m; width:
    the sat law's boundary layer (in units of s). Per axis."""

    k1: Axes
    k2: Axes
    beta: Axes
    ks: Axes
    width: Axes

    @classmethod
    def from_params(cls, params: ControllerParams) -> NtsmGains:
        return cls(k1=three(params.k1), k2=three(params.k2), beta=three(params.beta),
                   ks=three(params.ks), width=three(params.boundary_layer))


class NtsmController(SlidingCascade):
    """Backstepping + Feng's NTSM attitude loop (no estimator; the law has no state)."""

    kind = "ntsm"
    Gains = NtsmGains

    def axis_law(self, e1: Value, e2: Value, accel_d: Value, rate: Value, law: Value, beta: Value,
                  ks: Value, width: Value, inertia: Value, damping: Value
                  ) -> tuple[Value, ...]:
        """One axis: (torque N m, the law's unchanged (zero) state, s)."""
        st = self.settings
        s, gamma2 = sliding_terms(e1, e2, beta, st.p_over_q)
        switching = intsm.switching_term(s, ks, st.switching, width)
        return torque(rate, accel_d, gamma2, switching, inertia, damping), law, s

    def law_numbers(self) -> tuple:
        g, m = self.gains, self.model
        return (g.beta, g.ks, g.width, m.inertia, m.angular_damping)
