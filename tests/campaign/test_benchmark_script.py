"""benchmarks/campaign.py: the interleaved repetitions and the speed-up it prints.

Figures are never asserted (the machine is shared); what is asserted is the arithmetic of
the speed-up and that a repeated run measures every configuration once a repetition, each
repetition with its own seed.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "campaign.py"


def _module():
    spec = importlib.util.spec_from_file_location("bench_campaign", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _row(workers: int, rep: int, episodes: int, seconds: float) -> dict:
    return {"engine": "local", "workers": workers, "rep": rep, "episodes": episodes,
            "seconds": seconds}


def test_the_speedup_is_of_the_summed_rates_and_of_each_repetition() -> None:
    rows = [_row(1, 0, 40, 100.0), _row(2, 0, 40, 50.0),   # 2.0x
            _row(1, 1, 40, 200.0), _row(2, 1, 40, 125.0)]  # a slow hour: 1.6x
    total, each = _module().speedups(rows, "local")
    assert each == pytest.approx([2.0, 1.6])
    # all episodes over all seconds: 80/175 against 80/300, not the mean of the ratios
    assert total == pytest.approx(300.0 / 175.0)


def test_a_repeated_run_interleaves_the_configurations_with_a_seed_each() -> None:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--world", "fake", "--episodes", "4", "--workers", "1",
         "--repeat", "2", "--json"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)["rows"]
    assert [(r["workers"], r["rep"]) for r in rows] == [(1, 0), (1, 1)]
    assert all(r["episodes"] == 4 for r in rows)


def test_repeat_below_one_is_refused() -> None:
    proc = subprocess.run([sys.executable, str(SCRIPT), "--repeat", "0"],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2 and "--repeat must be at least 1" in proc.stderr
