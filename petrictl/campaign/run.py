"""A fault campaign: many episodes with random faults, a simulated teacher, rounds of learning.

:func:`run_campaign` runs ``rounds`` rounds; round r runs its episodes on an engine
(:mod:`petrictl.campaign.engines`: a local process pool under ``spawn``, one PyBullet
DIRECT client per process, or Ray tasks) against the current net, then merges the round's
lessons (:func:`petrictl.learn.merge.merge_lesson`) and round r+1 uses the merged net.

Each episode's seed comes from ``(seed, round, episode)`` alone, and its faults from that
seed, so the same campaign seed gives the same episodes and the same per-episode results
whatever the engine and the number of workers. ``resume`` keeps every whole line of
``episodes.jsonl`` (a torn last line is cut off) and runs only the episodes missing; the
merges are recomputed from the lesson nets on disk, so the result is that of an
uninterrupted campaign. The directory is :mod:`petrictl.campaign.directory`'s.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from petrictl.campaign.directory import CampaignDir
from petrictl.campaign.engines import make_engine
from petrictl.campaign.episode import episode_tasks
from petrictl.campaign.record import OUTCOMES, Episode
from petrictl.campaign.summary import COLOURS, summarize
from petrictl.errors import InputError
from petrictl.io import read_net
from petrictl.learn.merge import merge_lesson
from petrictl.net import Net
from petrictl.render.campaign import draw_campaign_pictures
from petrictl.run.loop import Limits
from petrictl.run.mcaplog import require_libraries
from petrictl.run.session import SIM_WORLD, SessionConfig, make_session_world, resolve_world
from petrictl.run.teacher import parse_teach
from petrictl.scenario.faults import load_faults
from petrictl.scenario.scene import Scene, load_scene

__all__ = ["CampaignConfig", "CampaignResult", "draw_pictures", "plan_episodes",
           "run_campaign"]

Progress = Callable[[int, int, Mapping[str, Any]], None]


@dataclass
class CampaignConfig:
    """What a campaign runs: net and scene files, fault model file, sizes, seed, teacher.

    ``task`` names the task in the reports (default: the scene file's directory, as
    ``blocks3`` of ``nets/blocks3/scene.yaml``)."""

    net: str
    scene: str
    faults: str
    out: str
    episodes: int = 40
    rounds: int = 4
    workers: int = 1
    engine: str = "local"
    address: str | None = None
    seed: int = 0
    teach: str = "always"
    resume: bool = False
    sense: str = "camera"
    learn_from: str = "video"
    limits: Limits = field(default_factory=lambda: CampaignConfig.default_limits())
    world_factory: str = SIM_WORLD
    record: bool = False
    generalise: bool = True
    #: ``mcap``: each episode's run is also written as ``run.mcap`` (docs/formats.md, "MCAP
    #: run logs"); the JSON-lines ``run.jsonl`` stays, as reports and ``--resume`` read it.
    log_format: str = "jsonl"
    task: str | None = None

    @staticmethod
    def default_limits() -> Limits:
        """A campaign episode's bounds (the belief's confidence is the run's default). A
        correction that could not be learned does not end the episode: the person put the
        world right, and the run goes on from there (``go_on_unlearned``; it counts as
        reached after teaching, with no lesson to merge)."""
        return Limits(max_actions=12, attempts_per_error=2, max_lessons=2, wall_time=300.0,
                      go_on_unlearned=True)


@dataclass
class CampaignResult:
    """The campaign's summary (``summary.json``), its episodes (the lines of
    ``episodes.jsonl``, in order; ``records`` the same as :class:`Episode`), and whether
    it was cut short."""

    summary: dict[str, Any]
    episodes: list[dict[str, Any]]
    interrupted: bool = False
    records: list[Episode] = field(default_factory=list)


def plan_episodes(total: int, rounds: int) -> list[int]:
    """Episodes per round: ``total`` split as evenly as it goes, earlier rounds first."""
    return [total // rounds + (1 if r < total % rounds else 0) for r in range(rounds)]


#: Settings that must match when a campaign is resumed (the others may change).
_FIXED = ("net", "scene", "faults", "episodes", "rounds", "seed", "teach", "sense",
          "learn_from", "world_factory", "generalise")


def _settings(config: CampaignConfig) -> dict[str, Any]:
    return {k: getattr(config, k) for k in _FIXED} | {"limits": asdict(config.limits)}


def _merge_round(net: Net, lines: Sequence[Mapping[str, Any]], out: Path
                 ) -> tuple[Net, list[dict[str, Any]], list[tuple[Net, dict[str, Any]]]]:
    """Merge the round's lessons into ``net`` in episode order: the merged net, the merge
    records, and each merge's net with its record (the history commits every one)."""
    base, records, grafts = net, [], []
    for line in sorted(lines, key=lambda x: x["episode"]):
        if not line.get("lesson_net"):
            continue
        lesson = read_net(out / line["lesson_net"])
        net, status, detail = merge_lesson(net, base, lesson)
        records.append({"round": line["round"], "episode": line["episode"],
                        "status": status, "detail": detail})
        if status == "merged":
            grafts.append((net, records[-1]))
    return net, records, grafts


