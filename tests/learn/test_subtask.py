"""Learning with sub-tasks: a known sub-task recognised in a longer demonstration and
learned as a refined transition (petrictl.learn.subtask, `learn --subtask`)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from learn_fakes import BLOCKS_SCENE, blocks_poses, fake_perception, write_trace_recording

from petrictl.cli.main import cli
from petrictl.errors import InputError
from petrictl.io import read_net
from petrictl.io.hier import dump_hier, read_hier
from petrictl.learn.induction import induce
from petrictl.learn.subtask import induce_with_subtasks, load_subtasks, subtask_of
from petrictl.net import Net, ObjectState
from petrictl.scenario.scene import load_scene

TOWER = Path(__file__).parents[2] / "nets" / "hier" / "sub" / "tower.yaml"
OBJECTS = ["red", "green", "blue"]


def st(obj: str, at: str, on=(), under=()) -> ObjectState:
    return ObjectState(obj, at, tuple(on), tuple(under))


R0 = {"red": st("red", "L"), "green": st("green", "R"), "blue": st("blue", "L2")}
BLUE = {"blue": st("blue", "CL")}
GREEN = {"green": st("green", "C")}
STACK = {"green": st("green", "C", under=["red"]), "red": st("red", "C", on=["green"])}


def by_states(net: Net) -> tuple:
    """A net's structure by object states (ids left out): transitions and markings."""
    def states(ids):
        return frozenset(net.place(p).state for p in ids)
    trans = sorted((str(t.action), sorted(map(str, states(net.preset(t.id)))),
                    sorted(map(str, states(net.postset(t.id))))) for t in net.transitions)
    return (trans, states(net.marking_dict(net.initial)), states(net.marking_dict(net.goal)))


def learn(rests, tmp_path):
    return induce_with_subtasks([fake_perception(rests)], OBJECTS, load_subtasks([TOWER]),
                                name="task", out_dir=tmp_path)


def test_a_sub_task_in_a_demonstration_becomes_one_refined_transition(tmp_path):
    r1 = {**R0, **BLUE}
    learned = learn([R0, r1, {**r1, **GREEN}, {**r1, **STACK}], tmp_path)
    [[span]] = learned.spans
    assert (span.subtask.name, span.start, span.end, span.fired) == \
        ("tower", 1, 3, ("move_green", "stack_red"))
    h = learned.hier
    assert h.net.transition_ids == ("t1", "tower")
    assert h.net.transition("t1").action.object == "blue"
    # green at C (inside the sub-task) is no place of the top net
    assert st("green", "C") not in {p.state for p in h.net.places}
    # written, read back and flattened: the sub-task's own (refined) steps appear
    out = tmp_path / "task.yaml"
    out.write_text(dump_hier(h))
    back = read_hier(out)
    assert back.refinements["tower"].ref.endswith("nets/hier/sub/tower.yaml")
    flat = back.flat()
    assert set(flat.transition_ids) == {"t1", "tower.move_green.grasp",
                                        "tower.move_green.place", "tower.stack_red"}


def test_the_flattened_net_has_the_flat_learned_nets_states_and_markings(tmp_path):
    r1 = {**R0, **BLUE}
    rests = [R0, r1, {**r1, **GREEN}, {**r1, **STACK}]
    flat = induce([fake_perception(rests)], OBJECTS, name="task")
    h = learn(rests, tmp_path).hier
    assert {p.state for p in flat.places} <= {p.state for p in h.flat().places} | {None}
    assert by_states(h.net)[1:] == by_states(flat)[1:]


def test_a_sub_task_interleaved_with_other_steps_is_not_recognised(tmp_path):
    # green to C, then blue, then red onto green: the tower is not done in one run
    r1 = {**R0, **GREEN}
    r2 = {**r1, **BLUE}
    learned = learn([R0, r1, r2, {**r2, **STACK}], tmp_path)
    assert learned.spans == [[]]
    assert not learned.hier.refinements
    assert len(learned.hier.net.transitions) == 3


