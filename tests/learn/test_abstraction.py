"""State abstraction: poses of the paper's blocks → the places of nets/blocks3/net.yaml."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.errors import FormatError
from petrictl.io import read_net
from petrictl.learn.abstraction import (
    OFF_REGION,
    StateFilter,
    abstract_states,
    quat_from_yaw,
    quat_to_matrix,
    yaw_deviation,
)
from petrictl.net import ObjectState
from petrictl.scenario.scene import load_scene, parse_scene

ROOT = Path(__file__).resolve().parents[2]
SCENE_PATH = ROOT / "nets" / "blocks3" / "scene.yaml"
SCENE = load_scene(SCENE_PATH)
NET = read_net(str(ROOT / "nets" / "blocks3" / "net.yaml"))
Q0 = (0.0, 0.0, 0.0, 1.0)

#: Poses of the five valid markings of the paper (Table III): centres of the boxes.
MARKING_POSES = {
    "mu1": {"red": (0.5, -0.30, 0.065), "green": (0.5, -0.30, 0.02), "blue": (0.5, 0.30, 0.025)},
    "mu2": {"red": (0.5, -0.06, 0.025), "green": (0.5, -0.30, 0.02), "blue": (0.5, 0.30, 0.025)},
    "mu3": {"red": (0.5, -0.30, 0.065), "green": (0.5, -0.30, 0.02), "blue": (0.5, 0.06, 0.025)},
    "mu4": {"red": (0.5, -0.06, 0.025), "green": (0.5, -0.30, 0.02), "blue": (0.5, 0.06, 0.025)},
    "mu5": {"red": (0.5, -0.06, 0.025), "green": (0.5, 0.0, 0.07), "blue": (0.5, 0.06, 0.025)},
}


def poses(centres: dict, quats: dict | None = None) -> dict:
    quats = quats or {}
    return {n: (np.array(c, float), quats.get(n, Q0)) for n, c in centres.items()}


def marked_states(name: str) -> set[ObjectState]:
    m = NET.marking_dict(NET.marking(name))
    return {NET.place(p).state for p in m}  # type: ignore[misc]


@pytest.mark.parametrize("marking", sorted(MARKING_POSES))
def test_clean_states_are_exactly_the_net_places(marking: str) -> None:
    states = abstract_states(poses(MARKING_POSES[marking]), SCENE)
    assert all(s is not None for s in states.values())
    assert set(states.values()) == marked_states(marking)
    assert all(s.attrs == () for s in states.values())  # type: ignore[union-attr]


def test_turned_bar_on_one_support_is_a_state_of_its_own() -> None:
    centres = dict(MARKING_POSES["mu5"], green=(0.5, -0.06, 0.07))
    states = abstract_states(poses(centres, {"green": quat_from_yaw(math.radians(15))}), SCENE)
    green = states["green"]
    assert green == ObjectState("green", "CR", ("red",), (), (("pose", "turned"),))
    assert states["red"].under == ("green",)  # type: ignore[union-attr]
    assert states["blue"] == ObjectState("blue", "CL")
    places = {p.state for p in NET.places}
    assert green not in places


def test_bar_resting_on_one_support_without_turn_is_not_rounded() -> None:
    centres = dict(MARKING_POSES["mu5"], green=(0.5, -0.06, 0.07))
    states = abstract_states(poses(centres), SCENE)
    assert states["green"] == ObjectState("green", "CR", ("red",), ())
    assert states["blue"] == ObjectState("blue", "CL")


def test_tilted_bar_leaning_on_red() -> None:
    # one end on the table, the other on red: tilted about x by atan(0.05 / 0.10)
    tilt = math.atan2(0.05, 0.105)
    quat = (math.sin(tilt / 2), 0.0, 0.0, math.cos(tilt / 2))
    centre = (0.5, -0.0, 0.045)
    states = abstract_states(poses(dict(MARKING_POSES["mu4"], green=centre), {"green": quat}),
                             SCENE)
    green = states["green"]
    assert green is not None
    assert dict(green.attrs)["pose"] == "tilted"
    assert green not in {p.state for p in NET.places}


def test_unknown_when_not_seen_or_in_the_air_and_off_region_outside_regions() -> None:
    centres = dict(MARKING_POSES["mu1"])
    assert abstract_states(poses({k: v for k, v in centres.items() if k != "blue"}),
                           SCENE)["blue"] is None
    far = dict(centres, blue=(0.5, 0.18, 0.025))  # between CL and L: a state, not None
    off = abstract_states(poses(far), SCENE)["blue"]
    assert off == ObjectState("blue", OFF_REGION) and off.describe() == (
        "blue outside every region on the table")
    # anywhere else outside the regions it is the same state: recognised next time
    farther = dict(centres, blue=(0.62, 0.16, 0.025))
    assert abstract_states(poses(farther), SCENE)["blue"] == off
    air = dict(centres, blue=(0.5, 0.3, 0.12))
    assert abstract_states(poses(air), SCENE)["blue"] is None
    missing = dict(poses(centres), blue=None)
    assert abstract_states(missing, SCENE)["blue"] is None


def test_region_hysteresis_keeps_a_state_near_its_border() -> None:
    # CL: centre y = 0.06, radius 0.03; at y = 0.095 the block is outside every region
    centres = dict(MARKING_POSES["mu4"], blue=(0.5, 0.095, 0.025))
    assert abstract_states(poses(centres), SCENE)["blue"] == ObjectState("blue", OFF_REGION)
    prev = {"blue": ObjectState("blue", "CL")}
    assert abstract_states(poses(centres), SCENE, previous=prev)["blue"] == prev["blue"]
    beyond = dict(centres, blue=(0.5, 0.11, 0.025))
    assert abstract_states(poses(beyond), SCENE, previous=prev)["blue"].at == OFF_REGION


def test_contact_hysteresis() -> None:
    lifted = dict(MARKING_POSES["mu1"], red=(0.5, -0.3, 0.065 + 0.015))
    assert abstract_states(poses(lifted), SCENE)["red"] is None
    prev = {"red": ObjectState("red", "R", ("green",)),
            "green": ObjectState("green", "R", (), ("red",))}
    assert abstract_states(poses(lifted), SCENE, previous=prev)["red"] == prev["red"]


def test_state_filter_needs_consecutive_observations() -> None:
    f = StateFilter(n=3)
    a, b = ObjectState("red", "R"), ObjectState("red", "CR")
    assert f.update({"red": a})["red"] == a
    assert f.update({"red": b})["red"] == a
    assert f.update({"red": a})["red"] == a  # the flicker is forgotten
    assert f.update({"red": b})["red"] == a
    assert f.update({"red": b})["red"] == a
    assert f.update({"red": b})["red"] == b


@settings(max_examples=60, deadline=None)
@given(st.floats(-180, 180), st.floats(-0.004, 0.004), st.floats(-0.004, 0.004))
def test_yaw_against_plain_reference(yaw: float, dx: float, dy: float) -> None:
    """A block turned by any yaw is ``turned`` exactly when its yaw modulo 90° is beyond 8°
    (reference: the plain modulo arithmetic), and stays at its region and supports."""
    centres = dict(MARKING_POSES["mu4"], blue=(0.5 + dx, 0.06 + dy, 0.025))
    state = abstract_states(poses(centres, {"blue": quat_from_yaw(math.radians(yaw))}),
                            SCENE)["blue"]
    assert state is not None and state.at == "CL" and state.on == ()
    dev = min(abs(yaw) % 90, 90 - abs(yaw) % 90)
    if abs(dev - 8.0) > 1e-6:
        assert (dict(state.attrs).get("pose") == "turned") == (dev > 8.0)
    assert abs(abs(yaw_deviation(yaw)) - dev) < 1e-9


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda q: sum(x * x for x in q) > 0.01))
def test_quaternion_matrix_is_a_rotation(q: list[float]) -> None:
    r = quat_to_matrix(q)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-9)
    assert abs(np.linalg.det(r) - 1.0) < 1e-9


def test_a_scene_may_not_name_a_region_table() -> None:
    text = SCENE_PATH.read_text().replace("  C:  {center", "  table: {center")
    with pytest.raises(FormatError, match="region 'table' is reserved"):
        parse_scene(text, "bad.yaml")
