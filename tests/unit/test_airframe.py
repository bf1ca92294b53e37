"""The ground-strike geometry (quad_vtol.vehicle.airframe) against MuJoCo's own world poses.

The closed forms are checked against what MuJoCo computes for the same state
(mj_kinematics' geom_xpos and geom_xmat): a box's lowest corner exactly, a disc's lowest rim
point by a dense sampling of both rims.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from quad_vtol.scenario.params import VehicleParams
from quad_vtol.sim.plant import diagnose, suspect
from quad_vtol.vehicle.airframe import (
    ARMS,
    DISCS,
    HULL,
    Airframe,
    Box,
    Capsule,
    Disc,
    body_z_row,
)
from quad_vtol.vehicle.model import build
from quad_vtol.vehicle.presets import PRESETS

RIM_SAMPLES = 20000


def _model(preset: str | None) -> mujoco.MjModel:
    vehicle = VehicleParams() if preset is None else VehicleParams(preset=preset)
    return build(vehicle)[0]


def _random_pose(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    quat = rng.normal(size=4)
    return rng.uniform(-0.5, 0.5, size=3), quat / np.linalg.norm(quat)


def _mujoco_lowest(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """The lowest world height of geom ``name``, from MuJoCo's pose of it."""
    g = model.geom(name).id
    centre, rot, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
    if name == HULL:    # the 8 corners
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return float(min(centre[2] + rot[2] @ (s * size) for s in signs))
    if name in ARMS:    # the sphere at the lower end of the segment
        return float(min(centre[2] + side * size[1] * rot[2, 2] for side in (-1.0, 1.0))
                     - size[0])
    angle = np.linspace(0.0, 2.0 * np.pi, RIM_SAMPLES, endpoint=False)
    rim = size[0] * (np.outer(np.cos(angle), rot[:, 0]) + np.outer(np.sin(angle), rot[:, 1]))
    return float(min((centre + rim + side * size[1] * rot[:, 2])[:, 2].min()
                     for side in (-1.0, 1.0)))


@pytest.mark.parametrize("preset", [None, *sorted(PRESETS)])
def test_lowest_points_match_mujocos_pose_of_every_part(preset):
    model = _model(preset)
    data = mujoco.MjData(model)
    airframe = Airframe.of(model)
    rng = np.random.default_rng(7)
    body = model.body("quadrotor").id
    adr = model.jnt_qposadr[model.body_jntadr[body]]
    for _ in range(50):
        position, quat = _random_pose(rng)
        data.qpos[adr:adr + 3], data.qpos[adr + 3:adr + 7] = position, quat
        mujoco.mj_kinematics(model, data)
        ours = dict(airframe.lowest(float(position[2]), body_z_row(*quat.tolist())))
        assert set(ours) == {*DISCS, *ARMS, HULL}
        for name, height in ours.items():
            theirs = _mujoco_lowest(model, data, name)
            if name not in DISCS:
                assert height == pytest.approx(theirs, abs=1e-12)
            else:   # sampling finds a point at most rho (1 - cos(pi / N)) above the lowest
                radius = model.geom_size[model.geom(name).id, 0]
                assert theirs - radius * (1.0 - math.cos(math.pi / RIM_SAMPLES)) - 1e-12 \
                    <= height <= theirs + 1e-12


def test_no_part_reaches_farther_than_the_bound_and_a_far_body_is_never_screened():
    airframe = Airframe.of(_model(None))
    rng = np.random.default_rng(3)
    for _ in range(200):
        _, quat = _random_pose(rng)
        lowest = min(h for _, h in airframe.lowest(0.0, body_z_row(*quat.tolist())))
        assert lowest >= -airframe.reach
    # the paper's frame: rotor discs 0.18 m at (0.33, 0.33) m: the bound is at least that far
    assert airframe.reach >= math.hypot(0.33, 0.33) + 0.18



