"""Benchmark of the planner (issue 4): prints figures; asserts nothing but its target.

1. End to end through the CLI (a fresh ``python -m petrictl plan`` process each time) on
   Kanban-PT-00004 (454,475 reachable markings): from the initial marking to the deep
   partial target ``--cover Pout1=4`` and to the unreachable ``--cover Pout1=5``.
   Seconds (median of ``--repeat`` runs), explored markings and the child's peak memory.
   Target: each under 5 s, and the reachable one explores less than the whole graph.
2. In-process: the same searches with the library call alone, with the NumPy layers and
   (for the reachable target) with the plain-Python engine forced, to show what the
   NumPy layers buy.
3. Replanning on the paper's net (blocks3), the executor's case: median time of one
   ``plan()`` call from each known error marking, with the plain-Python fast path and
   with the NumPy engine forced, to show why small searches stay in Python.

Run: ``python benchmarks/plan.py [--repeat 3]``. Exit status 1 when the target is missed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
KANBAN = ROOT / "tests" / "data" / "Kanban-PT-02000.pnml"
BLOCKS = ROOT / "nets" / "blocks3" / "net.yaml"
REACHABLE_K4 = 454_475
TARGET_SECONDS = 5.0


def kanban_file(n: int, directory: Path) -> Path:
    """Write Kanban-PT-0000N (the 2000-token places set to ``n``) and return its path."""
    from petrictl.io import read_net, write_net

    net = read_net(KANBAN)
    m = net.initial.copy()
    m[m == 2000] = n
    path = directory / f"Kanban-PT-{n:05d}.pnml"
    write_net(net.with_marking("initial", m), path)
    return path


def run_cli(args: list[str]) -> tuple[float, int, dict, int]:
    """Run ``petrictl plan ARGS --json`` in a child; seconds, exit code, JSON, peak KiB.

    The child is reaped with ``os.wait4`` so its own peak resident memory is known; its
    output goes to a temporary file, so no pipe can fill up while we wait.
    """
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "petrictl", "plan", *args, "--json"],
                                stdout=out, stderr=err, cwd=ROOT)
        _pid, status, usage = os.wait4(proc.pid, 0)
        seconds = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read()
    return seconds, proc.returncode, json.loads(text or b"{}"), usage.ru_maxrss


def median_time(fn, repeat: int) -> float:
    """Median seconds of ``repeat`` calls of ``fn``."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="CLI runs per case (median)")
    ap.add_argument("--calls", type=int, default=5000, help="replanning calls per marking")
    args = ap.parse_args()

    from petrictl import plan as plan_mod
    from petrictl.errors import NoPath
    from petrictl.io import read_net

    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        k4 = kanban_file(4, Path(tmp))
        print(f"== end to end: petrictl plan Kanban-PT-00004 (CLI, median of {args.repeat})")
        print(f"{'target':<14} {'exit':>4} {'seconds':>8} {'explored':>9} {'length':>6} "
              f"{'peak MiB':>8}")
        for cover in ("Pout1=4", "Pout1=5"):
            runs = [run_cli([str(k4), "--cover", cover]) for _ in range(args.repeat)]
            secs = statistics.median(r[0] for r in runs)
            code, data, peak = runs[-1][1], runs[-1][2], max(r[3] for r in runs)
            explored = data.get("explored")
            length = len(data["paths"][0]) if data.get("paths") else "-"
            print(f"--cover {cover:<6} {code:>4} {secs:>8.2f} {explored:>9} {length:>6} "
                  f"{peak / 1024:>8.0f}")
            if secs >= TARGET_SECONDS:
                ok = False
            if cover == "Pout1=4" and not (code == 0 and explored < REACHABLE_K4):
                ok = False
            if cover == "Pout1=5" and not (code == 1 and explored == REACHABLE_K4):
                ok = False

        print("\n== in process: plan() on Kanban-PT-00004")
        net = read_net(k4)
        for cover, layer, label in ((4, plan_mod.NUMPY_LAYER, "numpy layers"),
                                    (4, 10**12, "plain Python"),
                                    (5, plan_mod.NUMPY_LAYER, "numpy layers")):
            saved = plan_mod.NUMPY_LAYER
            plan_mod.NUMPY_LAYER = layer
            try:
                t0 = time.perf_counter()
                try:
                    r = plan_mod.plan(net, net.initial, cover={"Pout1": cover})
                    what = f"{r.length} actions, explored {r.explored}, seen {r.seen}"
                except NoPath as exc:
                    what = f"no path, explored {exc.explored}"
                secs = time.perf_counter() - t0
            finally:
                plan_mod.NUMPY_LAYER = saved
            print(f"--cover Pout1={cover}  {label:<13} {secs:>7.3f} s  {what}")

        print("\n== in process: plan(by='cost') on Kanban-PT-00004, the first transition "
              "costing 2")
        first = dataclasses.replace(net.transitions[0], cost=2.0)
        costly = dataclasses.replace(net, transitions=(first, *net.transitions[1:]))
        for cover in (4, 5):
            t0 = time.perf_counter()
            try:
                r = plan_mod.plan(costly, costly.initial, cover={"Pout1": cover}, by="cost")
                what = f"{r.length} actions, cost {r.cost:g}, explored {r.explored} ({r.method})"
            except NoPath as exc:
                what = f"no path, explored {exc.explored}"
            print(f"--cover Pout1={cover}  {'by cost':<13} {time.perf_counter() - t0:>7.3f} s  "
                  f"{what}")

    print(f"\n== replanning on blocks3 (median of {args.calls} calls, microseconds)")
    net = read_net(BLOCKS)
    print(f"{'from':<5} {'plan':<10} {'python':>8} {'numpy':>8} {'python --all':>13}")
    worst = 0.0
    for name in ("mu1", "mu2", "mu3", "mu4", "mu5"):
        m = net.marking(name)
        plan_mod.plan(net, m)  # warm the per-net cache, as the executor does
        py = _per_call(lambda m=m: plan_mod.plan(net, m), args.calls)
        allp = _per_call(lambda m=m: plan_mod.plan(net, m, all_paths=True), args.calls)
        saved = plan_mod.NUMPY_LAYER
        plan_mod.NUMPY_LAYER = 0
        try:
            nx = _per_call(lambda m=m: plan_mod.plan(net, m), args.calls // 5)
        finally:
            plan_mod.NUMPY_LAYER = saved
        worst = max(worst, py, allp)
        path = " ".join(plan_mod.plan(net, m).path) or "(empty)"
        print(f"{name:<5} {path:<10} {py * 1e6:>8.1f} {nx * 1e6:>8.1f} {allp * 1e6:>13.1f}")
    if worst >= 1e-3:
        ok = False
    print(f"\ntarget (each Kanban case < {TARGET_SECONDS:g} s end to end, the reachable one "
          f"exploring less than the graph; replanning < 1 ms): {'met' if ok else 'MISSED'}")
    return 0 if ok else 1


def _per_call(fn, calls: int) -> float:
    """Median over 5 batches of the mean time of one call."""
    batch = max(1, calls // 5)
    return statistics.median(median_time(fn, 1) if batch == 1 else
                             _batch(fn, batch) for _ in range(5))


def _batch(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


if __name__ == "__main__":
    sys.exit(main())
