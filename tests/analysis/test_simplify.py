"""The formulas' simplification (petrictl.analysis.simplify) keeps every answer: on random
small nets and random CTL and LTL formulas, the simplified query (with the place bounds
the semiflows prove, the exact bounds of the complete state space, and the atoms the
state equation decides) answers as the original does on the complete graph; the
contest's NUPN safety declaration is read; a formula made constant by the bounds is
settled by the portfolio before any exploration."""

from __future__ import annotations

import time

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from nets_strategies import nets
from temporal_plain import atoms, complete_space, ctl_formulas, path_formulas

from petrictl.analysis.ctl import Graph
from petrictl.analysis.formula import (
    Cmp,
    Const,
    Fireable,
    Not,
    PathQ,
    Query,
    Sum,
    Temporal,
    classify,
    evaluate,
)
from petrictl.analysis.ltl import check_ltl
from petrictl.analysis.portfolio import Board, solve
from petrictl.analysis.simplify import (
    cheap_bounds,
    declared_safe,
    lp_atoms,
    simplified_query,
    simplify,
)
from petrictl.net import Net, NetBuilder


def _answer(ss, q: Query | Const) -> bool:
    """The query's answer on the complete state space ``ss``, by the checker the
    portfolio uses for its kind."""
    if isinstance(q, Const):
        return q.value
    if q.quantifier in ("EF", "AG"):
        sat = evaluate(ss.net, q.state, ss.markings)
        return bool(sat.any() if q.quantifier == "EF" else sat.all())
    if q.quantifier == "LTL":
        return check_ltl(ss, q.state)[0]
    f = q.state if q.quantifier == "CTL" else PathQ("A", Temporal("G", (
        PathQ("E", Temporal("F", (q.state,))),)))
    return bool(Graph(ss).sat(f)[0])


def _same_answers(net: Net, f) -> None:
    ss = complete_space(net)
    q = classify(f)
    if ss is None or q is None:
        return
    want = _answer(ss, q)
    exact = ss.markings.max(axis=0).astype(np.int64)
    for hi in (cheap_bounds(net), exact):
        known = lp_atoms(net, [q.state], hi)
        got = simplified_query(net, q, hi, known)
        assert _answer(ss, got) == want, (f, got)


@settings(max_examples=300, deadline=None)
@given(net=nets(annotations=False, max_places=4, max_transitions=4), data=st.data())
def test_simplified_ctl_answers_as_the_original(net: Net, data: st.DataObject) -> None:
    _same_answers(net, data.draw(ctl_formulas(_atoms(net))))


@settings(max_examples=300, deadline=None)
@given(net=nets(annotations=False, max_places=4, max_transitions=4), data=st.data())
def test_simplified_ltl_answers_as_the_original(net: Net, data: st.DataObject) -> None:
    _same_answers(net, PathQ("A", data.draw(path_formulas(_atoms(net)))))


def test_an_ag_query_stays_one() -> None:
    """``A G is-fireable(c)`` classifies as an AG query, whose ``state`` is the formula
    under the quantifier: simplifying it as a CTL or LTL formula evaluated that state
    formula at M0 and answered true, but firing ``c`` disables it (hypothesis found the
    net: ``b`` fires forever without changing anything). It stays an AG query."""
    b = NetBuilder("n")
    b.add_place("d", tokens=1)
    b.add_transition("b")
    b.add_transition("c")
    b.add_arc("d", "c")
    net = b.build()
    q = classify(PathQ("A", Temporal("G", (Fireable((1,)),))))
    assert q is not None and q.quantifier == "AG"
    assert simplified_query(net, q, cheap_bounds(net), {}) == q


def _atoms(net: Net) -> st.SearchStrategy:
    """The plain reference's atoms, and the contest's kind a bound decides: a place
    against a constant up to 3, both ways, and ``false``."""
    return st.one_of(
        atoms(net.n_places, net.n_transitions),
        st.builds(lambda p, k, le: Cmp(Sum(((1, p),)), "<=", Sum((), k)) if le
                  else Cmp(Sum((), k), "<=", Sum(((1, p),))),
                  st.integers(0, net.n_places - 1), st.integers(0, 3), st.booleans()),
        st.just(Const(False)))


def test_laws_under_each_semantics() -> None:
    """X of a constant folds in LTL (a deadlock repeats) but EX true stays in CTL (false
    at a deadlock); R with a constant side becomes G, the operand, or a constant."""
    p = Cmp(Sum(((1, 0),)), ">=", Sum((), 1))
    t, f = Const(True), Const(False)
    assert simplify(PathQ("A", Temporal("X", (t,))), ltl=True) == t
    assert simplify(PathQ("E", Temporal("X", (t,)))) == PathQ("E", Temporal("X", (t,)))
    assert simplify(PathQ("E", Temporal("X", (f,)))) == f
    assert simplify(PathQ("A", Temporal("R", (f, p))), ltl=True) == \
        PathQ("A", Temporal("G", (p,)))
    assert simplify(PathQ("A", Temporal("R", (t, p))), ltl=True) == p
    assert simplify(PathQ("E", Temporal("F", (PathQ("E", Temporal("F", (p,))),)))) == \
        PathQ("E", Temporal("F", (p,)))
    assert simplify(Not(Not(p))) == p


def _safe_net(declared: bool) -> Net:
    """Two places passing one token back and forth, with the contest's NUPN block."""
    b = NetBuilder("pingpong", toolspecific=(
        '<toolspecific tool="nupn" version="1.1">\n<size places="2" transitions="2" '
        f'arcs="4"/>\n<structure units="1" root="u0" safe="{str(declared).lower()}">'
        '</structure></toolspecific>',))
    b.add_place("a", tokens=1)
    b.add_place("b")
    for t, src, dst in (("ab", "a", "b"), ("ba", "b", "a")):
        b.add_transition(t)
        b.add_arc(src, t)
        b.add_arc(t, dst)
    return b.build()


def test_the_nupn_declaration_bounds_every_place_by_one() -> None:
    assert declared_safe(_safe_net(True)) and not declared_safe(_safe_net(False))
    assert cheap_bounds(_safe_net(True)).tolist() == [1, 1]


def test_a_formula_a_bound_decides_is_settled_before_any_exploration() -> None:
    """``A G X (2 <= a)`` on a declared-safe net: false by the bound alone, settled with
    TOPOLOGICAL and USE_NUPN, though the exploration gets no time (shares of 0)."""
    net = _safe_net(True)
    two_in_a = Cmp(Sum((), 2), "<=", Sum(((1, 0),)))
    f = PathQ("A", Temporal("G", (Temporal("X", (two_in_a,)),)))
    key = ("LTLCardinality", "f")
    board = Board(net, [key], {key: classify(f)}, time.perf_counter(), 5.0)
    solve(board, shares=(0.0, 0.0, 0.0, 0.0))
    got = board.done[key]
    assert got.value is False and got.techniques == ("TOPOLOGICAL", "USE_NUPN")
    fire = PathQ("E", Temporal("F", (Fireable((0,)),)))
    assert simplified_query(net, classify(fire), np.array([0, 1])) == Const(False)
