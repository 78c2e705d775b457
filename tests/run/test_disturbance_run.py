"""The execution loop learning from disturbances, with the real learner and check.

A :class:`FakeWorld` whose ``teach`` hands back a perception of the lesson (the states at
each rest) stands in for the simulator; the extender is the real
:func:`petrictl.run.learning_extender` (classification, extension, five-rule check).
The simulated end-to-end runs with the camera are in ``test_blocks4.py`` (slow).
"""

from __future__ import annotations

from types import SimpleNamespace

import yaml
from conftest import blocks3
from fakeworld import FakeWorld
from learn_fakes import OBJECTS, fake_perception

from petrictl.run.loop import GOAL_REACHED, NEEDS_HELP, execute, learning_extender
from petrictl.scenario.perturbation import perturbations_from_data
from petrictl.scenario.script import parse_script


class PerceivingWorld(FakeWorld):
    """A fake world whose lessons come back as a perception: one rest per move."""

    def teach(self, script):
        self.taught.append(script)
        rests = [self.states()]
        for m in script.moves:
            self._apply(m)
            rests.append(self.states())
        return fake_perception(rests)


def perturb(*items: dict):
    return perturbations_from_data({"perturbations": list(items)})


def script(*moves: dict):
    return parse_script(yaml.safe_dump({"moves": list(moves)}))


def run(net, plan, lesson=None):
    world = PerceivingWorld(net)
    events: list[dict] = []
    result = execute(net, world, perturbations=plan,
                     on_unknown=None if lesson is None else (lambda s: lesson),
                     extender=learning_extender(SimpleNamespace(object_names=OBJECTS)),
                     listener=events.append)
    return result, world, events


def test_a_disturbance_mid_run_is_learned_then_recovered_alone() -> None:
    net = blocks3()
    bump = perturb({"when": "after", "action": "t1", "move": {"object": "blue", "to": "C"}})
    fix = script({"object": "blue", "to": "CL"})  # straight to where it belongs next
    taught, _, _ = run(net, bump, fix)
    assert taught.verdict == GOAL_REACHED, taught.reason
    (info,) = taught.learned
    new = taught.net
    assert new.transition(info["added_transitions"][0]).kind == "disturbance"
    assert info["error_kind"] == "disturbance" and info["disturbance"] == "t4"
    kinds = sorted(new.transition(t).kind for t in info["added_transitions"])
    assert kinds == ["disturbance", "recovery"]
    # the second run with the same perturbation: a known error now, no teacher needed
    bump = perturb({"when": "after", "action": "t1", "move": {"object": "blue", "to": "C"}})
    alone, _, _ = run(new, bump)
    assert alone.verdict == GOAL_REACHED and alone.learned == []
    assert [e["kind"] for e in alone.errors] == ["known"]
    recovery = next(t.id for t in new.transitions if t.kind == "recovery")
    assert recovery in alone.actions and alone.actions[0] == "t1"
    # without the lesson the same run needs help
    stuck, _, _ = run(net, perturb({"when": "after", "action": "t1",
                                    "move": {"object": "blue", "to": "C"}}))
    assert stuck.verdict == NEEDS_HELP


def test_an_unknown_state_before_the_first_action_is_learned() -> None:
    net = blocks3()

    def early():
        return perturb({"when": "before", "move": {"object": "blue", "to": "C"}})

    taught, _, _ = run(net, early(), script({"object": "blue", "to": "L"}))
    assert taught.verdict == GOAL_REACHED, taught.reason
    assert taught.errors[0]["after"] is None
    alone, _, _ = run(taught.net, early())
    assert alone.verdict == GOAL_REACHED and not alone.learned


def test_a_mixed_error_is_learned_in_one_lesson() -> None:
    net = blocks3()

    def mixed():
        # t2 puts blue at C instead of CL (its outcome), and the person moves red to L
        return perturb({"when": "during", "action": "t2", "move": {"object": "blue", "to": "C"}},
                       {"when": "after", "action": "t2", "move": {"object": "red", "to": "L"}})

    lesson = script({"object": "red", "to": "CR"}, {"object": "blue", "to": "CL"})
    taught, _, _ = run(net, mixed(), lesson)
    assert taught.verdict == GOAL_REACHED, taught.reason
    (info,) = taught.learned
    new = taught.net
    kinds = sorted(new.transition(t).kind for t in info["added_transitions"])
    assert kinds == ["disturbance", "outcome", "recovery", "recovery"]
    assert new.transition(info["outcome"]).outcome_of == "t2" and info["error_kind"] == "mixed"
    dist = next(t for t in info["added_transitions"] if new.transition(t).kind == "disturbance")
    assert new.preset(dist) == {"p4": 1}  # red where t1 had put it
    alone, _, _ = run(new, mixed())
    assert alone.verdict == GOAL_REACHED and not alone.learned
    assert alone.actions[-1] == "t3" and len(alone.actions) == 5


def test_several_unknown_errors_in_one_run_are_each_learned() -> None:
    net = blocks3()

    def two():
        return perturb({"when": "after", "action": "t1", "move": {"object": "blue", "to": "C"}},
                       {"when": "after", "action": "t2", "move": {"object": "red", "to": "L"}})

    lessons = {"blue": script({"object": "blue", "to": "L"}),
               "red": script({"object": "red", "to": "CR"})}
    world = PerceivingWorld(net)
    result = execute(net, world, perturbations=two(),
                     on_unknown=lambda s: lessons[next(iter(s.observation.unknown))],
                     extender=learning_extender(SimpleNamespace(object_names=OBJECTS)))
    assert result.verdict == GOAL_REACHED, result.reason
    assert len(result.learned) == 2
    new = result.net
    dists = [t for t in new.transitions if t.kind == "disturbance"]
    assert [sorted(new.preset(t.id)) for t in dists] == [["p3"], ["p4"]]
    alone, _, _ = run(new, two())
    assert alone.verdict == GOAL_REACHED and not alone.learned