def test_the_bound_holds_for_an_arm_that_reaches_farthest():
    """reach bounds every part, whichever reaches farthest: tiny discs and hull at the body
    origin and one 1 m arm of radius 0.1 m along +x (the arm reaches 1 + 0.1 = 1.1 m). Pitched
    +90 deg about y (body x straight down) at z = 1.05 m the capsule reaches
    1.05 - 1 - 0.1 = -0.05 m: a strike, on the float path and the batch path, though the
    origin is above 1 m."""
    discs = tuple(Disc(name, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.01, 0.001) for name in DISCS)
    arms = (Capsule(ARMS[0], ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)), 0.1),
            *(Capsule(name, ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), 0.01) for name in ARMS[1:]))
    hull = Box(HULL, (0.0, 0.0, 0.0), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
               (0.01, 0.01, 0.01))
    frame = Airframe(discs, arms, hull)
    assert frame.reach >= 1.1 - 1e-12
    c = math.cos(math.pi / 4)
    quat = (c, 0.0, c, 0.0)
    name, height = frame.lowest_part(1.05, quat)
    assert name == ARMS[0] and height == pytest.approx(-0.05, abs=1e-12)
    assert frame.struck(1.05, quat)
    batch = frame.struck(np.array([1.05, 1.2]), tuple(np.array([q, q]) for q in quat))
    assert batch.tolist() == [True, False]

def test_a_batch_screens_each_member_as_its_own_run_would():
    """struck() on (m,) arrays gives each member the float answer, bit for bit; members far
    from the ground are not worked out but cannot have struck it."""
    airframe = Airframe.of(_model(None))
    rng = np.random.default_rng(11)
    m = 400
    quat = rng.normal(size=(4, m))
    quat /= np.linalg.norm(quat, axis=0)
    z = rng.uniform(-0.2, 1.2, size=m)
    z[:3] = np.nan, 5.0, -1.0
    r3 = body_z_row(*quat)
    batch = airframe.struck(z, quat)
    single = [airframe.struck(float(z[j]), quat[:, j].tolist()) for j in range(m)]
    assert batch.tolist() == single
    assert 50 < batch.sum() < m - 50        # both answers occur
    assert not batch[0] and not batch[1] and batch[2]
    heights = [airframe.lowest(z[j:j + 1], [c[j:j + 1] for c in r3]) for j in range(m)]
    assert [min(float(h[0]) for _, h in hs) < 0.0 for hs in heights] == batch.tolist()


def test_level_on_its_feet_no_part_touches_and_a_tilted_disc_does():
    """The paper's vehicle standing level on its feet (CoM 0.138 m up): the hull's bottom is
    0.138 - 0.03 m up, the discs 0.138 + 0.02 - 0.004 m, the arms 0.138 - 0.012 m. Rolled by
    a about the body x axis, the disc of a rotor at y = -l (rotors 1, 2) has its lowest point
    at z0 - l sin a + h cos a - rho sin a - eta cos a: hand-worked at 40 degrees below."""
    airframe = Airframe.of(_model(None))
    level = dict(airframe.lowest(0.138, (0.0, 0.0, 1.0)))
    assert level[HULL] == pytest.approx(0.138 - 0.03)
    for name in DISCS:
        assert level[name] == pytest.approx(0.138 + 0.02 - 0.004)
    for name in ARMS:     # capsules of radius 0.012 in the CoM's plane
        assert level[name] == pytest.approx(0.138 - 0.012)
    a = math.radians(40.0)
    r3 = (0.0, math.sin(a), math.cos(a))   # R = Rx(a): R31 = 0, R32 = sin a, R33 = cos a
    tilted = dict(airframe.lowest(0.138, r3))
    # rotors 1 and 2 sit at y = -0.33 (eq. 4's layout): down the slope
    expected = (0.138 - 0.33 * math.sin(a) + 0.02 * math.cos(a) - 0.18 * math.sin(a)
                - 0.004 * math.cos(a))
    assert tilted["rotor1"] == pytest.approx(expected)
    assert tilted["rotor2"] == pytest.approx(expected)
    assert expected < 0.0


def test_the_check_names_the_part_that_struck():
    airframe = Airframe.of(_model(None))
    a = math.radians(40.0)
    quat = [math.cos(a / 2), math.sin(a / 2), 0.0, 0.0]     # roll a
    qpos, qvel = [0.0, 0.0, 0.138, *quat], [0.0] * 6
    assert suspect(qpos, qvel, 0.002, 1, 1e-3, math.cos(1.4), airframe)
    error = diagnose(qpos, qvel, 0.002, 0, 0, [], 1, 1e-3, 1.4, airframe)
    assert error is not None and "ground strike: rotor" in str(error)
    level = [0.0, 0.0, 0.138, 1.0, 0.0, 0.0, 0.0]
    assert not suspect(level, qvel, 0.002, 1, 1e-3, math.cos(1.4), airframe)
    assert diagnose(level, qvel, 0.002, 0, 0, [], 1, 1e-3, 1.4, airframe) is None
