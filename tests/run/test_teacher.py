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
