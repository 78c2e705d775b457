"""A tiny campaign in PyBullet: the simulated teacher teaches on camera, lessons merge,
and an episode's perturbation file replays through ``petrictl run``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.campaign import CampaignConfig, run_campaign
from petrictl.cli.main import cli

pytestmark = pytest.mark.slow  # a few PyBullet episodes, each a minute or two when taught

ROOT = Path(__file__).resolve().parents[2]
B3 = ROOT / "nets" / "blocks3"


def test_sim_campaign_runs_teaches_and_replays(tmp_path: Path) -> None:
    out = tmp_path / "c"
    res = run_campaign(CampaignConfig(
        net=str(B3 / "net.yaml"), scene=str(B3 / "scene.yaml"), faults=str(B3 / "faults.yaml"),
        out=str(out), episodes=2, rounds=1, workers=2, seed=0))
    assert len(res.episodes) == 2
    assert all(e["verdict"] in ("goal reached", "needs help", "gave up") for e in res.episodes)
    assert (out / "curve.png").is_file() and (out / "curve.svg").is_file()
    # an episode replays with petrictl run from its perturbation file and seed
    ep = res.episodes[0]
    replay = CliRunner().invoke(cli, [
        "run", str(out / "rounds" / "r1.yaml"), "--scene", str(B3 / "scene.yaml"),
        "--perturb", str(out / ep["perturb"]), "--seed", str(ep["seed"]),
        "--on-unknown", "stop", "--json"])
    data = json.loads(replay.stdout[replay.stdout.index("{"):])
    if ep["lessons"] == 0:  # the same run: same actions, same verdict
        assert data["actions"] == ep["transitions"] and data["verdict"] == ep["verdict"]
    else:  # stopped where the teacher was asked: the same actions up to the question
        assert ep["transitions"][:len(data["actions"])] == data["actions"]


def test_record_films_each_episode_into_its_directory(tmp_path: Path) -> None:
    out = tmp_path / "c"
    res = run_campaign(CampaignConfig(
        net=str(B3 / "net.yaml"), scene=str(B3 / "scene.yaml"), faults=str(B3 / "faults.yaml"),
        out=str(out), episodes=1, rounds=1, workers=1, seed=3, sense="truth", teach="never",
        record=True))
    ep = res.episodes[0]
    video = out / ep["video"]
    assert video.parent == out / "episodes" / "0001" and video.stat().st_size > 10_000
    cv2 = pytest.importorskip("cv2")
    cap = cv2.VideoCapture(str(video))
    try:
        frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        fps = cap.get(cv2.CAP_PROP_FPS)
    finally:
        cap.release()
    assert frames > 10 and fps == pytest.approx(10.0)
    # without --record nothing is filmed
    res = run_campaign(CampaignConfig(
        net=str(B3 / "net.yaml"), scene=str(B3 / "scene.yaml"), faults=str(B3 / "faults.yaml"),
        out=str(tmp_path / "d"), episodes=1, rounds=1, workers=1, seed=3, sense="truth",
        teach="never"))
    assert "video" not in res.episodes[0]
    assert not list((tmp_path / "d" / "episodes").rglob("*.mp4"))
