"""On-the-fly LTL (petrictl.analysis.onthefly) against the complete-graph product of
petrictl.analysis.ltl on random nets and random formulas, with and without stubborn
sets; its lassos are real firing sequences that the plain lasso semantics
(tests/temporal_plain.py) judge as claimed; it answers a violated formula on a net far
too large to explore."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nets_small import independent_lines, small_net
from nets_strategies import nets
from temporal_plain import (
    atom_value,
    atoms,
    complete_space,
    ctl_formulas,
    holds_on_lasso,
    path_formulas,
)

from petrictl.analysis.ctl import Graph
from petrictl.analysis.formula import PathQ, Temporal, parse_query, parse_state
from petrictl.analysis.ltl import check_ltl
from petrictl.analysis.onthefly import STAY, check_ctl_onthefly, check_ltl_onthefly, uses_next
from petrictl.errors import BudgetExceeded
from petrictl.net import Net


def _fires(net: Net, m: tuple[int, ...], t: int) -> tuple[int, ...] | None:
    """The marking after firing ``t`` at ``m`` (None when it is not enabled)."""
    a = np.array(m)
    if t == STAY:
        return m if not any(np.all(net.pre[u] <= a) for u in range(net.n_transitions)) \
            else None
    if not np.all(net.pre[t] <= a):
        return None
    return tuple(int(x) for x in a - net.pre[t] + net.post[t])


def _check_lasso(net: Net, r, phi, q: str) -> None:
    """The lasso is a firing sequence from the initial marking that satisfies ``phi``
    (for ``E``) or violates it (for ``A``)."""
    states = r.prefix + r.cycle
    trs = r.prefix_tr + r.cycle_tr
    assert states and states[0] == tuple(int(x) for x in net.initial)
    for a, b, t in zip(states, [*states[1:], r.cycle[0]], trs, strict=True):
        assert _fires(net, a, t) == b
    got = holds_on_lasso(phi, states, len(r.prefix),
                         lambda f, m: atom_value(net, f, np.array(m)))
    assert got == (q == "E")


@settings(max_examples=300, deadline=None)
@given(net=nets(annotations=False, max_places=5, max_transitions=5), data=st.data())
def test_onthefly_equals_complete_product(net: Net, data: st.DataObject) -> None:
    """A and E of a random path formula: the on-the-fly answer, reduced or not, equals
    the complete graph's, and every lasso it gives is a real one that shows it."""
    ss = complete_space(net)
    if ss is None:
        return
    phi = data.draw(path_formulas(atoms(net.n_places, net.n_transitions)))
    for q in "AE":
        want, _ = check_ltl(ss, PathQ(q, phi))
        for reduce in (False, True):
            r = check_ltl_onthefly(net, PathQ(q, phi), reduce=reduce)
            assert r.holds == want, (q, phi, reduce)
            if (q == "A") != r.holds:
                _check_lasso(net, r, phi, q)


@settings(max_examples=300, deadline=None)
@given(net=nets(annotations=False, max_places=4, max_transitions=4), data=st.data())
def test_local_ctl_equals_fixpoints(net: Net, data: st.DataObject) -> None:
    """Random CTL formulas: the local search's answer at the initial marking equals the
    complete graph's fixpoints (petrictl.analysis.ctl)."""
    ss = complete_space(net)
    if ss is None:
        return
    f = data.draw(ctl_formulas(atoms(net.n_places, net.n_transitions)))
    assert check_ctl_onthefly(net, f) == bool(Graph(ss).sat(f)[0]), f


@st.composite
def _cycles(draw: st.DrawFn) -> Net:
    """Two to four independent cycles of two or three places, one token each: the
    interleavings stubborn sets cut."""
    places, moves = [], {}
    for i in range(draw(st.integers(2, 4))):
        k = draw(st.integers(2, 3))
        names = [f"c{i}_{j}" for j in range(k)]
        places += [names[0] + "=1", *names[1:]]
        moves |= {f"t{i}_{j}": f"{names[j]} -> {names[(j + 1) % k]}" for j in range(k)}
        if draw(st.booleans()):  # a way out: the cycle can end in a deadlock
            moves[f"x{i}"] = f"{names[-1]} ->"
    return small_net(" ".join(places), moves)


