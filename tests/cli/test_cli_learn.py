"""``petrictl learn``, ``learn --extend``, ``history``, ``undo`` on the command line.

The acceptance cases of issue 6 run on recordings made in the simulator once per session
(tests/fixtures_sim.py); the input checks run on small synthetic trace recordings.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

# the session-scoped simulator recordings, requested by name (request.getfixturevalue)
from learn_fakes import BLOCKS_NET, BLOCKS_SCENE, blocks_poses, write_trace_recording

from petrictl.cli.main import cli
from petrictl.io import read_net
from petrictl.io.yamlio import read_yaml
from petrictl.learn.induction import structure_differences
from petrictl.net import Action
from petrictl.scenario.scene import Region, load_scene

SCENE = str(BLOCKS_SCENE)


def run(*args: str):
    return CliRunner().invoke(cli, [str(a) for a in args])


def one_error_line(result) -> str:
    assert "Traceback" not in result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, result.stderr
    return lines[0]


@pytest.fixture(autouse=True, scope="module")
def _repository_nets_untouched():
    """Tests write only in temporary directories: nothing appears beside the example net
    (a history, a lock, a temporary file) and the net itself does not change."""
    before = sorted(p.name for p in BLOCKS_NET.parent.iterdir())
    data = BLOCKS_NET.read_bytes()
    yield
    assert sorted(p.name for p in BLOCKS_NET.parent.iterdir()) == before
    assert BLOCKS_NET.read_bytes() == data


@pytest.fixture(scope="module")
def scene():
    return load_scene(BLOCKS_SCENE)


@pytest.fixture
def traces(tmp_path, scene):
    """Synthetic trace recordings: red-first, blue-first, the VI-B fix and the bad fix."""
    p = blocks_poses(scene)
    return {
        "red": write_trace_recording(tmp_path / "red", scene, [
            p["start"], p["red_moved"], p["both_moved"], p["done"]]),
        "blue": write_trace_recording(tmp_path / "blue", scene, [
            p["start"], p["blue_moved"], p["both_moved"], p["done"]]),
        "fix": write_trace_recording(tmp_path / "fix", scene, [p["green_tilted"], p["done"]]),
        "bad": write_trace_recording(tmp_path / "bad", scene, [p["green_tilted"],
                                                               p["blue_back"]]),
    }


# ----- help --------------------------------------------------------------------------
@pytest.mark.parametrize("cmd", ["learn", "history", "undo"])
def test_help_ends_with_examples(cmd):
    result = run(cmd, "--help")
    assert result.exit_code == 0
    tail = result.output.split("Examples:")[1]
    assert f"petrictl {cmd}" in tail


def test_learn_help_says_where_initial_and_goal_come_from():
    text = " ".join(run("learn", "--help").output.split())
    assert "first recording's first rest is the initial marking and its last rest the goal" \
        in text
    assert "directory made by `petrictl record`, or its video file, or its trace file" in text


# ----- the acceptance cases, on simulated recordings -----------------------------------
@pytest.mark.slow  # the simulator
def test_learn_the_papers_net_from_two_videos(tmp_path, request):
    rec_red_first = request.getfixturevalue("recording_red_first")
    rec_blue_first = request.getfixturevalue("recording_blue_first")
    out = tmp_path / "learned.yaml"
    result = run("learn", rec_red_first, rec_blue_first, "--scene", SCENE,
                 "-o", out, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert len(data["places"]) == 9 and len(data["transitions"]) == 3
    net = read_net(out)
    # Table II: t1 red R -> CR, t2 blue L -> CL, t3 green R -> C on blue and red
    assert [t.action for t in net.transitions] == [
        Action("red", "move", "CR"), Action("blue", "move", "CL"),
        Action("green", "move", "C", ("blue", "red"))]
    # Table I, place for place: p1..p9 are the paper's states, the arcs Figure 3's
    fig3 = read_net(BLOCKS_NET)
    assert {p.id: p.state for p in net.places} == {p.id: p.state for p in fig3.places}
    assert {t.id: (net.preset(t.id), net.postset(t.id)) for t in net.transitions} == {
        t.id: (fig3.preset(t.id), fig3.postset(t.id)) for t in fig3.transitions}
    assert all(t.motion_model["type"] == "dmp" for t in net.transitions)
    reach = json.loads(run("reach", out, "--json").stdout)
    assert reach["states"] == 5
    plans = json.loads(run("plan", out, "--all", "--json").stdout)
    assert plans["paths"] == [["t1", "t2", "t3"], ["t2", "t1", "t3"]]


@pytest.mark.slow  # the simulator
def test_video_and_trace_of_one_recording_give_the_same_net(tmp_path, request):
    rec_red_first = request.getfixturevalue("recording_red_first")
    nets = {}
    for source in ("video", "trace"):
        out = tmp_path / f"{source}.yaml"
        result = run("learn", rec_red_first, "--from", source, "--scene", SCENE, "-o", out)
        assert result.exit_code == 0, result.output
        nets[source] = read_net(out)
    # same places (ids, states, names), transitions (ids, actions), arcs, markings;
    # only the motion models differ, fitted to slightly different perceived paths
    assert structure_differences(nets["video"], nets["trace"]) == []
    # the trace file alone gives the same net as the directory read --from trace
    alone = tmp_path / "alone.yaml"
    assert run("learn", Path(rec_red_first) / "trace.jsonl", "--scene", SCENE,
               "-o", alone).exit_code == 0
    assert read_net(alone).same_as(nets["trace"])


@pytest.mark.slow  # the simulator
def test_extend_with_the_papers_correction(tmp_path, request):
    rec_fix_green = request.getfixturevalue("recording_fix_green")
    net_path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, net_path)
    out = tmp_path / "extended.yaml"
    result = run("learn", "--extend", net_path, "--failed", "t3", rec_fix_green,
                 "--scene", SCENE, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["added_places"] == ["p10"] and data["added_transitions"] == ["t4", "t5"]
    assert data["outcome"] == "t4" and data["recovery"] == ["t5"]
    assert data["check"]["sound"] is True and data["written"] is True
    ext = read_net(out)
    assert ext.transition("t4").kind == "outcome" and ext.transition("t4").outcome_of == "t3"
    assert ext.transition("t5").kind == "recovery"
    assert ext.place("p10").state.object == "green"
    assert run("check", out, "--against", net_path).exit_code == 0
    plan0 = json.loads(run("plan", out, "--json").stdout)
    assert plan0["paths"] == [["t1", "t2", "t3"]]
    plan_err = json.loads(run("plan", out, "--from", "error_t4", "--json").stdout)
    assert plan_err["paths"] == [["t5"]]
    # the base is untouched; the history beside OUT lists the extension, undo restores it
    assert net_path.read_bytes() == BLOCKS_NET.read_bytes()
    hist = json.loads(run("history", out, "--json").stdout)
    assert [e["op"] for e in hist["entries"]] == ["extend"]
    assert hist["entries"][0]["recording"] == str(rec_fix_green)
    assert run("undo", out).exit_code == 0
    assert read_net(out).same_as(read_net(BLOCKS_NET))


@pytest.mark.slow  # the simulator
def test_bad_correction_is_refused_with_the_rule_and_a_witness(tmp_path, request):
    rec_bad_fix = request.getfixturevalue("recording_bad_fix")
    net_path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, net_path)
    result = run("learn", "--extend", net_path, "--failed", "t3", rec_bad_fix,
                 "--from", "trace", "--scene", SCENE)
    assert result.exit_code == 1
    line = one_error_line(result)
    assert "option_to_complete" in line and "witness: t1 t2 t4" in line
    assert net_path.read_bytes() == BLOCKS_NET.read_bytes()
    assert not Path(f"{net_path}.history.jsonl").exists()


# ----- on synthetic trace recordings ----------------------------------------------------
def test_learn_from_traces_and_summary(tmp_path, traces):
    out = tmp_path / "n.yaml"
    result = run("learn", traces["red"], traces["blue"], "--from", "trace", "--scene", SCENE,
                 "-o", out)
    assert result.exit_code == 0, result.output
    assert "9 places, 3 transitions" in result.stdout
    assert "t1: move red to CR" in result.stdout
    net = read_net(out)
    assert [t.action.object for t in net.transitions] == ["red", "blue", "green"]
    result = run("learn", traces["red"], "--from", "trace", "--scene", SCENE, "-o", out,
                 "--initial", "p3,p4,p5", "--goal", "p4,p5,p6", "--name", "part", "--json")
    data = json.loads(result.stdout)
    assert data["initial"] == {"p3": 1, "p4": 1, "p5": 1}
    assert data["goal"] == {"p4": 1, "p5": 1, "p6": 1} and data["name"] == "part"


def test_learn_checks_the_net_it_writes(tmp_path, traces):
    """A sound learned net says so (exit 0); one that is not is written all the same,
    with each violated rule, why and its witness named by action, and exit 1 (issue 27:
    learn exited 0 with an unsound Hanoi net and said nothing)."""
    out = tmp_path / "n.yaml"
    result = run("learn", traces["red"], "--from", "trace", "--scene", SCENE, "-o", out)
    assert result.exit_code == 0 and "check: sound" in result.stdout
    # a goal the demonstration never reaches from where it starts: stuck after any move
    result = run("learn", traces["red"], "--from", "trace", "--scene", SCENE, "-o", out,
                 "--goal", "p1,p2,p3")
    assert result.exit_code == 1, result.output
    assert out.is_file() and read_net(out).marking_dict(read_net(out).goal) == {
        "p1": 1, "p2": 1, "p3": 1}
    assert "check: NOT sound" in result.stdout and "the net was written" in result.stdout
    assert "option_to_complete: from marking" in result.stdout
    assert "witness: t1 move red to CR" in result.stdout
    data = json.loads(run("learn", traces["red"], "--from", "trace", "--scene", SCENE, "-o",
                          out, "--goal", "p1,p2,p3", "--json").stdout)
    assert data["sound"] is False and data["check"]["violations"][0]["witness"] == ["t1"]


def test_learn_says_when_a_motion_goes_outside_every_region(tmp_path, scene):
    """A demonstration that puts red down between regions learns "move red to table",
    which no run can aim at (issue 27: the last Hanoi move, from a misperceived rest): the
    net is written, the transition named, exit 1."""
    p = blocks_poses(scene)
    off = dict(p["start"], red=((0.5, -0.18, scene.object("red").size[2] / 2), 0.0))
    rec = write_trace_recording(tmp_path / "off", scene, [p["start"], off])
    out = tmp_path / "n.yaml"
    result = run("learn", rec, "--from", "trace", "--scene", SCENE, "-o", out)
    assert result.exit_code == 1 and out.is_file(), result.output
    assert "check: sound" in result.stdout
    assert "t1 move red to table: puts red outside every region" in result.stdout
    data = json.loads(run("learn", rec, "--from", "trace", "--scene", SCENE, "-o", out,
                          "--json").stdout)
    assert data["sound"] and data["off_region_actions"] == ["t1"]


def test_extend_dry_run_then_real_then_again(tmp_path, traces):
    net_path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, net_path)
    args = ("learn", "--extend", net_path, "--failed", "t3", traces["fix"], "--from", "trace",
            "--scene", SCENE)
    dry = run(*args, "--dry-run")
    assert dry.exit_code == 0, dry.output
    assert "new place p10" in dry.stdout and "dry run: nothing written" in dry.stdout
    assert net_path.read_bytes() == BLOCKS_NET.read_bytes()
    real = run(*args)
    assert real.exit_code == 0 and "new recovery transition t5" in real.stdout
    assert read_net(net_path).n_transitions == 5
    again = run(*args, "--json")
    assert again.exit_code == 0
    data = json.loads(again.stdout)
    assert data["added_places"] == [] and data["written"] is False
    assert set(data["reused"]) == {"t4", "t5"}
    hist = run("history", net_path)
    assert "#1" in hist.stdout and "extend (failed t3): added p10, t4, t5" in hist.stdout
    assert "undo would take back #1" in hist.stdout


def test_forced_bad_extension_then_undo(tmp_path, traces):
    net_path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, net_path)
    result = run("learn", "--extend", net_path, "--failed", "t3", traces["bad"], "--from",
                 "trace", "--scene", SCENE, "--force")
    assert result.exit_code == 0, result.output
    assert "NOT sound (forced)" in result.stdout and "option_to_complete" in result.stdout
    assert "forced, not sound" in run("history", net_path).stdout
    undo = run("undo", net_path, "--json")
    assert undo.exit_code == 0 and json.loads(undo.stdout)["undoes"] == 1
    assert net_path.read_bytes() == BLOCKS_NET.read_bytes()
    again = run("undo", net_path)
    assert again.exit_code == 2 and "nothing to undo" in one_error_line(again)


# ----- bad input: exit 2, one line naming the file --------------------------------------
def test_missing_and_empty_recordings(tmp_path, traces):
    out = tmp_path / "n.yaml"
    r = run("learn", tmp_path / "nope", "--scene", SCENE, "-o", out)
    assert r.exit_code == 2 and "no such recording" in one_error_line(r)
    (tmp_path / "emptydir").mkdir()
    r = run("learn", tmp_path / "emptydir", "--scene", SCENE, "-o", out)
    assert r.exit_code == 2 and "meta.json" in one_error_line(r)
    (tmp_path / "empty.jsonl").write_text("")
    r = run("learn", tmp_path / "empty.jsonl", "--scene", SCENE, "-o", out)
    assert r.exit_code == 2 and "empty" in one_error_line(r)
    d = traces["red"]
    (d / "trace.jsonl").write_text("\n\n")
    r = run("learn", d, "--from", "trace", "--scene", SCENE, "-o", out)
    assert r.exit_code == 2 and "empty trace" in one_error_line(r)
    r = run("learn", d, "--scene", SCENE, "-o", out)  # no video in a trace-only recording
    assert r.exit_code == 2 and "video.mp4" in one_error_line(r)
    assert not out.exists()


def test_truncated_and_corrupt_recordings(tmp_path, traces):
    out = tmp_path / "n.yaml"
    d = traces["red"]
    trace = d / "trace.jsonl"
    text = trace.read_text()
    trace.write_text(text[: len(text) // 2])  # cut in the middle of a line
    r = run("learn", d, "--from", "trace", "--scene", SCENE, "-o", out)
    line = one_error_line(r)
    assert r.exit_code == 2 and "truncated" in line and "trace.jsonl" in line
    lines = text.splitlines()
    trace.write_text("\n".join(lines[:100]) + "\n")  # whole lines, fewer than meta says
    r = run("learn", d, "--from", "trace", "--scene", SCENE, "-o", out)
    assert r.exit_code == 2 and "truncated trace: 100 frames" in one_error_line(r)
    trace.write_text(text)
    (d / "meta.json").write_text("{not json")
    r = run("learn", d, "--from", "trace", "--scene", SCENE, "-o", out)
    line = one_error_line(r)
    assert r.exit_code == 2 and "corrupt recording metadata" in line and "meta.json" in line
    (d / "meta.json").write_text("[1, 2]")
    r = run("learn", d, "--from", "trace", "--scene", SCENE, "-o", out)
    assert r.exit_code == 2 and "not a petrictl recording" in one_error_line(r)
    assert not out.exists()


def test_scene_lacking_an_object_of_the_trace(tmp_path, traces):
    scene2 = tmp_path / "two.yaml"
    scene2.write_text(
        "petrictl_scene: 1\nname: blocks3\nobjects:\n"
        "  red:   {colour: red, size: [0.05, 0.05, 0.05], start: {at: R, on: [green]}}\n"
        "  green: {colour: green, size: [0.05, 0.16, 0.04], start: {at: R}}\n"
        "regions:\n  L: {center: [0.5, 0.3], radius: 0.08}\n"
        "  CL: {center: [0.5, 0.06], radius: 0.03}\n  C: {center: [0.5, 0.0], radius: 0.03}\n"
        "  CR: {center: [0.5, -0.06], radius: 0.03}\n  R: {center: [0.5, -0.3], radius: 0.08}\n")
    assert [o.name for o in load_scene(scene2).objects] == ["red", "green"]
    r = run("learn", traces["red"], "--from", "trace", "--scene", scene2, "-o",
            tmp_path / "n.yaml")
    line = one_error_line(r)
    assert r.exit_code == 2 and "'blue'" in line and "lacks" in line


def test_two_recordings_of_different_scenes(tmp_path, scene, traces):
    regions = dict(scene.regions)
    regions["L"] = Region("L", (0.5, 0.32), 0.08)
    other = dataclasses.replace(scene, regions=regions)
    p = blocks_poses(scene)
    d2 = write_trace_recording(tmp_path / "other", other, [p["start"], p["blue_moved"]])
    r = run("learn", traces["red"], d2, "--from", "trace", "--scene", SCENE, "-o",
            tmp_path / "n.yaml")
    line = one_error_line(r)
    assert r.exit_code == 2 and "different scenes" in line and "regions" in line


def test_usage_errors(tmp_path, traces):
    # the net of the repository is only ever read here: a copy, in case a check regresses
    base = tmp_path / "base" / "net.yaml"
    base.parent.mkdir()
    shutil.copy(BLOCKS_NET, base)
    r = run("learn", traces["red"], "--from", "trace", "--scene", SCENE)
    assert r.exit_code == 2 and "-o NET" in one_error_line(r)
    r = run("learn", "--scene", SCENE, "-o", tmp_path / "n.yaml")
    assert r.exit_code == 2 and "at least one RECORDING" in one_error_line(r)
    r = run("learn", "--extend", base, traces["fix"], "--scene", SCENE)
    assert r.exit_code == 2 and "--failed" in one_error_line(r)
    r = run("learn", traces["fix"], "--failed", "t3", "--scene", SCENE, "-o", tmp_path / "x")
    assert r.exit_code == 2 and "--extend" in one_error_line(r)
    r = run("learn", "--extend", base, "--failed", "t3", traces["fix"], traces["bad"],
            "--scene", SCENE)
    assert r.exit_code == 2 and "exactly one" in one_error_line(r)
    r = run("learn", "--extend", base, "--failed", "t7", traces["fix"], "--from",
            "trace", "--scene", SCENE)
    assert r.exit_code == 2 and "no transition 't7'" in one_error_line(r)
    r = run("history", tmp_path / "missing.yaml")
    assert r.exit_code == 2
    lone = tmp_path / "lone" / "net.yaml"
    lone.parent.mkdir()
    shutil.copy(BLOCKS_NET, lone)
    r = run("undo", lone)
    assert r.exit_code == 2 and "nothing to undo" in one_error_line(r)
    assert [p.name for p in lone.parent.iterdir()] == ["net.yaml"]  # nothing written
    assert [p.name for p in base.parent.iterdir()] == ["net.yaml"]


def test_history_of_a_net_without_one(tmp_path):
    net = tmp_path / "n.yaml"
    shutil.copy(BLOCKS_NET, net)
    r = run("history", net)
    assert r.exit_code == 0 and "no recorded extensions" in r.stdout
    data = json.loads(run("history", net, "--json").stdout)
    assert data["entries"] == [] and data["undoable"] == []


def test_recording_of_another_scene_than_the_given_one(tmp_path, traces):
    other = tmp_path / "wide.yaml"
    other.write_text(BLOCKS_SCENE.read_text().replace(
        "L:  {center: [0.50,  0.30], radius: 0.08}", "L:  {center: [0.50,  0.30], radius: 0.10}"))
    assert load_scene(other).regions["L"].radius == 0.10
    r = run("learn", traces["red"], "--from", "trace", "--scene", other, "-o",
            tmp_path / "n.yaml")
    line = one_error_line(r)
    assert r.exit_code == 2 and "another scene" in line and "regions" in line
    base = tmp_path / "base.yaml"
    shutil.copy(BLOCKS_NET, base)
    r = run("learn", "--extend", base, "--failed", "t3", traces["fix"], "--from",
            "trace", "--scene", other)
    assert r.exit_code == 2 and "another scene" in one_error_line(r)
    assert base.read_bytes() == BLOCKS_NET.read_bytes()


@pytest.mark.slow  # the simulator
def test_truncated_video_is_refused(tmp_path, request):
    rec = request.getfixturevalue("recording_fix_green")
    cut = tmp_path / "cut"
    shutil.copytree(rec, cut)
    video = cut / "video.mp4"
    data = video.read_bytes()
    video.write_bytes(data[: len(data) * 2 // 3])
    r = run("learn", cut, "--scene", SCENE, "-o", tmp_path / "n.yaml")
    line = one_error_line(r)
    assert r.exit_code == 2 and "video.mp4" in line
    assert not (tmp_path / "n.yaml").exists()


def test_learning_over_an_existing_net_keeps_it_in_the_history(tmp_path, traces):
    out = tmp_path / "n.yaml"
    shutil.copy(BLOCKS_NET, out)
    before = out.read_bytes()
    r = run("learn", traces["red"], "--from", "trace", "--scene", SCENE, "-o", out)
    assert r.exit_code == 0, r.output
    assert out.read_bytes() != before and read_net(out).n_transitions == 3
    hist = run("history", out)
    assert "learned anew over the file" in hist.stdout
    u = run("undo", out)
    assert u.exit_code == 0 and "restored the net before it" in u.stdout
    assert out.read_bytes() == before


def test_history_file_of_garbage_is_refused_but_a_torn_first_append_is_not(tmp_path):
    net = tmp_path / "n.yaml"
    shutil.copy(BLOCKS_NET, net)
    jsonl = tmp_path / "n.yaml.history.jsonl"
    jsonl.write_bytes(bytes(range(256)) + b"\nmore junk\n")
    r = run("history", net)
    line = one_error_line(r)
    assert r.exit_code == 2 and "n.yaml.history.jsonl" in line and "not a petrictl history" in line
    # a crash in the middle of the first append leaves a prefix of one record: tolerated
    jsonl.write_bytes(b'{"v":1,"op":"extend","seq":1,"time":"2026-')
    r = run("history", net)
    assert r.exit_code == 0 and "no recorded extensions" in r.stdout


def test_one_file_is_classified_alike_by_learn_and_perceive(tmp_path, traces):
    """A trace under .jsonl, .ndjson or .json is a trace for both commands; an unknown ending
    is refused by both with the same line."""
    nets = []
    for suffix in (".jsonl", ".ndjson", ".json"):
        f = tmp_path / f"t{suffix}"
        shutil.copy(traces["red"] / "trace.jsonl", f)
        r = run("learn", f, "--scene", SCENE, "-o", tmp_path / f"n{suffix}.yaml")
        assert r.exit_code == 0, r.output
        nets.append(read_net(tmp_path / f"n{suffix}.yaml"))
        p = run("perceive", f, "--scene", SCENE, "--json")
        assert p.exit_code == 0 and json.loads(p.stdout)["source"] == "trace"
    assert nets[0].same_as(nets[1]) and nets[0].same_as(nets[2])
    odd = tmp_path / "t.txt"
    shutil.copy(traces["red"] / "trace.jsonl", odd)
    lines = {one_error_line(run("learn", odd, "--scene", SCENE, "-o", tmp_path / "x.yaml")),
             one_error_line(run("perceive", odd, "--scene", SCENE))}
    assert len(lines) == 1 and "cannot tell what kind of recording .txt" in lines.pop()


def test_extend_learns_a_disturbance_with_expected(tmp_path, scene):
    """blue left between L and CL (at: table) before the start, or after t1: --expected
    names what the robot expected; --failed alone cannot say where blue was."""
    p = blocks_poses(scene)
    off = (0.5, 0.18, p["start"]["blue"][0][2])  # between CL and L: outside every region
    early = write_trace_recording(tmp_path / "early", scene, [
        {**p["start"], "blue": (off, 0.0)}, p["start"]])
    net_path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, net_path)
    r = run("learn", "--extend", net_path, "--expected", "initial", early, "--from", "trace",
            "--scene", SCENE, "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["kind"] == "disturbance" and data["failed"] is None and data["written"]
    assert data["added_transitions"] == [data["disturbance"], *data["recovery"]]
    net = read_yaml(net_path)
    assert net.transition(data["disturbance"]).kind == "disturbance"
    assert net.place(data["added_places"][0]).state.at == "table"
    hist = run("history", net_path)
    assert "before the first action; disturbance" in hist.stdout
    # the same error after t1: --failed alone does not know where blue was expected
    mid = write_trace_recording(tmp_path / "mid", scene, [
        {**p["red_moved"], "blue": (off, 0.0)}, p["red_moved"]])
    base = tmp_path / "base.yaml"
    shutil.copy(BLOCKS_NET, base)
    r = run("learn", "--extend", base, "--failed", "t1", mid, "--from", "trace", "--scene", SCENE)
    assert r.exit_code == 2 and "--expected" in one_error_line(r)
    r = run("learn", "--extend", base, "--failed", "t1", "--expected", "mu2", mid, "--from",
            "trace", "--scene", SCENE)
    assert r.exit_code == 0, r.output
    assert "new disturbance transition t4" in r.stdout and "(disturbance; expected" in r.stdout
