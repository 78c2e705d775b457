"""The contest portfolio (petrictl.analysis.portfolio): each technique on nets whose answers
are known, whatever a tiny budget answers equals the exact answer on random small nets,
and examine_all against the official answers of contest instances without exploring."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nets_strategies import nets
from statespace_plain import PlainUnbounded, plain_explore

from petrictl.analysis.formula import Bound, Cmp, Fireable, Not, Query, Sum, parse_state
from petrictl.analysis.mcc import EXAMINATIONS, examine_all, open_instance
from petrictl.analysis.portfolio import GLOBAL_EXAMS, Board, solve
from petrictl.analysis.structural import lp_max, never_satisfied
from petrictl.net import Net, NetBuilder

DATA = Path(__file__).resolve().parents[1] / "data" / "mcc"
CODES = {"StateSpace": "SS", "ReachabilityDeadlock": "RD", "Liveness": "L",
         "QuasiLiveness": "QL", "OneSafe": "OS", "StableMarking": "SM", "UpperBounds": "UB",
         "ReachabilityCardinality": "RC", "ReachabilityFireability": "RF",
         "CTLCardinality": "CTLC", "CTLFireability": "CTLF", "LTLCardinality": "LTLC",
         "LTLFireability": "LTLF"}
#: Phase ends with no exploration at all: only walks, the state equation, the search.
NO_EXPLICIT = (0.0, 0.3, 0.8, 0.9)


def _doubler() -> Net:
    """``t: p -> 2 q`` with one token on p: q holds 0 or 2, never 1."""
    b = NetBuilder("doubler")
    b.add_place("p", tokens=1)
    b.add_place("q")
    b.add_transition("t")
    b.add_arc("p", "t")
    b.add_arc("t", "q", weight=2)
    return b.build()


def test_integer_state_equation_proves_what_the_lp_cannot() -> None:
    """q == 1 has a real solution (t fired half a time), no integer one."""
    net = _doubler()
    phi = parse_state(net, "q = 1")
    assert not never_satisfied(net, phi, net.initial)
    assert never_satisfied(net, phi, net.initial, integral=True)
    assert not never_satisfied(net, parse_state(net, "q = 2"), net.initial, integral=True)


def test_negated_fireability_is_linear_over_the_preset() -> None:
    """!is-fireable(t) & q = 0 is the initial marking's negation: never (t is enabled
    while q is empty)."""
    net = _doubler()
    phi = parse_state(net, "!is-fireable(t) & q = 0")
    assert never_satisfied(net, phi, net.initial)
    assert not never_satisfied(net, parse_state(net, "!is-fireable(t)"), net.initial)


def test_lp_max_bounds_token_sums() -> None:
    net = _doubler()
    p, q = net.place_index["p"], net.place_index["q"]
    assert lp_max(net, {q: 1}, net.initial) == 2
    assert lp_max(net, {p: 1, q: 1}, net.initial) == 2
    assert lp_max(net, {p: 1}, net.initial) == 1
    assert lp_max(net, {p: -1}, net.initial) == 0  # p's minimum is 0
    assert lp_max(net, {q: 1}, net.initial, integral=True) == 2


def _board(net: Net, queries: dict[tuple[str, str], Query], timeout: float | None,
           exams: tuple[str, ...] = GLOBAL_EXAMS) -> Board:
    import time

    keys = [(e, e) for e in exams] + list(queries)
    return Board(net, keys, dict(queries), time.perf_counter(), timeout)


def test_each_technique_names_itself() -> None:
    """Without exploring: the walk finds q = 2, the state equation rules out q = 1, the
    LP bound of q meets the walk's maximum, a deadlock is met, p never changes back."""
    net = _doubler()
    q = net.place_index["q"]
    queries = {("ReachabilityCardinality", "ef2"): Query("EF", parse_state(net, "q = 2")),
               ("ReachabilityCardinality", "ef1"): Query("EF", parse_state(net, "q = 1")),
               ("UpperBounds", "bq"): Query("BOUND", Bound((q,)))}
    board = solve(_board(net, queries, 5.0), shares=NO_EXPLICIT)
    got = {k[1]: (s.value, s.techniques) for k, s in board.done.items()}
    assert got["ef2"] == (True, ("RANDOM_WALK",))
    assert got["ef1"] == (False, ("STATE_EQUATION",))
    assert got["bq"] == (2, ("RANDOM_WALK", "STATE_EQUATION"))
    assert got["ReachabilityDeadlock"] == (True, ("RANDOM_WALK",))
    assert got["Liveness"][0] is False
    assert got["OneSafe"] == (False, ("RANDOM_WALK",))


