"""The local pool and Ray give the same per-episode lines in PyBullet (the camera, the
simulated teacher, the referee's truth): every key of every line but the times."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from petrictl.campaign import CampaignConfig, run_campaign

# two small PyBullet campaigns and a local Ray; under pytest-xdist (--dist loadgroup) the
# tests that start a local Ray share one worker: two Ray clusters starting side by side on a
# loaded 2-core machine both timed out in their start (each is a GCS, a raylet, agents and
# workers), where one alone started
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("ray")]

ROOT = Path(__file__).resolve().parents[2]
#: blocks4, and the first task of the suite with a net of its own, when there is one
TASKS = [ROOT / "nets" / "blocks4",
         *[d for d in sorted((ROOT / "nets" / "suite").glob("*/"))
           if (d / "net.yaml").is_file() and (d / "faults.yaml").is_file()][:1]]


def untimed(line: dict, where: Path) -> dict:
    """The line without its times, the campaign's own directory written as DIR (a reason
    may name a lesson's recording, which lies in it)."""
    text = json.dumps({k: v for k, v in line.items() if k not in ("seconds", "cpu_seconds")})
    return json.loads(text.replace(str(where), "DIR"))


@pytest.mark.parametrize("task", TASKS, ids=lambda p: p.name)
def test_local_pool_and_ray_give_the_same_lines(task: Path, tmp_path: Path) -> None:
    pytest.importorskip("ray")
    runs = {}
    for engine in ("local", "ray"):
        runs[engine] = run_campaign(CampaignConfig(
            net=str(task / "net.yaml"), scene=str(task / "scene.yaml"),
            faults=str(task / "faults.yaml"), out=str(tmp_path / engine), episodes=4,
            rounds=2, workers=2, seed=11, engine=engine))
    local, ray = ([untimed(x, tmp_path / e) for x in runs[e].episodes]
                  for e in ("local", "ray"))
    assert len(local) == 4 and local == ray
    assert all(x["judged"] is not None for x in local), "PyBullet tells its truth"
    assert runs["local"].summary["by_mode"] == runs["ray"].summary["by_mode"]
