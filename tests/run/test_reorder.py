"""The ``reorder`` fault in the run loop: the next planned action done in the k-th's place
when it is enabled already, found at the next look; otherwise nothing happens."""

from __future__ import annotations

from conftest import blocks3
from fakeworld import FakeWorld

from petrictl.run.loop import GOAL_REACHED, execute
from petrictl.scenario.perturbation import perturbations_from_data


def _run(action: int):
    net = blocks3()
    world = FakeWorld(net)
    events: list[dict] = []
    plan = perturbations_from_data({"perturbations": [
        {"when": "during", "action": action, "reorder": True}]})
    return execute(net, world, perturbations=plan, listener=events.append), world, events


def test_a_reordered_step_is_done_out_of_turn_and_found_as_a_known_error():
    result, world, events = _run(1)
    first_plan = next(e for e in events if e["event"] == "plan")["path"]
    reported = next(e for e in events if e["event"] == "action")["transition"]
    assert reported == first_plan[0]
    assert world.performed[0] == first_plan[1]  # t1 and t2 are both enabled at the start
    errors = [e for e in events if e["event"] == "error"]
    assert errors and errors[0]["kind"] == "known"
    assert result.verdict == GOAL_REACHED
    assert sorted(world.performed) == ["t1", "t2", "t3"]  # the swapped one done after


def test_a_reorder_whose_next_action_is_not_enabled_does_nothing():
    result, world, _events = _run(3)  # the last action has no next one
    assert result.verdict == GOAL_REACHED and not result.errors
    assert world.performed[-1] == "t3"
    result, world, _ = _run(2)  # t3 needs the second action first
    assert result.verdict == GOAL_REACHED and not result.errors
