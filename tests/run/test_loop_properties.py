"""Properties of the run loop (:class:`petrictl.run.loop.Loop`) under random disturbances.

The person moves the blocks into any named marking of the paper's net after any actions
(the FakeWorld, no physics). Whatever the sequence, the loop must: end with exactly one
verdict, the last event; plan only firing sequences of the net that end covering the goal;
fire only enabled transitions; and record a known error exactly when a plain reference
(the marking seen after an action differs from the one the net predicts) says so.
"""

from __future__ import annotations

import numpy as np
from conftest import blocks3
from fakeworld import FakeWorld
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.run.loop import GAVE_UP, GOAL_REACHED, Limits, covers, execute
from petrictl.scenario.perturbation import perturbations_from_data

NET = blocks3()
NAMED = ("mu1", "mu2", "mu3", "mu4", "mu5")


def moves_to(name: str) -> list[dict]:
    """The person's moves that put every object into its state in marking ``name``."""
    out = []
    for pid in NET.marking_dict(NET.marking(name)):
        state = NET.place(pid).state
        assert state is not None
        out.append({"object": state.object, "to": state.at, "on": list(state.on)})
    return out


disturbances = st.dictionaries(st.integers(1, 6), st.sampled_from(NAMED), max_size=4)


def expected_errors(events: list[dict]) -> int:
    """The reference: after each action, does the next look differ from the prediction?"""
    n, marking, predicted = 0, None, None
    for e in events:
        if e["event"] == "observation":
            seen = NET.vector(e["marking"])
            if predicted is not None and not np.array_equal(seen, predicted):
                n += 1
            marking, predicted = seen, None
        elif e["event"] == "action":
            predicted = NET.fire(marking, e["transition"])
    return n


@settings(max_examples=60, deadline=None)
@given(disturbances, st.integers(3, 12), st.integers(0, 3))
def test_the_loop_ends_plans_and_errs_as_the_net_says(after, max_actions, attempts):
    plan = perturbations_from_data({"perturbations": [
        {"when": "after", "action": k, "move": moves_to(name)} for k, name in after.items()]})
    events: list[dict] = []
    result = execute(NET, FakeWorld(NET), perturbations=plan, listener=events.append,
                     limits=Limits(max_actions=max_actions, attempts_per_error=attempts))
    verdicts = [e for e in events if e["event"] == "verdict"]
    assert len(verdicts) == 1 and events[-1] is verdicts[0]
    assert result.verdict in (GOAL_REACHED, GAVE_UP)
    assert (result.budget is None) == (result.verdict == GOAL_REACHED)
    assert len(result.actions) <= max_actions
    for e in events:
        if e["event"] == "plan":
            m = NET.vector(e["from"])
            for tid in e["path"]:
                m = NET.fire(m, tid)  # raises when the plan fires a disabled transition
            assert covers(m, NET.goal)
    marking = None
    for e in events:
        if e["event"] == "observation":
            marking = NET.vector(e["marking"])
        elif e["event"] == "action":
            assert e["transition"] in NET.enabled(marking)
    assert len(result.errors) == expected_errors(events)
    assert all(err["kind"] == "known" for err in result.errors)
    if result.reached_goal:
        assert result.final is not None and covers(result.final.marking, NET.goal)
