"""``petrictl mcc`` on contest instances carried in tests/data/mcc: the answers agree with
the official ones; budgets end every command on time (slow: the two large nets)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from petrictl.analysis.mcc import EXAMINATIONS, examine, open_instance
from petrictl.cli.main import cli
from petrictl.net import Arcs

DATA = Path(__file__).resolve().parents[1] / "data" / "mcc"
CODES = {"StateSpace": "SS", "ReachabilityDeadlock": "RD", "Liveness": "L",
         "QuasiLiveness": "QL", "OneSafe": "OS", "StableMarking": "SM", "UpperBounds": "UB",
         "ReachabilityCardinality": "RC", "ReachabilityFireability": "RF",
         "CTLCardinality": "CTLC", "CTLFireability": "CTLF", "LTLCardinality": "LTLC",
         "LTLFireability": "LTLF"}
TEMPORAL = ("CTLCardinality", "CTLFireability", "LTLCardinality", "LTLFireability")


def _answers(lines: list[str]) -> dict[str, str]:
    return {w[1]: w[2] for w in (line.split() for line in lines)
            if len(w) >= 3 and w[0] in ("FORMULA", "STATE_SPACE")}


@pytest.mark.parametrize("exam", EXAMINATIONS)
def test_philosophers_agrees_with_the_oracle(exam: str) -> None:
    inst = open_instance(DATA / "Philosophers-PT-000005.tgz")
    got = _answers(examine(inst, exam, timeout=60).lines)
    oracle = _answers((DATA / "oracle" / f"Philosophers-PT-000005-{CODES[exam]}.out")
                      .read_text().splitlines())
    assert got and got == oracle


def test_cli_prints_contest_lines_and_refuses_unknown_exams() -> None:
    r = CliRunner()
    res = r.invoke(cli, ["mcc", str(DATA / "Philosophers-PT-000005.tgz"),
                         "--examination", "StateSpace"])
    assert res.exit_code == 0
    assert res.output.splitlines()[0] == "STATE_SPACE STATES 243 TECHNIQUES EXPLICIT"
    res = r.invoke(cli, ["mcc", str(DATA / "Philosophers-PT-000005.tgz"),
                         "--examination", "CTLStarFireability"])
    assert res.exit_code == 2 and "unknown examination" in res.output


def _temporal_agree(archive: str) -> None:
    """All four temporal examinations of a small instance, answered together: every
    formula answered, each answer the official one."""
    from petrictl.analysis.mcc import examine_all

    inst = open_instance(DATA / archive)
    res = examine_all(inst, TEMPORAL, timeout=120)
    for exam in TEMPORAL:
        got = _answers(res[exam].lines)
        name = archive.removesuffix(".tgz")
        oracle = _answers((DATA / "oracle" / f"{name}-{CODES[exam]}.out")
                          .read_text().splitlines())
        assert got == oracle, (exam, {k: (v, oracle.get(k)) for k, v in got.items()
                                      if oracle.get(k) != v})


@pytest.mark.parametrize("archive", ["Angiogenesis-PT-01.tgz", "NQueens-PT-05.tgz"])
def test_temporal_examinations_agree_on_deadlocking_nets(archive: str) -> None:
    """Two nets with deadlocks, where the contest's deadlock convention decides answers
    (EX false and AX true at a deadlock, LTL's deadlock repeating forever)."""
    _temporal_agree(archive)


@pytest.mark.slow
@pytest.mark.parametrize("archive", ["ShieldRVs-PT-001A.tgz", "ResAllocation-PT-R005C002.tgz",
                                     "Sudoku-PT-AN01.tgz"])
def test_temporal_examinations_agree_on_more_nets(archive: str) -> None:
    _temporal_agree(archive)


def test_sparse_enabling_matches_dense() -> None:
    """Arcs.all_le_rows against the dense definition on a random matrix."""
    rng = np.random.default_rng(7)
    dense = rng.integers(0, 3, size=(40, 25)) * (rng.random((40, 25)) < 0.2)
    entries = {(int(r), int(c)): int(dense[r, c]) for r, c in zip(*np.nonzero(dense),
                                                                   strict=True)}
    arcs = Arcs.from_entries(entries, 40, 25)
    marks = rng.integers(0, 3, size=(30, 25)).astype(np.int8)
    want = np.all(marks[:, None, :] >= dense[None, :, :], axis=2)
    assert np.array_equal(arcs.all_le_rows(marks), want)
    assert np.array_equal(arcs.dense(), dense)


@pytest.mark.slow
@pytest.mark.parametrize("archive", ["ServersAndClients-PT-100160.tgz",
                                     "MultiCrashLeafsetExtension-PT-S32C02.tgz"])
@pytest.mark.parametrize("exam", ["StateSpace", "Liveness", "ReachabilityFireability"])
def test_timeout_holds_on_large_nets(archive: str, exam: str) -> None:
    """With --timeout 20 every command ends with a verdict, no traceback: exit 0 with every
    line answered, or exit 3 with the lines left open saying CANNOT_COMPUTE.

    The wall-clock figure (ends within 25 s) is measured by benchmarks/timeouts.py, not
    asserted here: a shared machine's load would make such an assertion flaky. The
    subprocess's own limit only keeps a hang from stalling the suite."""
    p = subprocess.run([sys.executable, "-m", "petrictl", "mcc", str(DATA / archive),
                        "--examination", exam, "--timeout", "20"],
                       capture_output=True, text=True, timeout=300)
    assert "Traceback" not in p.stderr
    open_lines = "CANNOT_COMPUTE" in p.stdout
    assert p.returncode == (3 if open_lines else 0), (p.returncode, p.stdout, p.stderr)
    assert p.stdout.strip(), "no answer line at all"
