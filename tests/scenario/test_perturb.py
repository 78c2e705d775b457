"""Perturbation files: parsing, clear errors with lines, when they apply, the examples."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import blocks3
from hypothesis import given
from hypothesis import strategies as st

from petrictl.demo import CASES
from petrictl.errors import FormatError, InputError
from petrictl.net import ObjectState
from petrictl.run.loop import GAVE_UP, GOAL_REACHED, NEEDS_HELP, RunResult, observe_marking
from petrictl.scenario.perturbation import (
    PerturbationPlan,
    load_perturbations,
    parse_perturbations,
    perturbations_from_data,
)
from petrictl.scenario.scene import load_scene
from petrictl.scenario.script import load_script

ROOT = Path(__file__).resolve().parents[2]
PERTURB = ROOT / "nets" / "blocks3" / "perturb"
SCENE = ROOT / "nets" / "blocks3" / "scene.yaml"


def test_every_example_file_reads_and_fits_the_paper_net_and_scene():
    files = sorted(PERTURB.glob("*.yaml"))
    assert len(files) >= 8
    scene, net = load_scene(SCENE), blocks3()
    for f in files:
        plan = load_perturbations(f)
        assert plan.items, f
        plan.check(scene, net.transition_ids, source=str(f))


def test_the_demo_cases_are_the_example_files():
    by_name = {c.name: c for c in CASES}
    for f in PERTURB.glob("vi-*.yaml"):
        name = "vi-b-teach" if f.stem == "vi-b" else f.stem
        case = by_name[name]
        assert load_perturbations(f).to_dict() == perturbations_from_data(
            {"perturbations": list(case.perturbations)}).to_dict(), f.name


def test_packaged_demo_files_match_the_repository():
    data = ROOT / "petrictl" / "data" / "blocks3"
    for rel in ("scene.yaml", "demos/red-first.yaml", "demos/blue-first.yaml",
                "demos/fix-green.yaml"):
        assert (data / rel).read_text() == (ROOT / "nets" / "blocks3" / rel).read_text(), (
            f"petrictl/data/blocks3/{rel} is stale: copy nets/blocks3/{rel} over it")


def test_parse_all_three_kinds():
    plan = parse_perturbations("""
perturbations:
  - {when: before, move: {object: red, to: CR}}
  - {when: after, action: t1, move: [{object: blue, to: CL}, {object: red, to: R, on: [green]}]}
  - {when: during, action: t3, misplace: {offset: [0, -0.06], yaw: 15}}
  - {when: during, action: 2, slip: true, times: 2}
""")
    before, after, mis, slip = plan.items
    assert before.kind == "move" and before.action is None
    assert before.moves[0].object == "red" and before.moves[0].placement.at == "CR"
    assert [m.object for m in after.moves] == ["blue", "red"]
    assert after.moves[1].placement.on == ("green",)
    assert mis.kind == "misplace" and mis.offset == (0.0, -0.06) and mis.yaw == 15.0
    assert slip.kind == "slip" and slip.action == 2 and slip.times == 2
    assert "the person moves blue to CL, then red to R on green" in after.describe()
    assert "turned 15 deg" in mis.describe()
    assert [p.line for p in plan.items] == [3, 4, 5, 6]


def test_take_applies_each_perturbation_times_times():
    plan = parse_perturbations("""