def test_a_sub_task_that_starts_elsewhere_is_not_recognised(tmp_path):
    r0 = {**R0, "red": st("red", "CR")}
    learned = learn([r0, {**r0, **GREEN}], tmp_path)
    assert learned.spans == [[]]


def test_a_learned_sub_task_from_a_directory_is_recognised(tmp_path):
    # a sub-task over green and blue (learned from a demonstration of those two alone):
    # blue to CL, then green to C; the task then moves red as well
    two = ["green", "blue"]
    r0 = {o: R0[o] for o in two}
    sub = tmp_path / "sub.yaml"
    sub.write_text(dump_hier(induce_with_subtasks(
        [fake_perception([r0, {**r0, **BLUE}, {**r0, **BLUE, **GREEN}])], two, [],
        name="pair", out_dir=tmp_path).hier))
    subs = load_subtasks([tmp_path])
    done = {**R0, **BLUE, **GREEN}
    rests = [R0, {**R0, **BLUE}, done, {**done, "red": st("red", "CR")}]
    learned = induce_with_subtasks([fake_perception(rests)], OBJECTS, subs, name="t",
                                   out_dir=tmp_path)
    [[span]] = learned.spans
    assert span.subtask.name == "pair" and (span.start, span.end) == (0, 2)
    assert learned.hier.net.transition_ids == ("pair", "t1")
    assert learned.hier.refinements["pair"].ref == "sub.yaml"


@pytest.mark.parametrize("text, message", [
    ("places: {a: {}}\ntransitions: {}\nmarkings: {initial: [a], goal: [a]}\n",
     "has no object state"),
    ("places:\n  a: {state: {object: red, at: L}}\n  b: {state: {object: red, at: R}}\n"
     "transitions: {t: {in: [a], out: [b]}}\nmarkings: {initial: [a]}\n", "has no goal"),
    ("places:\n  a: {state: {object: red, at: L}}\n  b: {state: {object: red, at: R}}\n"
     "  c: {state: {object: blue, at: L}}\n"
     "transitions: {t: {in: [a], out: [b]}}\nmarkings: {initial: [a, c], goal: [b, c]}\n",
     "same state at its start and its goal"),
])
def test_a_net_that_cannot_be_recognised_is_refused_naming_its_file(tmp_path, text, message):
    bad = tmp_path / "bad.yaml"
    bad.write_text("petrictl: 1\nname: bad\n" + text)
    with pytest.raises(InputError) as exc:
        load_subtasks([bad])
    assert message in str(exc.value) and "bad.yaml" in str(exc.value)


def test_subtask_of_finds_the_file_of_a_flattened_transition():
    h = read_hier(TOWER)
    assert subtask_of(h, TOWER.parent, "move_green.grasp") == \
        (TOWER.parent / "grasp-place.yaml", "grasp", ["move_green"])
    assert subtask_of(h, TOWER.parent, "stack_red") is None
    assert subtask_of(h, TOWER.parent, "move_green.nothing") is None


# ----- the command ----------------------------------------------------------------------
def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture
def recordings(tmp_path):
    scene = load_scene(BLOCKS_SCENE)
    p = blocks_poses(scene)
    return {
        "red_part": write_trace_recording(tmp_path / "rp", scene, [p["start"], p["red_moved"],
                                                                   p["both_moved"]]),
        "blue_part": write_trace_recording(tmp_path / "bp", scene, [
            p["start"], p["blue_moved"], p["both_moved"]]),
        "red": write_trace_recording(tmp_path / "r", scene, [
            p["start"], p["red_moved"], p["both_moved"], p["done"]]),
        "blue": write_trace_recording(tmp_path / "b", scene, [
            p["start"], p["blue_moved"], p["both_moved"], p["done"]]),
    }


