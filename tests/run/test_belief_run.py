"""The run loop decides on the belief (issue 26): it acts when the likeliest marking reaches
``--confidence``, looks again (bounded) when not, and never says "goal reached" below it; at
``confidence=0`` it is the loop it was (the FakeWorld: no simulator)."""

from __future__ import annotations

import json
from collections.abc import Mapping

import belief_scenarios
from belief_scenarios import Hiding
from conftest import blocks3
from fakeworld import FakeWorld

from petrictl.learn.beliefstate import LookBelief
from petrictl.net import ObjectState
from petrictl.run.loop import GOAL_REACHED, NEEDS_HELP, Limits, execute
from petrictl.run.words import run_story


def test_confidence_zero_gives_exactly_the_runs_of_the_loop_before_the_belief():
    reference = json.loads(belief_scenarios.GOLDEN.read_text(encoding="utf-8"))
    assert belief_scenarios.events(confidence=0) == reference


class UnsureWorld(FakeWorld):
    """A FakeWorld whose camera is sure of every object but ``obj``, of which look k (counted
    from the first look after action ``after``) is sure with probability ``sure[k]`` (the
    last one repeats); the rest of its mass goes to "some other state"."""

    def __init__(self, net, obj: str, after: int, sure: list[float]):
        super().__init__(net)
        self.obj, self.after, self.sure = obj, after, sure
        self.looks_after = 0
        self.waits: list[float] = []

    def observe(self) -> Mapping[str, ObjectState | None]:
        if len(self.performed) >= self.after:
            self.looks_after += 1
        return self.states()

    def belief(self) -> LookBelief:
        states = self.states()
        dist: dict[str, dict[ObjectState | None, float]] = {
            o: {s: 1.0} for o, s in states.items() if s is not None}
        if self.looks_after:
            p = self.sure[min(self.looks_after, len(self.sure)) - 1]
            dist[self.obj] = {states[self.obj]: p, None: 1.0 - p}
        return LookBelief(dist)

    def wait(self, seconds: float) -> None:
        self.waits.append(seconds)


def _run(world, **limits):
    events: list[dict] = []
    result = execute(blocks3(), world, listener=events.append, limits=Limits(**limits))
    return result, events


def test_an_unsure_look_is_taken_again_after_a_settle_and_the_run_goes_on_when_sure():
    world = UnsureWorld(blocks3(), "green", after=3, sure=[0.6, 0.99])
    result, events = _run(world)
    assert result.verdict == GOAL_REACHED and world.performed == ["t1", "t2", "t3"]
    looks = [e for e in events if e["event"] == "observation"]
    assert [e.get("again") for e in looks] == [None, None, None, None, ["green"]]
    assert world.waits == [Limits().unseen_wait]
    # the belief of each look is in the log, and the story tells the look again
    assert looks[-2]["belief"]["objects"]["green"]["p"] == 0.6
    assert looks[-1]["belief"]["markings"][0]["p"] >= Limits().confidence
    story = run_story(events, blocks3())
    assert any(line.startswith("looked again: green is at C on blue and red (0.")
               for line in story), story


def test_goal_reached_needs_the_goal_believed_at_the_threshold():
    # the camera sees the goal, but never surer of green than 0.7: no "goal reached"
    world = UnsureWorld(blocks3(), "green", after=3, sure=[0.7])
    result, events = _run(world, confidence=0.9, belief_looks=2)
    assert result.verdict == NEEDS_HELP
    assert "not sure enough that green is green at C on blue and red" in result.reason
    looks = [e for e in events if e["event"] == "observation"]
    assert len(looks) == 4 + 2  # the start, three actions, two looks again: bounded
    assert result.final is not None and list(result.final.unknown) == ["green"]
    # the same world at confidence 0: the camera's verdict, as before
    plain, _ = _run(UnsureWorld(blocks3(), "green", after=3, sure=[0.7]), confidence=0)
    assert plain.verdict == GOAL_REACHED


