"""The skills in camera mode: they act on what the camera saw, never on the simulator.

The world is sealed while a skill runs (``World.sealed``): any read of ground truth by the
skill layer raises :class:`TruthRead`, so every test here that runs a skill to the end is
also a test that the skill read no truth.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from petrictl.scenario.perturbation import ActionFault
from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim.belief import Belief
from petrictl.sim.robot import PLACE_TOLERANCE
from petrictl.sim.world import TruthRead

pytestmark = pytest.mark.slow  # every test here drives the simulated robot

SCENE = "nets/blocks3/scene.yaml"


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def _sim(scene):
    from petrictl.run.simworld import SimWorld  # the run layer fills beliefs by perception

    return SimWorld(scene, sense="camera")


def _skill(sim, obj, placement, **kw):
    with sim.world.sealed():
        return sim.robot.pick_and_place(obj, placement, look=sim.look, **kw)


def test_a_sealed_world_refuses_truth_but_still_renders_and_steps(scene):
    with _sim(scene) as sim:
        w = sim.world
        with w.sealed():
            assert w.is_sealed
            for read in (lambda: w.pose("red"), lambda: w.poses(), lambda: w.aabb("red"),
                         lambda: w.contacts("red"), lambda: w.is_still(),
                         lambda: w.in_workspace("red"),
                         lambda: w.p.getBasePositionAndOrientation(w.object_id("red"))):
                with pytest.raises(TruthRead):
                    read()
            rgb, _depth, _seg = w.render()  # the camera is the robot's own sense
            w.step(8)
            sim.robot.joint_positions()  # and so are its joints
        assert not w.is_sealed and w.pose("red")[0].shape == (3,)
        assert rgb.shape == (scene.camera.height, scene.camera.width, 3)


def test_the_paper_task_done_on_perceived_poses_alone(scene):
    with _sim(scene) as sim:
        for obj, placement in (("red", Placement("CR")), ("blue", Placement("CL")),
                               ("green", Placement("C", on=("blue", "red")))):
            res = _skill(sim, obj, placement)
            assert res.ok, res.reason
            assert "regrasp" not in res.phases
            truth = sim.world.pose(obj)[0]
            # what the skill says it saw is where the block is
            assert math.dist(res.landed[:2], truth[:2]) < 0.01
        states = sim.truth()
        assert states["green"].at == "C" and set(states["green"].on) == {"blue", "red"}


def _biased(belief: Belief, name: str, dx: float) -> Belief:
    seen = dict(belief.seen)
    s = seen[name]
    seen[name] = replace(s, position=(s.position[0] + dx, s.position[1], s.position[2]))
    return Belief(belief.scene, seen)


def test_a_block_put_off_by_a_camera_error_is_seen_and_taken_again(scene):
    with _sim(scene) as sim:
        sim.observe()
        wrong = _biased(sim.sensing.belief, "red", 0.02)  # the camera saw red 2 cm off
        res = _skill(sim, "red", Placement("CR"), belief=wrong)
        assert res.ok, res.reason
        assert "regrasp" in res.phases
        truth = sim.world.pose("red")[0]
        assert math.dist(truth[:2], res.target[:2]) < PLACE_TOLERANCE


def test_without_regrasps_the_misplacement_is_reported_not_hidden(scene):
    with _sim(scene) as sim:
        sim.observe()
        wrong = _biased(sim.sensing.belief, "red", 0.02)
        res = _skill(sim, "red", Placement("CR"), belief=wrong, regrasps=0)
        assert not res.ok and "from its target" in res.reason
        truth = sim.world.pose("red")[0]
        assert math.dist(truth[:2], res.target[:2]) > PLACE_TOLERANCE
        assert math.dist(res.landed[:2], truth[:2]) < 0.01  # it says where it saw it


def test_a_deliberate_misplacement_is_kept_and_a_slip_is_felt_by_the_fingers(scene):
    with _sim(scene) as sim:
        res = _skill(sim, "red", Placement("CR"), fault=ActionFault(offset=(0.0, 0.03)))
        assert res.ok, res.reason
        assert "regrasp" not in res.phases
        truth = sim.world.pose("red")[0]
        cr = np.array(scene.regions["CR"].center)
        assert math.dist(truth[:2], cr + np.array([0.0, 0.03])) < PLACE_TOLERANCE
        sim.observe()
        res = _skill(sim, "blue", Placement("CL"), fault=ActionFault(slip=True))
        assert not res.ok and "slipped" in res.reason
        assert sim.truth()["blue"].at != "CL"


def test_an_unseen_block_is_not_grasped_blind(scene):
    with _sim(scene) as sim:
        sim.observe()
        seen = dict(sim.sensing.belief.seen)
        seen["red"] = None
        res = _skill(sim, "red", Placement("CR"), belief=Belief(scene, seen))
        assert not res.ok and "red was not seen" in res.reason
        assert res.frames == 0  # refused before the arm moved
