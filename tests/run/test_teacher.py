"""The simulated teacher: a correction to the expected marking, or another known one."""

from __future__ import annotations

from pathlib import Path

import pytest

from petrictl.errors import InputError
from petrictl.io import read_net
from petrictl.net import ObjectState
from petrictl.run.loop import UnknownSituation, observe_marking
from petrictl.run.teacher import correction_script, parse_teach, teacher

NET = read_net(Path(__file__).resolve().parents[2] / "nets" / "blocks3" / "net.yaml")


def situation(states: dict, expected: dict | None) -> UnknownSituation:
    obs = observe_marking(NET, states)
    return UnknownSituation(3, "t3", obs, "unknown", 1, NET,
                            NET.marking_dict(NET.goal), expected=expected)


def goal_states() -> dict:
    return {NET.place(p).state.object: NET.place(p).state
            for p in NET.marking_dict(NET.goal)}


def test_misaligned_green_is_put_where_the_net_expected_it() -> None:
    states = goal_states()
    states["green"] = ObjectState("green", "CR", ("red",), ())
    states["red"] = ObjectState("red", "CR", (), ("green",))
    states["blue"] = ObjectState("blue", "CL", (), ())
    script = correction_script(situation(states, NET.marking_dict(NET.goal)))
    assert script is not None and script.setup == ()
    assert [(m.object, m.placement.at, m.placement.on) for m in script.moves] == [
        ("green", "C", ("blue", "red"))]


def test_without_an_expectation_a_named_marking_is_used_table_first() -> None:
    states = {"red": None, "green": ObjectState("green", "R", (), ()),
              "blue": ObjectState("blue", "L", (), ())}
    script = correction_script(situation(states, None))
    assert script is not None
    moved = [m.object for m in script.moves]
    assert "red" in moved
    assert all(len(a.placement.on) <= len(b.placement.on)
               for a, b in zip(script.moves, script.moves[1:], strict=False))


def test_teach_policies() -> None:
    assert parse_teach("always").agrees(99) and not parse_teach("never").agrees(1)
    budget = parse_teach("budget:2")
    assert [budget.agrees(e) for e in (1, 2, 3)] == [True, True, False]
    assert str(budget) == "budget:2" and teacher(budget, 3) is None
    for bad in ("sometimes", "budget:", "budget:-1"):
        with pytest.raises(InputError, match="--teach"):
            parse_teach(bad)


def test_an_error_marking_a_lesson_named_is_never_a_correction_target() -> None:
    """After a lesson the net names the error it learned (``error_t4``: green outside every
    region); a second unknown state must not be 'corrected' back into that error, nor
    into a state no region names (the campaign's episode that asked the person to move
    green to region 'table')."""
    from petrictl.io.yamlio import data_to_net, net_to_data

    data = net_to_data(NET)
    data["places"]["p10"] = {"name": "green outside every region",
                             "state": {"object": "green", "at": "table", "on": [], "under": []}}
    data["transitions"]["t4"] = {"name": "green lands outside every region",
                                 "kind": "outcome", "outcome_of": "t3",
                                 "in": ["p4", "p5", "p6"], "out": ["p4", "p10", "p6"]}
    data["transitions"]["t5"] = {
        "name": "move green to C (recovers t4)", "kind": "recovery",
        "action": {"object": "green", "motion": "move", "to": "C", "on": ["blue", "red"]},
        "in": ["p4", "p10", "p6"], "out": ["p7", "p8", "p9"]}
    data["markings"]["error_t4"] = ["p4", "p10", "p6"]
    net = data_to_net(data)
    states = {"red": ObjectState("red", "CR", (), ("green",), (("pose", "turned"),)),
              "green": ObjectState("green", "C", ("blue", "red"), ()),
              "blue": ObjectState("blue", "CL", (), ("green",))}
    obs = observe_marking(net, states)
    sit = UnknownSituation(5, "t3", obs, "unknown", 1, net, net.marking_dict(net.goal),
                           expected=net.marking_dict(net.goal))
    script = correction_script(sit)
    assert script is not None
    assert all(m.placement.at in ("R", "L", "CR", "CL", "C") for m in script.moves)
    assert ("green", "table") not in [(m.object, m.placement.at) for m in script.moves]


