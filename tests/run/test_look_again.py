"""An object seen in no state (a hand over it, a block not at rest) is looked at again,
after a wait, a bounded number of times in a row, before the loop takes it as an unknown
state and asks (the symbolic FakeWorld: no simulator). The tests that count looks run with
``confidence=0``: the camera's verdict alone (the belief's looks again are in
tests/run/test_belief_run.py)."""

from __future__ import annotations

from collections.abc import Mapping

import pytest
from conftest import blocks3
from fakeworld import FakeWorld
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.net import ObjectState
from petrictl.run.loop import GOAL_REACHED, NEEDS_HELP, Limits, execute


class CoveringWorld(FakeWorld):
    """A FakeWorld in which ``obj`` is hidden for the looks numbered in ``hidden_at``
    (1-based, counting every look), and which records the waits asked of it."""

    def __init__(self, net, hidden_at: set[int], obj: str = "red", *, can_wait: bool = True):
        super().__init__(net)
        self.hidden_at, self.obj, self.looks, self.waits = hidden_at, obj, 0, []
        if not can_wait:
            self.wait = None  # type: ignore[assignment]

    def observe(self) -> Mapping[str, ObjectState | None]:
        self.looks += 1
        self.hidden = {self.obj} if self.looks in self.hidden_at else set()
        return self.states()

    def wait(self, seconds: float) -> None:  # type: ignore[no-redef]
        self.waits.append(seconds)


def _run(world, limits=None):
    events: list[dict] = []
    result = execute(world.net, world, listener=events.append, limits=limits or Limits())
    return result, events


def _world(hidden_at, **kw):
    net = blocks3()
    world = CoveringWorld(net, set(hidden_at), **kw)
    world.net = net
    return world


def test_a_block_hidden_for_one_look_is_seen_again_and_the_goal_reached():
    world = _world({2})  # hidden in the look after the first action
    result, events = _run(world)
    assert result.verdict == GOAL_REACHED
    assert world.performed == ["t1", "t2", "t3"]  # nothing asked, nothing redone
    assert world.waits == [0.5]
    assert not [e for e in events if e["event"] in ("error", "ask")]
    looks = [e for e in events if e["event"] == "observation"]
    assert looks[1]["unknown"] == {"red": None} and looks[2]["unknown"] == {}


def test_looks_again_are_bounded_then_the_loop_asks():
    world = _world(set(range(2, 100)))  # hidden from the second look on, for good
    result, events = _run(world, Limits(unseen_looks=3, unseen_wait=0.25,
                                         confidence=0))
    assert result.verdict == NEEDS_HELP  # no teacher: the unknown state ends the run
    assert world.looks == 2 + 3  # the start, the look after t1, three looks again
    assert world.waits == [0.25] * 3
    assert [e["event"] for e in events].count("error") == 1


def test_no_looks_again_when_the_limit_is_zero():
    world = _world({2})
    result, _events = _run(world, Limits(unseen_looks=0, confidence=0))
    assert result.verdict == NEEDS_HELP and world.looks == 2 and world.waits == []


def test_a_world_that_cannot_wait_is_only_looked_at_again():
    world = _world({2}, can_wait=False)
    result, _events = _run(world)
    assert result.verdict == GOAL_REACHED and world.looks == 5


@settings(max_examples=40, deadline=None)
@given(hidden=st.sets(st.integers(1, 8), max_size=6), looks=st.integers(0, 3))
def test_looks_in_a_row_never_exceed_the_limit(hidden: set[int], looks: int):
    # reference: the run asks (needs help, no teacher) exactly when some look sees the
    # block hidden for the (looks + 1)-th time in a row; otherwise the goal is reached
    world = _world(hidden)
    result, events = _run(world, Limits(unseen_looks=looks, confidence=0))
    seen = [bool(e["unknown"]) for e in events if e["event"] == "observation"]
    run, longest = 0, 0
    for hidden_now in seen:
        run = run + 1 if hidden_now else 0
        longest = max(longest, run)
    assert longest <= looks + 1
    assert (result.verdict == NEEDS_HELP) == (longest == looks + 1)
    assert len(world.waits) == sum(seen) - (1 if result.verdict == NEEDS_HELP else 0)


def test_limits_default_to_two_looks_again():
    assert Limits().unseen_looks == 2 and Limits().unseen_wait == pytest.approx(0.5)
