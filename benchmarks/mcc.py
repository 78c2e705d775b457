"""The engine on the Model Checking Contest's models, scored against the official answers.

Usage::

    python benchmarks/mcc.py [DIR] [--timeout S] [--jobs N] [--only NAME] [--exams A,B]
                             [--reduce | --compare] [--no-symbolic] [--out FILE]
                             [--results FILE]

DIR holds ``models/<Instance>.tgz`` and ``oracle/<Instance>-<EXAM>.out`` (default
``/work/shared/mcc2023``). Every instance runs in its own process (``--jobs`` of them at
once): it loads the instance and answers all the examinations together with
:func:`petrictl.analysis.mcc.examine_all` within ``--timeout S`` seconds counted from the
process's start (loading included, the shared phases counting for every examination: an
answer printed was found within S seconds); the process is killed at S + 30 s. Every
answer line is compared with the oracle's. Prints, per examination: asked (the oracle's
answers), answered, agree, disagree, budget (CANNOT_COMPUTE), error (anything else: a
crash, a kill) and seconds (summed over instances: when the examination's last answer was
settled), the overall answered share, how many answers each technique settled (the
``TECHNIQUES`` words), then the disagreements. A disagreement is a bug, except the
disputed EisenbergMcGuire-PT-04 Liveness (see the sample's README), listed apart.

The structural reductions (:mod:`petrictl.analysis.reduce`) run first with ``--reduce``
(off by default, as in ``petrictl mcc``, where ``--reduce`` turns them on: docs/query.md
has the measurements); ``--compare`` runs every instance twice, reductions
off then on, and prints both tables, the answered share of each, and the median factor by which the
reductions shrink the instances' nets (places + transitions before / after).
``--no-symbolic`` turns the portfolio's decision-diagram phase off (what it adds is the
difference). ``--results FILE`` writes the report with the commit, machine and load
(benchmarks/_results.py).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from _results import add_option, recorded

EXAMS = {"StateSpace": "SS", "ReachabilityDeadlock": "RD", "Liveness": "L",
         "QuasiLiveness": "QL", "OneSafe": "OS", "StableMarking": "SM", "UpperBounds": "UB",
         "ReachabilityCardinality": "RC", "ReachabilityFireability": "RF",
         "CTLCardinality": "CTLC", "CTLFireability": "CTLF", "LTLCardinality": "LTLC",
         "LTLFireability": "LTLF"}
DISPUTED = {("EisenbergMcGuire-PT-04", "Liveness")}


def answers(lines: list[str]) -> dict[str, str]:
    """``{key: value}`` from answer lines: FORMULA id value / STATE_SPACE what n."""
    out = {}
    for line in lines:
        w = line.split()
        if len(w) >= 3 and w[0] in ("FORMULA", "STATE_SPACE"):
            out[w[1]] = w[2]
        elif len(w) == 2 and w[0] == "STATE_SPACE":
            out["STATES"] = w[1]
    return out


def worker(archive: str, timeout: float, exams: list[str], reduced: bool = False,
           symbolic: bool = True) -> None:
    """In a child process: load the instance and answer every examination together,
    within ``timeout`` seconds from now (``symbolic``: with the portfolio's decision-diagram
    phase), printing ``@size before after`` (places + transitions, reduced or not), then
    ``@exam seconds`` and its lines."""
    from petrictl.analysis import portfolio
    from petrictl.analysis.mcc import examine_all, open_instance
    from petrictl.analysis.statespace import prefer_small_pages
    from petrictl.errors import PetrictlError

    prefer_small_pages()
    portfolio.USE_SYMBOLIC = symbolic
    t0 = time.perf_counter()
    try:
        inst = open_instance(archive, deadline=time.monotonic() + timeout)
        loaded = time.perf_counter() - t0
        res = examine_all(inst, exams, timeout=max(0.0, timeout - loaded), reduced=reduced)
    except PetrictlError as exc:
        print(f"@load-error {exc}", flush=True)
        return
    print(f"@loaded {loaded:.2f}", flush=True)
    print("@size " + " ".join(f"{e}:{res[e].size[0]}:{res[e].size[1]}" for e in exams),
          flush=True)
    for exam in exams:
        print(f"@{exam} {loaded + res[exam].seconds:.2f}", flush=True)
        for line in res[exam].lines:
            print(line, flush=True)


def run_instance(archive: Path, timeout: float, exams: list[str], reduced: bool = False,
                 symbolic: bool = True
                 ) -> tuple[int | None, dict[str, list[str]], dict[str, float], float]:
    """Run :func:`worker` in a child process (killed at ``timeout + 30`` s): its exit
    code, lines and seconds per examination (and ``@size``: the net's size before and
    after the reductions), and its wall time."""
    cmd = [sys.executable, __file__, "--worker", str(archive), "--timeout", str(timeout),
           "--exams", ",".join(exams), *(["--reduce"] if reduced else []),
           *([] if symbolic else ["--no-symbolic"])]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout + 30)
        rc, out = p.returncode, p.stdout
    except subprocess.TimeoutExpired as exc:
        rc = None
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
    lines: dict[str, list[str]] = {}
    secs: dict[str, float] = {}
    cur = None
    for line in out.splitlines():
        if line.startswith("@loaded") or line.startswith("@load-error"):
            continue
        if line.startswith("@size"):
            lines["@size"] = line.split()[1:]
            continue
        if line.startswith("@"):
            cur, s = line[1:].split()
            lines[cur], secs[cur] = [], float(s)
        elif cur is not None:
            lines[cur].append(line)
    return rc, lines, secs, time.perf_counter() - t0


def techniques(line: str) -> list[str]:
    """The words after TECHNIQUES in an answer line."""
    w = line.split()
    return w[w.index("TECHNIQUES") + 1:] if "TECHNIQUES" in w else []


class Score:
    """The table: per examination counts, techniques, disagreements."""

    def __init__(self, root: Path, exams: list[str]):
        self.root = root
        self.stats = {e: dict(asked=0, answered=0, agree=0, disagree=0, budget=0, error=0,
                              seconds=0.0) for e in exams}
        self.techs: Counter[str] = Counter()
        self.bad: list[str] = []
        self.disputed: list[str] = []

    def add(self, inst: str, rc: int | None, got_lines: dict[str, list[str]],
            secs: dict[str, float]) -> None:
        for exam, s in self.stats.items():
            oracle_file = self.root / "oracle" / f"{inst}-{EXAMS[exam]}.out"
            oracle = answers(oracle_file.read_text().splitlines()) if oracle_file.exists() else {}
            s["asked"] += max(1, len(oracle))
            if exam not in got_lines:
                s["error"] += max(1, len(oracle))
                self.bad.append(f"ERROR {inst} {exam}: exit {rc}")
                continue
            s["seconds"] += secs[exam]
            for line in got_lines[exam]:
                self._one(inst, exam, s, oracle, line)

    def _one(self, inst: str, exam: str, s: dict, oracle: dict[str, str], line: str) -> None:
        got = answers([line])
        if not got:
            return
        ((key, value),) = got.items()
        if value == "CANNOT_COMPUTE":
            s["budget"] += max(1, len(oracle)) if exam == "StateSpace" else 1
            return
        s["answered"] += 1
        want = oracle.get(key)
        if want is None:
            return
        if want == value:
            s["agree"] += 1
            self.techs.update(techniques(line))
        elif (inst, exam) in DISPUTED:
            self.disputed.append(f"DISPUTED {inst} {exam} {key}: ours {value}, oracle {want}")
        else:
            s["disagree"] += 1
            self.bad.append(f"DISAGREE {inst} {exam} {key}: ours {value}, oracle {want}")

    def table(self) -> list[str]:
        out = [f"{'examination':26} {'asked':>6} {'answered':>8} {'agree':>6} "
               f"{'disagree':>8} {'budget':>6} {'error':>5} {'seconds':>8}"]
        tot = Counter()
        for e, s in self.stats.items():
            out.append(f"{e:26} {s['asked']:6} {s['answered']:8} {s['agree']:6} "
                       f"{s['disagree']:8} {s['budget']:6} {s['error']:5} {s['seconds']:8.1f}")
            tot.update({k: v for k, v in s.items() if k != "seconds"})
        share = 100.0 * (tot["agree"] + tot["disagree"]) / max(1, tot["asked"])
        out.append(f"{'total':26} {tot['asked']:6} {tot['answered']:8} {tot['agree']:6} "
                   f"{tot['disagree']:8} {tot['budget']:6} {tot['error']:5}")
        out.append(f"answered where the oracle has an answer: {tot['agree'] + tot['disagree']}"
                   f" of {tot['asked']} ({share:.1f}%)")
        out.append("answers agreeing with the oracle, by technique (a line may name two): "
                   + ", ".join(f"{k} {v}" for k, v in self.techs.most_common()))
        return out + self.bad + self.disputed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default="/work/shared/mcc2023")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--jobs", type=int, default=1, help="instances run at once")
    ap.add_argument("--only", default=None, help="instances whose name contains this")
    ap.add_argument("--exams", default=",".join(EXAMS))
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--reduce", action="store_true",
                      help="structural reductions before the portfolio (off by default, as "
                           "in petrictl mcc: they cost the global examinations time)")
    mode.add_argument("--compare", action="store_true",
                      help="every instance without then with the reductions: both tables, "
                           "both answered shares and the median shrink factor")
    ap.add_argument("--no-symbolic", action="store_true",
                    help="without the portfolio's decision-diagram phase")
    ap.add_argument("--out", default=None, help="also write the report to this file")
    add_option(ap)
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker, args.timeout, args.exams.split(","), args.reduce,
               not args.no_symbolic)
        return
    with recorded(args.results):
        report = run(args)
    if args.out:
        Path(args.out).write_text("\n".join(report) + "\n")


def run(args: argparse.Namespace) -> list[str]:
    """Score every instance (twice with ``--compare``); print and return the report."""
    root = Path(args.dir)
    models = sorted((root / "models").glob("*.tgz"))
    if args.only:  # comma-separated parts of instance names
        parts = [s for s in args.only.split(",") if s]
        models = [m for m in models if any(s in m.name for s in parts)]
    exams = args.exams.split(",")
    modes = [False, True] if args.compare else [args.reduce]
    flags = (" --compare" if args.compare else " --reduce" if args.reduce else "") \
        + (" --no-symbolic" if args.no_symbolic else "")
    report: list[str] = [f"python benchmarks/mcc.py {root} --timeout {args.timeout:g} "
                         f"--jobs {args.jobs} --exams {args.exams}{flags}: {len(models)} "
                         f"instances; load average at the start {_load()}"]
    print(report[0], flush=True)
    tables, shares = [], []
    factors: dict[str, list[float]] = {}
    for reduced in modes:
        score = Score(root, exams)
        t0 = time.perf_counter()
        word = "reductions on" if reduced else "reductions off"
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            runs = pool.map(lambda a, r=reduced: (a, *run_instance(
                a, args.timeout, exams, r, not args.no_symbolic)), models)
            for archive, rc, got_lines, secs, wall in runs:
                inst = archive.name.removesuffix(".tgz")
                score.add(inst, rc, got_lines, secs)
                what = ""
                if reduced and got_lines.get("@size"):
                    what = _sizes(got_lines["@size"], factors)
                line = f"{word}: {inst}: exit {rc}, {wall:.1f} s{what}, load {_load()}"
                report.append(line)
                print(line, flush=True)
        table = score.table()
        shares.append(table[len(exams) + 2])
        tables += ["", f"{word}: wall time {time.perf_counter() - t0:.0f} s; load average "
                   f"at the end {_load()}", "", *table]
    report += tables
    summary = [""] + [f"{'reductions on' if r else 'reductions off'}: {s}"
                      for r, s in zip(modes, shares, strict=True)]
    if factors:
        summary += _shrink(factors)
    report += summary
    print("\n".join(tables + summary))
    return report


def _sizes(words: list[str], factors: dict[str, list[float]]) -> str:
    """Record each examination's shrink factor (from ``exam:before:after`` words); the
    distinct reduced sizes as text."""
    after: dict[int, list[str]] = {}
    before = 0
    for w in words:
        exam, b, a = w.split(":")
        before = int(b)
        factors.setdefault(exam, []).append(int(b) / max(1, int(a)))
        after.setdefault(int(a), []).append(EXAMS.get(exam, exam))
    return f", {before} places+transitions, reduced " + ", ".join(
        f"{a} ({' '.join(es)})" for a, es in sorted(after.items()))


def _shrink(factors: dict[str, list[float]]) -> list[str]:
    """The median shrink factor per examination and over every (instance, examination)."""
    every = [f for fs in factors.values() for f in fs]
    out = [f"reductions shrink the nets (places+transitions before / after) by a median "
           f"factor of {statistics.median(every):.2f} over every instance and examination "
           f"(mean {statistics.mean(every):.2f}, largest {max(every):.2f}; "
           f"{sum(f > 1 for f in every)} of {len(every)} reduced); per examination:"]
    out += [f"  {e:26} median {statistics.median(fs):.2f}, mean {statistics.mean(fs):.2f}, "
            f"{sum(f > 1 for f in fs)} of {len(fs)} reduced" for e, fs in factors.items()]
    return out


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


if __name__ == "__main__":
    main()
