"""Structural reductions: each rule, on random nets, gives the answers of the original net.

For every rule and every examination class that allows it (``RULES``), a random net (with
the patterns the rules look for planted in it: duplicate places and transitions, constant
and sink places, neutral transitions, a chain to agglomerate, a dead transition) is
reduced by that rule alone and both nets are solved by the explicit engine; the answers of
the class's examinations (mapped back as :func:`~petrictl.analysis.mcc.examine_all` maps
them) must be equal. A reduced firing sequence, expanded, must fire in the original net.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from statespace_plain import PlainUnbounded, plain_explore
from temporal_plain import atoms, ctl_formulas, path_formulas

from petrictl.analysis.formula import Bound, Cmp, Fireable, Not, PathQ, Query, Sum
from petrictl.analysis.mcc import reduced_board
from petrictl.analysis.portfolio import SS_KEYS, Board, solve
from petrictl.analysis.reduce import RULES, protected_by, reduce, remap_query
from petrictl.net import Net, NetBuilder

CLASS_EXAMS = {
    "statespace": [("StateSpace", k) for k in SS_KEYS],
    "deadlock": [("ReachabilityDeadlock",) * 2],
    "liveness": [("Liveness",) * 2, ("QuasiLiveness",) * 2],
    "markings": [("OneSafe",) * 2, ("StableMarking",) * 2],
    "reachability": [],
    "temporal": [],
}
PAIRS = sorted((rule, cls) for cls, rules in RULES.items() for rule in rules)


@st.composite
def reducible_nets(draw: st.DrawFn) -> Net:
    """A small random net with the patterns of every rule planted in it."""
    n_p, n_t = draw(st.integers(1, 4)), draw(st.integers(1, 4))
    w = st.integers(0, 2)
    pre = [draw(st.lists(w, min_size=n_p, max_size=n_p)) for _ in range(n_t)]
    post = [draw(st.lists(w, min_size=n_p, max_size=n_p)) for _ in range(n_t)]
    m0 = draw(st.lists(st.integers(0, 2), min_size=n_p, max_size=n_p))
    plant = draw(st.sets(st.sampled_from(["dup_p", "dup_t", "const", "sink", "neutral",
                                          "chain", "dead"])))

    def col(i: int) -> None:  # a new place, its arcs given by col-wise entries below
        for row in pre + post:
            row.append(0)
        m0.append(0)

    def row() -> None:
        pre.append([0] * len(m0))
        post.append([0] * len(m0))

    if "dup_p" in plant:
        src = draw(st.integers(0, n_p - 1))
        col(0)
        for r in pre + post:
            r[-1] = r[src]
        m0[-1] = m0[src]
    if "dup_t" in plant:
        src = draw(st.integers(0, n_t - 1))
        row()
        pre[-1], post[-1] = list(pre[src]), list(post[src])
    if "const" in plant:
        col(0)
        m0[-1] = draw(st.integers(0, 2))
        for j in range(len(pre)):
            k = draw(st.integers(0, 3))
            pre[j][-1] = post[j][-1] = k
    if "sink" in plant:
        col(0)
        for j in range(len(post)):
            post[j][-1] = draw(st.integers(0, 1))
    if "neutral" in plant:
        row()
        for i in range(len(m0)):
            pre[-1][i] = post[-1][i] = draw(st.integers(0, 1))
    if "chain" in plant:
        t = draw(st.integers(0, len(pre) - 1))
        col(0)
        post[t][-1] = 1
        row()
        pre[-1][-1] = 1
        for i in range(len(m0) - 1):
            post[-1][i] = draw(st.integers(0, 1))
    if "dead" in plant:
        col(0)  # never marked
        row()
        pre[-1][-1] = 1
        post[-1][0] = 1
    b = NetBuilder("r")
    for i, k in enumerate(m0):
        b.add_place(f"p{i}", tokens=k)
    for j in range(len(pre)):
        b.add_transition(f"t{j}")
        for i in range(len(m0)):
            if pre[j][i]:
                b.add_arc(f"p{i}", f"t{j}", pre[j][i])
            if post[j][i]:
                b.add_arc(f"t{j}", f"p{i}", post[j][i])
    return b.build()


def _temporal_queries(net: Net, data: st.DataObject) -> dict[tuple[str, str], Query]:
    """Two random CTL formulas and two random LTL ones (A and E), X included."""
    base = atoms(net.n_places, net.n_transitions)
    out = {("CTLCardinality", f"c{i}"): Query("CTL", data.draw(ctl_formulas(base)))
           for i in range(2)}
    for i, q in enumerate("AE"):
        out[("LTLCardinality", f"l{i}")] = Query("LTL", PathQ(q, data.draw(path_formulas(base))))
    return out


def _queries(net: Net, data: st.DataObject) -> dict[tuple[str, str], Query]:
    out: dict[tuple[str, str], Query] = {}
    for i in range(3):
        p = data.draw(st.integers(0, net.n_places - 1))
        r = data.draw(st.integers(0, net.n_places - 1))
        t = data.draw(st.integers(0, net.n_transitions - 1))
        cmp = Cmp(Sum(((1, p), (1, r))), data.draw(st.sampled_from(["<=", ">=", "="])),
                  Sum((), data.draw(st.integers(0, 3))))
        phi = data.draw(st.sampled_from([cmp, Not(cmp), Fireable((t,)), Not(Fireable((t,)))]))
        out[("ReachabilityCardinality", f"f{i}")] = Query(
            data.draw(st.sampled_from(["EF", "AG"])), phi)
        out[("UpperBounds", f"b{i}")] = Query("BOUND", Bound(tuple(sorted({p, r}))))
    return out


def _bounded(net: Net) -> bool:
    try:
        return plain_explore(net, max_states=300).complete
    except PlainUnbounded:
        return False


def _solve(board: Board) -> dict[tuple[str, str], bool | int]:
    solve(board)
    assert board.all_done()
    return {k: s.value for k, s in board.done.items()}


@pytest.mark.parametrize(("rule", "cls"), PAIRS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(net=reducible_nets(), data=st.data())
def test_each_rule_keeps_the_answers_of_its_classes(rule: str, cls: str, net: Net,
                                                    data: st.DataObject) -> None:
    if not _bounded(net):
        return
    queries = _queries(net, data) if cls == "reachability" else \
        _temporal_queries(net, data) if cls == "temporal" else {}
    keys = CLASS_EXAMS[cls] + list(queries)
    places, trans = protected_by(net, queries.values())
    red = reduce(net, places, trans, (cls,), rules={rule})
    assert set(red.applied) <= {rule}
    want = _solve(Board(net, keys, dict(queries), time.perf_counter(), None))
    got = _solve(reduced_board(red, keys, {k: remap_query(q, red) for k, q in queries.items()},
                               time.perf_counter(), None, False))
    assert got == want, (rule, cls, red.applied)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(net=reducible_nets(), data=st.data())
def test_all_rules_together_and_the_way_back(net: Net, data: st.DataObject) -> None:
    """Every rule of the reachability class at once keeps the formulas' answers; a random
    run of the reduced net, expanded, fires in the original and ends in a marking that
    agrees on every place kept."""
    if not _bounded(net):
        return
    queries = _queries(net, data)
    places, trans = protected_by(net, queries.values())
    red = reduce(net, places, trans, ("reachability",))
    assert places <= set(red.places.tolist()) and trans <= set(red.transitions.tolist())
    keys = list(queries)
    want = _solve(Board(net, keys, dict(queries), time.perf_counter(), None))
    got = _solve(reduced_board(red, keys, {k: remap_query(q, red) for k, q in queries.items()},
                               time.perf_counter(), None, False))
    assert got == want
    m, run = red.net.initial, []
    for _ in range(data.draw(st.integers(0, 6))):
        ok = [j for j in range(red.net.n_transitions)
              if np.all(red.net.pre[j] <= m)] if red.net.n_transitions else []
        if not ok:
            break
        j = data.draw(st.sampled_from(ok))
        run.append(j)
        m = m + red.net.post[j] - red.net.pre[j]
    mo = net.initial
    for t in red.trace_back(run):
        assert np.all(net.pre[t] <= mo)
        mo = mo + net.post[t] - net.pre[t]
    assert np.array_equal(mo[red.places], m)


def test_every_rule_applies_and_is_counted() -> None:
    """A net with one instance of each pattern: every rule of the deadlock and markings
    classes fires once at least; the dead transition and the constant are reported."""
    b = NetBuilder("all")
    for pid, k in (("a", 1), ("b", 0), ("a2", 1), ("c", 2), ("s", 0), ("z", 0), ("m", 0)):
        b.add_place(pid, tokens=k)
    for tid in ("go", "go2", "back", "never", "fill", "take"):
        b.add_transition(tid)
    for t in ("go", "go2"):  # duplicate transitions a -> b, reading c
        b.add_arc("a", t)
        b.add_arc("a2", t)
        b.add_arc("c", t)
        b.add_arc(t, "c")
        b.add_arc(t, "b")
    b.add_arc("b", "back")
    b.add_arc("back", "a")
    b.add_arc("back", "a2")
    b.add_arc("back", "s")   # s: a sink
    b.add_arc("z", "never")  # z never marked: never is dead
    b.add_arc("never", "a")
    net = b.build()
    dl = reduce(net, classes=("deadlock",))
    assert {"DEAD", "CONST", "DUP_PLACE", "DUP_TRANS", "SINK"} <= set(dl.applied)
    assert net.transition_index["never"] in dl.dead
    assert dl.constants[net.place_index["c"]] == 2
    assert net.n_places + net.n_transitions > sum(dl.size()[1:])


def test_agglomeration_fuses_a_chain_and_expands_back() -> None:
    """a -t-> p -h-> b: p and h go, t puts the token in b; t's firing expands to t, h;
    not when a formula reads p or b."""
    b = NetBuilder("chain")
    for pid, k in (("a", 1), ("p", 0), ("b", 0)):
        b.add_place(pid, tokens=k)
    b.add_transition("t")
    b.add_transition("h")
    b.add_arc("a", "t")
    b.add_arc("t", "p")
    b.add_arc("p", "h")
    b.add_arc("h", "b")
    net = b.build()
    red = reduce(net, {net.place_index["a"]}, (), ("reachability",), rules={"AGGLOMERATE"})
    assert red.applied["AGGLOMERATE"] == 1
    assert [p.id for p in red.net.places] == ["a", "b"]
    assert red.trace_back([0]) == [net.transition_index["t"], net.transition_index["h"]]
    for seen in ("p", "b"):  # p protected, or h writes a protected place: no fusion
        kept = reduce(net, {net.place_index[seen]}, (), ("reachability",))
        assert kept.applied["AGGLOMERATE"] == 0
