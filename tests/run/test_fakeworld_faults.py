"""The tests' symbolic world honours every fault kind as the simulator does: a campaign on
``--world fake`` sees each AHA failure mode change the world (or, for ``skip``, not)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import blocks3
from fakeworld import FakeWorld

from petrictl.net import ObjectState
from petrictl.scenario.faults import FAULT_KINDS, draw_faults, parse_faults
from petrictl.scenario.perturbation import perturbations_from_data


def _perform(world: FakeWorld, tid: str, *entries: dict):
    """Perform ``tid`` with the ``during`` perturbations ``entries``."""
    net = blocks3()
    tr = net.transition(tid)
    plan = perturbations_from_data({"perturbations": list(entries)})
    return world.perform(tr, tr.action, None, perturbations=plan.take("during", 1, tid))


def _where(world: FakeWorld) -> dict[str, tuple]:
    return {o: (s.at, s.on, s.attrs) for o, s in world.states().items() if s is not None}


def test_a_miss_lifts_nothing_and_fails():
    world = FakeWorld(blocks3())
    before = _where(world)
    out = _perform(world, "t1", {"when": "during", "action": 1, "miss": True})
    assert not out.ok and "missed" in (out.reason or "")
    assert _where(world) == before


def test_a_skip_does_nothing_and_says_done():
    world = FakeWorld(blocks3())
    before = _where(world)
    out = _perform(world, "t1", {"when": "during", "action": 1, "skip": True})
    assert out.ok and _where(world) == before


def test_the_wrong_object_goes_to_the_target():
    world = FakeWorld(blocks3())
    out = _perform(world, "t1", {"when": "during", "action": 1, "wrong-object": True})
    after = world.states()
    assert out.ok
    assert after["red"] == ObjectState("red", "R", ("green",))  # red stayed on green
    assert after["blue"] == ObjectState("blue", "CR")  # the free one was taken instead
    world = FakeWorld(blocks3())
    _perform(world, "t2", {"when": "during", "action": 1, "wrong-object": {"object": "red"}})
    assert world.states()["red"] == ObjectState("red", "CL")
    assert world.states()["blue"] == ObjectState("blue", "L")


def test_a_drop_leaves_the_block_in_no_region():
    world = FakeWorld(blocks3())
    out = _perform(world, "t2", {"when": "during", "action": 1, "drop": {"at": 0.5}})
    assert not out.ok and world.states()["blue"].at is None


def test_a_turn_on_target_and_a_turn_left_out():
    world = FakeWorld(blocks3())
    _perform(world, "t2", {"when": "during", "action": 1,
                           "misplace": {"offset": [0.0, 0.0], "yaw": 25}})
    assert world.states()["blue"] == ObjectState("blue", "CL", attrs=(("pose", "turned"),))
    world = FakeWorld(blocks3())
    world.attrs["blue"] = (("pose", "turned"),)  # taken turned
    _perform(world, "t2", {"when": "during", "action": 1, "no-rotate": True})
    assert world.states()["blue"].attrs == (("pose", "turned"),)  # and put down so
    world = FakeWorld(blocks3())
    world.attrs["blue"] = (("pose", "turned"),)
    _perform(world, "t2")
    assert world.states()["blue"].attrs == ()  # turned square without the fault


def test_a_knock_and_a_hand_over_a_block():
    net = blocks3()
    world = FakeWorld(net)
    plan = perturbations_from_data({"perturbations": [
        {"when": "before", "knock": {"object": "green"}}]})
    world.intervene(plan.items[0])
    assert {o: s.attrs for o, s in world.states().items() if o != "blue"} == {
        "red": (("pose", "lying"),), "green": (("pose", "lying"),)}  # red fell with it
    world = FakeWorld(net)
    plan = perturbations_from_data({"perturbations": [
        {"when": "before", "occlude": {"object": "blue", "looks": 2}}]})
    world.intervene(plan.items[0])
    assert [world.observe()["blue"] is None for _ in range(3)] == [True, True, False]
    assert world.truth()["blue"] is not None


@pytest.mark.parametrize("kind", [k for k in FAULT_KINDS if k != "reorder"])
def test_every_kind_drawn_by_a_fault_model_changes_the_fake_world(kind: str):
    """Each kind but reorder (the run loop's, tests/run/test_reorder.py), drawn at the
    first action as a campaign draws it, leaves the world unlike the clean action's (a
    skip: the action not done; no-rotate: red, taken turned, left so), on some seed."""
    net = blocks3()
    model = parse_faults(f"petrictl_faults: 1\nfaults_per_episode: 1\nactions: 1\n"
                         f"kinds:\n  - {{kind: {kind}, when: [after]}}\n"
                         if kind in ("move-known", "move-off", "move-region", "knock-over",
                                     "occlude") else
                         f"petrictl_faults: 1\nfaults_per_episode: 1\nactions: 1\n"
                         f"kinds:\n  - {{kind: {kind}}}\n")
    changed = False
    for seed in range(8):
        entries, _ = draw_faults(model, np.random.default_rng(seed), net, ["L", "R", "C",
                                                                          "CL", "CR"])
        world = FakeWorld(net)
        world.attrs["red"] = (("pose", "turned"),)  # taken turned (for no-rotate)
        first = net.transition("t1")
        plan = perturbations_from_data({"perturbations": entries})
        world.perform(first, first.action, None, perturbations=plan.take("during", 1, "t1"))
        for p in plan.take("after", 1, "t1"):
            world.intervene(p)
        ref = FakeWorld(net)
        ref.attrs["red"] = (("pose", "turned"),)
        ref.perform(first, first.action, None)
        changed |= world.observe() != ref.observe()
    assert changed, kind
