"""Campaign throughput: episodes per second with 1 and 2 workers, local pool and Ray.

Runs the same small campaign (nets/blocks3, its fault model, one round unless
``--rounds``) once per (engine, workers) and prints episodes/s and the speed-up of 2
workers over 1. One round is the heaviest case: every unknown error of it is taught
(filmed, perceived, checked); with ``--rounds 4`` (the acceptance campaign's shape) the
later rounds meet errors the first round's lessons made known. ``--world
sim`` (default) is the PyBullet world with the camera and the simulated teacher;
``--world fake`` is the symbolic world of the tests (the campaign machinery's own cost).
Usage::

    python benchmarks/campaign.py --episodes 6
    python benchmarks/campaign.py --episodes 40 --rounds 4 --workers 2
    python benchmarks/campaign.py --world fake --episodes 200 --engines local ray
    python benchmarks/campaign.py --episodes 40 --repeat 3

The machine is shared, and its speed drifts (by a third within minutes on the 2-core
machine this was written on): compare figures of one run. ``--repeat R`` measures every
(engine, workers) R times, interleaved (1 worker, 2 workers, 1 worker, ...; repetition r
runs the campaign of seed ``--seed + r`` in every configuration, so each pair runs the same
episodes), and prints the speed-up of the sums (all episodes over all seconds) and of each
repetition, so a drift of the machine's speed weighs on both worker counts alike.
Each measurement runs in a process of its own, started for it.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from petrictl.campaign import CampaignConfig, run_campaign  # noqa: E402

WORLDS = {"sim": "petrictl.run.session:sim_world", "fake": "tests.fakeworld:campaign_world"}


def _cpu() -> float:
    """CPU seconds of this process and of its reaped children (the local pool's workers,
    once the campaign has shut its pool down; Ray's workers are not children)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _cpu_ticks() -> tuple[int, int]:
    """(all, stolen) CPU ticks of the machine so far (/proc/stat; (0, 0) elsewhere): on
    a virtual machine the hypervisor's *steal* is time the guest's CPUs were not given."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return sum(fields[:8]), fields[7] if len(fields) > 7 else 0


def measure(engine: str, workers: int, args: argparse.Namespace, base: Path,
            rep: int = 0) -> dict:
    """One campaign's wall time and rate, the load around it, and (local pool) its CPU
    seconds per episode; ``steady_per_hour`` is the rate from the episodes' own times
    (``workers`` x 3600 / mean seconds of an episode): without the campaign's start-up
    (spawning the workers, their imports) and its end (the pictures); ``episode_cpu`` the
    mean CPU seconds of an episode in its worker (the figure the load disturbs least)."""
    out = base / f"{engine}-{workers}-{rep}"
    config = CampaignConfig(
        net=str(ROOT / "nets/blocks3/net.yaml"), scene=str(ROOT / "nets/blocks3/scene.yaml"),
        faults=str(args.faults), out=str(out), episodes=args.episodes,
        rounds=args.rounds, workers=workers, engine=engine, seed=args.seed + rep,
        sense=args.sense,
        world_factory=WORLDS[args.world])
    load0, cpu0, ticks0 = os.getloadavg()[0], _cpu(), _cpu_ticks()
    t0 = time.monotonic()
    res = run_campaign(config)
    seconds = time.monotonic() - t0
    n = len(res.episodes)
    mean = sum(e["seconds"] for e in res.episodes) / max(1, n)
    cpu_mean = sum(e.get("cpu_seconds", 0.0) for e in res.episodes) / max(1, n)
    ticks = [b - a for a, b in zip(ticks0, _cpu_ticks(), strict=True)]
    return {"engine": engine, "workers": workers, "rep": rep, "episodes": n,
            "seconds": round(seconds, 2), "episodes_per_s": round(n / seconds, 4),
            "episodes_per_hour": round(3600 * n / seconds),
            "mean_episode_seconds": round(mean, 2),
            "steady_per_hour": round(workers * 3600 / mean) if mean else None,
            "episode_cpu": round(cpu_mean, 2),
            "cpu_per_episode": round((_cpu() - cpu0) / max(1, n), 2)
            if engine == "local" else None,
            "load": [round(load0, 1), round(os.getloadavg()[0], 1)],
            "steal": round(ticks[1] / ticks[0], 3) if ticks[0] else None,
            "verdicts": [e["verdict"] for e in res.episodes]}


def _fresh(engine: str, workers: int, rep: int, tmp: str) -> dict:
    """:func:`measure` in a new process, with this run's arguments: every configuration
    pays its own start-up (the simulator's clients, the first frames), as the campaign of
    a ``petrictl campaign`` command does, rather than the one measured first paying it for
    those after it."""
    argv = [a for a in sys.argv[1:] if a != "--json"]
    proc = subprocess.run([sys.executable, __file__, *argv, "--one", engine, str(workers),
                           str(rep), tmp], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        raise SystemExit(f"the measurement of {engine} with {workers} worker(s) failed")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def speedups(rows: list[dict], engine: str) -> tuple[float, list[float]]:
    """2 workers over 1 on ``engine``: the ratio of the summed rates (all episodes over
    all seconds of each worker count) and each repetition's."""
    def rate(w: int, rep: int | None = None) -> float:
        sel = [r for r in rows if r["engine"] == engine and r["workers"] == w
               and (rep is None or r["rep"] == rep)]
        return sum(r["episodes"] for r in sel) / sum(r["seconds"] for r in sel)
    reps = sorted({r["rep"] for r in rows})
    return rate(2) / rate(1), [rate(2, k) / rate(1, k) for k in reps]


def _print(args: argparse.Namespace, rows: list[dict], load: float) -> None:
    print(f"campaign benchmark: world {args.world}, {args.episodes} episodes in "
          f"{args.rounds} round(s), {args.repeat} repetition(s), "
          f"{os.cpu_count()} CPUs, load {load:.1f}")
    for r in rows:
        steal = "" if r["steal"] is None else f", steal {100 * r['steal']:.0f} %"
        cpu = f"; CPU s an episode: {r['episode_cpu']:.2f} in the episode" + (
            "" if r["cpu_per_episode"] is None else
            f", {r['cpu_per_episode']:.2f} with start-up and pictures")
        rep = f" (seed {args.seed + r['rep']})" if args.repeat > 1 else ""
        print(f"  {r['engine']:5} {r['workers']} worker(s){rep}: {r['episodes_per_s']:.3f} "
              f"episodes/s ({r['episodes_per_hour']} per hour, {r['seconds']:.1f} s; "
              f"episodes {r['mean_episode_seconds']:.2f} s each: {r['steady_per_hour']} per "
              f"hour without start-up and pictures{cpu}; load {r['load'][0]}-{r['load'][1]}"
              f"{steal})")
    for engine in args.engines:
        two = [r for r in rows if r["engine"] == engine and r["workers"] == 2]
        if two and args.repeat > 1:
            n, secs = sum(r["episodes"] for r in two), sum(r["seconds"] for r in two)
            print(f"  {engine}: 2 workers, all repetitions: {3600 * n / secs:.0f} episodes "
                  f"per hour ({n} in {secs:.1f} s)")
        if len(args.workers) == 2:
            total, each = speedups(rows, engine)
            per = "" if args.repeat == 1 else (
                f" (each repetition: {', '.join(f'{x:.2f}x' for x in each)}; median "
                f"{statistics.median(each):.2f}x)")
            print(f"  {engine}: 2 workers are {total:.2f}x 1 worker{per}")
    if len(args.engines) > 1:
        same = all(len({tuple(r["verdicts"]) for r in rows if r["rep"] == k}) == 1
                   for k in range(args.repeat))
        print(f"  the same verdicts per episode on every engine and worker count: {same}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=6)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2], choices=[1, 2],
                    help="The worker counts to measure (the ratio needs both).")
    ap.add_argument("--repeat", type=int, default=1,
                    help="Measure every configuration this many times, interleaved.")
    ap.add_argument("--world", choices=sorted(WORLDS), default="sim")
    ap.add_argument("--sense", choices=["camera", "truth"], default="camera")
    ap.add_argument("--engines", nargs="+", default=["local"], choices=["local", "ray"])
    ap.add_argument("--faults", default=str(ROOT / "nets/blocks3/faults.yaml"),
                    help="The fault model (give an older one to compare like with like).")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--one", nargs=4, metavar=("ENGINE", "WORKERS", "REP", "DIR"),
                    help=argparse.SUPPRESS)  # one measurement, in the process _fresh starts
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error("--repeat must be at least 1")
    if args.one:
        engine, workers, rep, tmp = args.one
        print(json.dumps(measure(engine, int(workers), args, Path(tmp), int(rep))))
        return 0
    rows = []
    with tempfile.TemporaryDirectory(prefix="petrictl-campaign-bench-") as tmp:
        for rep in range(args.repeat):
            for engine in args.engines:
                for workers in args.workers:
                    rows.append(_fresh(engine, workers, rep, tmp))
    load = os.getloadavg()[0]
    if args.json:
        print(json.dumps({"rows": rows, "load": load, "cpus": os.cpu_count()}, indent=2))
        return 0
    _print(args, rows, load)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
