"""Issue 13's acceptance on budgets: every analysis command given ``--timeout 20`` ends within
25 s on contest models, large ones included, with an exit code of the contract and no
traceback.

This is a bound on a budget, not a speed figure: each command runs in a subprocess (loading
included) and the wall clock is allowed five seconds past the timeout. The models are the
three contest instances carried in ``tests/data/mcc`` (two of them with tens of thousands of
places and transitions) and, when ``../shared/mcc2023`` is there, two more drawn from it with
a fixed seed.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import tarfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CARRIED = sorted((ROOT / "tests" / "data" / "mcc").glob("*.tgz"))
SHARED = ROOT.parent.parent / "shared" / "mcc2023" / "models"
if not SHARED.is_dir():
    SHARED = Path("/work/shared/mcc2023/models")
TIMEOUT = 20
WALL = 25.0


def _sample() -> list[Path]:
    """The carried models, and two drawn from the shared sample (fixed seed) if present."""
    models = list(CARRIED)
    if SHARED.is_dir():
        names = {p.name for p in models}
        pool = sorted(p for p in SHARED.glob("*.tgz") if p.name not in names)
        models += random.Random(13).sample(pool, min(2, len(pool)))
    return models


MODELS = _sample()
COMMANDS = {
    "reach": ["reach", "{net}"],
    "bound": ["bound", "{net}"],
    "live": ["live", "{net}"],
    "check": ["check", "{net}"],
    "query": ["query", "{net}", "AG !deadlock"],
    "plan": ["plan", "{net}", "--cover", "{place}=1"],
    "mcc": ["mcc", "{dir}", "--examination", "ReachabilityDeadlock"],
}


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Each model's instance directory, unpacked once."""
    out = {}
    base = tmp_path_factory.mktemp("mcc")
    for tgz in MODELS:
        with tarfile.open(tgz) as tar:
            tar.extractall(base, filter="data")
        out[tgz.name] = base / tgz.name.removesuffix(".tgz")
    return out


def _last_place(pnml: Path) -> str:
    """The id of the model's last place (a cover target for ``plan``), read from the text."""
    text = pnml.read_text(encoding="utf-8", errors="replace")
    at = text.rindex("<place ")
    start = text.index('id="', at) + 4
    return text[start:text.index('"', start)]


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("model", [m.name for m in MODELS])
def test_timeout_20_ends_within_25_seconds(model: str, command: str,
                                           unpacked: dict[str, Path]) -> None:
    inst = unpacked[model]
    net = inst / "model.pnml"
    args = [a.format(net=net, dir=inst, place=_last_place(net) if command == "plan" else "")
            for a in COMMANDS[command]]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "petrictl", *args, "--timeout", str(TIMEOUT)],
                          capture_output=True, text=True, env=env, timeout=120, check=False)
    wall = time.monotonic() - t0
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert proc.returncode in (0, 1, 3), (proc.returncode, proc.stderr[-500:])
    assert wall < WALL, f"{command} on {model} took {wall:.1f} s with --timeout {TIMEOUT}"
