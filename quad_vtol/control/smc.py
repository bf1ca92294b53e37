"""Backstepping + a linear sliding surface: the regular SMC inner loop of the paper's [8]
(kind ``smc``), the baseline the paper argues against (no finite-time convergence).

Per attitude axis, with e_1 = phi - phi_d (wrapped), e_2 = phi' - phi_d' and the error
dynamics of eq. 2, e_1' = e_2, e_2' = (tau - D phi' + d) / I - phi_d'':

    s   = e_2 + lambda e_1
    tau = D phi' + I (phi_d'' - lambda e_2) - K_s sgn(s)     (or K_s sat(s / width))

so s' = (d - K_s sgn(s)) / I and s s' <= -(K_s - |d|) |s| / I: s reaches 0 in finite time,
after which e_1' = -lambda e_1, e_1 decays only exponentially (time constant 1 / lambda).
"""

from __future__ import annotations

from dataclasses import dataclass

from quad_vtol.control import intsm
from quad_vtol.control.cascade import SlidingCascade
from quad_vtol.control.design import three
from quad_vtol.control.elementwise import Value
from quad_vtol.control.signals import Axes
from quad_vtol.scenario.params import ControllerParams


def sliding_variable(e1: Value, e2: Value, slope: Value) -> Value:
    """s = e_2 + lambda e_1 (rad/s)."""
    return e2 + slope * e1


def torque(rate: Value, accel_d: Value, e2: Value, slope: Value, switching: Value,
           inertia: Value, damping: Value) -> Value:
    """tau = D phi' + I (phi_d'' - lambda e_2) - K_s sgn(s), N m."""
    return damping * rate + inertia * (accel_d - slope * e2) - switching


@dataclass(frozen=True)
class SmcGains:
    """k1, k2: the backstepping gains (1/s); slope: lambda (1/s); ks: K_s, N m; width: the
    sat law's boundary layer (rad/s). Per axis."""

    k1: Axes
    k2: Axes
    slope: Axes
    ks: Axes
    width: Axes

    @classmethod
    def from_params(cls, params: ControllerParams) -> SmcGains:
        return cls(k1=three(params.k1), k2=three(params.k2), slope=three(params.slope),
                   ks=three(params.ks), width=three(params.boundary_layer))


class SmcController(SlidingCascade):
    """Backstepping + linear-surface SMC attitude loop (the law has no state)."""

    kind = "smc"
    Gains = SmcGains

    def axis_law(self, e1: Value, e2: Value, accel_d: Value, rate: Value, law: Value, slope: Value,
                 ks: Value, width: Value, inertia: Value, damping: Value
                 ) -> tuple[Value, ...]:
        """One axis: (torque N m, the law's unchanged (zero) state, s)."""
        s = sliding_variable(e1, e2, slope)
        switching = intsm.switching_term(s, ks, self.settings.switching, width)
        return torque(rate, accel_d, e2, slope, switching, inertia, damping), law, s

    def law_numbers(self) -> tuple:
        g, m = self.gains, self.model
        return (g.slope, g.ks, g.width, m.inertia, m.angular_damping)
