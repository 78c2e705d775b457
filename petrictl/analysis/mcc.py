"""The Model Checking Contest's examinations, answered as the contest states them.

:func:`examine_all` answers several examinations of one instance together, sharing the
work (one exploration, one set of random walks, one incidence matrix for the linear
programs: the portfolio of :mod:`petrictl.analysis.portfolio`); :func:`examine` is it for
one examination. Both return the contest's own answer lines (``STATE_SPACE STATES n
TECHNIQUES ...``, ``FORMULA id TRUE|FALSE ...``, ``FORMULA id n ...``), so the output
compares directly with the official answers. An instance is a ``model.pnml``, the
directory holding it and its formula files, or the contest's ``.tgz`` of that directory
(read in memory; nothing is extracted).

Every line names the techniques that settled it (``TECHNIQUES EXPLICIT``,
``DECISION_DIAGRAMS``, ``RANDOM_WALK``, ``STATE_EQUATION``, ``TOPOLOGICAL``,
``PARTIAL_ORDER``, and ``STRUCTURAL_REDUCTION`` when it was settled on a reduced net,
:mod:`~.reduce`). What is not settled within the
timeout, counted from the call for every examination alike, gets ``CANNOT_COMPUTE`` (the
contest's word) and :attr:`Examination.budget_hit` is set; answers are never guessed.
"""

from __future__ import annotations

import tarfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from petrictl.analysis.formula import Query, parse_mcc_xml
from petrictl.analysis.portfolio import SHARES, SS_KEYS, Board, Disagreement, Settled, solve
from petrictl.analysis.reduce import Reduction, exam_class, protected_by, reduce, remap_query
from petrictl.deadline import check as check_deadline
from petrictl.errors import InputError
from petrictl.io import read_net
from petrictl.io.pnml import parse_pnml
from petrictl.net import Net

__all__ = ["EXAMINATIONS", "FORMULA_EXAMS", "Examination", "Instance", "examine",
           "examine_all", "open_instance", "reduced_board"]

EXAMINATIONS = ("StateSpace", "ReachabilityDeadlock", "Liveness", "QuasiLiveness", "OneSafe",
                "StableMarking", "UpperBounds", "ReachabilityCardinality",
                "ReachabilityFireability", "CTLCardinality", "CTLFireability",
                "LTLCardinality", "LTLFireability")
FORMULA_EXAMS = ("UpperBounds", "ReachabilityCardinality", "ReachabilityFireability",
                 "CTLCardinality", "CTLFireability", "LTLCardinality", "LTLFireability")
#: An examination class gets its own run when its reduction is at most this share of the
#: common reduction's size (:func:`examine_all`); else it shares the common run.
SPLIT = 0.9
#: Runs share the time in proportion to their questions plus this many.
WEIGHT0 = 4
#: The most of a run's time the reductions may take (they stop between rules).
REDUCE_SHARE = 0.2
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
    """The answer lines of one examination; ``budget_hit`` when some are CANNOT_COMPUTE;
    ``seconds``: when its last answer was settled (after the start of the call);
    ``size``: places + transitions of the net before and after the structural
    reductions."""

    name: str
    lines: list[str]
    budget_hit: bool = False
    seconds: float = 0.0
    size: tuple[int, int] = (0, 0)


def examine(inst: Instance, exam: str, *, formulas: bytes | None = None,
            timeout: float | None = None, max_memory: int | None = None,
            reduced: bool = False) -> Examination:
    """Answer examination ``exam`` on ``inst`` within the budgets (:func:`examine_all` of
    that one examination; ``formulas`` replaces the instance's ``EXAM.xml``; ``reduced``:
    the structural reductions first)."""
    given = {exam: formulas} if formulas is not None else None
    return examine_all(inst, [exam], formulas=given, timeout=timeout,
                       max_memory=max_memory, reduced=reduced)[exam]


