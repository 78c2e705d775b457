"""The net model: validation refusals, markings, the token game against a plain reference,
and the behaviour the example nets claim (checked by a plain breadth-first search)."""

from __future__ import annotations

import re
from collections import deque

import numpy as np
import pytest
from conftest import blocks3, example, fms2, kanban
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nets_strategies import nets

from petrictl.errors import InputError, NetValidationError, NotEnabled
from petrictl.net import Net, NetBuilder, format_marking, parse_marking, parse_marking_spec


# ----- a plain reference: dictionaries, no NumPy ---------------------------------------------
def ref_arcs(net: Net) -> tuple[dict[str, dict[str, int]], dict[str, dict[str, int]]]:
    """Pre and post of every transition as {transition: {place: weight}}, from the matrices."""
    pre = {t.id: {} for t in net.transitions}
    post = {t.id: {} for t in net.transitions}
    for ti, t in enumerate(net.transitions):
        for pi, p in enumerate(net.places):
            if int(net.pre[ti][pi]):
                pre[t.id][p.id] = int(net.pre[ti][pi])
            if int(net.post[ti][pi]):
                post[t.id][p.id] = int(net.post[ti][pi])
    return pre, post


def ref_enabled(pre: dict[str, dict[str, int]], m: dict[str, int]) -> list[str]:
    return [t for t, need in pre.items() if all(m.get(p, 0) >= w for p, w in need.items())]


def ref_fire(pre, post, m: dict[str, int], t: str) -> dict[str, int]:
    out = dict(m)
    for p, w in pre[t].items():
        out[p] = out.get(p, 0) - w
    for p, w in post[t].items():
        out[p] = out.get(p, 0) + w
    return {p: k for p, k in out.items() if k}


def ref_reachable(net: Net, limit: int = 200_000) -> dict[tuple, list[tuple[str, tuple]]]:
    """Reachability graph {marking: [(t, marking')]} by plain BFS (bounded by ``limit``)."""
    pre, post = ref_arcs(net)
    order = net.place_ids
    start = tuple(int(x) for x in net.initial)
    graph: dict[tuple, list[tuple[str, tuple]]] = {}
    queue = deque([start])
    graph[start] = []
    while queue:
        key = queue.popleft()
        m = {p: k for p, k in zip(order, key, strict=True) if k}
        for t in ref_enabled(pre, m):
            nxt = ref_fire(pre, post, m, t)
            nkey = tuple(nxt.get(p, 0) for p in order)
            graph[key].append((t, nkey))
            if nkey not in graph:
                if len(graph) >= limit:
                    raise RuntimeError("state space over the limit")
                graph[nkey] = []
                queue.append(nkey)
    return graph


# ----- the builder refuses invalid nets, naming the problem ---------------------------------
def _builder() -> NetBuilder:
    b = NetBuilder("n")
    b.add_place("a", tokens=1)
    b.add_place("b")
    b.add_transition("t")
    b.add_arc("a", "t")
    b.add_arc("t", "b")
    return b


@pytest.mark.parametrize("change, words", [
    (lambda b: b.add_place("a"), "duplicate id 'a'"),
    (lambda b: b.add_transition("a"), "duplicate id 'a'"),
    (lambda b: b.add_place("t"), "duplicate id 't'"),
    (lambda b: b.add_arc("zz", "t"), "unknown source 'zz'"),
    (lambda b: b.add_arc("t", "zz"), "unknown target 'zz'"),
    (lambda b: b.add_arc("a", "b"), "arc a->b: joins two places"),
    (lambda b: (b.add_transition("u"), b.add_arc("t", "u")), "arc t->u: joins two transitions"),
    (lambda b: b.add_arc("a", "t", 0), "weight 0 is not positive"),
    (lambda b: b.add_arc("a", "t", -2), "weight -2 is not positive"),
    (lambda b: b.add_arc("a", "t", 1.5), "weight 1.5 is not an integer"),
    (lambda b: b.add_arc("a", "t", True), "is not an integer"),
    (lambda b: b.set_marking("goal", {"a": -1}), "marking goal: negative tokens (-1) on a"),
    (lambda b: b.set_marking("goal", {"a": 0.5}), "tokens 0.5 on a is not an integer"),
    (lambda b: b.set_marking("goal", {"zz": 1}), "marking goal: unknown place 'zz'"),
    (lambda b: b.add_place("c", tokens=-3), "negative tokens (-3) on c"),
    (lambda b: b.add_place("c", tokens="x"), "tokens 'x' on c is not an integer"),
    (lambda b: b.add_arc("a", "t", 2**70), f"weight {2**70} is over the limit of 2**62"),
    (lambda b: b.set_marking("goal", {"a": 10**30}), "tokens on a is over the limit of 2**62"),
    (lambda b: (b.add_transition("f", kind="outcome", outcome_of="t"), b.add_arc("b", "f")),
     "transition f: its preset differs from that of t"),
    (lambda b: b.add_transition("f", kind="outcome"), "an outcome needs 'outcome_of'"),
    (lambda b: b.add_transition("f", kind="outcome", outcome_of="zz"),
     "outcome_of names unknown transition 'zz'"),
    (lambda b: b.add_transition("f", outcome_of="t"), "outcome_of is only for outcome"),
    (lambda b: b.add_transition("f", kind="magic"), "kind 'magic' is not one of"),
    (lambda b: b.add_transition("f", cost=-1), "cost -1 is not a non-negative number"),
    (lambda b: b.add_place(""), "empty or non-text id"),
    (lambda b: b.add_place("c", state={"at": "R"}), "bad state"),
])
def test_builder_refusals(change, words) -> None:
    b = _builder()
    change(b)
    with pytest.raises(NetValidationError, match=re.escape(words)):
        b.build(source="n.yaml")


