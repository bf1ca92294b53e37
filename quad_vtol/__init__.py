"""quad_vtol: a MuJoCo testbed for the backstepping + INTSM quadrotor VTOL controller."""

__version__ = "0.2.0"
