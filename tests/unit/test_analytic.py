"""The paper's eq. 1-2 (``paper_dynamics``) and its RK4 stepper against closed forms."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from quad_vtol.sim.analytic import PaperModelParams, paper_dynamics, rk4

# Table I: m = 1.5 kg, I = (0.075, 0.075, 0.13) kg m^2, K = 0.01 N s/m, l = 0.33 m,
# K_phi = K_theta = K_psi = 0.012
M, G, K, ARM, KROT = 1.5, 9.81, 0.01, 0.33, 0.012
INERTIA = (0.075, 0.075, 0.13)
DAMPING = (ARM * KROT, ARM * KROT, KROT)
PARAMS = PaperModelParams(mass=M, inv_inertia=tuple(1.0 / i for i in INERTIA),
                          drag_per_mass=(K / M,) * 3, damping=DAMPING, gravity=G)


def state(position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0),
          rates=(0.0, 0.0, 0.0)):
    return [*position, *velocity, *euler, *rates]


def inputs(thrust=0.0, torque=(0.0, 0.0, 0.0), force=(0.0, 0.0, 0.0), d=(0.0, 0.0, 0.0)):
    return (thrust, *torque, *force, *d)


def test_hover_is_an_equilibrium():
    """T = m g, level, at rest, no torque: every derivative is exactly zero, at any yaw and
    position (level means R e_z = e_z whatever psi)."""
    x = state(position=(3.0, -2.0, 1.0), euler=(0.0, 0.0, 0.7))
    assert paper_dynamics(0.0, x, inputs(thrust=M * G), PARAMS) == (0.0,) * 12


def test_free_fall_with_linear_drag_matches_the_closed_form():
    """T = 0: v' = -g e_z - (K/m) v, so with k = K/m, v0 = (vx0, 0, 0):
    x(t) = x0 + vx0 (1 - e^{-kt}) / k, z(t) = z0 - g t / k + g (1 - e^{-kt}) / k^2.
    RK4 at h = 1 ms over 2 s (2000 steps) reaches it to 1e-9 m (its error is O(h^4))."""
    k = K / M
    x0, z0, vx0 = 0.5, 10.0, 2.0
    x = state(position=(x0, 0.0, z0), velocity=(vx0, 0.0, 0.0))
    h, steps = 1e-3, 2000
    for j in range(steps):
        x = rk4(paper_dynamics, j * h, x, inputs(), PARAMS, h)
    t = steps * h
    decay = 1.0 - math.exp(-k * t)
    assert x[0] == pytest.approx(x0 + vx0 * decay / k, abs=1e-9)
    assert x[1] == 0.0
    assert x[2] == pytest.approx(z0 - G * t / k + G * decay / k**2, abs=1e-9)
    assert x[3] == pytest.approx(vx0 * math.exp(-k * t), abs=1e-12)
    assert x[5] == pytest.approx(-(G / k) * decay, abs=1e-9)
    assert x[6:] == [0.0] * 6


def test_roll_torque_gives_the_eq2_angular_acceleration():
    """A pure roll torque tau plus disturbance d at roll rate phi' = 0.3 rad/s:
    phi'' = (tau + d - l K_phi phi') / I_x; pitch and yaw stay at rest."""
    tau, d, dphi = 0.2, -0.05, 0.3
    x = state(rates=(dphi, 0.0, 0.0))
    xdot = paper_dynamics(0.0, x, inputs(torque=(tau, 0.0, 0.0), d=(d, 0.0, 0.0)), PARAMS)
    assert xdot[6:9] == (dphi, 0.0, 0.0)
    assert xdot[9] == pytest.approx((tau + d - ARM * KROT * dphi) / INERTIA[0], rel=1e-14)
    assert xdot[10:] == (0.0, 0.0)
    # and yaw: psi'' = (tau_3 - K_psi psi') / I_z
    x = state(rates=(0.0, 0.0, -1.0))
    xdot = paper_dynamics(0.0, x, inputs(torque=(0.0, 0.0, 0.02)), PARAMS)
    assert xdot[11] == pytest.approx((0.02 + KROT * 1.0) / INERTIA[2], rel=1e-14)


def rotation(phi, theta, psi):
    """R = Rz(psi) Ry(theta) Rx(phi), body -> world (ZYX Euler angles), built by hand."""
    c, s = math.cos, math.sin
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    return rz @ ry @ rx


@pytest.mark.parametrize("euler", [(0.3, 0.0, 0.0), (0.0, -0.4, 0.0), (0.2, 0.5, 1.1),
                                   (-0.7, 0.3, -2.5), (1.2, -1.0, 3.0)])
def test_thrust_acts_along_body_z_eq16(euler):
    """With no gravity or drag, v' = R(eta) e_z T / m: the third column of Rz Ry Rx
    (eq. 16: c phi s theta c psi + s phi s psi, c phi s theta s psi - s phi c psi,
    c phi c theta) times T / m."""
    params = replace(PARAMS, gravity=0.0, drag_per_mass=(0.0, 0.0, 0.0))
    thrust = 20.0
    xdot = paper_dynamics(0.0, state(euler=euler, velocity=(1.0, 2.0, 3.0)),
                          inputs(thrust=thrust), params)
    expected = rotation(*euler)[:, 2] * thrust / M
    assert np.allclose(xdot[3:6], expected, rtol=0, atol=1e-14)
    assert np.linalg.norm(xdot[3:6]) == pytest.approx(thrust / M, rel=1e-14)


def test_disturbance_force_adds_in_the_world_frame():
    """F / m is added to v' unrotated, whatever the attitude (it is world-frame)."""
    params = replace(PARAMS, gravity=0.0, drag_per_mass=(0.0, 0.0, 0.0))
    xdot = paper_dynamics(0.0, state(euler=(0.5, -0.3, 2.0)),
                          inputs(force=(1.5, -3.0, 0.75)), params)
    assert xdot[3:6] == pytest.approx((1.0, -2.0, 0.5), abs=1e-15)


def test_rk4_is_fourth_order():
    """On x' = cos(t) x (x = e^{sin t}, time-dependent so the stage times matter) the error
    at t = 1 falls ~16x when h halves: h = 0.1, 0.05, 0.025."""

    def f(t, x, u, p):
        return [math.cos(t) * x[0]]

    def error(h):
        x = [1.0]
        n = round(1.0 / h)
        for j in range(n):
            x = rk4(f, j * h, x, (), None, h)
        return abs(x[0] - math.exp(math.sin(1.0)))

    e1, e2, e3 = error(0.1), error(0.05), error(0.025)
    assert 14.0 < e1 / e2 < 18.0
    assert 14.0 < e2 / e3 < 18.0


def test_rk4_holds_the_input_over_the_step():
    """x' = u with u held: one step of any h is exactly x + h u."""
    x = rk4(lambda t, x, u, p: [u[0], u[1]], 0.0, [1.0, -2.0], (0.5, 4.0), None, 0.25)
    assert x == [1.125, -1.0]
