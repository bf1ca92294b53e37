"""The paper's controller (Fig. 2): eq. 6-10 -> eq. 17-19 -> command filter -> eq. 21-32.

:class:`PaperController` (kind ``intsm``) is the shared cascade of :mod:`.cascade` with the
improved nonsingular terminal sliding mode attitude law (eq. 21-24) and the adaptive
disturbance estimator (eq. 32). Its numbers are :class:`IntsmGains` (Table II) and the
cascade's :class:`~quad_vtol.control.design.DesignModel`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quad_vtol.control import intsm
from quad_vtol.control.cascade import (
    CascadeSettings,
    CascadeState,
    SlidingCascade,
    zeros_like,
)
from quad_vtol.control.design import DesignModel, three
from quad_vtol.control.elementwise import Value, ops
from quad_vtol.control.signals import (
    Axes,
    ControlOutput,
    Observation,
    ReferenceSample,
    axes,
)
from quad_vtol.scenario.params import ControllerParams

#: The cascade's settings and state under the names the paper's controller had.
IntsmSettings = CascadeSettings
ControllerState = CascadeState

__all__ = ["Axes", "ControlOutput", "ControllerState", "DesignModel", "IntsmGains",
           "IntsmSettings", "Observation", "PaperController", "ReferenceSample", "axes"]


@dataclass(frozen=True)
class IntsmGains:
    """Table II and the open settings that are numbers, per axis (x, y, z) or
    (phi, theta, psi).

    k1, k2: eq. 6-10 gains, 1/s; alpha, r, beta: eq. 24; ks: switching gain K_s of eq. 21,
    N m; width: boundary layer of the 'sat' law, rad; gain: adaptation gain of eq. 32;
    bound: D-hat's projection bound, N m (inf: none, the paper).
    """

    k1: Axes
    k2: Axes
    alpha: Axes
    r: Axes
    beta: Axes
    ks: Axes
    width: Axes
    gain: Axes
    bound: Axes = (math.inf, math.inf, math.inf)

    @classmethod
    def from_params(cls, params: ControllerParams) -> IntsmGains:
        """The [controller] table's gains, each broadcast to three axes."""
        return cls(k1=three(params.k1), k2=three(params.k2), alpha=three(params.alpha),
                   r=three(params.r), beta=three(params.beta), ks=three(params.ks),
                   width=three(params.boundary_layer), gain=three(params.adaptation_gain),
                   bound=three(math.inf if params.estimator_bound is None
                               else params.estimator_bound))


class PaperController(SlidingCascade):
    """Backstepping + INTSM + estimator: the paper's controller (kind ``intsm``).

    The law state is D-hat of eq. 32 per axis (N m), zero at the start.
    """

    kind = "intsm"
    Gains = IntsmGains

    logged = ("s", "dhat")

    def __init__(self, settings: CascadeSettings, gains: IntsmGains, model: DesignModel
                 ) -> None:
        super().__init__(settings, gains, model)
        #: Whether D-hat is projected (some estimator_bound is finite).
        self.bounded = bool(np.isfinite(np.asarray(gains.bound)).any())

    def law_numbers(self) -> tuple:
        g, m = self.gains, self.model
        return (g.alpha, g.r, g.beta, g.ks, g.width, g.gain, m.inertia, m.angular_damping,
                g.bound)

    def law_inputs(self, t: float, law: Axes) -> tuple[Axes, tuple]:
        """D-hat is used (and updated) from estimator_start on (zero before); whether it is
        is the value every axis shares."""
        st = self.settings
        estimating = st.estimator and t >= st.estimator_start - 1e-12
        return (law if estimating else zeros_like(law)), (estimating,)

    def axis_law(self, e1: Value, e2: Value, accel_d: Value, rate: Value, d_hat: Value,
                 estimating: bool, alpha: Value, r: Value, beta: Value, ks: Value,
                 width: Value, gain: Value, inertia: Value, damping: Value, bound: Value
                 ) -> tuple[Value, ...]:
        """One axis: the eq. 21 torque (N m), the eq. 32 update of D-hat (projected onto
        +-bound, inf: none), eq. 24's s and the D-hat used."""
        st = self.settings
        s, g1, g2, g3 = intsm.sliding_terms(e1, e2, alpha, r, beta, st.p_over_q)
        switching = intsm.switching_term(s, ks, st.switching, width)
        torque = intsm.torque(rate, accel_d, g1, g2, switching, d_hat, inertia, damping)
        if estimating:
            d_next = d_hat + st.period * intsm.estimator_rate(s, g3, gain)
            if self.bounded:                  # projection onto [-bound, bound]
                d_next = ops(d_next).clip(d_next, -bound, bound)
        else:
            d_next = d_hat
        return torque, d_next, s, d_hat

    @classmethod
    def from_params(cls, params: ControllerParams, **model: Any) -> PaperController:
        return super().from_params(params, **model)
