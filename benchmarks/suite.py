"""The task suite end to end: per task, record → learn → check → campaign, and one table.

For every task directory given (default: nets/blocks3, nets/blocks4 and every
nets/suite/*/ present; each laid out as nets/blocks3 is: ``scene.yaml``, ``demos/``,
``faults.yaml``), as a new user would with the command line:

1. ``petrictl record`` each task demonstration (a script of ``demos/`` without ``setup``:
   it starts where the scene does; the others are corrections), with the task's seed, and
   with depth where the scene has a container (a bowl, a tray): what stands in a tray is
   partly hidden by its walls, and RGB alone cannot tell a box behind another in it from
   one on it (as tests/e2e/test_suite_tasks.py records them);
2. ``petrictl learn`` the task net from those videos;
3. ``petrictl check`` it (task soundness); an unsound net is said, with the check's
   words, and its campaign is not run;
4. ``petrictl campaign``'s :func:`~petrictl.campaign.run_campaign` on the learned net with
   the task's fault model (``--episodes`` in ``--rounds``, the simulated teacher).

Each task's seed comes from ``--seed`` and the task's name (printed). At the end one table:
per task and per failure mode of the episodes' faults, the share of the episodes that
reached the goal alone, after teaching, stopped for help rightly, wrongly, and said goal
falsely (the world's ground truth judging; "other": gave up or crashed); and per task the
goal-alone share per round. The campaign directories are kept under ``--out`` (default: a
temporary directory), one per task: ``petrictl report OUT`` draws the suite's page with
the per-task curves. ``--world fake`` runs the tests' symbolic world on each task's own
``net.yaml`` (no recording or learning: the machinery's check). Usage::

    python benchmarks/suite.py --episodes 8 --rounds 2 nets/blocks3 nets/blocks4
    python benchmarks/suite.py --episodes 40 --rounds 4 --workers 2 --out /tmp/suite
    python benchmarks/suite.py --world fake --episodes 24 --rounds 3
    python benchmarks/suite.py --episodes 8 --rounds 2 nets/blocks3 nets/blocks4 \\
        --results benchmarks/results/suite-8x2.txt
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))  # _results, also when loaded from a test

from _results import add_option, recorded  # noqa: E402

from petrictl.campaign import CampaignConfig, format_mode_table, run_campaign  # noqa: E402
from petrictl.errors import PetrictlError  # noqa: E402
from petrictl.scenario.scene import load_scene  # noqa: E402
from petrictl.scenario.script import load_script  # noqa: E402

WORLDS = {"sim": "petrictl.run.session:sim_world", "fake": "tests.fakeworld:campaign_world"}


def default_tasks() -> list[Path]:
    """nets/blocks3, nets/blocks4 and every task directory under nets/suite/."""
    suite = sorted(d for d in (ROOT / "nets" / "suite").glob("*/") if (d / "scene.yaml").is_file())
    return [ROOT / "nets" / "blocks3", ROOT / "nets" / "blocks4", *suite]


def task_seed(seed: int, name: str) -> int:
    """The task's seed: from the suite's seed and the task's name alone."""
    return (seed * 1_000_003 + zlib.crc32(name.encode("utf-8"))) % 2**31


def task_demos(task: Path) -> list[Path]:
    """The task's demonstrations: the scripts of ``demos/`` that start where the scene
    does (no ``setup``)."""
    return [p for p in sorted((task / "demos").glob("*.yaml")) if not load_script(p).setup]


def record_options(task: Path) -> list[str]:
    """The options a task's demonstrations are recorded with: ``--depth`` where its scene
    has a container (RGB alone reads a box behind another in a tray as one on it)."""
    scene = load_scene(task / "scene.yaml")
    return ["--depth"] if any(o.container for o in scene.objects) else []


