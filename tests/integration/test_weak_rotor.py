"""Why the sliding controllers fail the benchmark's weak rotor (docs/benchmark.md, "Results").

To hold the vehicle level with rotor 1 at 70 %, rotor 1 must be commanded 1/0.7 of its share
of the thrust, so the controller must command a steady roll and pitch torque of
-l (T/4) (1/0.7 - 1) through eq. 4's mixer: 0.52 N m at hover on the realistic vehicle. The
INTSM's steady torque is at most K_s plus D-hat's projection bound (0.3 + 0.12 = 0.42 N m in
the realistic scenario), so it tips; with the bound raised well past the need it flies.
"""

from __future__ import annotations

import pytest

from quad_vtol.scenario.params import load_scenario
from quad_vtol.sim.flight import Flight
from quad_vtol.vehicle.mixer import combine

from ..conftest import SCENARIOS

REALISTIC = SCENARIOS / "case2_vtol_realistic.toml"
WEAK = "vehicle.thrust_scale=[0.7, 1.0, 1.0, 1.0]"
EFFICIENCY = 0.7


def test_holding_level_takes_a_steady_torque_of_l_quarter_thrust_times_0_43():
    """The commands whose applied forces are equal (level, no torque) map, through the
    mixer's own wrench, to roll and pitch torques of -l (T/4) (1/0.7 - 1) and the thrust
    T (1 + (1/0.7 - 1)/4): the torque the controller must keep commanding."""
    scenario = load_scenario(REALISTIC, (WEAK,))
    vehicle = Flight.mujoco(scenario).vehicle
    share = vehicle.mass * vehicle.gravity / 4.0
    thrust, tau_phi, tau_theta, _ = combine(share / EFFICIENCY, share, share, share,
                                            vehicle.arm, vehicle.yaw_moment_coeff)
    need = vehicle.arm * share * (1.0 / EFFICIENCY - 1.0)
    assert tau_phi == pytest.approx(-need, rel=1e-12)
    assert tau_theta == pytest.approx(-need, rel=1e-12)
    assert thrust == pytest.approx(4.0 * share + share * (1.0 / EFFICIENCY - 1.0), rel=1e-12)
    assert need == pytest.approx(0.52, abs=0.005)
    ks, bound = max(scenario.controller.ks[:2]), max(scenario.controller.estimator_bound[:2])
    assert ks + bound < need          # the scenario's INTSM cannot hold it in steady state


@pytest.mark.parametrize(("bound", "flies"), [(0.12, False), (1.0, True)])
def test_the_intsm_flies_the_weak_rotor_only_with_a_bound_past_the_need(bound, flies):
    """The scenario's bound (0.12 N m) tips the vehicle in Case 2's climb (a rotor strikes
    the ground at ~1.07 s); 1 N m (K_s + bound well past the ~0.6 N m the climb needs) flies
    it past the 1.67 s where a 0.3 N m bound still tips."""
    scenario = load_scenario(REALISTIC, (WEAK, f"controller.estimator_bound=[{bound}, "
                                               f"{bound}, {bound}]", "sim.duration=3.0"))
    result = Flight.mujoco(scenario).run()
    if flies:
        assert result.status == "completed", result.metrics
    else:
        assert result.status == "diverged"
        assert result.metrics["diverged_at_s"] < 2.0
