"""The engine on the Model Checking Contest's models, scored against the official answers.

Usage::

    python benchmarks/mcc.py [DIR] [--timeout S] [--only NAME] [--out FILE]

DIR holds ``models/<Instance>.tgz`` and ``oracle/<Instance>-<EXAM>.out`` (default
``/work/shared/mcc2023``). Every instance runs in its own process (``petrictl mcc`` once per
examination, each with ``--timeout S``, killed at S + 15 s), and every answer line is
compared with the oracle's. Prints, per examination: answered, agree, disagree, budget
(CANNOT_COMPUTE or exit 3), error (anything else: a crash, a kill) and seconds, then the
disagreements. A disagreement is a bug, except the disputed EisenbergMcGuire-PT-04
Liveness (see the sample's README), which is listed apart.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

EXAMS = {"StateSpace": "SS", "ReachabilityDeadlock": "RD", "Liveness": "L",
         "QuasiLiveness": "QL", "OneSafe": "OS", "StableMarking": "SM", "UpperBounds": "UB",
         "ReachabilityCardinality": "RC", "ReachabilityFireability": "RF"}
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


def worker(archive: str, timeout: float, exams: list[str]) -> None:
    """In a child process: load the instance once, explore once (within ``timeout``) and
    answer every examination from that exploration, printing ``@exam`` then its lines."""
    from petrictl.analysis.mcc import examine, open_instance
    from petrictl.analysis.statespace import Unbounded, explore, prefer_small_pages
    from petrictl.errors import PetrictlError

    prefer_small_pages()
    t0 = time.perf_counter()
    try:
        inst = open_instance(archive)
    except PetrictlError as exc:
        print(f"@load-error {exc}", flush=True)
        return
    try:
        ss = explore(inst.net, timeout=timeout)
    except Unbounded as u:
        ss = u
    print(f"@explored {time.perf_counter() - t0:.2f}", flush=True)
    for exam in exams:
        t1 = time.perf_counter()
        try:
            res = examine(inst, exam, timeout=timeout, explored=ss)
            lines = res.lines
        except PetrictlError as exc:
            lines = [f"ERROR {exc}"]
        print(f"@{exam} {time.perf_counter() - t1:.2f}", flush=True)
        for line in lines:
            print(line, flush=True)


def run_instance(archive: Path, timeout: float, exams: list[str]
                 ) -> tuple[int | None, dict[str, list[str]], dict[str, float], float]:
    """Run :func:`worker` in a child process (killed at ``10 * timeout + 30`` s)."""
    cmd = [sys.executable, __file__, "--worker", str(archive), "--timeout", str(timeout),
           "--exams", ",".join(exams)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=10 * timeout + 30)
        rc, out = p.returncode, p.stdout
    except subprocess.TimeoutExpired as exc:
        rc = None
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
    lines: dict[str, list[str]] = {}
    secs: dict[str, float] = {}
    explore_s = 0.0
    cur = None
    for line in out.splitlines():
        if line.startswith("@explored"):
            explore_s = float(line.split()[1])
        elif line.startswith("@") and not line.startswith("@load-error"):
            cur, s = line[1:].split()
            lines[cur], secs[cur] = [], float(s)
        elif cur is not None:
            lines[cur].append(line)
    return rc, lines, secs, explore_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default="/work/shared/mcc2023")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--only", default=None, help="instances whose name contains this")
    ap.add_argument("--exams", default=",".join(EXAMS))
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker, args.timeout, args.exams.split(","))
        return
    root = Path(args.dir)
    models = sorted((root / "models").glob("*.tgz"))
    if args.only:  # comma-separated parts of instance names
        parts = [s for s in args.only.split(",") if s]
        models = [m for m in models if any(s in m.name for s in parts)]
    exams = args.exams.split(",")
    stats = {e: dict(answered=0, agree=0, disagree=0, budget=0, error=0, seconds=0.0,
                     asked=0) for e in exams}
    bad: list[str] = []
    disputed: list[str] = []
    explore_total = 0.0
    for archive in models:
        inst = archive.name.removesuffix(".tgz")
        rc, got_lines, secs, explore_s = run_instance(archive, args.timeout, exams)
        explore_total += explore_s
        print(f"{inst}: exit {rc}, explored in {explore_s:.1f}s", flush=True)
        for exam in exams:
            oracle_file = root / "oracle" / f"{inst}-{EXAMS[exam]}.out"
            oracle = answers(oracle_file.read_text().splitlines()) if oracle_file.exists() else {}
            s = stats[exam]
            s["asked"] += max(1, len(oracle))
            if exam not in got_lines or any(x.startswith("ERROR") for x in got_lines[exam]):
                s["error"] += 1
                bad.append(f"ERROR {inst} {exam}: exit {rc} {got_lines.get(exam)}")
                continue
            s["seconds"] += secs[exam]
            for key, value in answers(got_lines[exam]).items():
                if value == "CANNOT_COMPUTE":
                    s["budget"] += 1
                    continue
                s["answered"] += 1
                want = oracle.get(key)
                if want is None:
                    continue
                if want == value:
                    s["agree"] += 1
                elif (inst, exam) in DISPUTED:
                    disputed.append(f"DISPUTED {inst} {exam} {key}: ours {value}, oracle {want}")
                else:
                    s["disagree"] += 1
                    bad.append(f"DISAGREE {inst} {exam} {key}: ours {value}, oracle {want}")
    print(f"\nexploration (shared by the examinations of an instance): {explore_total:.1f} s")
    print()
    print(f"{'examination':26} {'asked':>6} {'answered':>8} {'agree':>6} {'disagree':>8} "
          f"{'budget':>6} {'error':>5} {'seconds':>8}")
    for e, s in stats.items():
        print(f"{e:26} {s['asked']:6} {s['answered']:8} {s['agree']:6} {s['disagree']:8} "
              f"{s['budget']:6} {s['error']:5} {s['seconds']:8.1f}")
    for line in bad + disputed:
        print(line)


if __name__ == "__main__":
    main()
