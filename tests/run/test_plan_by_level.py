"""Planning and running a hierarchical net by level (run/levels.py, issue 28), in the
symbolic world: the plan is made over the top net and a sub-task is planned when it is
entered; an error inside a sub-task is recovered inside it first (its remaining steps
before any other sub-task's), and at the level above only when the sub-task has no plan of
its own; every action, error and plan names its level in the log and in ``--json``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from fakeworld import FakeWorld

from petrictl.io import read_hier_net, read_net
from petrictl.io.compose import Part, compose
from petrictl.io.hier import write_hier
from petrictl.run.levels import TOP, LevelPlanner, level_planner
from petrictl.run.loop import default_planner, execute
from petrictl.scenario.perturbation import perturbations_from_data

TASK = Path(__file__).resolve().parents[2] / "nets" / "hier" / "task.yaml"


def run(net_file, perturb=(), **kw):
    """Run ``net_file`` (flattened) by level in the symbolic world; (result, events)."""
    net = read_net(net_file)
    events: list[dict] = []
    result = execute(net, FakeWorld(net), listener=events.append,
                     perturbations=perturbations_from_data({"perturbations": list(perturb)}),
                     levels=level_planner(net_file, net, default_planner), **kw)
    assert result.reached_goal, result.reason
    return result, events


def plans(events):
    return [(e["reason"], e.get("level"), e["path"]) for e in events if e["event"] == "plan"]


def test_the_plan_is_made_over_the_top_net_and_a_sub_task_when_it_is_entered():
    result, events = run(TASK)
    assert plans(events) == [
        ("start", TOP, ["tower", "line"]),
        ("entering sub-task tower", "tower", ["tower.move_green", "tower.stack_red"]),
        ("entering sub-task tower.move_green", "tower.move_green",
         ["tower.move_green.grasp", "tower.move_green.place"]),
        ("entering sub-task line", "line", ["line.move_blue", "line.move_yellow"])]
    assert result.actions == ["tower.move_green.grasp", "tower.move_green.place",
                              "tower.stack_red", "line.move_blue", "line.move_yellow"]
    assert result.to_dict()["levels"] == ["tower.move_green", "tower.move_green", "tower",
                                          "line", "line"]
    levels = [(e["transition"], e["level"]) for e in events if e["event"] == "action"]
    assert levels[2] == ("tower.stack_red", "tower")


def test_an_error_inside_a_sub_task_is_recovered_inside_it_before_the_level_above():
    """In the line, after blue, the person takes red off the tower (the tower is half
    undone). The robot finishes the line first (the sub-task it is in), then mends the
    tower at the top level. A flat replan would put the tower's step first: it comes
    first in the flattened net's order and is just as short."""
    result, events = run(TASK, [{"when": "after", "action": "line.move_blue",
                                 "move": {"object": "red", "to": "L"}}])
    [error] = [e for e in events if e["event"] == "error"]
    assert (error["kind"], error["after"], error["level"]) == ("known", "line.move_blue",
                                                                "line")
    [replan] = [e for e in events if e["event"] == "plan" and e["reason"] == "known error"]
    assert replan["path"] == ["line.move_yellow", "tower.stack_red"]
    assert replan["level"] == "line" and "tried" not in replan
    assert replan["segments"] == [{"level": "line", "path": ["line.move_yellow"]},
                                  {"level": TOP, "path": ["tower.stack_red"]}]
    assert result.actions[-2:] == ["line.move_yellow", "tower.stack_red"]
    assert result.errors[0]["level"] == "line"


def _pair(i: int) -> dict:
    """Sub-task i: blocks a and b from region Ri to R(i+1), either order."""
    here, there = f"R{i}", f"R{i + 1}"

    def st(obj: str, at: str) -> dict:
        return {"state": {"object": obj, "at": at, "on": [], "under": []}}
    return {"petrictl": 1, "name": f"pair{i}",
            "places": {f"a{i}": st("a", here), f"b{i}": st("b", here),
                       f"a{i + 1}": st("a", there), f"b{i + 1}": st("b", there)},
            "transitions": {
                "move_a": {"action": {"object": "a", "to": there}, "in": [f"a{i}"],
                           "out": [f"a{i + 1}"]},
                "move_b": {"action": {"object": "b", "to": there}, "in": [f"b{i}"],
                           "out": [f"b{i + 1}"]}},
            "markings": {"initial": [f"a{i}", f"b{i}"], "goal": [f"a{i + 1}", f"b{i + 1}"]}}


def _sequence(tmp_path, k: int = 2) -> Path:
    parts = []
    for i in range(k):
        path = tmp_path / f"pair{i}.yaml"
        path.write_text(json.dumps(_pair(i)))
        parts.append(Part(read_hier_net(path), str(path)))
    out = tmp_path / "task.yaml"
    write_hier(compose("sequence", parts, name="pairs", out_dir=tmp_path), out)
    return out