def test_a_block_with_another_on_it_is_moved_after_that_one_is_set_aside() -> None:
    # the person carried green off R with red on it: the robot cannot pick green like that,
    # so the lesson sets red down in a free region first, then green, then red back on it
    states = {"red": ObjectState("red", "table", ("green",), ()),
              "green": ObjectState("green", "table", (), ("red",)),
              "blue": ObjectState("blue", "L", (), ())}
    script = correction_script(situation(states, NET.marking_dict(NET.initial)))
    assert script is not None
    assert [(m.object, m.placement.at, m.placement.on) for m in script.moves] == [
        ("red", "C", ()), ("green", "R", ()), ("red", "R", ("green",))]


def test_every_move_of_a_correction_takes_a_block_with_nothing_on_it() -> None:
    # from the goal's stack to the initial marking: green must wait for red to leave it
    states = {"red": ObjectState("red", "table", (), ()),
              "green": ObjectState("green", "table", ("blue",), ()),
              "blue": ObjectState("blue", "table", (), ("green",))}
    script = correction_script(situation(states, NET.marking_dict(NET.initial)))
    assert script is not None
    where = {o: s.on for o, s in states.items()}
    for m in script.moves:
        assert not any(m.object in on for o, on in where.items() if o != m.object), m
        where[m.object] = tuple(m.placement.on)
    assert where == {"red": ("green",), "green": (), "blue": ()}


def test_a_block_turned_where_it_belongs_is_put_down_square_again() -> None:
    # after t3's slip red is still at CR but turned: the goal's red at CR is square
    states = {"red": ObjectState("red", "CR", (), (), (("pose", "turned"),)),
              "green": ObjectState("green", "table", (), ()),
              "blue": ObjectState("blue", "CL", (), ())}
    script = correction_script(situation(states, NET.marking_dict(NET.goal)))
    assert script is not None
    assert [(m.object, m.placement.at, m.placement.on) for m in script.moves] == [
        ("red", "CR", ()), ("green", "C", ("blue", "red"))]


KITCHEN = read_net(Path(__file__).resolve().parents[2] / "nets" / "kitchen" / "net.yaml")


def test_the_teacher_corrects_into_containers_and_lays_a_cup_down_again() -> None:
    """The kitchen after t2 with the block taken out of the tray and the lying cup stood
    up: the correction puts the block back in the tray and lays the cup down again where
    the net expected it (red and green in the tray, blue lying at CR)."""
    expected = {"p1": 1, "p2": 1, "p4": 1, "p6": 1, "p7": 1}
    states = {"tray": ObjectState("tray", "R"), "bowl": ObjectState("bowl", "L"),
              "red": ObjectState("red", "R", attrs=(("in", "tray"),)),
              "green": ObjectState("green", "table"),
              "blue": ObjectState("blue", "CR")}
    obs = observe_marking(KITCHEN, states)
    sit = UnknownSituation(3, "t2", obs, "unknown", 1, KITCHEN,
                           KITCHEN.marking_dict(KITCHEN.goal), expected=expected)
    script = correction_script(sit)
    assert script is not None
    moves = {m.object: m.placement for m in script.moves}
    assert (moves["green"].at, moves["green"].inside, moves["green"].pose) == \
        ("R", "tray", "upright")
    assert (moves["blue"].at, moves["blue"].inside, moves["blue"].pose) == \
        ("CR", None, "lying")


def test_the_teacher_stands_a_toppled_cup_up_in_the_tray() -> None:
    """The kitchen after t1 with the red cup knocked over in the tray: the correction is
    the one move that stands it up there (upright, in the tray), which the robot follows
    with its stand-up skill (sim/standup.py)."""
    expected = {"p1": 1, "p2": 1, "p4": 1, "p5": 1, "p6": 1}
    states = {"tray": ObjectState("tray", "R"), "bowl": ObjectState("bowl", "L"),
              "red": ObjectState("red", "R", attrs=(("in", "tray"), ("pose", "lying"))),
              "green": ObjectState("green", "C"),
              "blue": ObjectState("blue", "CR", attrs=(("pose", "lying"),))}
    obs = observe_marking(KITCHEN, states)
    sit = UnknownSituation(2, "t1", obs, "unknown", 1, KITCHEN,
                           KITCHEN.marking_dict(KITCHEN.goal), expected=expected)
    script = correction_script(sit)
    assert script is not None
    assert [(m.object, m.placement.at, m.placement.inside, m.placement.pose)
            for m in script.moves] == [("red", "R", "tray", "upright")]