- {when: after, action: t1, move: {object: blue, to: CL}}
- {when: during, action: 2, slip: true, times: 2}
- {when: before, move: {object: red, to: CR}}
""")
    assert [p.kind for p in plan.take("before")] == ["move"]
    assert plan.take("before") == []
    assert plan.take("after", 1, "t2") == []
    assert len(plan.take("after", 1, "t1")) == 1
    assert plan.take("after", 2, "t1") == []  # used up: t1 repeated does not fire it again
    assert plan.take("during", 1, "t1") == []
    assert len(plan.take("during", 2, "t1")) == 1
    assert plan.take("during", 3, "t1") == []  # by number, not by transition
    plan.reset()
    assert len(plan.take("after", 5, "t1")) == 1


@pytest.mark.parametrize("text, message, line", [
    ("- {when: soon, move: {object: red, to: CR}}", "'when' must be one of", 1),
    ("- {when: after, move: {object: red, to: CR}}", "needs 'action'", 1),
    ("- {when: before, action: t1, move: {object: red, to: CR}}", "take no 'action'", 1),
    ("- {when: after, action: t1, slip: true}", "happens 'during'", 1),
    ("- {when: before, slip: true}", "only 'move'", 1),
    ("- {when: during, action: t1}", "exactly one of", 1),
    ("- {when: during, action: t1, slip: true, misplace: {yaw: 3}}", "exactly one of", 1),
    ("\n\n- {when: during, action: t1, misplace: {yaw: x}}", "'yaw' a number", 3),
    ("- {when: during, action: t1, misplace: {}}", "needs an offset or a yaw", 1),
    ("- {when: during, action: t1, misplace: {offset: [1]}}", "must be [dx, dy]", 1),
    ("- {when: during, action: 0, slip: true}", "needs 'action'", 1),
    ("- {when: during, action: -1, slip: true}", "start at 1", 1),
    ("- {when: during, action: t1, slip: yes}", "write 'slip: true'", 1),
    ("- {when: after, action: t1, move: {to: CR}}", "needs 'object' and 'to'", 1),
    ("- {when: after, action: t1, move: {object: red}}", "region name", 1),
    ("- {when: after, action: t1, move: {object: red, to: CR, colour: 3}}", "unknown key", 1),
    ("- {when: after, action: t1, move: [], times: 1}", "'move' is empty", 1),
    ("- {when: during, action: t1, slip: true, times: 0}", "'times' must be", 1),
    ("- {when: after, action: t1, slipp: true}", "unknown key 'slipp'", 1),
    ("perturbation: []", "unknown key 'perturbation'", 1),
    ("perturbations: 3", "must be a list", 1),
    ("- [1, 2]", "expected a mapping", None),
    ("- {when: after\n", "YAML syntax error", 2),
    ("- {when: before, drop: {at: 0.5}}", "only 'move'", 1),
    ("- {when: during, action: 1, drop: {at: 1.5}}", "between 0 and 1", 1),
    ("- {when: during, action: 1, drop: {when: 1}}", "drop: unknown key 'when'", 1),
    ("- {when: during, action: 1, knock: {object: red}}", "happens 'before' the run", 1),
    ("- {when: after, action: 1, knock: {push: 1}}", "'knock' needs 'object'", 1),
    ("- {when: after, action: 1, knock: {object: red, push: -1}}", "must be > 0", 1),
    ("- {when: after, action: 1, knock: {object: 3}}", "'knock.object' must be a name", 1),
    ("- {when: after, action: 1, occlude: {object: red, looks: 0}}", "must be >= 1", 1),
    ("- {when: after, action: 1, occlude: {object: red, looks: 1.5}}", "an integer", 1),
])
def test_bad_files_name_the_problem_and_line(tmp_path, text, message, line):
    f = tmp_path / "p.yaml"
    f.write_text(text)
    with pytest.raises(FormatError) as info:
        load_perturbations(f)
    assert message in str(info.value)
    assert str(f) in str(info.value)
    assert info.value.line == line


def test_check_refuses_what_the_scene_or_net_lacks():
    scene, net = load_scene(SCENE), blocks3()
    cases = [
        ("- {when: after, action: t9, move: {object: red, to: CR}}", "no transition 't9'"),
        ("- {when: after, action: t1, move: {object: pink, to: CR}}", "no object 'pink'"),
        ("- {when: after, action: t1, move: {object: red, to: XX}}", "no region 'XX'"),
        ("- {when: after, action: t1, move: {object: red, to: R, on: [red]}}", "bad support"),
    ]
    for text, message in cases:
        plan = parse_perturbations(text, "p.yaml")
        with pytest.raises(FormatError, match=message):
            plan.check(scene, net.transition_ids, source="p.yaml")


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_perturbations(tmp_path / "nope.yaml")


def test_empty_file_is_an_empty_plan(tmp_path):
    f = tmp_path / "empty.yaml"
    f.write_text("# nothing happens\n")
    assert load_perturbations(f).items == ()


moves = st.fixed_dictionaries({"object": st.sampled_from(["red", "green", "blue"]),
                               "to": st.sampled_from(["L", "CL", "C", "CR", "R"]),
                               "on": st.lists(st.sampled_from(["red", "green", "blue"]),
                                              max_size=2, unique=True)})
entries = st.one_of(
    st.fixed_dictionaries({"when": st.just("before"), "move": st.lists(moves, min_size=1,
                                                                       max_size=3)}),
    st.fixed_dictionaries({"when": st.sampled_from(["during", "after"]),
                           "action": st.one_of(st.sampled_from(["t1", "t2", "t3"]),
                                               st.integers(1, 9)),
                           "move": st.lists(moves, min_size=1, max_size=3),
                           "times": st.integers(1, 4)}),
    st.fixed_dictionaries({"when": st.just("during"), "action": st.integers(1, 9),
                           "misplace": st.fixed_dictionaries({
                               "offset": st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1)),
                               "yaw": st.floats(1, 90)})}),
    st.fixed_dictionaries({"when": st.just("during"), "action": st.sampled_from(["t1", "t3"]),
                           "slip": st.just(True)}),
)


@pytest.mark.slow  # many generated examples: the full suite runs it
@given(st.lists(entries, max_size=6))
def test_to_data_round_trips(items):
    plan = perturbations_from_data({"perturbations": items})
    again = perturbations_from_data(plan.to_dict())
    assert again.to_dict() == plan.to_dict()
    assert isinstance(again, PerturbationPlan) and len(again.items) == len(items)
    for a, b in zip(plan.items, again.items, strict=True):
        assert (a.when, a.kind, a.action, a.moves, a.offset, a.yaw, a.times) == (
            b.when, b.kind, b.action, b.moves, b.offset, b.yaw, b.times)


def _soak():
    spec = importlib.util.spec_from_file_location("soak", ROOT / "benchmarks" / "soak.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_soak_draws_valid_perturbation_files():
    soak = _soak()
    scene, net = load_scene(SCENE), blocks3()
    kinds = set()
    for k in range(200):
        items = soak.draw_perturbations(np.random.default_rng([1, k]), scene.object_names,
                                        tuple(scene.regions))
        plan = perturbations_from_data({"perturbations": items})
        plan.check(scene, net.transition_ids)
        assert len(plan.items) <= 3
        kinds |= {(p.when, p.kind) for p in plan.items}
    assert kinds == {("before", "move"), ("after", "move"), ("during", "misplace"),
                     ("during", "slip")}


def test_the_soak_judges_runs_and_looks_strictly_against_ground_truth():
    soak = _soak()
    net = blocks3()
    start = {"red": ObjectState("red", "R", ("green",), ()),
             "green": ObjectState("green", "R", (), ("red",)),
             "blue": ObjectState("blue", "L", (), ())}
    known = observe_marking(net, start)
    blue_off = observe_marking(net, {**start, "blue": ObjectState("blue", "C", (), ())})
    red_gone = observe_marking(net, {**start, "red": None,
                                     "green": ObjectState("green", "R", (), ())})

    def result(verdict, final):
        return RunResult(verdict, "why", [], [], [], [], 0.0, net, final=final)

    done = observe_marking(net, {
        "red": ObjectState("red", "CR", (), ("green",)),
        "green": ObjectState("green", "C", ("blue", "red"), ()),
        "blue": ObjectState("blue", "CL", (), ("green",))})
    assert soak.classify(result(GOAL_REACHED, done), done)[0] == "goal"
    # the camera saw the goal, the world is elsewhere: a wrong belief, not a success
    outcome, reason = soak.classify(result(GOAL_REACHED, done), known)
    assert outcome == "wrong-goal"
    # the goal with a cube turned: judged strictly, not at the goal
    turned = observe_marking(net, {**done.states, "blue": ObjectState(
        "blue", "CL", (), ("green",), (("pose", "turned"),))})
    outcome, reason = soak.classify(result(GOAL_REACHED, done), turned)
    assert outcome == "wrong-goal" and "blue at CL on the table under green pose=turned" in reason
    assert soak.classify(result(NEEDS_HELP, blue_off), blue_off)[0] == "stopped-right"
    # the camera saw an unknown state where the world is in a known marking
    outcome, reason = soak.classify(result(NEEDS_HELP, blue_off), known)
    assert outcome == "stopped-wrong" and "ground truth is a known marking" in reason
    # both unknown, but not the same objects
    outcome, reason = soak.classify(result(NEEDS_HELP, blue_off), red_gone)
    assert outcome == "stopped-wrong" and "the camera named blue unknown, ground truth" in reason
    assert soak.classify(result(GAVE_UP, known), known)[0] == "gave-up"
    # each look: right, a false known marking (a turn only, or not), undecided, unknown
    assert soak.judge_look(net, done, done) == "right"
    assert soak.judge_look(net, done, turned) == "false-known-turn"
    assert soak.judge_look(net, done, known) == "false-known"
    assert soak.judge_look(net, blue_off, known) == "unseen"
    assert soak.judge_look(net, blue_off, red_gone) == "unknown"


def test_the_tutorials_files_read_and_fit_together(tmp_path):
    """docs/tutorial.md's scene, scripts and perturbation files (each a ```yaml block
    headed by its path) read, and name only what the scene and the learned net have."""

    doc = (ROOT / "docs" / "tutorial.md").read_text()
    files = {}
    for path, body in re.findall(r"```yaml\n# (/tmp/tower/\S+)\n(.*?)```", doc, flags=re.S):
        f = tmp_path / Path(path).relative_to("/tmp/tower")
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(body)
        files[Path(path).relative_to("/tmp/tower").as_posix()] = f
    assert set(files) == {"scene.yaml", "demos/build.yaml", "knock.yaml", "turned.yaml",
                          "demos/fix-yellow.yaml"}
    scene = load_scene(files["scene.yaml"])
    assert scene.object_names == ("yellow", "blue")
    for name in ("demos/build.yaml", "demos/fix-yellow.yaml"):
        load_script(files[name]).check(scene)
    # the transitions the learned net has, as the tutorial's `petrictl show` prints them
    shown = re.search(r"^transitions:\n((?:  t\d+ .*\n)+)", doc, flags=re.M)
    assert shown is not None
    tids = re.findall(r"^  (t\d+) ", shown.group(1), flags=re.M)
    assert tids == ["t1", "t2"]
    for name in ("knock.yaml", "turned.yaml"):
        load_perturbations(files[name]).check(scene, tids, source=name)


def test_a_move_with_an_offset_says_so() -> None:
    plan = perturbations_from_data({"perturbations": [
        {"when": "after", "action": "t1", "move": {"object": "yellow", "to": "F",
                                                   "offset": [0.0, 0.15]}}]})
    (p,) = plan.items
    assert p.describe() == "after t1: the person moves yellow to F offset by (+0.000, +0.150) m"


def test_the_faults_of_one_action_are_one_value():
    from petrictl.scenario.perturbation import NO_FAULT, ActionFault

    plan = parse_perturbations("""
perturbations:
  - {when: during, action: 1, misplace: {offset: [0.01, -0.02], yaw: 5}}
  - {when: during, action: 1, misplace: {offset: [0.02, 0.0]}}
  - {when: during, action: 1, drop: {at: 0.7}}
  - {when: during, action: 1, drop: {at: 0.4}}
  - {when: during, action: 1, slip: true}
""")
    fault = ActionFault.of(plan.take("during", 1, "t1"))
    assert fault == ActionFault(offset=(0.03, -0.02), yaw=5.0, slip=True, drop_at=0.4)
    assert fault.carry_free == ActionFault(offset=(0.03, -0.02), yaw=5.0)
    assert ActionFault.of(()) == NO_FAULT