def test_an_error_a_sub_task_cannot_mend_is_recovered_at_the_level_above(tmp_path):
    """In the second sub-task, after a reached R2, the person puts b back at R0: the
    second sub-task's moves cannot bring b from R0 (it has none), so the level above
    replans over its flattened net: the first sub-task's move of b, then the second's."""
    task = _sequence(tmp_path)
    result, events = run(task, [{"when": "after", "action": "pair1.move_a",
                                 "move": {"object": "b", "to": "R0"}}])
    [replan] = [e for e in events if e["event"] == "plan" and e["reason"] == "known error"]
    assert replan["tried"] == ["pair1"]
    assert replan["level"] == TOP
    assert replan["path"] == ["pair0.move_b", "pair1.move_b"]
    assert result.actions[-2:] == ["pair0.move_b", "pair1.move_b"]


def test_a_flat_net_is_planned_flat_and_its_log_has_no_level(tmp_path):
    net_file = tmp_path / "pair0.yaml"
    net_file.write_text(json.dumps(_pair(0)))
    assert level_planner(net_file, read_net(net_file), default_planner) is None
    result, events = run(net_file)
    assert all("level" not in e for e in events)
    assert "levels" not in result.to_dict()


def test_the_level_planner_finishes_the_sub_task_then_plans_the_top_lazily():
    h = read_hier_net(TASK)
    flat = h.flat()
    lp = LevelPlanner(h, default_planner)
    m = flat.fire(flat.initial, "tower.move_green.grasp")
    plan = lp.plan(flat, m, flat.goal, within="tower.move_green")
    assert plan.segments == [("tower.move_green", ["tower.move_green.place"]),
                             ("tower", ["tower.stack_red"]), (TOP, ["line"])]
    assert lp.placeholders == {"tower", "tower.move_green", "line"}
    assert lp.level("tower") == TOP and lp.level("tower.move_green") == "tower"
    with pytest.raises(Exception, match="no plan"):
        lp.plan(flat, np.zeros(flat.n_places, dtype=np.int64), flat.goal)


def test_the_account_and_the_story_tell_the_plan_by_level():
    from petrictl.run.words import Narrator, run_story
    net = read_net(TASK)
    _, events = run(TASK, [{"when": "after", "action": "line.move_blue",
                            "move": {"object": "red", "to": "L"}}])
    lines: list[str] = []
    narrate = Narrator(net, lines.append)
    for e in events:
        narrate(e)
    assert "  plan (start): at the top level: tower line" in lines
    assert "  plan (entering sub-task line): line.move_blue line.move_yellow" in lines
    assert "  plan (known error): in sub-task line: line.move_yellow, then at the top " \
           "level: tower.stack_red" in lines
    assert any(x.startswith("  in sub-task line: error after line.move_blue") for x in lines)
    story = run_story(events, net)
    assert story[0] == "it plans: at the top level: sub-task tower, sub-task line"
    assert story[1] == ("entering sub-task tower, it plans: sub-task tower.move_green, "
                        "tower.stack_red (move red to C on green)")
    assert any(x.startswith("so it replans from there: in sub-task line: line.move_yellow")
               for x in story)


def test_a_lesson_learned_inside_a_sub_task_joins_its_level():
    """An unknown error inside the line (blue pushed to X after its move), taught: the
    lesson's transitions touch only the line's places and the one it adds, so they are the
    line's, and the plan after the lesson starts inside the line."""
    from fakeworld import FakeLearner

    from petrictl.scenario.script import script_from_data
    net = read_net(TASK)
    world = FakeWorld(net)
    levels = level_planner(TASK, net, default_planner)
    fix = script_from_data({"moves": [{"object": "blue", "to": "CL"}]}, "fix-blue")
    events: list[dict] = []
    result = execute(net, world, listener=events.append, levels=levels,
                     on_unknown=lambda situation: fix, extender=FakeLearner(world),
                     perturbations=perturbations_from_data({"perturbations": [
                         {"when": "after", "action": "line.move_blue",
                          "move": {"object": "blue", "to": "X"}}]}))
    assert result.reached_goal, result.reason
    [lesson] = result.learned
    assert lesson["failed"] == "line.move_blue" and lesson["added_transitions"]
    assert all(levels.level(t) == "line" for t in lesson["added_transitions"])
    after = next(e for e in events if e["event"] == "plan"
                 and e["reason"] == "after learning a correction")
    assert after["level"] == "line" and after["path"] == ["line.move_yellow"]
    [error] = [e for e in events if e["event"] == "error"]
    assert (error["kind"], error["level"]) == ("unknown", "line")
