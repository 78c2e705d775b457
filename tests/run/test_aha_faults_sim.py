"""The AHA failure modes happen in the simulator as described, and the run loop's verdict
after each is sensible: the state is found known or unknown, never "goal reached" while the
simulator's truth denies it (blocks3, camera)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from petrictl.io import read_net
from petrictl.run.loop import GOAL_REACHED, NEEDS_HELP, Limits, execute
from petrictl.run.world import covers, observe_marking
from petrictl.scenario.perturbation import perturbations_from_data
from petrictl.scenario.scene import load_scene
from petrictl.sim.layout import yaw_of

pytestmark = pytest.mark.slow  # every test here drives the simulated robot

ROOT = Path(__file__).resolve().parents[2]


def _run(entry: dict, max_actions: int = 6, before: tuple[dict, ...] = (),
         net_file: Path = ROOT / "nets/blocks3/net.yaml"):
    from petrictl.run.simworld import SimWorld

    net = read_net(net_file)
    scene = load_scene(ROOT / "nets/blocks3/scene.yaml")
    events: list[dict] = []
    with SimWorld(scene, sense="camera") as sim:
        start = sim.world.poses()
        result = execute(net, sim, perturbations=perturbations_from_data(
            {"perturbations": [*before, entry]}), listener=events.append,
            limits=Limits(max_actions=max_actions))
        truth = sim.truth()
        yaws = {n: math.degrees(yaw_of(q)) for n, (_p, q) in sim.world.poses().items()}
    goal_true = observe_marking(net, truth).marking
    if result.verdict == GOAL_REACHED:  # never said while the truth denies it
        assert goal_true is not None and covers(goal_true, net.goal), truth
    looks = [e for e in events if e["event"] == "observation"]
    actions = [e for e in events if e["event"] == "action"]
    _run.yaws = yaws  # type: ignore[attr-defined]
    return result, events, looks, actions, start


def _after_first(looks):
    """The states of the look after the first action."""
    return looks[1]["states"]


def test_a_miss_lifts_nothing_and_the_next_look_finds_the_block_where_it_was():
    result, events, looks, actions, _ = _run({"when": "during", "action": 1, "miss": True})
    first = actions[0]
    assert not first["ok"] and "missed" in first["reason"]
    obj = first["action"]["object"]
    assert _after_first(looks)[obj] == looks[0]["states"][obj]  # nothing was lifted
    assert [e["kind"] for e in events if e["event"] == "error"][:1] == ["known"]
    assert result.verdict == GOAL_REACHED


def test_a_skipped_action_is_reported_done_and_found_undone():
    result, events, looks, actions, _ = _run({"when": "during", "action": 1, "skip": True})
    assert actions[0]["ok"]  # reported done
    assert _after_first(looks) == looks[0]["states"]  # but nothing moved
    assert [e["kind"] for e in events if e["event"] == "error"][:1] == ["known"]
    assert result.verdict == GOAL_REACHED


def test_a_reordered_action_does_the_next_one_first_and_the_robot_sees_it():
    result, events, looks, actions, _ = _run({"when": "during", "action": 1, "reorder": True})
    plan = next(e for e in events if e["event"] == "plan")["path"]
    assert actions[0]["transition"] == plan[0]
    net = read_net(ROOT / "nets/blocks3/net.yaml")
    moved = net.transition(plan[1]).action.object  # the next planned action's object
    kept = net.transition(plan[0]).action.object
    after = _after_first(looks)
    assert after[moved] != looks[0]["states"][moved]
    assert after[kept] == looks[0]["states"][kept]
    assert [e["kind"] for e in events if e["event"] == "error"][:1] == ["known"]
    assert result.verdict == GOAL_REACHED


def test_the_wrong_object_is_put_at_the_target_and_the_state_is_unknown():
    result, events, looks, actions, _ = _run(
        {"when": "during", "action": 1, "wrong-object": True})
    first = actions[0]
    intended = first["action"]["object"]
    after = _after_first(looks)
    assert after[intended] == looks[0]["states"][intended]  # the intended one stayed
    others = [n for n in after if n != intended and after[n] != looks[0]["states"][n]]
    assert others and all(after[n]["at"] == first["action"]["to"] for n in others)
    assert any(e["event"] == "error" for e in events)
    assert result.verdict in (NEEDS_HELP, GOAL_REACHED)  # unknown: help; known: replanned


def test_a_turn_left_out_leaves_the_block_turned_and_the_robot_sees_an_unknown_state(tmp_path):
    # blocks3 with blue starting turned at L (a known state): t2 must square it at CL
    text = (ROOT / "nets/blocks3/net.yaml").read_text()
    old = "p3: {name: blue at L, state: {object: blue, at: L, on: [], under: []}}"
    assert old in text
    net_file = tmp_path / "net.yaml"
    net_file.write_text(text.replace(old, "p3: {name: blue at L turned, state: {object: "
                                          "blue, at: L, on: [], under: [], pose: turned}}"))
    turned = {"when": "before", "move": {"object": "blue", "to": "L", "yaw": 30}}
    result, events, looks, actions, _ = _run(
        {"when": "during", "action": "t2", "no-rotate": True}, before=(turned,),
        net_file=net_file)
    assert looks[0]["states"]["blue"]["pose"] == "turned" and looks[0]["marking"]
    assert any(a["transition"] == "t2" and a["ok"] for a in actions)
    blue = (_run.yaws["blue"] + 45.0) % 90.0 - 45.0  # type: ignore[attr-defined]
    assert abs(blue - 30.0) < 5.0  # put down as it was taken, not turned square
    errors = [e for e in events if e["event"] == "error"]
    assert errors and errors[0]["kind"] == "unknown"  # blue at CL, turned: never in the net
    assert result.verdict == NEEDS_HELP
