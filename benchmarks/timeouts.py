"""Do the budgets hold? Every analysis command with ``--timeout T`` on contest models, in a
subprocess (loading included), its wall time against ``T`` + the allowed slack.

Issue 13 asks that every command given ``--timeout 20`` ends within 25 s on every model of the
sample. That is a wall-clock figure on a shared machine, so it is measured here and printed,
never asserted in a test. The models are the contest instances carried in ``tests/data/mcc``
(two of them with tens of thousands of places and transitions) and, when ``../shared/mcc2023``
is beside the checkout, ``--shared N`` more drawn from it with a fixed seed. Usage::

    python benchmarks/timeouts.py                     # --timeout 20, slack 5 s
    python benchmarks/timeouts.py --timeout 10 --slack 3 --shared 0 --commands reach,live

Prints one line per (model, command): wall seconds, exit code, within or over; then the count
over. Exit 0 when every run ended within the slack with an exit code of the contract (0, 1, 3)
and no traceback, else 1.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CARRIED = sorted((ROOT / "tests" / "data" / "mcc").glob("*.tgz"))
#: ``../shared/mcc2023`` beside the checkout (or beside the directory of worktrees).
SHARED = next((d for d in (ROOT.parent / "shared" / "mcc2023" / "models",
                           ROOT.parent.parent / "shared" / "mcc2023" / "models")
               if d.is_dir()), ROOT.parent / "shared" / "mcc2023" / "models")
COMMANDS = {
    "reach": ["reach", "{net}"],
    "bound": ["bound", "{net}"],
    "live": ["live", "{net}"],
    "check": ["check", "{net}"],
    "query": ["query", "{net}", "AG !deadlock"],
    "plan": ["plan", "{net}", "--cover", "{place}=1"],
    "mcc": ["mcc", "{dir}", "--examination", "ReachabilityDeadlock"],
}


def sample(shared: int) -> list[Path]:
    """The carried models, and ``shared`` drawn from the shared sample (fixed seed)."""
    models = list(CARRIED)
    if shared and SHARED.is_dir():
        names = {p.name for p in models}
        pool = sorted(p for p in SHARED.glob("*.tgz") if p.name not in names)
        models += random.Random(13).sample(pool, min(shared, len(pool)))
    return models


def last_place(pnml: Path) -> str:
    """The id of the model's last place (a cover target for ``plan``), read from the text."""
    text = pnml.read_text(encoding="utf-8", errors="replace")
    at = text.rindex("<place ")
    start = text.index('id="', at) + 4
    return text[start:text.index('"', start)]


def run_one(inst: Path, command: str, timeout: float) -> tuple[float, int, bool]:
    """Wall seconds, exit code and whether a traceback was printed, for one command."""
    net = inst / "model.pnml"
    args = [a.format(net=net, dir=inst, place=last_place(net) if command == "plan" else "")
            for a in COMMANDS[command]]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "petrictl", *args, "--timeout", str(timeout)],
                          capture_output=True, text=True, env=env, timeout=10 * timeout + 60,
                          check=False)
    return time.monotonic() - t0, proc.returncode, "Traceback" in proc.stderr


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--slack", type=float, default=5.0)
    ap.add_argument("--shared", type=int, default=2, help="Models drawn from ../shared/mcc2023.")
    ap.add_argument("--commands", default=",".join(COMMANDS))
    ap.add_argument("--model", action="append", default=[],
                    help="only these instances (names of the sample's archives)")
    args = ap.parse_args(argv)
    commands = [c for c in args.commands.split(",") if c]
    bad = 0
    models = [m for m in sample(args.shared)
              if not args.model or m.name.removesuffix(".tgz") in args.model]
    print(f"load average {os.getloadavg()[0]:.2f}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for tgz in models:
            with tarfile.open(tgz) as tar:
                tar.extractall(tmp, filter="data")
            inst = Path(tmp) / tgz.name.removesuffix(".tgz")
            for command in commands:
                wall, code, trace = run_one(inst, command, args.timeout)
                ok = wall <= args.timeout + args.slack and code in (0, 1, 3) and not trace
                bad += not ok
                print(f"{inst.name:45s} {command:6s} {wall:6.1f} s  exit {code}"
                      f"{'  traceback' if trace else ''}  {'within' if ok else 'OVER'}",
                      flush=True)
    print(f"{bad} run(s) over {args.timeout:g} + {args.slack:g} s or off the contract; "
          f"load average {os.getloadavg()[0]:.2f}")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
