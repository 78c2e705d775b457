"""The box-fit memo's A/B: the same campaign episodes with it and without it, in one process.

Each episode of a small blocks3 campaign (one round) runs twice in this process, once with
perception's remembered fits (``Perceiver._fit``) and once solving every fit
(``Perceiver._solve_fit``), in alternating order so that both see the same load; prints the
CPU seconds of each and whether its ``episodes.jsonl`` line is the same both ways. Usage::

    python benchmarks/fit_memo_ab.py --episodes 8
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from petrictl import campaign  # noqa: E402
from petrictl.campaign.directory import CampaignDir  # noqa: E402
from petrictl.io import read_net  # noqa: E402
from petrictl.learn.perception import Perceiver  # noqa: E402
from petrictl.run.teacher import parse_teach  # noqa: E402
from petrictl.scenario.faults import load_faults  # noqa: E402
from petrictl.scenario.scene import load_scene  # noqa: E402

TIMES = ("seconds", "cpu_seconds")


def _run(task: dict[str, Any], out: Path, memo: bool) -> dict[str, Any]:
    """The episode's line, run with (or without) the fit memo in its own directory."""
    edir = out / f"{task['index']:04d}-{'memo' if memo else 'plain'}"
    edir.mkdir(parents=True, exist_ok=True)
    remembered = Perceiver._fit
    if not memo:
        Perceiver._fit = Perceiver._solve_fit  # type: ignore[method-assign]
    try:
        return campaign.run_episode(dict(task, dir=str(edir)))
    finally:
        Perceiver._fit = remembered  # type: ignore[method-assign]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="petrictl-fit-memo-") as tmp:
        out = Path(tmp)
        config = campaign.CampaignConfig(
            net=str(ROOT / "nets/blocks3/net.yaml"), scene=str(ROOT / "nets/blocks3/scene.yaml"),
            faults=str(ROOT / "nets/blocks3/faults.yaml"), out=tmp, episodes=args.episodes,
            rounds=1, seed=args.seed)
        tasks = campaign.episode_tasks(config, 1, args.episodes, 0, read_net(config.net),
                                       load_faults(config.faults),
                                       list(load_scene(config.scene).regions),
                                       parse_teach("always"), CampaignDir(tmp))
        _run(tasks[0], out / "warm", True)  # imports and per-process caches, not counted
        total = {True: 0.0, False: 0.0}
        same_all = True
        for k, task in enumerate(tasks):
            lines = {}
            for memo in ((True, False) if k % 2 == 0 else (False, True)):
                lines[memo] = _run(task, out, memo)
                total[memo] += lines[memo]["cpu_seconds"]
            same = ({a: b for a, b in lines[True].items() if a not in TIMES}
                    == {a: b for a, b in lines[False].items() if a not in TIMES})
            same_all = same_all and same
            print(f"{task['index']} {lines[True]['verdict']:12} memo "
                  f"{lines[True]['cpu_seconds']:.2f} plain {lines[False]['cpu_seconds']:.2f} "
                  f"same line {same}", flush=True)
    print(f"total CPU s: memo {total[True]:.2f}, plain {total[False]:.2f} "
          f"({100 * (1 - total[True] / total[False]):.1f}% less); every line the same: "
          f"{same_all}; load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
