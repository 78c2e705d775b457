"""The robot's belief: placement geometry over perceived poses (no simulator)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim.belief import Belief, Unseen

SCENE = "nets/blocks3/scene.yaml"


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def _at(scene, region, z=None, **kw):
    x, y = scene.regions[region].center
    return ((x, y, scene.table_height + 0.025 if z is None else z), kw.get("yaw", 0.0))


def test_an_unseen_object_has_no_pose_and_is_left_out_of_the_geometry(scene):
    b = Belief.from_poses(scene, {"red": _at(scene, "L"), "blue": None,
                                  "green": _at(scene, "R")})
    assert b.located("red") and not b.located("blue")
    assert b.located_names() == ["red", "green"]
    with pytest.raises(Unseen, match="blue"):
        b.pose("blue")
    # what is in the way is decided among the objects seen
    assert b.blocking("blue", scene.regions["L"].center, 0.0) == ["red"]


@given(yaw=st.floats(-math.pi, math.pi))
def test_the_box_of_a_turned_block_holds_its_corners(yaw):
    scene = load_scene(SCENE)
    b = Belief.from_poses(scene, {"green": ((0.5, 0.1, 0.1), yaw)})
    lo, hi = b.aabb("green")
    h = b.half_extents("green")
    c, s = math.cos(yaw), math.sin(yaw)
    corners = [(0.5 + c * sx * h[0] - s * sy * h[1], 0.1 + s * sx * h[0] + c * sy * h[1])
               for sx in (-1, 1) for sy in (-1, 1)]
    xs, ys = zip(*corners, strict=True)
    assert lo[0] == pytest.approx(min(xs)) and hi[0] == pytest.approx(max(xs))
    assert lo[1] == pytest.approx(min(ys)) and hi[1] == pytest.approx(max(ys))
    assert hi[2] - lo[2] == pytest.approx(2 * h[2])


def test_a_block_seen_on_two_others_rests_on_both_and_the_target_follows_them(scene):
    top = scene.table_height + 0.05 + scene.object("green").size[2] / 2
    cl, cr = scene.regions["CL"].center, scene.regions["CR"].center
    mid = ((cl[0] + cr[0]) / 2, (cl[1] + cr[1]) / 2, top)
    b = Belief.from_poses(scene, {"red": _at(scene, "CR"), "blue": _at(scene, "CL"),
                                  "green": (mid, 0.0)})
    assert b.resting_on("red") == ["green"] and b.resting_on("blue") == ["green"]
    assert b.resting_on("green") == []
    # a support seen 1 cm off moves the place target with it
    shifted = Belief.from_poses(scene, {"red": ((cr[0] + 0.01, cr[1], 0.025), 0.0),
                                        "blue": _at(scene, "CL"), "green": None})
    base = Belief.from_poses(scene, {"red": _at(scene, "CR"), "blue": _at(scene, "CL"),
                                     "green": None})
    on = Placement("C", on=("blue", "red"))
    dx = shifted.placement_pose("green", on)[0] - base.placement_pose("green", on)[0]
    assert dx[0] == pytest.approx(0.005, abs=1e-6) and abs(dx[1]) < 1e-9