def test_learn_with_a_sub_task_writes_a_hierarchy_whose_flat_net_is_the_flat_learned_one(
        tmp_path, recordings):
    sub = tmp_path / "lib" / "clear.yaml"
    sub.parent.mkdir()
    r = run("learn", recordings["red_part"], recordings["blue_part"], "--from", "trace",
            "--scene", BLOCKS_SCENE, "--name", "clear", "-o", sub)
    assert r.exit_code == 0, r.output
    out = tmp_path / "task.yaml"
    r = run("learn", recordings["red"], recordings["blue"], "--from", "trace", "--scene",
            BLOCKS_SCENE, "--subtask", sub.parent, "-o", out)
    assert r.exit_code == 0, r.output
    assert "recognised sub-task clear in" in r.output and "refined by lib/clear.yaml" in \
        r.output
    h = read_hier(out)
    assert h.net.transition_ids == ("clear", "t1")
    r = run("learn", recordings["red"], recordings["blue"], "--from", "trace", "--scene",
            BLOCKS_SCENE, "-o", tmp_path / "flat.yaml")
    assert r.exit_code == 0, r.output
    assert by_states(read_net(out)) == by_states(read_net(tmp_path / "flat.yaml"))
    shown = run("show", out, "--flat")
    assert shown.exit_code == 0 and "clear.t1" in shown.output
    data = json.loads(run("learn", recordings["red"], "--from", "trace", "--scene",
                          BLOCKS_SCENE, "--subtask", sub, "-o", out, "--json").output)
    assert data["subtasks"][0]["subtask"] == "clear" and data["subtasks"][0]["steps"] == [1, 2]


def test_learn_subtask_usage_errors(tmp_path, recordings):
    r = run("learn", recordings["red"], "--from", "trace", "--scene", BLOCKS_SCENE,
            "--subtask", tmp_path / "none.yaml", "-o", tmp_path / "t.yaml")
    assert r.exit_code == 2 and "none.yaml" in r.output and "not found" in r.output
    r = run("learn", recordings["red"], "--from", "trace", "--scene", BLOCKS_SCENE,
            "--subtask", TOWER, "-o", tmp_path / "t.pnml")
    assert r.exit_code == 2 and "hierarchical YAML" in r.output
    assert "Traceback" not in r.output


# ----- a lesson inside a sub-task ---------------------------------------------------------
HIER = Path(__file__).parents[2] / "nets" / "hier"
FOUR = ["red", "green", "blue", "yellow"]


def blue_missed_lesson(top: Path):
    """The lesson of line.move_blue putting blue at C (not CL), learned on the flat net."""
    from petrictl.learn.recovery import extend_from_perception
    r0 = {"red": st("red", "L"), "green": st("green", "R"), "blue": st("blue", "C"),
          "yellow": st("yellow", "R2")}
    return extend_from_perception(read_net(top), "line.move_blue",
                                  fake_perception([r0, {**r0, "blue": st("blue", "CL")}]),
                                  FOUR)


def test_a_lesson_inside_a_sub_task_is_stored_in_its_file_and_known_to_another_task(
        tmp_path):
    import shutil

    from petrictl.learn.subtask import store_lesson
    from petrictl.plan import plan
    from petrictl.run.world import observe_marking
    shutil.copytree(HIER, tmp_path / "h")
    top, line = tmp_path / "h" / "task.yaml", tmp_path / "h" / "sub" / "line.yaml"
    top_before = top.read_bytes()
    path, level, lesson, done = store_lesson(top, blue_missed_lesson(top))
    assert (path, level, done.written) == (line, "line", True)
    assert top.read_bytes() == top_before  # the top file is not touched
    sub = read_net(line)
    out = sub.transition(lesson.outcome)
    assert out.kind == "outcome" and out.outcome_of == "move_blue"
    assert [sub.transition(t).kind for t in lesson.recovery] == ["recovery"]
    assert {p.state for p in sub.places} >= {st("blue", "C")}
    # another task made of the same sub-task recovers from blue at C, never taught
    r = run("compose", "parallel", tmp_path / "h" / "sub" / "grasp-place.yaml", line, "-o",
            tmp_path / "h" / "other.yaml")
    assert r.exit_code == 0, r.output
    other = read_net(tmp_path / "h" / "other.yaml")
    seen = observe_marking(other, {"green": st("green", "R"), "blue": st("blue", "C"),
                                   "yellow": st("yellow", "R2")})
    assert seen.known
    [steps] = plan(other, seen.marking).paths
    assert f"line.{lesson.recovery[0]}" in steps
    # and the lesson is undone from the sub-task's own history
    assert run("undo", line).exit_code == 0
    assert lesson.outcome not in read_net(line).transition_ids


