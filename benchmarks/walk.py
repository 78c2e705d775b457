"""Random walks on contest models: markings visited per second (wall and CPU) by
:class:`petrictl.analysis.walk.Walks` (64 walkers, a visitor that never stops them).

Every step moves every walker, so markings visited = steps x walkers. The figure depends on
the net's size only through what a firing touches (the enabled rows are kept up to date
incrementally), so large nets such as ServersAndClients-PT-100160 (32,200 transitions)
should walk at a rate of the same order as small ones. The load average is printed beside
the figures: the machine may be shared. Usage::

    python benchmarks/walk.py                       # the default models, 5 s each
    python benchmarks/walk.py --seconds 2 Dekker-PT-015 ServersAndClients-PT-100160
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from petrictl.analysis.mcc import open_instance
from petrictl.analysis.walk import Walks

ROOT = Path(__file__).resolve().parent.parent
#: ``../shared/mcc2023`` beside the checkout (or beside the directory of worktrees).
MODELS = next((d for d in (ROOT.parent / "shared" / "mcc2023" / "models",
                           ROOT.parent.parent / "shared" / "mcc2023" / "models")
               if d.is_dir()), ROOT.parent / "shared" / "mcc2023" / "models")
DEFAULT = ["Dekker-PT-015", "Philosophers-PT-000005", "HexagonalGrid-PT-110",
           "ServersAndClients-PT-100160", "MultiCrashLeafsetExtension-PT-S32C02"]


def rate(name: str, seconds: float, walkers: int, models: Path) -> str:
    """One line: the model's size, markings visited and markings per second."""
    net = open_instance(models / f"{name}.tgz").net
    t0 = time.perf_counter()
    w = Walks(net, walkers=walkers, seed=0)
    setup = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    w.run(lambda marks: False, deadline=t0 + seconds)
    took, cpu = time.perf_counter() - t0, time.process_time() - c0
    seen = w.steps * w.k
    return (f"{name:38s} |P| {net.n_places:6,} |T| {net.n_transitions:6,} walkers {w.k:3d} "
            f"set-up {setup:4.2f} s {seen:9,} markings: {seen / took:9,.0f}/s wall, "
            f"{seen / max(cpu, 1e-9):9,.0f}/s CPU")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", default=DEFAULT, help="instance names")
    ap.add_argument("--seconds", type=float, default=5.0, help="walking time per model")
    ap.add_argument("--walkers", type=int, default=64)
    ap.add_argument("--dir", type=Path, default=MODELS, help="directory of contest .tgz")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}")
    for name in args.models:
        print(rate(name, args.seconds, args.walkers, args.dir), flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