def test_all_problems_are_listed_at_once() -> None:
    b = _builder()
    b.add_place("a")
    b.add_arc("a", "zz")
    b.add_arc("a", "t", 0)
    with pytest.raises(NetValidationError) as info:
        b.build(source="n.yaml")
    assert len(info.value.problems) == 3
    assert all(line.startswith("n.yaml: ") for line in info.value.lines)


def test_outcome_with_the_same_preset_is_accepted() -> None:
    b = _builder()
    b.add_place("c")
    b.add_transition("f", kind="outcome", outcome_of="t")
    b.add_arc("a", "f")
    b.add_arc("f", "c")
    net = b.build()
    assert net.outcomes_of("t")[0].id == "f"
    assert list(net.choosable) == [True, False]


def test_net_is_frozen() -> None:
    net = blocks3()
    with pytest.raises(ValueError):
        net.pre[0, 0] = 5
    with pytest.raises(AttributeError):
        net.name = "other"  # type: ignore[misc]


# ----- markings -----------------------------------------------------------------------------
def test_marking_syntax() -> None:
    net = blocks3()
    assert parse_marking_spec("p1, p2=2 ,p1") == {"p1": 2, "p2": 2}
    assert net.marking_dict(parse_marking(net, "p4,p5,p6")) == {"p4": 1, "p5": 1, "p6": 1}
    assert net.marking_dict(parse_marking(net, "mu4")) == {"p4": 1, "p5": 1, "p6": 1}
    assert net.marking_dict(parse_marking(net, "p1=3")) == {"p1": 3}
    assert format_marking(net, parse_marking(net, "p2=2,p1")) == "p1,p2=2"
    assert format_marking(net, np.zeros(9, dtype=int)) == "{}"
    assert net.marking_name(parse_marking(net, "p7,p8,p9")) == "mu5"


@pytest.mark.parametrize("text, words", [
    ("p1,zz", "unknown place(s) zz"),
    ("nosuch", "no stored marking is named 'nosuch'"),
    ("p1=x", "bad marking term 'p1=x'"),
    ("p1=-1", "negative tokens in marking term 'p1=-1'"),
    (f"p1={10**30}", "too many tokens in marking term"),
])
def test_bad_markings(text, words) -> None:
    with pytest.raises(InputError, match=re.escape(words)):
        parse_marking(blocks3(), text)


# ----- the token game -----------------------------------------------------------------------
def test_paper_sequences() -> None:
    net = blocks3()
    for seq in (["t1", "t2", "t3"], ["t2", "t1", "t3"]):
        ms = net.fire_sequence(net.initial, seq)
        assert net.marking_name(ms[-1]) == "mu5"
        assert np.array_equal(ms[-1], net.goal)
    assert net.enabled(net.initial) == ["t1", "t2"]


def test_not_enabled_names_the_missing_tokens() -> None:
    net = blocks3()
    with pytest.raises(NotEnabled) as info:
        net.fire(net.initial, "t3")
    assert info.value.missing == {"p4": 1, "p5": 1, "p6": 1}
    assert info.value.exit_code == 1
    with pytest.raises(InputError, match="no transition 'zz'"):
        net.fire(net.initial, "zz")


