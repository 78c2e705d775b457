"""Calibration of the robot's belief: how often a marking believed with probability p is the truth.

Runs the soak (``benchmarks/soak.py``: the same episodes, world seeds and referee) and takes,
from every look of every episode, the belief's likeliest markings (up to three) with their
probabilities, each judged against the ground truth's marking (a look whose truth is no
marking of the net makes every believed marking wrong). It prints the soak's own figures,
then a reliability table — per bin of believed probability: the markings in it, their mean
probability and how often they were the truth — and the Brier score (the mean of
``(p - right)^2`` over those markings; 0 is perfect). A calibrated belief has, in each bin,
an observed frequency near the bin's mean probability. Usage::

    python benchmarks/belief.py --episodes 40 --seed 1 --noise realistic --workers 1
    python benchmarks/belief.py --episodes 40 --seed 1 --noise realistic \\
        --results benchmarks/results/belief.txt
    python benchmarks/belief.py --soak /tmp/soak-a/soak.json --soak /tmp/soak-b/soak.json

``--soak FILE`` (repeatable) runs nothing: it pools the looks of soaks already run (their
``soak.json``, written in the soak's log directory) into one table, so the calibration of
many episodes costs no second run; each file's commit is not known to it, so say which
code made them.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import tempfile
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

from _results import add_option, recorded  # noqa: E402

#: Bin edges of the reliability table (finer near 1, where most beliefs are).
EDGES = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99, 1.0000001)
#: A bin with at least this many markings must be within TOLERANCE of its mean probability.
MIN_BIN, TOLERANCE = 20, 0.1


def _soak() -> Any:
    """benchmarks/soak.py, imported by its name (its episodes' processes import it so)."""
    import soak

    return soak


def pairs(rows: Iterable[dict[str, Any]]) -> list[tuple[float, bool]]:
    """(believed probability, whether that marking was the truth) of every look's markings."""
    return [(float(m["p"]), bool(m["right"])) for r in rows for look in r.get("looks", [])
            for m in look.get("belief", [])]


def reliability(items: Sequence[tuple[float, bool]]) -> list[dict[str, Any]]:
    """Per bin of :data:`EDGES`: its range, count, mean probability, observed frequency."""
    out = []
    for lo, hi in itertools.pairwise(EDGES):
        inside = [(p, r) for p, r in items if lo <= p < hi]
        n = len(inside)
        out.append({"lo": lo, "hi": min(hi, 1.0), "n": n,
                    "mean": sum(p for p, _ in inside) / n if n else None,
                    "observed": sum(r for _, r in inside) / n if n else None})
    return out


def brier(items: Sequence[tuple[float, bool]]) -> float | None:
    """The mean squared difference between probability and outcome (None: no items)."""
    return sum((p - float(r)) ** 2 for p, r in items) / len(items) if items else None


def render(table: Sequence[dict[str, Any]], score: float | None, n: int) -> list[str]:
    """The reliability table and the Brier score, one line each."""
    lines = [f"believed markings judged: {n} (up to 3 per look)",
             "bin            markings  mean p  observed  within 0.1"]
    for b in table:
        if not b["n"]:
            lines.append(f"[{b['lo']:.2f}, {b['hi']:.2f})  {0:8d}       -         -  -")
            continue
        ok = abs(b["mean"] - b["observed"]) <= TOLERANCE
        verdict = ("yes" if ok else "NO") if b["n"] >= MIN_BIN else f"(fewer than {MIN_BIN})"
        lines.append(f"[{b['lo']:.2f}, {b['hi']:.2f})  {b['n']:8d}  {b['mean']:6.3f}  "
                     f"{b['observed']:8.3f}  {verdict}")
    lines.append("Brier score: " + ("n/a" if score is None else f"{score:.4f}"))
    return lines


def main(argv: list[str] | None = None) -> int:
    """Run the soak, print its figures, the reliability table and the Brier score; exit 1
    when a bin of at least :data:`MIN_BIN` markings is off by more than the tolerance, or
    the soak itself fails."""
    soak = _soak()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--noise", choices=["clean", "realistic"], default="realistic")
    ap.add_argument("--confidence", type=float, default=soak.DEFAULT_CONFIDENCE)
    ap.add_argument("--out", default=None, help="Directory for the soak's run logs.")
    ap.add_argument("--soak", action="append", default=[], metavar="FILE",
                    help="Pool the looks of soaks already run (their soak.json); runs none.")
    add_option(ap)
    args = ap.parse_args(argv)
    with recorded(args.results, None if argv is None else ["benchmarks/belief.py", *argv]):
        return _run(soak, args)


def _pooled(soak: Any, files: Sequence[str]) -> int:
    """The table of the looks of soaks already run (``soak.json`` files): each file's own
    figures in a line, then the reliability table and the Brier score of all their looks."""
    import json

    rows: list[dict[str, Any]] = []
    for name in files:
        try:
            data = json.loads(Path(name).read_text())
            summary, episodes = data["summary"], data["episodes"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"belief.py: error: {name}: not a soak.json ({exc})", file=sys.stderr)
            return 2
        c = summary["outcomes"]
        print(f"{name}: {summary['episodes']} episodes, seed {summary['seed']}, noise "
              f"{summary['noise']}, confidence {summary['confidence']:g}; goal {c['goal']}, "
              f"wrong goal {c['wrong-goal']}, stopped wrongly {c['stopped-wrong']}, looks "
              f"{summary['looks']['total']}")
        rows += episodes
    items = pairs(rows)
    table = reliability(items)
    print("\n".join(render(table, brier(items), len(items))))
    off = [b for b in table if b["n"] >= MIN_BIN and abs(b["mean"] - b["observed"]) > TOLERANCE]
    return 0 if not off else 1


def _run(soak: Any, args: argparse.Namespace) -> int:
    if args.soak:
        return _pooled(soak, args.soak)
    ns = argparse.Namespace(episodes=args.episodes, seed=args.seed, workers=args.workers,
                            only=[], sense="camera", noise=args.noise, learned=None,
                            hang_after=300.0, confidence=args.confidence)
    out = Path(args.out or tempfile.mkdtemp(prefix="petrictl-belief-"))
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    rows = soak.run_all(ns, out)
    summary = soak.summarise(rows, ns, time.monotonic() - t0)
    print(soak.render(summary, rows, out))
    items = pairs(rows)
    table = reliability(items)
    print("\n".join(render(table, brier(items), len(items))))
    off = [b for b in table if b["n"] >= MIN_BIN and abs(b["mean"] - b["observed"]) > TOLERANCE]
    return 0 if soak.passed(summary) and not off else 1


if __name__ == "__main__":
    raise SystemExit(main())
