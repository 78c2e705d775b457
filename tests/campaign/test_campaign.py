"""Fault campaigns on the symbolic world (tests/fakeworld.py): rounds, merges, resume, engines.

The campaign's machinery (seeds, the process pool, episodes.jsonl, resume, the merge of
lessons, summary and pictures) is the same whatever the world; these tests give it the
symbolic world so a campaign of dozens of episodes takes seconds. The PyBullet campaign
is in ``test_campaign_sim.py`` (slow).
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.campaign import (
    CampaignConfig,
    _episode_safe,
    episode_seed,
    merge_lesson,
    plan_episodes,
    run_campaign,
)
from petrictl.cli.main import cli
from petrictl.errors import InputError
from petrictl.io import read_net
from petrictl.io.yamlio import data_to_net, net_to_data
from petrictl.report.campaign import read_campaign, write_campaign_report
from petrictl.scenario.perturbation import load_perturbations

ROOT = Path(__file__).resolve().parents[2]
NET = str(ROOT / "nets" / "blocks3" / "net.yaml")
SCENE = str(ROOT / "nets" / "blocks3" / "scene.yaml")
FAULTS = str(ROOT / "nets" / "blocks3" / "faults.yaml")
FAKE = "tests.fakeworld:campaign_world"


def config(out: Path, **kw: object) -> CampaignConfig:
    base = dict(net=NET, scene=SCENE, faults=FAULTS, out=str(out), episodes=24, rounds=4,
                workers=1, seed=3, world_factory=FAKE)
    base.update(kw)
    return CampaignConfig(**base)  # type: ignore[arg-type]


def results(episodes: list[dict]) -> list[tuple]:
    """What must not depend on the engine, the workers or interruptions."""
    return [(e["round"], e["episode"], e["seed"], tuple(e["faults"]), e["verdict"],
             tuple(e["transitions"]), e["lessons"], e["helped"]) for e in episodes]


def stable(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in ("run", "name")}


def test_episode_seeds_depend_only_on_seed_round_episode() -> None:
    seeds = {episode_seed(7, r, e) for r in range(1, 5) for e in range(1, 11)}
    assert len(seeds) == 40
    assert episode_seed(7, 2, 3) == episode_seed(7, 2, 3) != episode_seed(8, 2, 3)
    assert plan_episodes(10, 4) == [3, 3, 2, 2] and sum(plan_episodes(500, 7)) == 500


def test_campaign_writes_the_directory_contract(tmp_path: Path) -> None:
    res = run_campaign(config(tmp_path / "c", episodes=8, rounds=2))
    out = tmp_path / "c"
    lines = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(lines) == 8 and not res.interrupted
    assert sorted((x["round"], x["episode"]) for x in lines) == [
        (r, e) for r in range(1, 3) for e in range(1, 5)]
    summary, episodes = read_campaign(out)  # the report's reader accepts it
    assert summary["finished"] == 8 and len(episodes) == 8
    for name in ("curve", "faults", "modes", "lessons"):
        assert (out / f"{name}.png").stat().st_size > 1000
        assert b"<svg" in (out / f"{name}.svg").read_bytes()
    assert (out / "index.html").exists() is False
    write_campaign_report(out, video="none")
    assert "learning-curve" in (out / "index.html").read_text()
    # each episode's faults are an ordinary perturbation file naming its seed
    first = lines[0]
    plan = load_perturbations(out / first["perturb"])
    assert [p.describe() for p in plan.items] == first["faults"]
    assert f"--seed {first['seed']}" in (out / first["perturb"]).read_text()
    start = json.loads((out / first["log"]).read_text().splitlines()[0])
    assert start["seed"] == first["seed"]


def test_lessons_are_merged_and_the_curve_rises(tmp_path: Path) -> None:
    res = run_campaign(config(tmp_path / "c", episodes=40, rounds=4))
    rounds = res.summary["per_round"]
    assert rounds[-1]["alone_rate"] > rounds[0]["alone_rate"]
    statuses = {m["status"] for m in res.summary["merges"]}
    assert "merged" in statuses and "duplicate" in statuses  # one subnet per lesson
    final = read_net(tmp_path / "c" / "net.yaml")
    assert final.n_transitions == res.summary["transitions"] > 3
    history = (tmp_path / "c" / "net.yaml.history.jsonl").read_text().splitlines()
    assert len(history) == sum(m["status"] == "merged" for m in res.summary["merges"])


def test_teach_never_leaves_unknown_states_to_help(tmp_path: Path) -> None:
    res = run_campaign(config(tmp_path / "c", teach="never"))
    assert res.summary["merges"] == [] and res.summary["transitions"] == 3
    assert all(not e["helped"] for e in res.episodes)
    assert any(e["verdict"] == "needs help" for e in res.episodes)


def test_merge_refuses_a_conflicting_recovery(tmp_path: Path) -> None:
    res = run_campaign(config(tmp_path / "c", episodes=12, rounds=1))
    lessons = [e for e in res.episodes if e["lesson_net"]]
    assert lessons, "the fault model gives lessons"
    base = read_net(NET)
    lesson = read_net(tmp_path / "c" / lessons[0]["lesson_net"])
    merged, status, _ = merge_lesson(base, base, lesson)
    assert status == "merged"
    assert merge_lesson(merged, base, lesson)[1] == "duplicate"
    # the same recovery taking the same states but leading elsewhere: a conflict
    rec = next(t for t in lesson.transitions if t.kind == "recovery")
    other_out = next(p.id for p in base.places if p.id not in lesson.postset(rec.id))
    data = net_to_data(lesson)
    data["transitions"][rec.id]["out"] = [other_out]
    changed = data_to_net(data)
    assert merge_lesson(merged, base, changed)[1] == "conflict"


def test_same_results_with_one_or_two_workers(tmp_path: Path) -> None:
    one = run_campaign(config(tmp_path / "one", episodes=12, rounds=3, workers=1))
    two = run_campaign(config(tmp_path / "two", episodes=12, rounds=3, workers=2))
    assert results(one.episodes) == results(two.episodes)
    assert stable(one.summary) == stable(two.summary)


@pytest.mark.slow
@pytest.mark.xdist_group("ray")  # one local Ray at a time (tests/campaign/test_engines_sim.py)
def test_same_results_on_ray(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    local = run_campaign(config(tmp_path / "local", episodes=8, rounds=2, workers=2))
    ray = run_campaign(config(tmp_path / "ray", episodes=8, rounds=2, workers=2,
                              engine="ray"))
    assert results(local.episodes) == results(ray.episodes)
    assert stable(local.summary) == stable(ray.summary)
    assert [untimed(x) for x in local.episodes] == [untimed(x) for x in ray.episodes]


def untimed(line: dict) -> dict:
    """An episode's line without its times: what must not depend on the engine."""
    return {k: v for k, v in line.items() if k not in ("seconds", "cpu_seconds")}


