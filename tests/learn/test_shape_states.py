"""Object states of the shapes beyond boxes, from poses (the truth path): ``in: CONTAINER``
beside ``at`` and ``on``, and the poses upright / lying / tilted for cylinders and
containers, which have no yaw when they are round."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.learn.abstraction import TILT_DEG, abstract_states, quat_from_yaw
from petrictl.net import ObjectState
from petrictl.scenario.scene import parse_scene

SCENE = parse_scene("""\
objects:
  tray:  {shape: tray, colour: orange, inner: [0.14, 0.10], wall_height: 0.035,
          wall_thickness: 0.006, start: {at: R}}
  bowl:  {shape: bowl, colour: purple, inner: 0.11, wall_height: 0.04,
          wall_thickness: 0.006, start: {at: L}}
  cup:   {shape: cylinder, colour: red, radius: 0.025, height: 0.08, start: {at: C}}
  block: {colour: green, size: 0.04, start: {at: CR}}
regions:
  L: {center: [0.5, 0.25], radius: 0.08}
  C: {center: [0.5, 0.0], radius: 0.05}
  CR: {center: [0.55, -0.10], radius: 0.05}
  R: {center: [0.5, -0.25], radius: 0.09}
""", "k.yaml")
UP = (0.0, 0.0, 0.0, 1.0)
#: A quarter turn about x: toppled onto the side.
SIDE = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))


def _tilt(deg: float, yaw: float = 0.0) -> tuple[float, ...]:
    """A turn by ``deg`` about the x axis after ``yaw`` degrees about z."""
    a, y = math.radians(deg) / 2, math.radians(yaw) / 2
    # q = yaw(z) * tilt(x)
    return (math.cos(y) * math.sin(a), math.sin(y) * math.sin(a), math.sin(y) * math.cos(a),
            math.cos(y) * math.cos(a))


def _states(**poses: tuple) -> dict[str, ObjectState | None]:
    base = {"tray": ((0.5, -0.25, 0.0175), UP), "bowl": ((0.5, 0.25, 0.02), UP),
            "cup": ((0.5, 0.0, 0.04), UP), "block": ((0.55, -0.10, 0.02), UP)}
    base.update(poses)
    return abstract_states(base, SCENE)


def test_an_object_on_a_container_floor_is_in_it_not_on_the_table() -> None:
    st_ = _states(cup=((0.5, -0.25, 0.046), UP))
    assert st_["cup"] == ObjectState("cup", "R", attrs=(("in", "tray"),))
    assert st_["cup"].describe() == "cup at R in tray"
    assert st_["tray"] == ObjectState("tray", "R")  # the container carries no contents
    bowl = _states(block=((0.5, 0.25, 0.026), UP))["block"]
    assert bowl == ObjectState("block", "L", attrs=(("in", "bowl"),))


def test_what_rests_on_an_object_in_a_container_is_in_it_too() -> None:
    st_ = _states(block=((0.5, -0.25, 0.026), UP), cup=((0.5, -0.25, 0.086), UP))
    assert st_["block"] == ObjectState("block", "R", under=("cup",), attrs=(("in", "tray"),))
    assert st_["cup"] == ObjectState("cup", "R", on=("block",), attrs=(("in", "tray"),))
    assert st_["cup"].describe() == "cup at R in tray on block"


def test_beside_a_container_or_on_its_rim_is_not_in_it() -> None:
    beside = _states(cup=((0.5, -0.35, 0.04), UP))["cup"]  # 4 cm past the tray's far wall
    assert beside is not None and dict(beside.attrs).get("in") is None
    # a block lying across the rim rests on the tray, outside it
    rim = _states(block=((0.5, -0.25 - 0.053, 0.055), UP))["block"]
    assert rim is not None and rim.on == ("tray",) and "in" not in dict(rim.attrs)


def test_nothing_is_in_a_toppled_container() -> None:
    st_ = _states(tray=((0.5, -0.25, 0.056), SIDE), cup=((0.5, -0.25, 0.04), UP))
    assert st_["tray"] is not None and dict(st_["tray"].attrs)["pose"] == "lying"
    assert st_["cup"] is not None and "in" not in dict(st_["cup"].attrs)


def test_a_cylinder_has_no_yaw_and_lies_or_tilts() -> None:
    for yaw in (0.0, 17.0, 33.0, 45.0):
        cup = _states(cup=((0.5, 0.0, 0.04), quat_from_yaw(math.radians(yaw))))["cup"]
        assert cup == ObjectState("cup", "C"), yaw  # turned: the same state
    lying = _states(cup=((0.5, 0.0, 0.025), SIDE))["cup"]
    assert lying == ObjectState("cup", "C", attrs=(("pose", "lying"),))
    # leaning 20 degrees on its rim: tilted (its lowest point on the table)
    z = 0.04 * math.cos(math.radians(20)) + 0.025 * math.sin(math.radians(20))
    tilted = _states(cup=((0.5, 0.0, z), _tilt(20.0)))["cup"]
    assert tilted == ObjectState("cup", "C", attrs=(("pose", "tilted"),))


def test_a_tray_has_a_yaw_and_a_bowl_none() -> None:
    turned = _states(tray=((0.5, -0.25, 0.0175), quat_from_yaw(math.radians(20))))["tray"]
    assert turned is not None and dict(turned.attrs)["pose"] == "turned"
    bowl = _states(bowl=((0.5, 0.25, 0.02), quat_from_yaw(math.radians(20))))["bowl"]
    assert bowl == ObjectState("bowl", "L")


@settings(max_examples=80, deadline=None)
@given(st.floats(-0.06, 0.06), st.floats(-0.04, 0.04), st.floats(-180, 180),
       st.floats(-180, 180), st.floats(0.0, 25.0))
def test_cup_states_against_ground_truth_over_random_placements(
        dx: float, dy: float, yaw: float, tray_yaw: float, tilt: float) -> None:
    """A cup put anywhere over the tray's floor, turned any way, leaning up to 25 degrees:
    in the tray wherever its centre is over the floor, upright or tilted by its tilt
    (within a degree of the threshold either way is not asserted), never turned."""
    c, s = math.cos(math.radians(tray_yaw)), math.sin(math.radians(tray_yaw))
    xy = np.array([0.5, -0.25]) + np.array([c * dx - s * dy, s * dx + c * dy])
    a = math.radians(tilt)
    z = 0.006 + 0.04 * math.cos(a) + 0.025 * math.sin(a)
    st_ = _states(tray=((0.5, -0.25, 0.0175), quat_from_yaw(math.radians(tray_yaw))),
                  cup=((xy[0], xy[1], z), _tilt(tilt, yaw)))
    cup = st_["cup"]
    assert cup is not None and dict(cup.attrs)["in"] == "tray"
    pose = dict(cup.attrs).get("pose")
    assert pose != "turned" and pose != "lying"
    if tilt > TILT_DEG + 1:
        assert pose == "tilted"
    elif tilt < TILT_DEG - 1:
        assert pose is None
