"""Two cameras' looks at one rest, combined (``run/sense.with_view``): where the scene camera
and the wrist both located an upright block and agree, their readings are fused, so a turn
neither camera alone could decide (soak seed 1, episode 34: green put down turned 7.5
degrees, against the threshold of 8) is decided by the two; where they disagree the
wrist's is taken whole, as before. No simulator: the looks are made by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import NETS

from petrictl.learn.beliefstate import LookInput, look_distributions
from petrictl.learn.depthpose import PoseReading
from petrictl.learn.perception import FrameObservation
from petrictl.net import ObjectState
from petrictl.run.sense import with_view
from petrictl.scenario.scene import load_scene
from petrictl.sim.belief import Belief, Seen

#: Green on blue and red as the goal has it, but turned as episode 34 left it.
GREEN_ON = ObjectState("green", "C", ("blue", "red"), ())
RED = ObjectState("red", "CR", (), ("green",))
BLUE = ObjectState("blue", "CL", (), ("green",))


def _look(scene, green_xy, yaw_deg, yaw_se, sigma, tilt=(0.5, 0.7)
          ) -> tuple[FrameObservation, Belief]:
    """One camera's look: blue and red under green, green at ``green_xy`` turned
    ``yaw_deg`` with the standard error ``yaw_se`` (degrees), located within ``sigma``."""
    centres = {"blue": (0.5, 0.06, 0.025), "red": (0.5, -0.06, 0.025),
               "green": (*green_xy, 0.07)}
    yaws = {"blue": 0.0, "red": 0.0, "green": math.radians(yaw_deg)}
    readings = {n: PoseReading("upright", 2, None, None, yaws[n], 0.3, 200)
                for n in ("blue", "red")}
    readings["green"] = PoseReading("upright", 2, tilt[0], tilt[1], yaws["green"], yaw_se, 400)
    angles = {n: (0.0, 0.0, 0.3) for n in ("blue", "red")}
    angles["green"] = (tilt[0], tilt[1], yaw_se)
    obs = FrameObservation(positions={n: np.array(c) for n, c in centres.items()},
                           visible=dict.fromkeys(centres, True), yaw=yaws, angles=angles,
                           readings=readings)
    seen = {n: Seen(c, yaws[n], sigma, None, "upright", 2, readings[n].tilt_deg,
                    readings[n].tilt_sigma, readings[n].yaw_sigma)
            for n, c in centres.items()}
    return obs, Belief(scene, seen)


@pytest.fixture
def scene():
    return load_scene(NETS / "blocks3" / "scene.yaml")


def _green_placed(scene, obs: FrameObservation, belief: Belief) -> float:
    """The probability the look's belief gives green resting on both, not turned."""
    sigmas = {n: s.sigma for n, s in belief.seen.items() if s is not None}
    look = LookInput(obs.poses(), sigmas, dict(obs.angles), frozenset(obs.undecided))
    return look_distributions(look, scene)["green"].get(GREEN_ON, 0.0)


def test_agreeing_readings_of_a_turn_near_its_threshold_are_fused_and_decide_it(scene):
    obs, belief = _look(scene, (0.5222, -0.0170), 7.51, 0.31, 0.0031)
    view, view_belief = _look(scene, (0.5201, -0.0159), 7.55, 0.30, 0.0016, (1.8, 0.7))
    # each camera alone: the turn is within three standard errors of 8 degrees
    for o in (obs, view):
        assert "green" in o.decide(scene)[1]
    undecided = (obs.decide(scene)[1], view.decide(scene)[1])
    merged, seen, taken = with_view(obs, belief, view, view_belief, undecided)
    assert "green" in taken
    g = seen.seen["green"]
    assert g.yaw_sigma == pytest.approx(1 / math.sqrt(0.31 ** -2 + 0.30 ** -2))
    assert math.degrees(g.yaw) == pytest.approx(7.53, abs=0.01)
    assert g.sigma == pytest.approx(1 / math.sqrt(0.0031 ** -2 + 0.0016 ** -2))
    assert g.position[0] == pytest.approx(0.5205, abs=2e-4)  # nearer the better view's
    assert merged.angles["green"][2] == pytest.approx(g.yaw_sigma)
    assert merged.readings["green"].yaw_sigma == pytest.approx(g.yaw_sigma)
    # the fused look's belief is sure of green (the wrist's alone was not, the scene's less)
    assert _green_placed(scene, merged, seen) >= 0.95
    assert _green_placed(scene, view, view_belief) < 0.95
    assert _green_placed(scene, obs, belief) < 0.8
    # the angle's closeness to its threshold is what the belief's draws weigh; it is not
    # also a depth estimate "undecided" that halves the object's mass
    assert "green" not in merged.undecided


def test_disagreeing_readings_are_not_fused_the_better_view_is_taken(scene):
    obs, belief = _look(scene, (0.5222, -0.0170), 3.0, 0.31, 0.0031)
    view, view_belief = _look(scene, (0.5201, -0.0159), 7.55, 0.30, 0.0016)
    merged, seen, taken = with_view(obs, belief, view, view_belief)
    assert "green" in taken
    assert seen.seen["green"] == view_belief.seen["green"]  # the wrist's, whole
    assert merged.angles["green"] == view.angles["green"]


def test_a_view_that_cannot_decide_does_not_replace_a_scene_camera_that_can(scene):
    obs, belief = _look(scene, (0.5222, -0.0170), 3.0, 0.31, 0.0031)
    view, view_belief = _look(scene, (0.5201, -0.0159), 7.55, 0.30, 0.0016)
    undecided = (obs.decide(scene)[1], view.decide(scene)[1])
    assert "green" not in undecided[0] and "green" in undecided[1]
    _merged, seen, taken = with_view(obs, belief, view, view_belief, undecided)
    assert "green" not in taken and {"red", "blue"} <= taken
    assert seen.seen["green"] == belief.seen["green"]
