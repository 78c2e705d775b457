"""One campaign episode: its task (plain, picklable data), its run, its line.

:func:`episode_tasks` draws a round's episodes: each one's seed comes from ``(seed, round,
episode)`` alone (:func:`episode_seed`), its faults from that seed, and its perturbation
file is written before it runs, so ``petrictl run --perturb`` replays it. A worker runs a
task with :func:`episode_safe` (any engine: the same line) and returns its
:class:`~petrictl.campaign.record.Episode` as a dict. The run is watched by a
:class:`~petrictl.run.referee.Referee`, so the line says whether the world's truth agreed
with the robot's verdict (``judged``).
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from petrictl.campaign.directory import CampaignDir
from petrictl.campaign.record import Episode
from petrictl.fsutil import atomic_write
from petrictl.io import write_net
from petrictl.io.yamlio import data_to_net, net_to_data
from petrictl.net import Net
from petrictl.run.loop import Limits
from petrictl.run.mcaplog import write_mcap
from petrictl.run.referee import Referee
from petrictl.run.session import RECORD_EVERY, SIM_WORLD, SessionConfig, run_session
from petrictl.run.teacher import TeachPolicy, teacher
from petrictl.scenario.faults import FaultModel, draw_faults, failure_mode
from petrictl.scenario.perturbation import perturbations_from_data
from petrictl.scenario.scene import Scene, load_scene

if TYPE_CHECKING:  # (run imports this module)
    from petrictl.campaign.run import CampaignConfig

__all__ = ["episode_safe", "episode_seed", "episode_tasks", "run_episode"]


def episode_seed(seed: int, rnd: int, episode: int) -> int:
    """The run seed of episode ``episode`` of round ``rnd`` (depends on nothing else)."""
    return int(np.random.SeedSequence([seed, rnd, episode]).generate_state(1)[0] % (2**31))


@cache
def _scene(path: str) -> Scene:
    """The scene of ``path``, loaded once per worker process (a pure function's cache)."""
    return load_scene(path)


def episode_tasks(config: CampaignConfig, rnd: int, count: int, first: int, net: Net,
                  model: FaultModel, regions: Sequence[str], policy: TeachPolicy,
                  directory: CampaignDir) -> list[dict[str, Any]]:
    """The round's episode tasks (plain data), each with its perturbation file written."""
    out = []
    net_data = net_to_data(net)
    for e in range(1, count + 1):
        seed = episode_seed(config.seed, rnd, e)
        entries, kinds = draw_faults(model, np.random.default_rng(seed), net, regions)
        rel, edir = directory.episode_dir(first + e)
        header = (f"# campaign round {rnd}, episode {e}: replay with\n# petrictl run NET "
                  f"--scene {config.scene} --perturb {rel}/perturb.yaml --seed {seed}\n"
                  f"# (NET: the net of round {rnd}, rounds/r{rnd}.yaml)\n")
        atomic_write(edir / "perturb.yaml", header + yaml.safe_dump(
            {"perturbations": entries}, sort_keys=False, default_flow_style=None))
        plan = perturbations_from_data({"perturbations": entries})
        out.append({"round": rnd, "episode": e, "index": first + e, "seed": seed, "rel": rel,
                    "dir": str(edir), "net_data": net_data, "scene": config.scene,
                    "perturbations": entries, "kinds": kinds,
                    "descriptions": [p.describe() for p in plan.items],
                    "sense": config.sense, "learn_from": config.learn_from,
                    "teach": {"mode": policy.mode, "budget": policy.budget},
                    "limits": asdict(config.limits), "world_factory": config.world_factory,
                    "record": config.record, "generalise": config.generalise,
                    "log_format": config.log_format})
    return out


def _session(task: Mapping[str, Any], edir: Path, video: Path | None,
             referee: list[Referee]) -> SessionConfig:
    """The run's configuration; the referee it makes is put into ``referee``."""
    def judge(world: Any) -> Referee:
        referee.append(Referee(world))
        return referee[-1]

    return SessionConfig(
        net=data_to_net(task["net_data"]), scene=_scene(task["scene"]),
        perturbations=perturbations_from_data({"perturbations": task["perturbations"]}),
        seed=task["seed"], sense=task["sense"], learn_from=task["learn_from"],
        on_unknown=teacher(TeachPolicy(**task["teach"]), task["episode"]),
        limits=Limits(**task["limits"]), log=edir / "run.jsonl", teach_dir=edir / "lessons",
        world_factory=task["world_factory"],
        options={"campaign_round": task["round"], "campaign_episode": task["episode"]},
        video=video, video_every=RECORD_EVERY, generalise=task["generalise"],
        mode=f"teacher {task['teach']['mode']}", scene_file=task["scene"],
        perturb_file=str(edir / "perturb.yaml"), referee=judge)


def _base(task: Mapping[str, Any]) -> dict[str, Any]:
    """The fields of a line that the task decides."""
    rel = task["rel"]
    return {"round": task["round"], "episode": task["episode"], "index": task["index"],
            "seed": task["seed"], "faults": list(task["descriptions"]),
            "fault_kinds": list(task["kinds"]),
            "fault_modes": [failure_mode(k) for k in task["kinds"]],
            "log": f"{rel}/run.jsonl", "perturb": f"{rel}/perturb.yaml"}


def run_episode(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one episode from its task and return its line for ``episodes.jsonl``. The
    worker writes the episode's files under ``task['dir']``."""
    t0, cpu0 = time.monotonic(), time.process_time()
    edir, rel = Path(task["dir"]), task["rel"]
    shutil.rmtree(edir / "lessons", ignore_errors=True)
    # another world has no camera to film; the PyBullet one films as `run --record` does
    video = edir / "video.mp4" if task.get("record") and task["world_factory"] == SIM_WORLD \
        else None
    referee: list[Referee] = []
    result = run_session(_session(task, edir, video, referee))
    mcap = None
    if task.get("log_format") == "mcap":
        write_mcap(edir / "run.mcap", result.events, video=video)
        mcap = f"{rel}/run.mcap"
    lesson_net = None
    if result.learned:
        write_net(result.net, edir / "net.yaml")
        lesson_net = f"{rel}/net.yaml"
    judged = referee[0].outcome(result) if referee else None
    return Episode(
        **_base(task), verdict=result.verdict, reached_goal=result.reached_goal,
        helped=result.taught, actions=len(result.actions),
        transitions=list(result.actions), lessons=len(result.learned), reason=result.reason,
        budget=result.budget, lesson_net=lesson_net,
        video=None if video is None else f"{rel}/video.mp4", mcap=mcap,
        judged=None if judged is None else judged[0],
        truth=None if judged is None else judged[1],
        **looks_again(result.events, Limits(**task["limits"]).confidence),
        seconds=round(time.monotonic() - t0, 3),
        cpu_seconds=round(time.process_time() - cpu0, 3)).to_dict()


def looks_again(events: Sequence[Mapping[str, Any]], confidence: float) -> dict[str, int]:
    """How many looks the run took again (for the belief or an unseen object), and after
    how many of them the belief's likeliest marking reached ``confidence``."""
    again = [e for e in events if e.get("event") == "observation" and e.get("again")]
    sure = sum(bool(e.get("belief") and e["belief"]["markings"]
                    and e["belief"]["markings"][0]["p"] >= confidence) for e in again)
    return {"looks_again": len(again), "looks_again_sure": sure}


def episode_safe(task: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`run_episode`, with a crash turned into a ``crashed`` line (never lost)."""
    try:
        return run_episode(task)
    except Exception as exc:  # a crash is the episode's outcome, said, not the campaign's end
        reason = f"{type(exc).__name__}: {exc}"
        log = Path(task["dir"]) / "run.jsonl"
        if not log.is_file():  # the campaign directory's contract: every line has its log
            atomic_write(log, json.dumps({"event": "verdict", "reached_goal": False,
                                          "verdict": "crashed", "reason": reason}) + "\n")
        return Episode(**_base(task), verdict="crashed", reached_goal=False, helped=False,
                       actions=0, lessons=0, reason=reason, seconds=0.0).to_dict()
