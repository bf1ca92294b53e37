"""What every built-in controller shares: its design model and how its numbers batch.

:class:`DesignModel` is the vehicle a controller is designed for. :class:`NumericController`
is the base of the built-in controllers: three frozen dataclasses (``Settings``, what a
batch shares; ``Gains`` and the :class:`DesignModel`, numbers that stack member by member),
built from a scenario by :meth:`NumericController.from_params` and batched by
:meth:`~NumericController.stacked` / :meth:`~NumericController.take` through
:mod:`.stacking`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from quad_vtol.control.elementwise import Value
from quad_vtol.control.signals import Axes, axes
from quad_vtol.control.stacking import stack_fields, take_members
from quad_vtol.scenario.params import ControllerParams


def three(value: object) -> tuple[float, float, float]:
    """A scenario number or per-axis list as three per-axis Python floats."""
    return axes(np.broadcast_to(value, 3))


@dataclass(frozen=True)
class DesignModel:
    """The vehicle the controller is designed for.

    mass: m, kg; inertia: (I_x, I_y, I_z), kg m^2; angular_damping: (l K_phi, l K_theta,
    K_psi), N m s; drag_per_mass: K/m per axis, 1/s; gravity_up: g e_z = (0, 0, g), m/s^2.
    """

    mass: Value
    inertia: Axes
    angular_damping: Axes
    drag_per_mass: Axes
    gravity_up: Axes

    @classmethod
    def of(cls, *, mass: float, inertia: Sequence[float], translational_drag: Sequence[float],
           angular_damping: Sequence[float], gravity: float) -> DesignModel:
        """From physical values: m (kg), I (kg m^2), K (N s/m), D (N m s), g (m/s^2)."""
        return cls(mass=float(mass), inertia=axes(inertia),
                   angular_damping=axes(angular_damping),
                   drag_per_mass=axes(np.asarray(translational_drag, dtype=float) / mass),
                   gravity_up=(0.0, 0.0, float(gravity)))


class NumericController:
    """A controller made of ``Settings`` (shared by a batch: must have ``position_loop``),
    ``Gains`` and a :class:`DesignModel` (numbers, floats or stacked arrays).

    Args:
        settings: a ``Settings`` instance; gains: a ``Gains`` instance; model: the design
            model.
    """

    kind: ClassVar[str]
    Settings: ClassVar[Any]
    Gains: ClassVar[Any]

    def __init__(self, settings: Any, gains: Any, model: DesignModel) -> None:
        self.settings = settings
        self.gains = gains
        self.model = model
        self._attitude_only = settings.position_loop == "z"

    @classmethod
    def from_params(cls, params: ControllerParams, **model: Any) -> Any:
        """From the [controller] table and :meth:`DesignModel.of`'s physical values (mass,
        inertia, translational_drag, angular_damping, gravity)."""
        return cls(cls.Settings.from_params(params), cls.Gains.from_params(params),
                   DesignModel.of(**model))

    def batch_key(self) -> tuple:
        """What members of one batch must share: the kind and the settings."""
        return (self.kind, self.settings)

    @classmethod
    def stacked(cls, members: Sequence[Any]) -> Any:
        """One controller for every member: gains and model stacked field by field."""
        if len({m.batch_key() for m in members}) != 1:
            raise ValueError("the controllers of one batch must share batch_key()")
        return cls(members[0].settings, stack_fields([m.gains for m in members]),
                   stack_fields([m.model for m in members]))

    def take(self, keep: np.ndarray) -> Any:
        """The stacked controller restricted to the members ``keep``."""
        return type(self)(self.settings, take_members(self.gains, keep),
                          take_members(self.model, keep))
