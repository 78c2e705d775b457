"""The newer fault kinds in the simulator: drop, knock-over, a hand over a block.

Each is performed by :class:`petrictl.run.simworld.SimWorld` from its perturbation entry and
judged against the simulator's ground truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from petrictl.net import Action, Transition
from petrictl.run.simworld import SimWorld
from petrictl.scenario.perturbation import perturbations_from_data
from petrictl.scenario.scene import load_scene
from petrictl.sim.world import PROP_AWAY

pytestmark = pytest.mark.slow  # the simulator

SCENE = load_scene("nets/blocks3/scene.yaml")


def _one(entry: dict):
    return perturbations_from_data({"perturbations": [entry]}).items[0]


def test_a_drop_ends_the_carry_with_the_block_fallen_short_of_its_target() -> None:
    with SimWorld(SCENE, sense="truth", seed=3) as world:
        action = Action("blue", to="CL")
        start = world.world.pose("blue")[0]
        out = world.perform(Transition("t2", action=action), action, None,
                            perturbations=[_one({"when": "during", "action": 1,
                                                 "drop": {"at": 0.4}})])
        assert not out.ok and "dropped" in (out.reason or "")
        landed = world.world.pose("blue")[0]
        target = np.asarray(SCENE.regions["CL"].center)
        # it fell between where it was and where it was going, not on the target
        assert np.linalg.norm(landed[:2] - target) > 0.03
        assert np.linalg.norm(landed[:2] - start[:2]) > 0.02


def test_a_knock_tips_the_block_over() -> None:
    with SimWorld(SCENE, sense="truth", seed=3) as world:
        before = world.world.pose("red")
        world.intervene(_one({"when": "after", "action": 1,
                              "knock": {"object": "red", "push": 1.0, "toward": 90}}))
        after = world.world.pose("red")
        turned = abs(float(np.dot(before[1], after[1])))  # |cos(half the rotation)|
        moved = float(np.linalg.norm(after[0] - before[0]))
        assert turned < 0.99 or moved > 0.02  # red (on green) was tipped and fell


def test_a_hand_over_a_block_hides_it_for_its_looks_and_never_shows_a_wrong_state() -> None:
    with SimWorld(SCENE, sense="camera", seed=3) as world:
        seen = world.observe()
        assert seen["red"] is not None
        world.intervene(_one({"when": "after", "action": 1,
                              "occlude": {"object": "red", "looks": 2}}))
        for _ in range(2):  # hidden: no state at all, not the last one it had
            assert world.observe()["red"] is None
        assert world.observe()["red"] == seen["red"]  # the hand is gone: seen again
        # the hand is a prop put away out of sight (the layers keep drawing the frames)
        w = world.world
        assert w.p.getNumBodies() == 2 + len(SCENE.objects) + len(w.props()) == 6
        assert all(tuple(w.p.getBasePositionAndOrientation(b)[0]) == tuple(PROP_AWAY)
                   for b in w.props())
