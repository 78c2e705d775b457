"""Bounds, liveness, deadlocks, reversibility and home markings on real and classic nets."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import blocks3, example, fms2, kanban
from hypothesis import given, settings
from hypothesis import strategies as st
from nets_small import small_net

from petrictl.analysis import coverability as cov
from petrictl.analysis import properties
from petrictl.analysis.coverability import coverability, pump_witnesses, pumps
from petrictl.analysis.properties import (
    Liveness,
    boundedness,
    bounds,
    liveness,
    net_liveness,
    strong_components,
    tarjan_scc,
)
from petrictl.analysis.statespace import explore
from petrictl.errors import BudgetExceeded
from petrictl.net import Net, NetBuilder


def philosophers(n: int) -> Net:
    """The dining philosophers, each taking the left fork, then the right one."""
    b = NetBuilder(f"phil{n}")
    for i in range(n):
        b.add_place(f"think{i}", tokens=1)
        b.add_place(f"fork{i}", tokens=1)
        b.add_place(f"left{i}")
        b.add_place(f"eat{i}")
    for i in range(n):
        right = f"fork{(i + 1) % n}"
        b.add_transition(f"take_left{i}")
        for p in (f"think{i}", f"fork{i}"):
            b.add_arc(p, f"take_left{i}")
        b.add_arc(f"take_left{i}", f"left{i}")
        b.add_transition(f"take_right{i}")
        for p in (f"left{i}", right):
            b.add_arc(p, f"take_right{i}")
        b.add_arc(f"take_right{i}", f"eat{i}")
        b.add_transition(f"release{i}")
        b.add_arc(f"eat{i}", f"release{i}")
        for p in (f"think{i}", f"fork{i}", right):
            b.add_arc(f"release{i}", p)
    return b.build()


def assert_live_reversible(lv: Liveness, n_states: int) -> None:
    assert lv.live and set(lv.levels.values()) == {"L4"}
    assert lv.reversible and len(lv.deadlocks) == 0 and lv.deadlock_witness is None
    assert len(lv.home_markings) == n_states and lv.n_terminal == 1
    assert lv.not_live_witness == {}


@pytest.mark.parametrize("net", [kanban(2), fms2()], ids=["kanban2", "fms2"])
def test_contest_models_are_live_and_reversible(net: Net) -> None:
    ss = explore(net)
    assert_live_reversible(liveness(ss), ss.n_states())


def same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    """True when two labellings put the same nodes together."""
    pairs = set(zip(a.tolist(), b.tolist(), strict=True))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 30).flatmap(lambda n: st.tuples(
    st.just(n), st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
                         max_size=4 * n))))
def test_tarjan_matches_scipy(graph: tuple[int, list[tuple[int, int]]]) -> None:
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    n, edges = graph
    src = np.array([e[0] for e in edges], dtype=np.int64)
    dst = np.array([e[1] for e in edges], dtype=np.int64)
    k, labels = tarjan_scc(n, src, dst)
    adj = csr_matrix((np.ones(len(edges)), (src, dst)), shape=(n, n))
    k2, labels2 = connected_components(adj, directed=True, connection="strong")
    assert k == k2 and same_partition(labels, labels2)


@pytest.mark.parametrize("net", [kanban(2), fms2(), philosophers(3), blocks3()],
                         ids=["kanban2", "fms2", "phil3", "blocks3"])
def test_both_component_algorithms_give_the_same_verdicts(
        net: Net, monkeypatch: pytest.MonkeyPatch) -> None:
    ss = explore(net)
    small = liveness(ss)
    monkeypatch.setattr(properties, "SMALL_GRAPH_EDGES", 0)  # force SciPy's csgraph
    big = liveness(ss)
    assert big.levels == small.levels and big.reversible == small.reversible
    assert big.home_markings.tolist() == small.home_markings.tolist()
    assert big.not_live_witness == small.not_live_witness
    assert (big.n_components, big.n_terminal) == (small.n_components, small.n_terminal)


def test_kanban_bounds() -> None:
    b = bounds(explore(kanban(3)))
    assert b.bound == 3 and not b.safe and b.max_tokens_per_marking == 12
    net = kanban(3)
    for p, seq in b.witness.items():  # each witness reaches a marking where p peaks
        end = net.fire_sequence(net.initial, seq)[-1]
        assert end[net.place_index[p]] == b.places[p]


@pytest.mark.parametrize("n", [2, 3, 5])
def test_philosophers_deadlock_and_nothing_is_live(n: int) -> None:
    net = philosophers(n)
    ss = explore(net)
    lv = liveness(ss)
    assert not lv.live and "L4" not in lv.levels.values()
    assert set(lv.levels.values()) == {"L3"}  # each can eat again and again, but may starve
    assert len(lv.deadlocks) == 1  # all holding their left fork
    end = net.fire_sequence(net.initial, lv.deadlock_witness)[-1]
    assert not net.enabled(end)
    assert all(end[net.place_index[f"left{i}"]] == 1 for i in range(n))
    assert not lv.reversible
    assert lv.home_markings.tolist() == lv.deadlocks.tolist()
    assert bounds(ss).safe


def test_example_philosophers_net() -> None:
    lv = liveness(explore(example("classic/philosophers")))
    assert len(lv.deadlocks) >= 1 and "L4" not in lv.levels.values()


def test_blocks3_every_transition_l1_goal_is_the_deadlock() -> None:
    net = blocks3()
    ss = explore(net)
    lv = liveness(ss)
    assert lv.levels == {"t1": "L1", "t2": "L1", "t3": "L1"} and not lv.live
    assert [ss.marking(int(i)).tolist() for i in lv.deadlocks] == [list(net.goal)]
    assert lv.deadlock_witness == ["t1", "t2", "t3"]
    assert not lv.reversible
    assert [ss.marking(int(i)).tolist() for i in lv.home_markings] == [list(net.goal)]
    n, labels, terminal = strong_components(ss)
    assert n == 5 and terminal.sum() == 1 and terminal[labels[ss.index_of(net.goal)]]
    b = bounds(ss)
    assert b.safe and b.max_tokens_per_marking == 3


def test_levels_l0_l1_l3_l4_side_by_side() -> None:
    # a --go--> b <--back/forth--> c, and a dead transition needing d
    net = small_net("a=1 b c d", {"go": "a -> b", "forth": "b -> c", "back": "c -> b",
                                  "never": "d -> a",
                                  "spin": "a -> a"},  # a self-loop on a: fires only before `go`
                    name="levels")
    lv = liveness(explore(net))
    assert lv.levels == {"go": "L1", "forth": "L4", "back": "L4", "never": "L0", "spin": "L3"}
    assert not lv.reversible and len(lv.deadlocks) == 0
    assert lv.level_at_least("spin", "L2") and not lv.level_at_least("go", "L2")


def test_incomplete_space_has_no_liveness_verdict() -> None:
    ss = explore(kanban(2), max_states=100)
    with pytest.raises(BudgetExceeded) as info:
        liveness(ss)
    assert "max-states 100" in str(info.value) and info.value.exit_code == 3
    r = net_liveness(kanban(2), max_states=100)
    assert r.live is None and not r.complete and set(r.levels.values()) == {"unknown"}
    assert boundedness(kanban(2), max_states=100).bounded is None


def test_boundedness_of_a_bounded_net() -> None:
    r = boundedness(fms2())
    assert r.bounded is True and r.bound == 3 and r.safe is False and r.witness == []
    # FMS-2 adds tokens (no conservation proof) and is small: the finite graph decides
    assert r.method.startswith("exhaustive")
    assert boundedness(blocks3()).safe is True


def test_boundedness_of_the_generator() -> None:
    net = example("classic/generator")
    r = boundedness(net)
    assert r.bounded is False and r.bound == "omega" and r.complete
    cg = coverability(net)
    assert r.places == cg.bounds_by_place()
    assert set(r.growing) == {p for p, b in r.places.items() if b == "omega"}
    ms = net.fire_sequence(net.initial, r.witness)
    small, big = ms[r.pump_from], ms[-1]
    assert np.all(big >= small) and np.any(big > small)
    for p in r.growing:
        assert pumps(net, None, r.witnesses[p], r.pumps[p], p)


def pump_with_dead() -> Net:
    """``a`` pumps tokens into ``b``; ``z`` needs a token in ``c``, which nothing fills."""
    return small_net("a=1 b c", {"pump": "a -> a b", "drain": "b ->", "z": "c -> a"},
                     name="pumpdead")


def test_liveness_on_unbounded_nets_decides_only_dead_transitions() -> None:
    r = net_liveness(pump_with_dead())
    assert r.live is False and r.detail is None and r.unbounded is not None
    assert r.levels == {"pump": "unknown", "drain": "unknown", "z": "L0"}
    r = net_liveness(example("classic/generator"))
    assert r.live is None and r.complete and "L0" not in r.levels.values()


def test_coverability_bounds_and_dead_on_an_unbounded_net() -> None:
    cg = coverability(pump_with_dead())
    assert cg.complete and not cg.bounded
    assert cg.bounds_by_place() == {"a": 1, "b": "omega", "c": 0}
    assert cg.dead() == ["z"]
    assert cg.witness["b"] == ["pump"] and cg.pump_from["b"] == 0 and cg.exact["b"]
    assert cg.marking_dict(1) == {"a": 1, "b": "omega"}


def needs_two() -> Net:
    """``arrive`` fills ``q`` one token at a time; ``eat`` needs two of them to fill ``r``.
    The coverability tree reaches ``r = ω`` by ``arrive eat``, which does not fire."""
    return small_net("q r", {"arrive": "-> q", "eat": "2*q -> r"}, name="needs2")


def test_every_omega_place_gets_a_witness_that_fires() -> None:
    net = needs_two()
    cg = coverability(net)
    assert cg.bounds_by_place() == {"q": "omega", "r": "omega"}
    assert cg.witness["r"] == ["arrive", "eat"] and not pumps(net, None, ["arrive", "eat"],
                                                               cg.pump_from["r"], "r")
    r = boundedness(net)
    assert r.growing == ["q", "r"] and set(r.witnesses) == {"q", "r"}
    for p in r.growing:
        assert pumps(net, None, r.witnesses[p], r.pumps[p], p)
    assert r.witnesses["r"] == ["arrive", "arrive", "eat"] and r.pumps["r"] == 0
    assert pump_witnesses(net, ["r"], max_states=2) == {}  # out of budget: none, no guess


def test_coverability_reports_progress(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = iter(float(i) for i in range(10**6))
    monkeypatch.setattr(cov.time, "perf_counter", lambda: next(clock))
    seen: list = []
    cg = cov.coverability(kanban(1), progress=seen.append)
    assert seen and all(0 < p.states <= cg.n_nodes() for p in seen)
    assert [p.states for p in seen] == sorted(p.states for p in seen)


def test_coverability_budget() -> None:
    cg = coverability(kanban(2), max_nodes=50)
    assert not cg.complete and cg.cut == "max-states 50" and cg.n_nodes() == 50
