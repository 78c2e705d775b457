"""The Model Checking Contest's examinations, answered as the contest states them.

:func:`examine` answers one examination on one instance and returns the contest's own
answer lines (``STATE_SPACE STATES n TECHNIQUES ...``, ``FORMULA id TRUE|FALSE ...``,
``FORMULA id n ...``), so the output compares directly with the official answers. An
instance is a ``model.pnml``, the directory holding it and its formula files, or the
contest's ``.tgz`` of that directory (read in memory; nothing is extracted).

What cannot be settled within the budget gets ``CANNOT_COMPUTE`` (the contest's word) and
:attr:`Examination.budget_hit` is set; answers are never guessed.
"""

from __future__ import annotations

import tarfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.analysis.formula import Deadlock, Query, parse_mcc_xml
from petrictl.analysis.properties import strong_components
from petrictl.analysis.query import check, check_on
from petrictl.analysis.statespace import StateSpace, Unbounded, explore
from petrictl.deadline import check as check_deadline
from petrictl.errors import BudgetExceeded, InputError
from petrictl.io import read_net
from petrictl.io.pnml import parse_pnml
from petrictl.net import Net

__all__ = ["EXAMINATIONS", "FORMULA_EXAMS", "Examination", "Instance", "examine",
           "open_instance"]

EXAMINATIONS = ("StateSpace", "ReachabilityDeadlock", "Liveness", "QuasiLiveness", "OneSafe",
                "StableMarking", "UpperBounds", "ReachabilityCardinality",
                "ReachabilityFireability")
FORMULA_EXAMS = ("UpperBounds", "ReachabilityCardinality", "ReachabilityFireability")
TECHNIQUES = "TECHNIQUES EXPLICIT"
#: Largest member of an instance archive read into memory.
MAX_MEMBER_BYTES = 256 * 2**20


@dataclass
class Instance:
    """A contest instance: its net and its files (formula XMLs) by name."""

    name: str
    net: Net
    files: dict[str, bytes] = field(default_factory=dict)
    source: str = ""


def _from_tgz(path: Path, deadline: float | None = None) -> dict[str, bytes]:
    """The regular files of a contest archive by base name (read in memory, size-capped;
    the deadline is checked between members and between 1 MiB reads)."""
    out: dict[str, bytes] = {}
    try:
        with tarfile.open(path, "r:gz") as tar:
            while (m := tar.next()) is not None:
                check_deadline(deadline, str(path))
                if m.isfile() and m.size <= MAX_MEMBER_BYTES and (
                        m.name.endswith(".xml") or m.name.endswith(".pnml")):
                    f = tar.extractfile(m)
                    if f is not None:
                        out[Path(m.name).name] = _read_all(f, str(path), deadline)
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise InputError(f"not a readable contest archive ({exc})", source=str(path)) from None
    return out


def _read_all(f: Any, source: str, deadline: float | None) -> bytes:
    """All of a file object's bytes, read 1 MiB at a time with the deadline checked."""
    parts = []
    while chunk := f.read(1 << 20):
        parts.append(chunk)
        check_deadline(deadline, source)
    return b"".join(parts)