def test_stable_marking_topology_and_quasi_liveness_lp() -> None:
    """A place no transition changes is stable (TOPOLOGICAL); a transition needing a token
    the net can never hold is dead (QuasiLiveness false by the state equation)."""
    b = NetBuilder("dead")
    b.add_place("a", tokens=1)
    b.add_place("b")
    b.add_place("c")
    b.add_place("keep", tokens=1)
    b.add_transition("go")
    b.add_arc("a", "go")
    b.add_arc("go", "b")
    b.add_arc("keep", "go")
    b.add_arc("go", "keep")
    b.add_transition("never")
    b.add_arc("c", "never")
    b.add_arc("never", "a")
    net = b.build()
    board = solve(_board(net, {}, 5.0), shares=NO_EXPLICIT)
    got = {k[0]: (s.value, s.techniques) for k, s in board.done.items()}
    assert got["StableMarking"] == (True, ("TOPOLOGICAL",))
    assert got["QuasiLiveness"] == (False, ("STATE_EQUATION",))
    assert got["Liveness"][0] is False
    assert got["OneSafe"] == (True, ("STATE_EQUATION",))


# ----- random nets: a tiny budget answers less, never differently ---------------------------
def _queries(net: Net, data: st.DataObject) -> dict[tuple[str, str], Query]:
    out: dict[tuple[str, str], Query] = {}
    for i in range(4):
        p = data.draw(st.integers(0, net.n_places - 1))
        r = data.draw(st.integers(0, net.n_places - 1))
        k = data.draw(st.integers(0, 3))
        t = data.draw(st.integers(0, net.n_transitions - 1))
        op = data.draw(st.sampled_from(["<=", ">=", "=", "!=", "<", ">"]))
        cmp = Cmp(Sum(((1, p), (1, r))), op, Sum((), k))
        phi = data.draw(st.sampled_from([cmp, Not(cmp), Fireable((t,)), Not(Fireable((t,))),
                                         Not(Fireable(tuple(range(net.n_transitions))))]))
        quant = data.draw(st.sampled_from(["EF", "AG"]))
        out[("ReachabilityCardinality", f"f{i}")] = Query(quant, phi)
        out[("UpperBounds", f"b{i}")] = Query("BOUND", Bound(tuple(sorted({p, r}))))
    return out


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(net=nets(annotations=False, max_places=4, max_transitions=4), data=st.data())
def test_tiny_budget_answers_agree_with_the_full_state_space(net: Net,
                                                             data: st.DataObject) -> None:
    """Whatever walks, the state equation and the deadlock search settle within 0.3 s
    (no exploration) equals the answer of the complete state space; the formulas' and
    bounds' exact answers also agree with a plain explorer."""
    try:
        ref = plain_explore(net, max_states=400)
    except PlainUnbounded:
        return
    if not ref.complete:
        return
    queries = _queries(net, data)
    exact = solve(_board(net, queries, None))
    assert exact.all_done()
    marks = np.asarray(ref.markings, dtype=np.int64).reshape(-1, net.n_places)
    from petrictl.analysis.formula import evaluate

    for key, q in queries.items():
        if q.quantifier == "BOUND":
            want = int(marks[:, list(q.state.places)].sum(axis=1).max())
        else:
            sat = evaluate(net, q.state, marks)
            want = bool(sat.any()) if q.quantifier == "EF" else bool(sat.all())
        assert exact.done[key].value == want
    quick = solve(_board(net, queries, 0.3), shares=NO_EXPLICIT)
    for key, s in quick.done.items():
        assert s.value == exact.done[key].value, (key, s)
        assert "EXPLICIT" not in s.techniques