@settings(max_examples=200, deadline=None)
@given(net=_cycles(), data=st.data())
def test_stubborn_sets_keep_the_answer_on_concurrent_nets(net: Net,
                                                           data: st.DataObject) -> None:
    """On nets of independent parts (where the reduction fires few transitions), random
    X-free formulas get the complete graph's answer with stubborn sets."""
    ss = complete_space(net)
    if ss is None:
        return
    phi = data.draw(path_formulas(atoms(net.n_places, net.n_transitions))
                    .filter(lambda f: not uses_next(f)))
    for q in "AE":
        want, _ = check_ltl(ss, PathQ(q, phi))
        r = check_ltl_onthefly(net, PathQ(q, phi), reduce=True)
        assert r.holds == want, (q, phi)
        if (q == "A") != r.holds:
            _check_lasso(net, r, phi, q)


def test_stubborn_sets_shrink_the_search() -> None:
    """Eight independent lines and a formula about the first: the reduced search
    visits far fewer product states than the plain one, with the same answer."""
    net = independent_lines(8, 3)
    q = parse_query(net, "A F o0_2").state
    plain, red = check_ltl_onthefly(net, q, reduce=False), check_ltl_onthefly(net, q)
    assert plain.holds and red.holds
    assert red.states * 10 < plain.states


def test_uses_next() -> None:
    from petrictl.io import read_net

    net = read_net("nets/blocks3/net.yaml")
    assert uses_next(parse_query(net, "A (p1 U X p4)").state.arg)
    assert not uses_next(parse_query(net, "A G (p1 -> F p7)").state.arg)


def test_violation_found_on_a_huge_net() -> None:
    """Twenty independent toggles: 2^20 markings, but ``G (b0 < 1)`` fails after one
    firing and the search stops there; a formula that holds runs into the state cap."""
    n = 20
    places = " ".join(f"a{i}=1 b{i}" for i in range(n))
    moves = {f"t{i}": f"a{i} -> b{i}" for i in range(n)} | \
        {f"u{i}": f"b{i} -> a{i}" for i in range(n)}
    net = small_net(places, moves)
    def always(text: str) -> PathQ:
        return PathQ("A", Temporal("G", (parse_state(net, text),)))

    r = check_ltl_onthefly(net, always("b0 < 1"), reduce=False)
    assert not r.holds and r.states < 2000
    with pytest.raises(BudgetExceeded):
        check_ltl_onthefly(net, always("b0 < 2"), reduce=False, max_states=1000)


def test_query_falls_back_to_the_search_when_the_space_is_cut() -> None:
    """``petrictl query`` on an LTL formula whose state space passes --max-states: the
    on-the-fly search gives the counterexample, a lasso of named transitions."""
    from petrictl.analysis.query import check

    n = 12
    places = " ".join(f"a{i}=1 b{i}" for i in range(n))
    moves = {f"t{i}": f"a{i} -> b{i}" for i in range(n)} | \
        {f"u{i}": f"b{i} -> a{i}" for i in range(n)}
    net = small_net(places, moves)
    q = parse_query(net, "A F (b0 >= 1)")
    assert q.quantifier == "LTL"
    a = check(net, q, max_states=100)
    assert not a.holds and a.method == "on the fly" and a.cycle
    m = net.initial
    for t in (a.witness or []) + a.cycle:
        m = net.fire(m, t)
    assert net.marking_dict(m) == a.marking  # the cycle returns to where it starts
    assert all(t != "t0" for t in (a.witness or []) + a.cycle)  # b0 never marked