def examine_all(inst: Instance, exams: list[str] | tuple[str, ...], *,
                formulas: dict[str, bytes] | None = None, timeout: float | None = None,
                max_memory: int | None = None,
                shares: tuple[float, float, float, float] = SHARES, reduced: bool = False,
                cross_check: bool = False) -> dict[str, Examination]:
    """Answer every examination of ``exams`` on ``inst`` together (one portfolio run).

    Every answer given was settled within ``timeout`` seconds of the call (the shared
    phases count for every examination); the rest is CANNOT_COMPUTE. ``formulas`` maps a
    formula examination to its XML, instead of the instance's ``EXAM.xml``; ``shares``,
    when each phase of the portfolio ends (:data:`~.portfolio.SHARES`). With ``reduced``
    the net is reduced (within :data:`REDUCE_SHARE` of the time, :mod:`~.reduce`; the
    formulas' places and transitions kept): an examination class whose own reduction is
    much smaller (:data:`SPLIT`) gets its own portfolio run on it, the others share one
    on the net every one of them allows to reduce; the runs take the time in turn, the
    smallest first, each at least an even share of what is left and more in proportion
    to its questions (plus :data:`WEIGHT0`), the time one leaves going to the next (a
    share by questions alone gave a lone ReachabilityDeadlock run a tenth of the time
    beside three formula examinations, and cost it a third of its answers). Answers
    name ``STRUCTURAL_REDUCTION`` too when it removed something. ``cross_check`` (for tests):
    every technique runs on every question and, when reduced, the original net is
    solved too; two different answers raise :class:`~.portfolio.Disagreement`."""
    t0 = time.perf_counter()
    for exam in exams:
        if exam not in EXAMINATIONS:
            raise InputError(f"unknown examination {exam!r} (one of "
                             f"{', '.join(EXAMINATIONS)})")
    keys: list[tuple[str, str]] = []
    queries: dict[tuple[str, str], Query] = {}
    order_keys: dict[str, list[str]] = {}
    for exam in exams:
        if exam in FORMULA_EXAMS:
            parsed = _queries(inst, exam, (formulas or {}).get(exam))
            order_keys[exam] = [fid for fid, _ in parsed]
            queries.update({(exam, fid): q for fid, q in parsed})
        else:
            order_keys[exam] = list(SS_KEYS) if exam == "StateSpace" else [exam]
        keys += [(exam, k) for k in order_keys[exam]]
    if not reduced:
        board = solve(Board(inst.net, keys, queries, t0, timeout, cross_check=cross_check),
                      max_memory=max_memory, shares=shares)
        size = inst.net.n_places + inst.net.n_transitions
        return {exam: _render(board, exam, order_keys[exam], (size, size)) for exam in exams}
    board = Board(inst.net, keys, queries, t0, timeout)
    # SciPy's import (seconds of CPU on a busy machine) once, before the time is split:
    # inside the first run's share it ate that run's exploration (a lone
    # ReachabilityDeadlock run lost most of its answers so)
    import scipy.optimize
    import scipy.sparse.csgraph  # noqa: F401

    places, trans = protected_by(inst.net, queries.values())
    now = time.perf_counter()  # the reductions' share is of what the import left
    limit = None if timeout is None else now + REDUCE_SHARE * max(0.0, t0 + timeout - now)
    common = reduce(inst.net, places, trans, {exam_class(e) for e in exams}, deadline=limit)
    sizes = dict.fromkeys(exams, common.size())
    groups = _groups(inst.net, exams, queries, common, limit, sizes)
    split = {e for _, g in groups for e in g}
    runs = [(common, [e for e in exams if e not in split]), *groups]
    runs = [(red, g) for red, g in runs if g]
    weight = [WEIGHT0 + sum(k[0] in g for k in keys) for _, g in runs]
    order = sorted(range(len(runs)), key=lambda i: weight[i])
    for n, i in enumerate(order):
        red, group = runs[i]
        now = time.perf_counter()
        rest = order[n:]
        share = max(weight[i] / sum(weight[j] for j in rest), 1 / len(rest))
        left = None if timeout is None else max(0.0, t0 + timeout - now) * share
        _solve_group(board, red, group, now, left, cross_check, max_memory, shares)
    return {exam: _render(board, exam, order_keys[exam], sizes[exam]) for exam in exams}


def _groups(net: Net, exams: list[str] | tuple[str, ...], queries: dict[tuple[str, str], Query],
            common: Reduction, limit: float | None, sizes: dict[str, tuple[int, int]]
            ) -> list[tuple[Reduction, list[str]]]:
    """The examinations whose own class reduces the net to at most :data:`SPLIT` of
    ``common``'s size, grouped by reduced net (each class's formulas' places and
    transitions protected; classes with the same reduction share a run); none past
    ``limit``. ``sizes`` gets every examination's own reduced size."""
    by_class: dict[str, list[str]] = {}
    for e in exams:
        by_class.setdefault(exam_class(e), []).append(e)
    out: dict[tuple[Any, ...], tuple[Reduction, list[str]]] = {}
    for cls, group in by_class.items() if len(by_class) > 1 else ():
        if limit is not None and time.perf_counter() > limit:
            break
        places, trans = protected_by(net, [q for k, q in queries.items() if k[0] in group])
        red = reduce(net, places, trans, (cls,), deadline=limit)
        sizes.update(dict.fromkeys(group, red.size()))
        if red.size()[1] > SPLIT * common.size()[1]:
            continue
        same = (red.places.tobytes(), red.transitions.tobytes(), tuple(red.expands),
                red.copies.tobytes(), tuple(sorted(red.constants.items())), red.dead)
        out.setdefault(same, (red, []))[1].extend(group)
    return list(out.values())