def test_a_lower_threshold_acts_on_the_same_belief():
    result, _ = _run(UnsureWorld(blocks3(), "green", after=3, sure=[0.7]), confidence=0.6)
    assert result.verdict == GOAL_REACHED


def test_a_block_seen_at_rest_is_believed_where_it_was_while_unseen():
    # red is put at CR by t1, then hidden in the look after t2 (which moves blue only)
    world = Hiding(blocks3(), {3}, "red")
    result, events = _run(world)
    assert result.verdict == GOAL_REACHED and world.waits == []  # no look again needed
    look3 = [e for e in events if e["event"] == "observation"][2]
    assert look3["unknown"] == {"red": None}
    assert look3["belief"]["objects"]["red"]["place"] == "p4"  # red at CR, as last seen
    # without the belief the robot waits and looks again
    world0 = Hiding(blocks3(), {3}, "red")
    result0, _ = _run(world0, confidence=0)
    assert result0.verdict == GOAL_REACHED and world0.waits == [Limits().unseen_wait]


def test_a_block_the_robot_moved_is_not_believed_where_it_was():
    # red hidden in the look right after t1 moved it: the old looks are void, so it is
    # looked at again (as without the belief)
    world = Hiding(blocks3(), {2}, "red")
    result, events = _run(world)
    assert result.verdict == GOAL_REACHED
    look2 = [e for e in events if e["event"] == "observation"][1]
    assert look2["belief"]["objects"]["red"]["unseen"] == 1.0
    assert world.waits  # looked again


def test_run_json_carries_each_looks_belief_and_not_at_confidence_zero():
    result, events = _run(UnsureWorld(blocks3(), "green", after=3, sure=[0.6, 0.99]))
    data = result.to_dict()
    looks = [e for e in events if e["event"] == "observation"]
    assert [b["step"] for b in data["beliefs"]] == [e["step"] for e in looks]
    assert data["beliefs"][-1]["again"] == ["green"]
    assert data["beliefs"][-1]["markings"] == looks[-1]["belief"]["markings"]
    plain, _ = _run(UnsureWorld(blocks3(), "green", after=3, sure=[0.6]), confidence=0)
    assert "beliefs" not in plain.to_dict()


class HiddenUnderTurnedBar(FakeWorld):
    """After action 3 the camera sees green turned on blue and red (a state the net lacks)
    and red not at all; the belief is sure of red under the bar (as physical consistency,
    or a look from the wrist, makes it) and sure green is in a state the net lacks."""

    def observe(self) -> Mapping[str, ObjectState | None]:
        states = dict(self.states())
        if len(self.performed) >= 3:
            states["red"] = None
            states["green"] = ObjectState("green", "C", ("blue", "red"), (),
                                          (("pose", "turned"),))
        self._seen = states
        return states

    def belief(self) -> LookBelief:
        truth = self.states()
        dist: dict[str, dict[ObjectState | None, float]] = {
            o: {s: 0.99, None: 0.01} for o, s in self._seen.items() if s is not None}
        if len(self.performed) >= 3:
            dist["red"] = {truth["red"]: 0.99, None: 0.01}
            dist["green"] = {self._seen["green"]: 1.0}
        return LookBelief(dist)


def test_a_stop_names_only_the_objects_the_belief_is_not_sure_of():
    result, events = _run(HiddenUnderTurnedBar(blocks3()))
    assert result.verdict == NEEDS_HELP
    (error,) = [e for e in events if e["event"] == "error"]
    assert error["unknown"] == ["green"]  # red, unseen but believed under the bar: not named
    _result0, events0 = _run(HiddenUnderTurnedBar(blocks3()), confidence=0)
    (error0,) = [e for e in events0 if e["event"] == "error"]
    assert sorted(error0["unknown"]) == ["green", "red"]  # the camera's verdict, as before
