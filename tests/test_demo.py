"""The executor in the real simulated world (PyBullet, the Panda, the camera) and the demo.

Kept few and fast: ground truth where the point is the loop, the camera where it is the
perception. One end-to-end test of the demo (record, learn, run) on a subset of the cases.
"""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner
from conftest import blocks3
from runlog_docs import undocumented

from petrictl.cli.main import cli
from petrictl.perturb import load_perturbations
from petrictl.run import Limits, execute, learning_extender
from petrictl.runlog import RunLog, read_runlog
from petrictl.sim.scene import load_scene
from petrictl.sim.script import load_script

ROOT = Path(__file__).resolve().parent.parent
SCENE_FILE = ROOT / "nets" / "blocks3" / "scene.yaml"
PERTURB = ROOT / "nets" / "blocks3" / "perturb"
FIX = ROOT / "nets" / "blocks3" / "demos" / "fix-green.yaml"


def sim_run(net, sense="truth", perturb=None, **kw):
    from petrictl.sim.adapter import SimWorld

    scene = load_scene(SCENE_FILE)
    plan = load_perturbations(PERTURB / f"{perturb}.yaml") if perturb else None
    with SimWorld(scene, sense=sense, **{k: v for k, v in kw.items()
                                         if k in ("teach_dir", "video", "seed")}) as world:
        return execute(net, world, perturbations=plan, limits=Limits(max_actions=10),
                       **{k: v for k, v in kw.items()
                          if k in ("on_unknown", "extender", "listener")})


def test_plain_run_in_the_world_fires_t1_t2_t3():
    result = sim_run(blocks3(), sense="truth")
    assert result.reached_goal, result.reason
    assert result.actions == ["t1", "t2", "t3"] and result.errors == []
    assert result.final is not None and result.final.places == {
        "red": "p7", "green": "p9", "blue": "p8"}


def test_vi_a_mu3_seen_by_the_camera():
    result = sim_run(blocks3(), sense="camera", perturb="vi-a-mu3")
    assert result.reached_goal, result.reason
    assert [(e["after"], e["observed"], e["plan"]) for e in result.errors] == [
        ("t1", "mu3", ["t1", "t3"])]
    assert result.actions == ["t1", "t1", "t3"]


def test_vi_b_taught_then_recovered_alone(tmp_path):
    scene = load_scene(SCENE_FILE)
    fix = load_script(FIX)
    log = RunLog(tmp_path / "run.jsonl")
    first = sim_run(blocks3(), sense="truth", perturb="vi-b", teach_dir=tmp_path,
                    on_unknown=lambda s: fix, extender=learning_extender(scene, source="trace"),
                    listener=log)
    assert first.reached_goal, first.reason
    # the real log of a run that learned follows the documented schema, line for line
    events = read_runlog(tmp_path / "run.jsonl")
    assert undocumented(events) == []
    assert [e["event"] for e in events if e["event"] in ("ask", "teach", "learned")] == [
        "ask", "teach", "learned"]
    assert first.taught and first.errors[0]["kind"] == "unknown"
    assert first.errors[0]["unknown"] == ["green"] and first.errors[0]["after"] == "t3"
    extended = first.net
    (lesson,) = first.learned
    assert lesson["failed"] == "t3" and len(lesson["added_places"]) == 1
    recovery = lesson["recovery"]
    assert extended.transition(recovery).kind == "recovery"
    assert (tmp_path / "lesson-1" / "meta.json").is_file()
    # the same misalignment again: known now, recovered with the learned transition
    second = sim_run(extended, sense="camera", perturb="vi-b", on_unknown=lambda s: None)
    assert second.reached_goal, second.reason
    assert not second.taught
    assert second.actions == ["t1", "t2", "t3", recovery]
    assert second.errors[0]["kind"] == "known" and second.errors[0]["plan"] == [recovery]


def test_cli_run_records_a_video_and_a_log(tmp_path):
    from petrictl.sim.video import VideoReader

    video, log = tmp_path / "run.mp4", tmp_path / "run.jsonl"
    result = CliRunner().invoke(cli, [
        "run", str(ROOT / "nets" / "blocks3" / "net.yaml"), "--scene", str(SCENE_FILE),
        "--sense", "truth", "--goal", "mu2", "--record", str(video), "--log", str(log),
        "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["actions"] == ["t1"]
    with VideoReader(video) as reader:
        frames = sum(1 for _ in reader)
    assert frames > 30  # more than a second of video for the one action
    events = read_runlog(log)
    assert [e["event"] for e in events].count("action") == 1
    assert events[0]["versions"]["pybullet"]
    assert undocumented(events) == []
    (action,) = (e for e in events if e["event"] == "action")
    assert action["ok"] is True and len(action["landed"]) == 3


def test_demo_subset_end_to_end(tmp_path, recording_red_first, recording_blue_first):
    import shutil

    from petrictl.demo import run_demo

    # the session's recordings of the same scripts and scene: the demo reuses them
    for rec in (recording_red_first, recording_blue_first):
        shutil.copytree(rec, tmp_path / "recordings" / rec.name)
    said: list[str] = []
    report = run_demo(tmp_path, sense="truth", videos=False, learn_from="trace",
                      cases=["no-error", "vi-a-mu4"], progress=said.append)
    assert [x for x in said if "recording" in x] == [
        f"demo: reusing the recording {tmp_path / 'recordings' / n}"
        for n in ("red-first", "blue-first")]
    assert report.learned_net["places"] == 9 and report.learned_net["transitions"] == 3
    assert [c.case.name for c in report.cases] == ["no-error", "vi-a-mu4"]
    assert report.ok, report.table()
    mu4 = report.cases[1]
    assert mu4.observed == ["mu4"] and mu4.plans == [["t1", "t2", "t3"], ["t3"]]
    for name in ("net.yaml", "net.svg", "report.json", "report.txt", "tree-vi-a-mu4.svg",
                 "runs/no-error.jsonl", "perturb/vi-a-mu4.yaml", "recordings/red-first/meta.json",
                 "recordings/blue-first/meta.json"):
        assert (tmp_path / name).is_file(), name
    data = json.loads((tmp_path / "report.json").read_text())
    assert [c["reached_goal"] for c in data["cases"]] == [True, True]
    # the learned net carries the paper's marking names
    from petrictl.io import read_net

    learned = read_net(tmp_path / "net.yaml")
    assert {"mu1", "mu2", "mu3", "mu4", "mu5"} <= set(learned.markings)
