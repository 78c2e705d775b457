"""Soak test of the executor: many runs in the simulated world with random perturbations.

Each episode draws, from the seed, up to three perturbations of the paper's task: the
person moves a random block to a random region of the scene (before the run or after a
random action), the robot puts its block down offset and turned (a misplacement), or a
grasp slips. The robot runs with the camera and ``--on-unknown stop``. An episode ends in
one of:

* ``goal``: the goal was reached (the camera's marking covers the goal, and so does the
  ground truth's);
* ``unknown``: "needs help" on a *genuinely* unknown state: the simulator's ground truth,
  abstracted the same way, finds exactly the objects the camera named in states the net
  does not know;
* ``failed``: anything else (gave up, a perception error, a crash), with its reason.

Every episode's run log is written to ``--out`` (default: a temporary directory), so each
failure is explained there. Usage::

    python benchmarks/soak.py --episodes 50 --seed 1
    python benchmarks/soak.py --episodes 5 --json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from petrictl.fsutil import atomic_write  # noqa: E402
from petrictl.io import read_net  # noqa: E402
from petrictl.net import Net  # noqa: E402
from petrictl.run.log import RunLog, library_versions  # noqa: E402
from petrictl.run.loop import (  # noqa: E402
    GOAL_REACHED,
    NEEDS_HELP,
    Limits,
    Observation,
    RunResult,
    covers,
    execute,
    observe_marking,
)
from petrictl.scenario.perturbation import perturbations_from_data  # noqa: E402
from petrictl.scenario.scene import load_scene  # noqa: E402

NET = ROOT / "nets" / "blocks3" / "net.yaml"
SCENE = ROOT / "nets" / "blocks3" / "scene.yaml"


def draw_perturbations(rng: np.random.Generator, objects: Sequence[str],
                       regions: Sequence[str]) -> list[dict[str, Any]]:
    """Up to three random perturbations of the blocks task (see the module text)."""
    out: list[dict[str, Any]] = []
    for _ in range(int(rng.integers(0, 4))):
        kind = rng.choice(["move", "move", "misplace", "slip"])
        action = int(rng.integers(1, 4))
        if kind == "move":
            move = {"object": str(rng.choice(objects)), "to": str(rng.choice(regions))}
            when = "before" if rng.random() < 0.2 else "after"
            entry: dict[str, Any] = {"when": when, "move": [move]}
            if when == "after":
                entry["action"] = action
        elif kind == "misplace":
            entry = {"when": "during", "action": action,
                     "misplace": {"offset": [round(float(rng.uniform(-0.03, 0.03)), 3),
                                             round(float(rng.uniform(-0.03, 0.03)), 3)],
                                  "yaw": round(float(rng.uniform(0.0, 25.0)), 1)}}
        else:
            entry = {"when": "during", "action": action, "slip": True}
        out.append(entry)
    return out


def without_pose(obs: Observation, net: Net) -> Observation:
    """``obs`` with every ``pose`` quality dropped: what the camera can see of a cube,
    whose yaw it does not measure (its faces repeat every quarter turn)."""
    return observe_marking(net, {o: None if s is None else replace(s, attrs=())
                                 for o, s in obs.states.items()})


def classify(result: RunResult, truth: Observation) -> tuple[str, str]:
    """The episode's outcome (goal, unknown, failed) and its reason, judged against the
    ground truth ``truth`` of the world at the end of the run.

    A goal counts when ground truth covers it; when it does so only with the blocks'
    ``pose`` qualities dropped (a block turned more than the abstraction's threshold,
    which the camera cannot see on a cube) it still counts, and the reason says so.
    """
    if result.verdict == GOAL_REACHED:
        goal = result.net.goal
        if goal is not None and truth.marking is not None and covers(truth.marking, goal):
            return "goal", result.reason
        plain = without_pose(truth, result.net)
        if goal is not None and plain.marking is not None and covers(plain.marking, goal):
            return "goal", (f"{result.reason} (ground truth: {truth.describe_unknown()}, "
                            f"a turn the camera does not see on a cube)")
        return "failed", (f"{result.reason} (but ground truth is not at the goal: a "
                          f"perception error)")
    final = result.final
    if result.verdict != NEEDS_HELP or final is None or not final.unknown:
        return "failed", result.reason
    if truth.known:
        return "failed", (f"{result.reason} (but ground truth is a known marking: a "
                          f"perception error)")
    seen, real = sorted(final.unknown), sorted(truth.unknown)
    if seen != real:
        return "failed", (f"{result.reason} (the camera named {', '.join(seen)} unknown, "
                          f"ground truth {', '.join(real)}: a perception error)")
    return "unknown", result.reason


def episode(k: int, seed: int, out: Path, sense: str) -> dict[str, Any]:
    """One run; returns its outcome, reason, seconds and perturbations."""
    from petrictl.run.simworld import SimWorld

    net = read_net(NET)
    scene = load_scene(SCENE)
    rng = np.random.default_rng([seed, k])
    items = draw_perturbations(rng, scene.object_names, tuple(scene.regions))
    log = RunLog(out / f"episode-{k:03d}.jsonl")
    t0 = time.monotonic()
    row: dict[str, Any] = {"episode": k, "perturbations": items}
    try:
        plan = perturbations_from_data({"perturbations": items})
        with SimWorld(scene, sense=sense, seed=seed * 1000 + k) as world:
            result = execute(net, world, perturbations=plan, on_unknown=None,
                             limits=Limits(max_actions=15, attempts_per_error=2, wall_time=120),
                             listener=log,
                             start={"seed": seed * 1000 + k, "versions": library_versions(),
                                    "options": {"soak": True, "sense": sense,
                                                "perturbations": items}})
            # the same abstraction, hysteresis included, on the true poses
            truth = observe_marking(net, world.truth(
                previous=None if result.final is None else result.final.states))
        log.flush()
        outcome, reason = classify(result, truth)
        row.update(outcome=outcome, verdict=result.verdict, reason=reason,
                   actions=result.actions, unknown=sorted(truth.unknown),
                   unused_perturbations=result.unused_perturbations)
    except Exception as exc:  # a crash is a failure, explained, and the soak goes on
        row.update(outcome="failed", verdict="crash",
                   reason=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
        log.write({"event": "verdict", "reached_goal": False, "verdict": "crash",
                   "reason": row["reason"], "actions": [], "seconds": None, "errors": None,
                   "learned": None, "unused_perturbations": [],
                   "traceback": row["traceback"]})
    row["seconds"] = round(time.monotonic() - t0, 3)
    row["log"] = str(log.path)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sense", choices=["camera", "truth"], default="camera")
    ap.add_argument("--out", default=None, help="Directory for the run logs.")
    ap.add_argument("--json", action="store_true", help="Print every episode as JSON.")
    args = ap.parse_args(argv)
    out = Path(args.out or tempfile.mkdtemp(prefix="petrictl-soak-"))
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    t0 = time.monotonic()
    for k in range(args.episodes):
        row = episode(k, args.seed, out, args.sense)
        rows.append(row)
        print(f"episode {k:3d}: {row['outcome']:8s} {row['seconds']:6.1f} s  "
              f"{row.get('verdict')}: {row.get('reason')}", file=sys.stderr)
    counts = {o: sum(r["outcome"] == o for r in rows) for o in ("goal", "unknown", "failed")}
    turned = sum(r["outcome"] == "goal" and "does not see" in r["reason"] for r in rows)
    secs = np.array([r["seconds"] for r in rows]) if rows else np.zeros(1)
    ok = counts["goal"] + counts["unknown"]
    summary = {"episodes": len(rows), "seed": args.seed, "sense": args.sense, **counts,
               "goal_with_a_turned_cube": turned,
               "ok_fraction": round(ok / max(1, len(rows)), 3),
               "seconds_per_run": {"mean": round(float(secs.mean()), 2),
                                   "median": round(float(np.median(secs)), 2),
                                   "max": round(float(secs.max()), 2)},
               "total_seconds": round(time.monotonic() - t0, 1), "logs": str(out)}
    atomic_write(out / "soak.json", json.dumps({"summary": summary, "episodes": rows},
                                               indent=2) + "\n")
    if args.json:
        print(json.dumps({"summary": summary, "episodes": rows}, indent=2))
    else:
        print(f"episodes {summary['episodes']}: reached the goal {counts['goal']}, "
              f"needs help on a genuinely unknown state {counts['unknown']}, "
              f"failed otherwise {counts['failed']} "
              f"({100 * summary['ok_fraction']:.0f}% goal or genuine unknown); "
              f"{turned} of the goals with a cube turned past the abstraction's threshold, "
              f"which the camera does not see")
        s = summary["seconds_per_run"]
        print(f"seconds per run: mean {s['mean']}, median {s['median']}, max {s['max']}; "
              f"total {summary['total_seconds']} s; logs in {out}")
        for r in rows:
            if r["outcome"] == "failed":
                print(f"  failed episode {r['episode']}: {r['reason']} ({r['log']})")
    return 0 if summary["ok_fraction"] >= 0.9 else 1


if __name__ == "__main__":
    raise SystemExit(main())
