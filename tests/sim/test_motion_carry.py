"""The planned carry in the simulator: a tall stack stands between pick and place, and a
motion model whose carry sweeps low would go through it; the planned carry passes over it."""

from __future__ import annotations

import math

import numpy as np
import pytest

import petrictl.sim.robot as robot_module
from petrictl.scenario.perturbation import NO_FAULT
from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim.motion import CarryPlan
from petrictl.sim.robot import PLACE_TOLERANCE, Robot
from petrictl.sim.world import World, quat_from_yaw

pytestmark = pytest.mark.slow  # every test here drives the simulated robot

SCENE = "nets/blocks3/scene.yaml"


def sagging(start, goal, n):
    """A carry that dips 12 cm below the line from start to goal half way (as a model
    learned from a person sliding blocks low over the table would)."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    path = start + (goal - start) * s
    path[:, 2] -= 0.12 * np.sin(np.pi * s[:, 0])
    return path


def _wall(w: World) -> None:
    """Green turned across the way from L to R, at y = 0.15, with red on top: 9 cm tall."""
    w.p.resetBasePositionAndOrientation(w.object_id("green"), [0.5, 0.15, 0.02],
                                        quat_from_yaw(math.pi / 2).tolist())
    w.p.resetBasePositionAndOrientation(w.object_id("red"), [0.5, 0.15, 0.065], [0, 0, 0, 1])
    w.settle(240)


def _carry_blue(w: World, plans: list[CarryPlan]):
    """Blue from L to R with the sagging model; the frames on which the arm or blue touched
    red or green, and how far red and green moved."""
    robot = Robot(w)
    stack = {n: w.object_id(n) for n in ("red", "green")}
    before = {n: w.pose(n)[0] for n in stack}
    touched: set[str] = set()

    def on_frame(_k: int) -> None:
        for body in (w.robot, w.object_id("blue")):
            touched.update(n for n, i in stack.items()
                           if w.p.getContactPoints(bodyA=body, bodyB=i))

    res = robot.pick_and_place("blue", Placement("R"), carry_path=sagging, on_frame=on_frame)
    w.settle(240)
    moved = {n: float(np.linalg.norm(w.pose(n)[0] - before[n])) for n in stack}
    return res, touched, moved


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def test_a_carry_through_a_tall_stack_is_raised_over_it(scene, monkeypatch):
    plans: list[CarryPlan] = []
    real = robot_module.plan_carry

    def spy(*args, **kwargs):
        plans.append(real(*args, **kwargs))
        return plans[-1]

    monkeypatch.setattr(robot_module, "plan_carry", spy)
    with World(scene) as w:
        _wall(w)
        res, touched, moved = _carry_blue(w, plans)
        assert res.ok, res.reason
        assert math.dist(res.landed[:2], res.target[:2]) < PLACE_TOLERANCE
        assert touched == set()
        assert max(moved.values()) < 0.002
    assert len(plans) == 1
    assert plans[0].how == "raised" and "red" in plans[0].hits


def test_without_the_planner_the_same_carry_knocks_the_stack(scene, monkeypatch):
    def unchecked(path, *args, **kwargs):
        return CarryPlan(np.asarray(path, float), "free")

    monkeypatch.setattr(robot_module, "plan_carry", unchecked)
    with World(scene) as w:
        _wall(w)
        _res, touched, moved = _carry_blue(w, [])
    assert "red" in touched
    assert moved["red"] > 0.01


def test_no_collision_free_carry_puts_the_block_back(scene, monkeypatch):
    def none(path, *args, **kwargs):
        return CarryPlan(None, "none", "no way round (test)")

    monkeypatch.setattr(robot_module, "plan_carry", none)
    with World(scene) as w:
        start = w.pose("blue")[0]
        others = {n: w.pose(n)[0] for n in ("red", "green")}
        res = Robot(w).pick_and_place("blue", Placement("CL"))
        w.settle(240)
        assert not res.ok
        assert res.reason == "no collision-free carry of blue to CL: no way round (test)"
        assert "put back" in res.phases and "lower" not in res.phases
        assert math.dist(w.pose("blue")[0][:2], start[:2]) < 0.01
        assert abs(w.pose("blue")[0][2] - start[2]) < 0.003
        assert all(np.linalg.norm(w.pose(n)[0] - p) < 0.002 for n, p in others.items())


def test_a_joint_move_into_a_block_is_seen_on_the_shadow_arm(scene):
    with World(scene) as w:
        robot = Robot(w)
        job = robot_module._Move(robot, "blue", Placement("CL"), view=w, sense=robot_module.TRUTH,
                                 carry_path=None,
                                 fault=NO_FAULT, on_frame=None)
        red = w.pose("red")[0]
        up = red + np.array([0.0, 0.0, 0.15])
        above_red = robot.solve(up, robot.down(0.0), seed=robot.home).q
        into_red = robot.solve(red, robot.down(0.0), seed=robot.home).q
        assert job._joint_move_touches(robot.home, above_red) == []
        assert job._joint_move_touches(robot.home, into_red) == ["red"]
        assert job._joint_move_touches(above_red, into_red) == ["red"]
        # the boxes put on the shadow arm's client for the check are gone again
        assert robot._shadow_p.getNumBodies() == 1