def _solve_group(board: Board, red: Reduction, group: list[str], start: float,
                 seconds: float | None, cross_check: bool, max_memory: int | None,
                 shares: tuple[float, float, float, float]) -> None:
    """Solve the questions of ``group`` on the reduced net within ``seconds`` from
    ``start``; record what was settled in time on ``board`` (times from its start)."""
    keys = [k for k in board.keys if k[0] in group and k not in board.done]
    queries = {k: q for k, q in board.queries.items() if k in keys}
    sub = solve(reduced_board(red, keys, {k: remap_query(q, red) for k, q in queries.items()},
                              start, seconds, cross_check),
                max_memory=max_memory, shares=shares)
    if cross_check:
        _compare(sub, solve(Board(red.original, keys, queries, time.perf_counter(), seconds,
                                  cross_check=True), max_memory=max_memory, shares=shares))
    shrunk = red.size()[1] < red.size()[0]
    for k, s in sub.done.items():
        if seconds is None or s.at <= seconds:
            s.at += start - board.t0
            if shrunk and "STRUCTURAL_REDUCTION" not in s.techniques:
                s.techniques = (*s.techniques, "STRUCTURAL_REDUCTION")
            board.done[k] = s


def reduced_board(red: Reduction, keys: list[tuple[str, str]],
                   queries: dict[tuple[str, str], Query], t0: float, timeout: float | None,
                   cross_check: bool) -> Board:
    """The board of the reduced net, with what the reduction itself settles: a dead
    transition (QuasiLiveness and Liveness false), a removed place that never changes
    (StableMarking true; OneSafe false when it holds 2 tokens or more), and what maps the
    StateSpace token figures back (duplicates counted, constants added)."""
    consts = list(red.constants.values())
    board = Board(red.net, keys, queries, t0, timeout, cross_check=cross_check,
                  weights=red.copies, const_max=max(consts, default=0),
                  const_sum=sum(consts))
    settled: dict[str, bool] = {}
    if red.dead:
        settled.update(QuasiLiveness=False, Liveness=False)
    if consts:
        settled["StableMarking"] = True
    if max(consts, default=0) > 1:
        settled["OneSafe"] = False
    for exam, value in settled.items():
        # about the original net: the reduced net no longer has the removed place or
        # transition, so no technique on it may answer again (not even cross-checking)
        board.settle((exam, exam), value, "STRUCTURAL_REDUCTION")
        board.final.add((exam, exam))
    return board


def _compare(board: Board, plain: Board) -> None:
    """Cross-checking: the reduced net's answers against the original's."""
    for key, s in board.done.items():
        o: Settled | None = plain.done.get(key)
        if o is not None and o.value != s.value:
            raise Disagreement(key, (s.value, s.techniques), (o.value, o.techniques))


def _queries(inst: Instance, exam: str, data: bytes | None) -> list[tuple[str, Query]]:
    data = data if data is not None else inst.files.get(f"{exam}.xml")
    if data is None:
        raise InputError(f"no {exam}.xml formula file (give --formulas FILE.xml)",
                         source=inst.source)
    return parse_mcc_xml(inst.net, data, f"{exam}.xml")


def _render(board: Board, exam: str, keys: list[str], size: tuple[int, int]) -> Examination:
    """The contest's lines for ``exam``: settled answers in time, CANNOT_COMPUTE else."""
    got = {}
    for k in keys:
        s = board.done.get((exam, k))
        if s is not None and (board.timeout is None or s.at <= board.timeout):
            got[k] = s
    secs = max((s.at for s in got.values()), default=0.0)
    if exam == "StateSpace":
        if len(got) < len(keys):
            return Examination(exam, ["STATE_SPACE CANNOT_COMPUTE"], True, secs, size)
        return Examination(exam, [f"STATE_SPACE {k} {got[k].value} {_techs(got[k])}"
                                  for k in keys], False, secs, size)
    lines = [_line(k, got[k]) if k in got else f"FORMULA {k} CANNOT_COMPUTE" for k in keys]
    return Examination(exam, lines, len(got) < len(keys), secs, size)


def _techs(s: Any) -> str:
    return "TECHNIQUES " + " ".join(s.techniques)


def _line(fid: str, s: Any) -> str:
    value = s.value
    if isinstance(value, bool):
        value = "TRUE" if value else "FALSE"
    return f"FORMULA {fid} {value} {_techs(s)}"