def test_a_lesson_outside_a_sub_task_file_is_not_stored_in_one(tmp_path):
    import dataclasses
    import shutil

    from petrictl.learn.subtask import store_lesson
    shutil.copytree(HIER, tmp_path / "h")
    top = tmp_path / "h" / "task.yaml"
    lesson = blue_missed_lesson(top)
    # a flat file, a top-level failed action, no failed action: left to the caller
    assert store_lesson(tmp_path / "h" / "sub" / "line.yaml", lesson) is None
    assert store_lesson(top, dataclasses.replace(lesson, failed="line")) is None
    assert store_lesson(top, dataclasses.replace(lesson, failed=None)) is None
    # a sub-task file that is itself hierarchical (tower refines move_green) is not
    # rewritten flat: the lesson stays with the caller
    assert store_lesson(top, dataclasses.replace(lesson, failed="tower.stack_red")) is None


def test_run_save_of_a_hierarchy_keeps_it_hierarchical_and_the_lesson_in_the_sub_task(
        tmp_path):
    import shutil
    from types import SimpleNamespace

    from petrictl.run.session import save_net
    shutil.copytree(HIER, tmp_path / "h")
    top = tmp_path / "h" / "task.yaml"
    lesson = blue_missed_lesson(top)
    result = SimpleNamespace(extensions=[SimpleNamespace(extension=lesson)], net=lesson.net)
    out = tmp_path / "saved" / "task.yaml"
    out.parent.mkdir()
    save_net(str(top), result, out)
    h = read_hier(out)
    assert h.refinements["line"].ref == "../h/sub/line.yaml"
    assert "line.t1" in h.flat().transition_ids  # the lesson, from the sub-task's file
    assert lesson.outcome not in h.net.transition_ids


def test_learn_extend_on_the_twelve_block_task_stores_the_lesson_in_the_swap(tmp_path):
    import shutil
    here = tmp_path / "hier12"
    shutil.copytree(HIER.parent / "hier12", here)
    scene = load_scene(here / "scene.yaml")
    reg = scene.regions

    def at(region, z, dy=0.0):
        x, y = reg[region].center
        return ((x, y + dy, z), 0.0)
    rest = {"orange": at("SN", 0.025), "blue": at("SF", 0.025), "yellow": at("SF", 0.07),
            "purple": at("TX", 0.025), "cyan": at("TN", 0.02), "magenta": at("TF", 0.02),
            "grey": at("TY", 0.02), "lime": at("PN", 0.025), "teal": at("PF", 0.025),
            "brown": at("PX", 0.02), "navy": at("PY", 0.02)}
    rec = write_trace_recording(tmp_path / "fix", scene, [
        {**rest, "red": at("SM", 0.02, dy=0.12)}, {**rest, "red": at("SM", 0.02)}])
    task_before = (here / "net.yaml").read_bytes()
    r = run("learn", "--extend", here / "net.yaml", "--failed", "swap.t1", rec, "--from",
            "trace", "--scene", here / "scene.yaml")
    assert r.exit_code == 0, r.output
    assert f"in sub-task swap: the lesson is stored in {here / 'sub' / 'swap.yaml'}" in r.output
    assert (here / "net.yaml").read_bytes() == task_before
    swap = read_net(here / "sub" / "swap.yaml")
    assert sorted(t.kind for t in swap.transitions if t.kind != "action") == \
        ["outcome", "recovery"]
    assert "swap.t1_2" in read_net(here / "net.yaml").transition_ids