@pytest.mark.slow  # many generated examples: the full suite runs it
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nets(annotations=False), st.lists(st.integers(0, 10_000), max_size=12),
       st.lists(st.integers(0, 4), min_size=6, max_size=6))
def test_firing_agrees_with_the_plain_reference(net, choices, start) -> None:
    pre, post = ref_arcs(net)
    m_vec = np.array(start[: net.n_places], dtype=np.int64)
    m = {p: k for p, k in zip(net.place_ids, start, strict=False) if k}
    for c in choices:
        enabled = ref_enabled(pre, m)
        assert net.enabled(m_vec) == enabled
        disabled = [t for t in net.transition_ids if t not in enabled]
        for t in disabled:
            with pytest.raises(NotEnabled) as info:
                net.fire(m_vec, t)
            assert info.value.missing == {p: w - m.get(p, 0) for p, w in pre[t].items()
                                          if m.get(p, 0) < w}
        if not enabled:
            break
        t = enabled[c % len(enabled)]
        m = ref_fire(pre, post, m, t)
        m_vec = net.fire(m_vec, t)
        assert net.marking_dict(m_vec) == m


@pytest.mark.slow  # many generated examples: the full suite runs it
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nets())
def test_to_builder_copies_the_net(net) -> None:
    assert net.to_builder().build().same_as(net)


# ----- the contest models and the example nets behave as documented --------------------------
def test_kanban_1_state_space() -> None:
    """Kanban-PT-00001: 160 markings and 616 edges (the contest's published figures)."""
    graph = ref_reachable(kanban(1))
    assert len(graph) == 160
    assert sum(len(v) for v in graph.values()) == 616
    assert kanban(1).marking_dict(kanban(1).initial) == {"P1": 1, "P2": 1, "P3": 1, "P4": 1}


def test_fms2_state_space() -> None:
    graph = ref_reachable(fms2())
    assert len(graph) == 3444
    assert sum(len(v) for v in graph.values()) == 16311


def _terminal_sccs_cover_all(graph) -> bool:
    """Reversibility: the initial marking is reachable from every reachable marking."""
    start = next(iter(graph))
    back: dict[tuple, list[tuple]] = {k: [] for k in graph}
    for k, edges in graph.items():
        for _, nk in edges:
            back[nk].append(k)
    seen = {start}
    queue = deque([start])
    while queue:
        k = queue.popleft()
        for j in back[k]:
            if j not in seen:
                seen.add(j)
                queue.append(j)
    return len(seen) == len(graph)


def test_philosophers_deadlock() -> None:
    net = example("classic/philosophers")
    graph = ref_reachable(net)
    dead = [k for k, v in graph.items() if not v]
    assert dead == [tuple(int(x) for x in net.marking("deadlock"))]
    assert max(max(k) for k in graph) == 1  # safe


def test_producer_consumer_is_3_bounded_live_and_reversible() -> None:
    net = example("classic/producer-consumer")
    graph = ref_reachable(net)
    full = net.place_index["full"]
    assert max(k[full] for k in graph) == 3
    assert all(v for v in graph.values())
    assert _terminal_sccs_cover_all(graph)
    assert {t for v in graph.values() for t, _ in v} == set(net.transition_ids)


def test_workcell_is_live_and_reversible() -> None:
    net = example("classic/workcell")
    graph = ref_reachable(net)
    assert all(v for v in graph.values())
    assert _terminal_sccs_cover_all(graph)  # reversible, so every firing recurs: live
    assert {t for v in graph.values() for t, _ in v} == set(net.transition_ids)


def test_generator_is_unbounded() -> None:
    net = example("classic/generator")
    with pytest.raises(RuntimeError, match="over the limit"):
        ref_reachable(net, limit=2000)
    m = net.initial
    for _ in range(5):
        bigger = net.fire(m, "arrive")
        assert np.all(bigger >= m) and np.any(bigger > m)  # a strictly covering marking
        m = bigger
    assert net.preset("arrive") == {}
    assert net.preset("restock") == {"supplier": 1}
    assert net.postset("restock") == {"supplier": 1, "stock": 1}


@pytest.mark.parametrize("module", ["petrictl.net", "petrictl.io.pnml", "petrictl.io.dot",
                                    "petrictl.deadline", "petrictl.search",
                                    "petrictl.render.graph", "petrictl.render.layout",
                                    "petrictl.render.dot", "petrictl.render.formats",
                                    "petrictl.analysis.tree", "petrictl.analysis.reach",
                                    "petrictl.plan"])
def test_doctests(module) -> None:
    """The examples in the docstrings run."""
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module))
    assert result.attempted > 0 and result.failed == 0