def petrictl(*args: str) -> subprocess.CompletedProcess[str]:
    """``petrictl ARGS`` from this tree, its output captured."""
    return subprocess.run([sys.executable, "-m", "petrictl", *args], cwd=ROOT, text=True,
                          capture_output=True, check=False,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def learn_task(task: Path, work: Path, seed: int) -> tuple[Path | None, str]:
    """Record the task's demonstrations, learn its net, check it: ``(net, what happened)``,
    the net None when a step failed (the words say which and why)."""
    scene = str(task / "scene.yaml")
    recs, t0 = [], time.monotonic()
    demos = task_demos(task)
    if not demos:
        return None, "no task demonstration (a demos/*.yaml without setup)"
    depth = record_options(task)
    for demo in demos:
        out = work / f"rec-{demo.stem}"
        done = petrictl("record", "--scene", scene, "--script", str(demo), "-o", str(out),
                        "--seed", str(seed), *depth)
        if done.returncode != 0:
            return None, f"record {demo.name} failed: {done.stderr.strip()[-300:]}"
        recs.append(str(out))
    t1 = time.monotonic()
    net = work / "net.yaml"
    done = petrictl("learn", *recs, "--scene", scene, "-o", str(net))
    if done.returncode != 0:
        words = (done.stderr.strip() or done.stdout.strip())[-300:]  # an unsound net: stdout
        return None, f"learn failed: {words}"
    t2 = time.monotonic()
    done = petrictl("check", str(net))
    if done.returncode != 0:
        words = (done.stdout + done.stderr).strip().splitlines()
        return None, "check: not sound: " + " / ".join(words[:4])
    return net, (f"recorded {len(recs)} demonstration(s) in {t1 - t0:.0f} s, learned in "
                 f"{t2 - t1:.0f} s, check sound in {time.monotonic() - t2:.0f} s")


def run_task(task: Path, args: argparse.Namespace, out: Path) -> dict[str, Any] | None:
    """One task's steps and campaign; its summary (None when it could not run)."""
    name, seed = task.name, task_seed(args.seed, task.name)
    print(f"\n== {name}: seed {seed}", flush=True)
    work = out / f"{name}-work"
    work.mkdir(parents=True, exist_ok=True)
    if args.world == "fake":
        net, said = task / "net.yaml", "the task's own net.yaml (--world fake: not learned)"
    else:
        net, said = learn_task(task, work, seed)
    print(f"   {said}", flush=True)
    if net is None:
        return None
    try:
        result = run_campaign(CampaignConfig(
            net=str(net), scene=str(task / "scene.yaml"), faults=str(task / "faults.yaml"),
            out=str(out / name), episodes=args.episodes, rounds=args.rounds,
            workers=args.workers, seed=seed, world_factory=WORLDS[args.world],
            sense=args.sense, task=name))
    except PetrictlError as exc:  # a task's bad file is said, and the suite goes on
        print(f"   campaign: not run: {exc}", flush=True)
        return None
    summary = result.summary
    print(f"   campaign: {summary['finished']} episodes in {summary['run']['seconds']:.0f} s; "
          f"final net {summary['places']} places, {summary['transitions']} transitions",
          flush=True)
    return summary


def curves(summaries: dict[str, dict[str, Any]]) -> list[str]:
    """Per task, the goal-alone share of each round, and the last round's share that
    reached the goal alone or after teaching."""
    lines = ["goal reached alone, per round (last round: alone or after teaching):"]
    for name, s in summaries.items():
        rounds = [r for r in s["per_round"] if r["episodes"]]
        shares = "  ".join(f"r{r['round']} {100 * (r['alone_rate'] or 0):.0f}%" for r in rounds)
        last = rounds[-1]
        done = (last["alone"] + last["after teaching"]) / last["episodes"]
        lines.append(f"  {name}: {shares}  (last round {100 * done:.0f}%)")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tasks", nargs="*", type=Path, help="task directories (default: all)")
    ap.add_argument("--episodes", type=int, default=40, help="episodes per task")
    ap.add_argument("--rounds", type=int, default=4, help="rounds per task")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0, help="the suite's seed")
    ap.add_argument("--world", choices=sorted(WORLDS), default="sim")
    ap.add_argument("--sense", choices=["camera", "truth"], default="camera")
    ap.add_argument("--out", type=Path, default=None,
                    help="keep the campaign directories here (default: a temporary one)")
    add_option(ap)
    args = ap.parse_args(argv)
    tasks = args.tasks or default_tasks()
    with recorded(args.results), tempfile.TemporaryDirectory(prefix="petrictl-suite-") as tmp:
        out = args.out or Path(tmp)
        print(f"suite: {len(tasks)} task(s), {args.episodes} episodes in {args.rounds} "
              f"round(s) each, world {args.world}, sense {args.sense}, "
              f"{args.workers} worker(s), seed {args.seed}")
        summaries = {t.name: s for t in tasks if (s := run_task(t, args, out)) is not None}
        print("\nper task and failure mode (share of the mode's episodes):")
        for line in format_mode_table({n: s["by_mode"] for n, s in summaries.items()}):
            print(line)
        print()
        for line in curves(summaries):
            print(line)
        if args.out is not None:
            print(f"\npetrictl report {out}   # the suite's page")
        if len(summaries) < len(tasks):
            print(f"{len(tasks) - len(summaries)} task(s) could not run (see above)")
            return 1
        false_goals = sum(r["false goal"] for s in summaries.values() for r in s["per_round"])
        print(f"episodes that said goal where the truth denies it: {false_goals}")
        return 1 if false_goals else 0


if __name__ == "__main__":
    sys.exit(main())