def _check_world(config: CampaignConfig, net: Net, scene: Scene) -> None:
    """Refuse a ``--world`` that cannot be loaded, or whose world does not speak the
    protocol, before any episode (InputError, exit 2; an episode would only crash). An
    outside world is made once for the check, not entered; the built-in PyBullet world is
    known to speak it and is not started for nothing."""
    spec = config.world_factory
    if spec == SIM_WORLD:
        return
    make_session_world(SessionConfig(net=net, scene=scene, sense=config.sense,
                                     learn_from=config.learn_from, world_factory=spec,
                                     generalise=config.generalise))


def _checked(config: CampaignConfig) -> CampaignConfig:
    """``config`` with its world resolved and its task named; InputError for sizes that
    cannot be a campaign or a log format whose libraries are missing."""
    # a registered world's name becomes its MODULE:FACTORY: what the workers import, and
    # what the campaign's settings record (so --resume compares like with like)
    config = replace(config, world_factory=resolve_world(config.world_factory),
                     task=config.task or Path(config.scene).resolve().parent.name)
    if config.log_format == "mcap":
        require_libraries()
    if config.episodes < 1 or config.rounds < 1 or config.rounds > config.episodes:
        raise InputError("a campaign needs episodes >= rounds >= 1")
    return config


def _rounds(config: CampaignConfig, directory: CampaignDir, base: Net, scene: Scene,
            done: dict[tuple[int, int], dict[str, Any]], progress: Progress | None
            ) -> tuple[Net, list[dict[str, Any]], list[tuple[Net, dict[str, Any]]]]:
    """Run the rounds (the lines go into ``done`` as they finish): the final net, the
    merge records and the merged nets."""
    model, policy = load_faults(config.faults), parse_teach(config.teach)
    net, merges, grafts, first = base, [], [], 0
    with make_engine(config.engine, config.workers, config.address) as engine:
        for rnd, count in enumerate(plan_episodes(config.episodes, config.rounds), start=1):
            directory.write_round_net(rnd, net)
            tasks = [t for t in episode_tasks(config, rnd, count, first, net, model,
                                              list(scene.regions), policy, directory)
                     if (rnd, t["episode"]) not in done]
            lines = engine.run(tasks)
            try:
                for line in lines:
                    directory.append(line)
                    done[(rnd, line["episode"])] = line
                    if progress is not None:
                        progress(len(done), config.episodes, line)
            finally:
                lines.close()
            net, records, merged = _merge_round(
                net, [x for x in done.values() if x["round"] == rnd], directory.path)
            merges += records
            grafts += merged
            first += count
    return net, merges, grafts


def run_campaign(config: CampaignConfig, progress: Progress | None = None) -> CampaignResult:
    """Run (or resume) the campaign of ``config``; returns its summary and episodes.

    ``progress(done, total, line)`` is called as each episode finishes. Ctrl-C ends the
    campaign with a summary of what finished (``interrupted``); finished episodes are on
    disk and ``resume`` goes on from them.
    """
    t0 = time.monotonic()
    config = _checked(config)
    base, scene = read_net(config.net), load_scene(config.scene)
    load_faults(config.faults)  # a bad fault model is refused before the directory is made
    _check_world(config, base, scene)
    parse_teach(config.teach)
    directory = CampaignDir(config.out)
    done = {(x["round"], x["episode"]): x for x in directory.open(_settings(config),
                                                                   resume=config.resume)}
    net, merges, grafts, interrupted = base, [], [], False
    try:
        net, merges, grafts = _rounds(config, directory, base, scene, done, progress)
    except KeyboardInterrupt:
        interrupted = True
        # the file is the record: a Ctrl-C between appending a line and noting it must
        # not leave a finished episode out of the summary
        done = {(x["round"], x["episode"]): x for x in directory.lines()}
    directory.write_final(config.net, base, grafts)
    lines = sorted(done.values(), key=lambda x: (x["round"], x["episode"]))
    records = [Episode.from_dict(x) for x in lines]
    summary = summarize(config, records, merges, net)
    summary["run"] = {"engine": config.engine, "workers": config.workers,
                      "seconds": round(time.monotonic() - t0, 2), "interrupted": interrupted}
    directory.write_summary(summary)
    if lines:
        draw_pictures(directory.path, summary)
    return CampaignResult(summary, lines, interrupted, records)


def draw_pictures(out: Path, summary: Mapping[str, Any]) -> list[str]:
    """The learning curve, outcomes per fault kind and lessons per round, PNG and SVG,
    in the colours of the outcomes met (:func:`petrictl.render.campaign.draw_campaign_pictures`)."""
    met = {k for r in summary["per_round"] for k in OUTCOMES if r.get(k)}
    return draw_campaign_pictures(out, summary, {k: COLOURS[k] for k in OUTCOMES
                                                 if k in met or k == "alone"})
