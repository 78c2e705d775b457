"""The robot's own faults at the skill: a grasp that closes beside the block, a turn left
out (the AHA modes no-grasp and no-rotation), judged against the simulator's truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from petrictl.scenario.perturbation import ActionFault
from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim.layout import yaw_of
from petrictl.sim.robot import Robot
from petrictl.sim.world import World

pytestmark = pytest.mark.slow  # the simulator

SCENE = load_scene("nets/blocks3/scene.yaml")


def _turn(deg: float) -> float:
    """A cube's yaw folded into [-45, 45) degrees (its quarter-turn symmetry)."""
    return (deg + 45.0) % 90.0 - 45.0


def test_a_miss_closes_the_hand_beside_the_block_and_lifts_nothing():
    with World(SCENE) as w:
        start = w.pose("blue")[0]
        res = Robot(w).pick_and_place("blue", Placement("CL"), fault=ActionFault(miss=True))
        assert not res.ok and "missed" in (res.reason or "")
        assert "lift" not in res.phases
        assert float(np.linalg.norm(w.pose("blue")[0] - start)) < 0.005  # not touched


@pytest.mark.parametrize("fault, want", [(ActionFault(), 0.0),
                                         (ActionFault(no_rotate=True), 30.0)])
def test_no_rotate_puts_the_block_down_at_the_yaw_it_was_taken_at(fault, want):
    with World(SCENE) as w:
        w.place_object("blue", Placement("L", yaw=30.0))
        w.settle(240)
        res = Robot(w).pick_and_place("blue", Placement("CL"), fault=fault)
        assert res.ok, res.reason
        got = _turn(math.degrees(yaw_of(w.pose("blue")[1])))
        assert abs(got - want) < 4.0, got
        assert w.scene.region_of(w.pose("blue")[0][:2]) == "CL"
