"""The robot's skills for the new shapes (nets/kitchen), by the truth and by the camera
alone: an upright cup and a block into a tray, a lying cup into a bowl (taken across its
diameter, put down as held), out of a container again; a lying cup stood up (where it lies,
or beside the tray it toppled in); a full container refused; a container too small for the
fingers refused by the lowering's check against its walls.

Camera-mode tests run sealed (``World.sealed``): a skill that read the simulator's truth
would raise there, so each is also a test that the seal holds."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from petrictl.net import ObjectState
from petrictl.scenario.perturbation import ActionFault
from petrictl.scenario.scene import (
    Placement,
    data_to_scene,
    load_scene,
    parse_scene,
    scene_to_data,
    with_noise,
)

pytestmark = pytest.mark.slow  # every test here drives the simulated robot

SCENE = Path(__file__).resolve().parents[2] / "nets" / "kitchen" / "scene.yaml"
IN_TRAY = (("in", "tray"),)


def _sim(scene, sense: str):
    from petrictl.run.simworld import SimWorld  # the run layer fills beliefs by perception

    return SimWorld(scene, sense=sense)


def _skill(sim, obj, placement):
    if sim.sense == "truth":
        return sim.robot.pick_and_place(obj, placement)
    with sim.world.sealed():
        return sim.robot.pick_and_place(obj, placement, look=sim.look)


@pytest.mark.parametrize("sense, noise", [("truth", "clean"), ("camera", "clean"),
                                          ("camera", "realistic")])
def test_cups_and_a_block_are_put_away_into_a_tray_and_a_bowl(sense, noise) -> None:
    with _sim(with_noise(load_scene(SCENE), noise), sense) as sim:
        for obj, placement in (("red", Placement("R", inside="tray")),
                               ("green", Placement("R", inside="tray")),
                               ("blue", Placement("L", inside="bowl", pose="lying"))):
            res = _skill(sim, obj, placement)
            assert res.ok, res.reason
        st = sim.truth()
        assert st["red"] == ObjectState("red", "R", attrs=IN_TRAY)
        assert st["green"] == ObjectState("green", "R", attrs=IN_TRAY)
        # the lying cup was taken across its diameter and put down as it was held
        assert st["blue"] == ObjectState("blue", "L", attrs=(("in", "bowl"), ("pose", "lying")))
        res = _skill(sim, "tray", Placement("C"))
        assert not res.ok and res.reason == \
            "cannot pick tray: red, green are in it (a container is carried empty)"
        res = _skill(sim, "red", Placement("CL"))  # taken out again
        assert res.ok, res.reason
        assert sim.truth()["red"] == ObjectState("red", "CL")
        assert sim.truth()["green"] == ObjectState("green", "R", attrs=IN_TRAY)


def test_a_container_too_narrow_for_the_fingers_is_refused_before_the_arm_moves() -> None:
    data = scene_to_data(load_scene(SCENE))
    # the block fits between the walls, the fingers closed on it do not
    data["objects"]["tray"].update(inner=[0.05, 0.05], wall_height=0.045)
    scene = data_to_scene(data, str(SCENE))
    with _sim(scene, "truth") as sim:
        res = _skill(sim, "green", Placement("R", inside="tray"))
        assert not res.ok
        assert res.reason.startswith("cannot move green to R: the lowering into tray would "
                                     "touch tray"), res.reason
        assert res.phases == []  # every way to take it was refused before the arm moved
        assert sim.truth()["green"] == ObjectState("green", "C")


@pytest.mark.parametrize("sense, noise", [("truth", "clean"), ("camera", "clean"),
                                          ("camera", "realistic")])
def test_a_lying_cup_is_stood_up_where_it_lies(sense, noise) -> None:
    """Taken across its body, the hand turned a quarter turn, put down upright sideways,
    then set on its spot by the top grasp (a look checks it in camera mode)."""
    with _sim(with_noise(load_scene(SCENE), noise), sense) as sim:
        res = _skill(sim, "blue", Placement("CR"))
        assert res.ok, res.reason
        assert res.phases[:6] == ["approach", "descend", "grasp", "lift", "carry", "turn"]
        assert sim.truth()["blue"] == ObjectState("blue", "CR")  # upright: no pose attribute
        # its axis vertical, as the scene's upright cup
        rot = sim.world.p.getMatrixFromQuaternion(sim.world.pose("blue")[1].tolist())
        assert rot[8] > 0.99


@pytest.mark.parametrize("noise", ["clean", "realistic"])
def test_a_cup_toppled_in_the_tray_is_stood_up_beside_it_and_put_back(noise) -> None:
    """The sideways hand does not fit between the tray's walls: the cup is stood up on a
    free spot of the table (the block and the other cup still about), then put into the
    tray upright, and the block beside it."""
    with _sim(with_noise(load_scene(SCENE), noise), "camera") as sim:
        sim.world.place_object("red", Placement("R", inside="tray", pose="lying", yaw=90.0))
        sim.world.settle()
        assert sim.truth()["red"] == ObjectState("red", "R", attrs=(("in", "tray"),
                                                                    ("pose", "lying")))
        res = _skill(sim, "red", Placement("R", inside="tray"))
        assert res.ok, res.reason
        assert "turn" in res.phases
        assert sim.truth()["red"] == ObjectState("red", "R", attrs=IN_TRAY)
        assert _skill(sim, "green", Placement("R", inside="tray")).ok
        assert sim.truth()["green"] == ObjectState("green", "R", attrs=IN_TRAY)
        assert sim.truth()["red"] == ObjectState("red", "R", attrs=IN_TRAY)


def test_a_lying_cup_with_no_room_to_stand_it_up_is_refused_before_the_arm_moves() -> None:
    """The kitchen crowded round the lying cup (benchmarks/_crowd.py): it can be taken, but
    at every spot and approach the sideways hand would touch a block. The stand-up
    refuses with that reason, before the arm moves, and the cup still lies where it was."""
    sys.path.insert(0, str(SCENE.parents[2] / "benchmarks"))
    from _crowd import crowded_kitchen

    with _sim(crowded_kitchen(), "truth") as sim:
        before = sim.truth()
        assert before["blue"] == ObjectState("blue", "CR", attrs=(("pose", "lying"),))
        home = sim.robot.joint_positions()
        res = _skill(sim, "blue", Placement("CR"))
        assert not res.ok
        assert res.reason.startswith("cannot stand blue up: no spot on the table leaves the "
                                     "sideways hand room to put it down upright (at the "
                                     "roomiest, the lowering would touch b"), res.reason
        assert res.phases == []  # refused while planning: the arm never moved
        assert np.allclose(sim.robot.joint_positions(), home)
        assert sim.truth() == before


def test_putting_into_something_that_is_not_a_container_is_bad_input() -> None:
    from petrictl.errors import InputError

    scene = parse_scene(SCENE.read_text(), str(SCENE))
    with _sim(scene, "truth") as sim, pytest.raises(InputError, match="not a container"):
        sim.robot.pick_and_place("red", Placement("C", inside="green"))


def test_the_fault_kinds_work_with_every_shape() -> None:
    """A misplacement into a container stays in it, off its spot; a slip drops the block
    on the way; a drop late in the carry lets the lying cup fall into the bowl."""
    with _sim(load_scene(SCENE), "camera") as sim:
        with sim.world.sealed():
            res = sim.robot.pick_and_place("red", Placement("R", inside="tray"),
                                           look=sim.look, fault=ActionFault(offset=(0.04, 0.0)))
        assert res.ok, res.reason
        assert sim.truth()["red"] == ObjectState("red", "R", attrs=IN_TRAY)
        assert sim.world.pose("red")[0][0] == pytest.approx(0.54, abs=0.01)
        with sim.world.sealed():
            res = sim.robot.pick_and_place("green", Placement("R", inside="tray"),
                                           look=sim.look, fault=ActionFault(slip=True))
        assert not res.ok and "slipped during the carry" in res.reason
        assert "in" not in dict(sim.truth()["green"].attrs)
        with sim.world.sealed():
            res = sim.robot.pick_and_place("blue", Placement("L", inside="bowl", pose="lying"),
                                           look=sim.look, fault=ActionFault(drop_at=0.9))
        assert not res.ok and "dropped" in res.reason