# ----- contest instances -------------------------------------------------------------------
def _answers(lines: list[str]) -> dict[str, str]:
    return {w[1]: w[2] for w in (line.split() for line in lines)
            if len(w) >= 3 and w[0] in ("FORMULA", "STATE_SPACE")}


@pytest.mark.parametrize("archive", ["Philosophers-PT-000005", "Sudoku-PT-AN01"])
def test_without_exploring_every_answer_agrees_with_the_oracle(archive: str) -> None:
    """The non-explicit techniques alone (no exploration) on contest instances: every
    answer they give is the official one, and they give some."""
    inst = open_instance(DATA / f"{archive}.tgz")
    res = examine_all(inst, EXAMINATIONS, timeout=6.0, shares=NO_EXPLICIT)
    given_ = 0
    for exam, r in res.items():
        oracle = _answers((DATA / "oracle" / f"{archive}-{CODES[exam]}.out")
                          .read_text().splitlines())
        for key, value in _answers(r.lines).items():
            if value != "CANNOT_COMPUTE" and key in oracle:
                assert value == oracle[key], (exam, key)
                given_ += 1
    assert given_ >= 20


def test_examine_all_matches_examine_one_by_one() -> None:
    """One examination alone gets the same lines as within all of them."""
    inst = open_instance(DATA / "Sudoku-PT-AN01.tgz")
    every = examine_all(inst, EXAMINATIONS, timeout=60)
    for exam in ("UpperBounds", "QuasiLiveness"):
        one = examine_all(inst, [exam], timeout=60)[exam]
        assert _answers(one.lines) == _answers(every[exam].lines)
        assert not one.budget_hit


def test_deadlock_freedom_by_the_integer_state_equation() -> None:
    """A token cycling a -> b -> a never deadlocks; the doubler does (q stuck), and the
    encoding must not claim otherwise."""
    from petrictl.analysis.statespace import place_bounds_lp
    from petrictl.analysis.structural import never_deadlocks

    b = NetBuilder("cycle")
    b.add_place("a", tokens=1)
    b.add_place("b")
    for t, src, dst in (("go", "a", "b"), ("back", "b", "a")):
        b.add_transition(t)
        b.add_arc(src, t)
        b.add_arc(t, dst)
    cycle = b.build()
    assert never_deadlocks(cycle, cycle.initial, place_bounds_lp(cycle, cycle.initial))
    net = _doubler()
    assert not never_deadlocks(net, net.initial, place_bounds_lp(net, net.initial))
    assert not never_deadlocks(cycle, cycle.initial, np.array([-1, 1]))  # no bound: no proof


def test_ctl_is_searched_on_the_fly_before_the_exploration() -> None:
    """A CTL formula with a shallow witness on a net of 10^20 markings (twenty lines of
    ten places): settled by the search before the exploration, which here gets no time
    at all (shares of 0); main searched only LTL formulas there, and CTL ones only after
    a cut exploration."""
    from nets_small import independent_lines

    from petrictl.analysis.formula import PathQ, Temporal, classify

    net = independent_lines(20, 10)
    there = Cmp(Sum(((1, net.place_index["o0_2"]),)), ">=", Sum((), 1))
    f = PathQ("E", Temporal("X", (PathQ("E", Temporal("F", (there,))),)))  # EX EF o0_2
    key = ("CTLCardinality", "f")
    board = Board(net, [key], {key: classify(f)}, time.perf_counter(), 30.0)
    assert board.queries[key].quantifier == "CTL"
    solve(board, shares=(0.0, 0.0, 0.0, 0.0))
    assert board.done[key].value is True
