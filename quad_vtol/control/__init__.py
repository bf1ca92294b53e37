"""The paper's controller: backstepping outer loop, INTSM inner loop, disturbance estimator."""

from quad_vtol.control.controller import ControllerState, ControlOutput, PaperController

__all__ = ["ControlOutput", "ControllerState", "PaperController"]
