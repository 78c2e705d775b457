"""The campaign as a package: the episode schema, the engines, the truth's judgement, the
per-failure-mode table, and a directory written by the code before the package.

All on the symbolic world (tests/fakeworld.py), so they take seconds.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.campaign import CampaignConfig, Episode, mode_table, run_campaign
from petrictl.campaign.engines import LocalPool, make_engine
from petrictl.campaign.summary import format_mode_table
from petrictl.cli.main import cli
from petrictl.errors import FormatError
from petrictl.fsutil import append_durably
from petrictl.report.campaign import read_campaign
from petrictl.scenario.faults import FAILURE_MODES, FAULT_KINDS, failure_mode

ROOT = Path(__file__).resolve().parents[2]
B3 = ROOT / "nets" / "blocks3"
OLD = Path(__file__).resolve().parent / "data" / "old-campaign"
FAKE = "tests.fakeworld:campaign_world"
LIAR = "tests.fakeworld:lying_campaign_world"


def config(out: Path, **kw: object) -> CampaignConfig:
    base = dict(net=str(B3 / "net.yaml"), scene=str(B3 / "scene.yaml"),
                faults=str(B3 / "faults.yaml"), out=str(out), episodes=12, rounds=2,
                workers=1, seed=3, world_factory=FAKE)
    base.update(kw)
    return CampaignConfig(**base)  # type: ignore[arg-type]


def line(**kw: object) -> dict:
    base = {"round": 1, "episode": 1, "seed": 7, "faults": ["f"], "verdict": "goal reached",
            "reached_goal": True, "helped": False, "actions": 3, "lessons": 0,
            "seconds": 1.0}
    return {**base, **kw}


def test_every_fault_kind_has_a_failure_mode() -> None:
    for kind in FAULT_KINDS:
        assert isinstance(failure_mode(kind), str) and failure_mode(kind)
    assert failure_mode("slip") in FAILURE_MODES and failure_mode("misplace") in FAILURE_MODES


def test_an_episode_line_keeps_the_fields_it_does_not_know() -> None:
    raw = line(belief={"looked_again": 2}, fault_kinds=["slip"])
    ep = Episode.from_dict(raw)
    assert ep.extra == {"belief": {"looked_again": 2}}
    assert ep.fault_modes == [failure_mode("slip")]  # a line from before the modes
    back = ep.to_dict()
    assert back["belief"] == {"looked_again": 2} and "video" not in back
    assert Episode.from_dict(back) == ep
    with pytest.raises(FormatError, match="episode lacks verdict"):
        Episode.from_dict({k: v for k, v in raw.items() if k != "verdict"}, source="x")


@pytest.mark.parametrize(("fields", "outcome"), [
    ({}, "alone"), ({"helped": True}, "after teaching"),
    ({"judged": "goal", "helped": True}, "after teaching"),
    ({"judged": "wrong-goal"}, "false goal"),
    ({"verdict": "needs help", "reached_goal": False}, "needs help"),
    ({"verdict": "needs help", "reached_goal": False, "judged": "stopped-right"},
     "stopped rightly"),
    ({"verdict": "needs help", "reached_goal": False, "judged": "stopped-wrong"},
     "stopped wrongly"),
    ({"verdict": "gave up", "reached_goal": False, "judged": "gave-up"}, "failed"),
    ({"verdict": "crashed", "reached_goal": False}, "failed")])
def test_outcome_of_an_episode(fields: dict, outcome: str) -> None:
    assert Episode.from_dict(line(**fields)).outcome == outcome


def test_mode_table_counts_an_episode_under_each_of_its_modes() -> None:
    eps = [Episode.from_dict(line(episode=1, fault_kinds=["slip", "misplace"])),
           Episode.from_dict(line(episode=2, fault_kinds=["slip"], judged="wrong-goal")),
           Episode.from_dict(line(episode=3, fault_kinds=[]))]
    rows = {r["mode"]: r for r in mode_table(eps)}
    assert rows["slip"]["episodes"] == 2 and rows["slip"]["alone"] == 0.5
    assert rows["slip"]["false goal"] == 0.5
    assert rows[failure_mode("misplace")]["alone"] == 1.0 and rows["none"]["episodes"] == 1
    assert list(rows)[-1] == "none"
    text = format_mode_table({"t": mode_table(eps)})
    assert text[0].split()[:3] == ["task", "mode", "episodes"] and len(text) == 4


def test_the_referee_sees_a_goal_the_truth_denies(tmp_path: Path) -> None:
    """A camera that sees the goal whatever the world: every episode says goal reached,
    the truth denies it, the summary and the per-mode table say 'false goal'."""
    res = run_campaign(config(tmp_path / "c", episodes=4, rounds=1, world_factory=LIAR))
    assert {e.judged for e in res.records} == {"wrong-goal"}
    assert all(e["verdict"] == "goal reached" for e in res.episodes)
    assert res.summary["per_round"][0]["false goal"] == 4
    assert res.summary["per_round"][0]["alone"] == 0
    assert all(r["false goal"] == 1.0 for r in res.summary["by_mode"])


def test_an_honest_world_is_judged_and_each_episode_has_its_modes(tmp_path: Path) -> None:
    res = run_campaign(config(tmp_path / "c", teach="budget:1"))
    judged = {e.judged for e in res.records}
    assert judged <= {"goal", "stopped-right", "stopped-wrong", "gave-up"} and "goal" in judged
    assert "stopped-right" in judged  # the teacher's budget is spent: a right stop
    for e in res.records:
        assert e.fault_modes == [failure_mode(k) for k in e.fault_kinds]
    shares = res.summary["by_mode"]
    assert shares and all(abs(sum(r[k] for k in r if k not in ("mode", "episodes")) - 1)
                          < 1e-3 for r in shares)


def test_the_local_pool_is_a_context_manager_that_ends_its_workers(tmp_path: Path) -> None:
    with LocalPool(2) as pool:
        inner = pool._pool
        assert inner is not None
        procs = list(inner._processes.values()) if inner._processes else []
    assert pool._pool is None
    for proc in procs:
        proc.join(timeout=30)
        assert not proc.is_alive()
    assert isinstance(make_engine("local", 1), LocalPool)
    import petrictl.campaign.engines as engines
    assert not [k for k, v in vars(engines).items() if isinstance(v, dict) and k.isupper()
                and k != "QUIET_RAY"], "no module-level engine state"


def test_append_durably_appends_whole_lines(tmp_path: Path) -> None:
    path = tmp_path / "x.jsonl"
    append_durably(path, b"a\n")
    append_durably(path, b"b\n")
    assert path.read_bytes() == b"a\nb\n"


def test_a_directory_of_the_code_before_the_package_is_reported(tmp_path: Path) -> None:
    """tests/campaign/data/old-campaign: written by the single-module campaign (main at
    c6da326: 4 episodes on the symbolic world; the lesson nets and pictures left out)."""
    base = tmp_path / "old"
    shutil.copytree(OLD, base)
    _, episodes = read_campaign(base)
    assert len(episodes) == 4 and all(e.judged is None for e in episodes)
    assert all(e.fault_modes == [failure_mode(k) for k in e.fault_kinds] for e in episodes)
    res = CliRunner().invoke(cli, ["report", str(base), "--video", "none"])
    assert res.exit_code == 0, res.output
    page = (base / "index.html").read_text(encoding="utf-8")
    table = re.search(r'id="per-mode">(.*?)</table>', page)
    assert table, "the per-mode table is shown for an old directory too"
    shown = {m: int(n) for m, n in
             re.findall(r"<tr><td>([^<]+)</td><td>(\d+)</td>", table.group(1))}
    expected: dict[str, int] = {}
    for e in episodes:
        for mode in sorted({failure_mode(k) for k in e.fault_kinds} or {"none"}):
            expected[mode] = expected.get(mode, 0) + 1
    assert shown == expected and sum(shown.values()) >= 4
    assert 'id="learning-curve"' in page


def test_the_cli_names_the_task_and_prints_the_per_mode_table(tmp_path: Path) -> None:
    out = tmp_path / "c"
    res = CliRunner().invoke(cli, [
        "campaign", str(B3 / "net.yaml"), "--scene", str(B3 / "scene.yaml"), "--faults",
        str(B3 / "faults.yaml"), "--episodes", "4", "--rounds", "2", "--world", FAKE,
        "--task", "my-cell", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "summary.json").read_text())["task"] == "my-cell"
    table = res.output[res.output.index("per failure mode"):].splitlines()[1:]
    assert table[0].split()[:2] == ["task", "mode"]
    assert table[1].startswith("my-cell ") and "stopped-right" in res.output
