"""``petrictl campaign``: many random-fault episodes in rounds, with a simulated teacher."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import click

from petrictl.campaign import CampaignConfig, format_mode_table, run_campaign
from petrictl.cli.common import (
    confidence_option,
    emit_json,
    exit_with,
    json_option,
    progress_enabled,
    world_option,
)
from petrictl.cli.progress import StatusLine, bar
from petrictl.run.teacher import parse_teach

__all__ = ["campaign"]

#: Exit code when Ctrl-C cut the campaign short (its summary was still written).
EXIT_INTERRUPTED = 130


def _progress(status: StatusLine) -> Any:
    """A one-line progress bar on ``status`` (nothing when it is not on a terminal)."""
    if not status.enabled:
        return None

    def show(done: int, total: int, line: Mapping[str, Any]) -> None:
        status.show(f"{bar(done, total, 30)} {done}/{total} round {line['round']}: "
                    f"{line['verdict']}")

    return show


#: The per-round table's columns: (heading, the outcome counted).
_COLUMNS = (("alone", "alone"), ("after-teaching", "after teaching"),
            ("stopped-right", "stopped rightly"), ("stopped-wrong", "stopped wrongly"),
            ("needs-help", "needs help"), ("false-goal", "false goal"), ("failed", "failed"))


def _render(summary: Mapping[str, Any]) -> list[str]:
    """The per-round table printed at the end, then the per-failure-mode one."""
    rounds = summary["per_round"]
    # (an unjudged stop only in a world that cannot tell its truth)
    cols = [(h, k) for h, k in _COLUMNS if k != "needs help" or any(r[k] for r in rounds)]
    lines = ["round  episodes  " + "  ".join(h for h, _ in cols) + "  merged"]
    for r in rounds:
        lines.append(f"{r['round']:>5}  {r['episodes']:>8}  " +
                     "  ".join(f"{r[k]:>{len(h)}}" for h, k in cols) + f"  {r['merged']:>6}")
    run = summary["run"]
    lines.append(f"{summary['finished']}/{summary['episodes']} episodes in "
                 f"{run['seconds']:.1f} s ({run['engine']}, {run['workers']} worker(s))"
                 + ("; INTERRUPTED: --resume goes on" if run["interrupted"] else ""))
    if summary.get("by_mode"):
        lines += ["", "per failure mode (share of its episodes):",
                  *format_mode_table({summary["task"]: summary["by_mode"]})]
    return lines


@click.command()
@click.argument("net")
@click.option("--scene", "scene", required=True, help="The scene file.")
@click.option("--faults", "faults", required=True,
              help="The fault model (docs/formats.md, 'Fault models').")
@click.option("--episodes", type=click.IntRange(min=1), default=40, show_default=True,
              help="Episodes in all, split evenly over the rounds.")
@click.option("--rounds", type=click.IntRange(min=1), default=4, show_default=True,
              help="Rounds; the lessons of a round are merged before the next.")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Episodes run at once (processes, or Ray CPUs).")
@click.option("--engine", type=click.Choice(["local", "ray"]), default="local",
              show_default=True, help="A local process pool, or Ray tasks "
                                      "(pip install 'petrictl[ray]').")
@click.option("--address", default=None, help="The Ray cluster to join (default: a local "
                                              "Ray).")
@click.option("--seed", type=int, default=0, show_default=True,
              help="The campaign seed: each episode's seed comes from (seed, round, episode).")
@click.option("--teach", default="always", show_default=True,
              help="When the simulated teacher teaches: always, never, or budget:N (only "
                   "in episodes 1..N of each round).")
@click.option("--sense", type=click.Choice(["camera", "truth"]), default="camera",
              show_default=True, help="How the robot looks.")
@click.option("--generalise/--exact", default=True, show_default=True,
              help="A taught correction also covers its error state's twin across the "
                   "turned threshold (--exact: only the state the robot saw).")
@confidence_option
@world_option
@click.option("--record", is_flag=True,
              help="Film every episode: DIR/episodes/NNNN/video.mp4 from the scene camera, "
                   "10 frames per second (PyBullet world only; slower).")
@click.option("--log-format", "log_format", type=click.Choice(["jsonl", "mcap"]),
              default="jsonl", show_default=True,
              help="mcap: also write each episode's run as DIR/episodes/NNNN/run.mcap "
                   "(ROS 2 messages for Foxglove and Rerun, with the --record frames); the "
                   "run.jsonl logs stay, as reports and --resume read them.")
@click.option("--task", "task", default=None,
              help="The task's name in the reports and tables (default: the scene file's "
                   "directory, as blocks3 of nets/blocks3/scene.yaml).")
@click.option("--resume", is_flag=True,
              help="Continue the campaign in DIR: finished episodes are kept, not redone.")
@click.option("-o", "--out", "out", required=True, type=click.Path(file_okay=False),
              help="The campaign directory.")
@json_option
def campaign(net: str, scene: str, faults: str, episodes: int, rounds: int, workers: int,
             engine: str, address: str | None, seed: int, teach: str, sense: str,
             generalise: bool, confidence: float, world: str, record: bool, log_format: str,
             task: str | None, resume: bool, out: str, as_json: bool) -> None:
    """Run NET over many episodes with random faults drawn from --faults, in rounds.

    Each round runs its episodes in parallel against the current net; an unknown state
    is shown to the simulated teacher, who demonstrates a correction on camera, and the
    round's lessons are merged (each through the recovery check) before the next round.
    Each episode is judged against the world's ground truth (goal reached alone or after
    teaching, stopped for help rightly or wrongly, goal said falsely) and counted under
    the failure modes of its faults; the tables per round and per mode are printed.
    DIR gets episodes.jsonl (one line per finished episode), each episode's perturbation
    file (replay with `petrictl run --perturb DIR/episodes/NNNN/perturb.yaml --seed S`)
    and run log, the final net with its history, summary.json and the pictures
    (curve, faults, modes, lessons: .png and .svg). `petrictl report DIR` writes
    its HTML page. Exit 0 when it ran to the end, 2 for bad input, 130 after Ctrl-C (the
    summary of what finished is written; --resume goes on).

    \b
    Examples:
      petrictl campaign nets/blocks3/net.yaml --scene nets/blocks3/scene.yaml \\
          --faults nets/blocks3/faults.yaml --episodes 40 --rounds 4 --workers 2 \\
          -o /tmp/campaign --json
      petrictl campaign nets/blocks3/net.yaml --scene nets/blocks3/scene.yaml \\
          --faults nets/blocks3/faults.yaml --episodes 40 --rounds 4 -o /tmp/campaign --resume
    """
    parse_teach(teach)
    config = CampaignConfig(net=net, scene=scene, faults=faults, out=out, episodes=episodes,
                            rounds=rounds, workers=workers, engine=engine, address=address,
                            seed=seed, teach=teach, resume=resume, sense=sense,
                            generalise=generalise, world_factory=world, record=record,
                            log_format=log_format, task=task,
                            limits=replace(CampaignConfig.default_limits(),
                                           confidence=confidence))
    status = StatusLine(enabled=progress_enabled())
    try:
        result = run_campaign(config, progress=_progress(status))
    finally:
        status.clear()
    if as_json:
        emit_json({"summary": result.summary, "episodes": result.episodes})
    else:
        for line in _render(result.summary):
            click.echo(line)
    if result.interrupted:
        exit_with(EXIT_INTERRUPTED)