SCRIPT = """
import sys
from petrictl.campaign import CampaignConfig, run_campaign
run_campaign(CampaignConfig(net=sys.argv[1], scene=sys.argv[2], faults=sys.argv[3],
                            out=sys.argv[4], episodes=60, rounds=3, workers=1, seed=3,
                            resume=True, world_factory="tests.fakeworld:campaign_world"))
"""


@pytest.mark.slow  # about two minutes: a dozen campaigns started and killed
def test_resume_after_sigkill_at_random_moments(tmp_path: Path) -> None:
    """Ten SIGKILLs at random moments, each followed by --resume: every episode exactly
    once, and the summary of an uninterrupted campaign."""
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *sys.path])}
    rng = random.Random(14)
    kills = 0
    for _ in range(40):
        proc = subprocess.Popen([sys.executable, "-c", SCRIPT, NET, SCENE, FAULTS, str(out)],
                                cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
        time.sleep(rng.uniform(0.5, 4.0))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            kills += 1
        proc.wait(timeout=60)
        if (out / "summary.json").exists() and kills >= 10:
            break
        if (out / "summary.json").exists():  # it finished: start again from scratch
            lines = (out / "episodes.jsonl").read_text().splitlines()
            assert len(lines) == 60
            shutil.rmtree(out)
    assert kills >= 10
    proc = subprocess.run([sys.executable, "-c", SCRIPT, NET, SCENE, FAULTS, str(out)],
                          cwd=ROOT, env=env, capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr.decode()[-2000:]
    lines = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    keys = [(x["round"], x["episode"]) for x in lines]
    assert len(keys) == len(set(keys)) == 60
    whole = run_campaign(config(tmp_path / "whole", episodes=60, rounds=3))
    summary = json.loads((out / "summary.json").read_text())
    assert stable(summary) == stable(whole.summary)
    assert sorted(results(lines)) == results(whole.episodes)


def test_resume_refuses_other_settings_and_a_used_directory(tmp_path: Path) -> None:
    run_campaign(config(tmp_path / "c", episodes=4, rounds=1))
    with pytest.raises(InputError, match="--resume continues"):
        run_campaign(config(tmp_path / "c", episodes=4, rounds=1))
    with pytest.raises(InputError, match="seed"):
        run_campaign(config(tmp_path / "c", episodes=4, rounds=1, seed=9, resume=True))
    again = run_campaign(config(tmp_path / "c", episodes=4, rounds=1, resume=True))
    assert len(again.episodes) == 4


def test_cli_bad_fault_model_is_one_clean_line(tmp_path: Path) -> None:
    bad = tmp_path / "faults.yaml"
    bad.write_text("petrictl_faults: 1\nkinds:\n  - {kind: explode}\n")
    res = CliRunner().invoke(cli, ["campaign", NET, "--scene", SCENE, "--faults", str(bad),
                                   "-o", str(tmp_path / "c")])
    assert res.exit_code == 2
    assert res.output.startswith("petrictl: error: ") and "faults.yaml" in res.output
    assert "Traceback" not in res.output
    res = CliRunner().invoke(cli, ["campaign", NET, "--scene", SCENE, "--faults", FAULTS,
                                   "--teach", "sometimes", "-o", str(tmp_path / "c")])
    assert res.exit_code == 2 and "--teach" in res.output


@pytest.mark.slow  # starts a campaign process and interrupts it
def test_ctrl_c_ends_with_a_summary_and_exit_130(tmp_path: Path) -> None:
    out = tmp_path / "c"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *sys.path])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "petrictl", "campaign", NET, "--scene", SCENE, "--faults",
         FAULTS, "--episodes", "400", "--rounds", "2", "--workers", "2", "--world", FAKE,
         "-o", str(out)], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        # a background shell (`ci &`, nohup) starts its jobs with SIGINT ignored, and Python
        # keeps it so: give the campaign the terminal's default, as Ctrl-C would find it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while not (out / "episodes.jsonl").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr.decode()[-2000:]
    assert b"INTERRUPTED" in stdout and b"Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["interrupted"] is True
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert summary["finished"] == len(lines) < 400


def test_a_crashing_episode_is_a_crashed_line_with_a_log(tmp_path: Path) -> None:
    task = {"dir": str(tmp_path), "round": 1, "episode": 2, "index": 2, "seed": 5,
            "descriptions": ["x"], "kinds": ["slip"], "rel": "episodes/0002",
            "net_data": {"not": "a net"}}
    line = _episode_safe(task)
    assert line["verdict"] == "crashed" and not line["reached_goal"] and line["reason"]
    assert json.loads((tmp_path / "run.jsonl").read_text())["verdict"] == "crashed"


def test_an_episode_counts_its_looks_again_and_after_how_many_the_belief_was_sure():
    from petrictl.campaign import looks_again

    def look(again, p):
        return {"event": "observation", "again": again,
                "belief": {"markings": [{"marking": {}, "p": p}], "objects": {}}}

    events = [look(None, 0.97), look(["green"], 0.5), look(["green"], 0.95),
              {"event": "action"}, look(["red"], 0.2)]
    assert looks_again(events, 0.9) == {"looks_again": 3, "looks_again_sure": 1}
    assert looks_again(events, 0.0) == {"looks_again": 3, "looks_again_sure": 3}