def open_instance(path: str | Path, *, deadline: float | None = None) -> Instance:
    """Read an instance from ``model.pnml``, its directory or its ``.tgz``; past
    ``deadline`` (a :func:`time.monotonic` value) BudgetExceeded, exit 3."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or directory", source=str(p))
    if p.is_dir():
        files = {f.name: f.read_bytes() for f in p.iterdir()
                 if f.is_file() and f.suffix in (".xml", ".pnml")}
        name = p.name
    elif p.name.endswith((".tgz", ".tar.gz")):
        files = _from_tgz(p, deadline)
        name = p.name.split(".")[0]
    else:  # one net file (any format petrictl reads), formula files beside it
        files = {f.name: f.read_bytes() for f in p.parent.iterdir()
                 if f.is_file() and f.suffix == ".xml"}
        name = p.parent.name if p.name == "model.pnml" else p.stem
        return Instance(name, read_net(p, deadline=deadline), files, str(p))
    if "model.pnml" not in files:
        raise InputError("holds no model.pnml", source=str(p))
    net = parse_pnml(files["model.pnml"], f"{p}/model.pnml", deadline=deadline)
    return Instance(name, net, files, str(p))


@dataclass
class Examination:
    """The answer lines of one examination; ``budget_hit`` when some are CANNOT_COMPUTE."""

    name: str
    lines: list[str]
    budget_hit: bool = False
    seconds: float = 0.0


class _Budget:
    def __init__(self, timeout: float | None, max_memory: int | None,
                 given: StateSpace | Unbounded | None = None):
        self.given = given
        self.t0 = time.perf_counter()
        self.timeout, self.max_memory = timeout, max_memory

    def left(self) -> float | None:
        if self.timeout is None:
            return None
        return max(0.0, self.timeout - (time.perf_counter() - self.t0))


def _explore(net: Net, b: _Budget) -> StateSpace | Unbounded:
    if b.given is not None:
        return b.given
    try:
        return explore(net, timeout=b.left(), max_memory=b.max_memory)
    except Unbounded as u:
        return u


def examine(inst: Instance, exam: str, *, formulas: bytes | None = None,
            timeout: float | None = None, max_memory: int | None = None,
            explored: StateSpace | Unbounded | None = None) -> Examination:
    """Answer examination ``exam`` on ``inst`` within the budgets. ``explored``, the result
    of an earlier :func:`explore` of the net (or its Unbounded), is used instead of
    exploring again (several examinations of one instance share one exploration)."""
    if exam not in EXAMINATIONS:
        raise InputError(f"unknown examination {exam!r} (one of {', '.join(EXAMINATIONS)})")
    b = _Budget(timeout, max_memory, explored)
    if exam in FORMULA_EXAMS:
        data = formulas if formulas is not None else inst.files.get(f"{exam}.xml")
        if data is None:
            raise InputError(f"no {exam}.xml formula file (give --formulas FILE.xml)",
                             source=inst.source)
        queries = parse_mcc_xml(inst.net, data, f"{exam}.xml")
        lines = _formulas(inst.net, queries, b)
    else:
        lines = _global(inst.net, exam, b)
    hit = any("CANNOT_COMPUTE" in line for line in lines)
    return Examination(exam, lines, hit, time.perf_counter() - b.t0)


def _line(fid: str, value: Any) -> str:
    if value is None:
        return f"FORMULA {fid} CANNOT_COMPUTE"
    if isinstance(value, bool):
        value = "TRUE" if value else "FALSE"
    return f"FORMULA {fid} {value} {TECHNIQUES}"


def _formulas(net: Net, queries: list[tuple[str, Query]], b: _Budget) -> list[str]:
    """Every formula on one exploration (or on the fly, one by one, if unbounded)."""
    got = _explore(net, b)
    out = []
    for fid, q in queries:
        if b.left() == 0.0:
            out.append(_line(fid, None))
            continue
        try:
            if isinstance(got, StateSpace):
                a = check_on(got, q)
            else:
                a = check(net, q, timeout=b.left(), max_memory=b.max_memory)
            out.append(_line(fid, a.value if q.quantifier == "BOUND" else a.holds))
        except (BudgetExceeded, Unbounded):
            out.append(_line(fid, None))
    return out


def _global(net: Net, exam: str, b: _Budget) -> list[str]:
    """The examinations about the whole net."""
    if exam == "ReachabilityDeadlock" and b.given is None:
        try:
            a = check(net, Query("EF", Deadlock(), exam), timeout=b.left(),
                      max_memory=b.max_memory)
            return [_line(exam, a.holds)]
        except (BudgetExceeded, Unbounded):
            return [_line(exam, None)]
    got = _explore(net, b)
    if isinstance(got, Unbounded):
        value = False if exam == "OneSafe" else None
        if exam == "StateSpace":
            return ["STATE_SPACE CANNOT_COMPUTE"]
        return [_line(exam, value)]
    ss = got
    if exam == "ReachabilityDeadlock":
        try:
            return [_line(exam, check_on(ss, Query("EF", Deadlock(), exam)).holds)]
        except BudgetExceeded:
            return [_line(exam, None)]
    if exam == "StateSpace":
        if not ss.complete:
            return ["STATE_SPACE CANNOT_COMPUTE"]
        m = ss.markings
        return [f"STATE_SPACE STATES {ss.n_states()} {TECHNIQUES}",
                f"STATE_SPACE TRANSITIONS {ss.n_edges()} {TECHNIQUES}",
                f"STATE_SPACE MAX_TOKEN_IN_PLACE {int(m.max()) if m.size else 0} {TECHNIQUES}",
                f"STATE_SPACE MAX_TOKEN_PER_MARKING "
                f"{int(m.sum(axis=1, dtype=np.int64).max()) if m.size else 0} {TECHNIQUES}"]
    return [_line(exam, _verdict(ss, exam))]


def _verdict(ss: StateSpace, exam: str) -> bool | None:
    """TRUE/FALSE of a whole-net examination on ``ss``; None when a cut leaves it open."""
    n_t = ss.net.n_transitions
    fired = np.zeros(n_t, dtype=bool)
    fired[ss.tr.astype(np.int64)] = True
    if exam == "OneSafe":
        if ss.markings.size and int(ss.markings.max()) > 1:
            return False
        return True if ss.complete else None
    if exam == "QuasiLiveness":
        if fired.all():
            return True
        return False if ss.complete else None
    if not ss.complete:
        return None
    if exam == "StableMarking":
        m = ss.markings
        return bool(np.any(m.min(axis=0) == m.max(axis=0))) if m.size else True
    if exam == "Liveness":
        return _live(ss, fired)
    raise InputError(f"unknown examination {exam!r}")


def _live(ss: StateSpace, fired: np.ndarray) -> bool:
    """Every transition fires inside every terminal strongly connected component."""
    n_t = ss.net.n_transitions
    if not fired.all():
        return False
    n, labels, terminal = strong_components(ss)
    ls, ld = labels[ss.src], labels[ss.dst]
    inside = (ls == ld) & terminal[ls]
    pairs = np.unique(ls[inside].astype(np.int64) * max(n_t, 1) + ss.tr[inside])
    per_comp = np.bincount(pairs // max(n_t, 1), minlength=n)
    return bool(np.all(per_comp[terminal] == n_t))
