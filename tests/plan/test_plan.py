"""Tests for petrictl.plan: the paper's known-error cases, real models, and properties
against plain reference searches."""

from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nets_small import small_net

from petrictl import plan as plan_mod
from petrictl.errors import BudgetExceeded, InputError, NoPath
from petrictl.io import read_net
from petrictl.net import Net, NetBuilder
from petrictl.plan import Target, make_target, plan

ROOT = Path(__file__).resolve().parents[2]
BLOCKS = ROOT / "nets" / "blocks3" / "net.yaml"
VIB = ROOT / "tests" / "data" / "nets" / "blocks3-vib.yaml"
KANBAN = ROOT / "tests" / "data" / "Kanban-PT-02000.pnml"


@pytest.fixture(scope="module")
def blocks() -> Net:
    return read_net(BLOCKS)


def kanban(n: int) -> Net:
    """Kanban-PT-0000N: the contest model with its four 2000-token places set to ``n``."""
    net = read_net(KANBAN)
    m = net.initial.copy()
    m[m == 2000] = n
    return net.with_marking("initial", m)


# ----- plain references ------------------------------------------------------------------
def choosable(net: Net) -> list[str]:
    return [t.id for t in net.transitions if t.choosable]


def successors(net: Net, m: tuple[int, ...], ids: list[str]) -> list[tuple[str, tuple]]:
    out = []
    arr = np.array(m)
    for tid in ids:
        if tid in net.enabled(arr):
            out.append((tid, tuple(int(x) for x in net.fire(arr, tid))))
    return out


def reference_bfs(net: Net, src: tuple[int, ...], limit: int = 3000,
                  ids: list[str] | None = None) -> tuple[dict[tuple, int], bool]:
    """Distances of markings from ``src`` by a plain queue BFS, complete layers only.

    Returns the distances and whether the whole reachable set was seen.
    """
    ids = choosable(net) if ids is None else ids
    dist = {src: 0}
    q = deque([src])
    while q:
        m = q.popleft()
        if len(dist) > limit:
            # drop the last, possibly incomplete layer
            cut = dist[m]
            return {k: v for k, v in dist.items() if v <= cut}, False
        for _, s in successors(net, m, ids):
            if s not in dist:
                dist[s] = dist[m] + 1
                q.append(s)
    return dist, True


def reference_dijkstra(net: Net, src: tuple[int, ...], tgt: Target) -> float:
    """Cheapest cost to a marking that reaches ``tgt``; inf when none (finite nets)."""
    ids = choosable(net)
    cost = {t.id: t.cost for t in net.transitions}
    best = {src: 0.0}
    heap = [(0.0, src)]
    while heap:
        g, m = heapq.heappop(heap)
        if g > best[m]:
            continue
        if tgt.satisfied_by(m):
            return g
        for tid, s in successors(net, m, ids):
            ng = g + cost[tid]
            if ng < best.get(s, math.inf):
                best[s] = ng
                heapq.heappush(heap, (ng, s))
    return math.inf


def fires_to(net: Net, src: np.ndarray, path: list[str], tgt: Target) -> bool:
    m = src
    for tid in path:
        assert net.transition(tid).choosable, f"{tid} is not choosable"
        m = net.fire(m, tid)
    return tgt.satisfied_by(m)


# ----- the paper's cases (section VI-A) -----------------------------------------------
def test_mu1_all_shortest_paths(blocks: Net) -> None:
    r = plan(blocks, blocks.marking("mu1"), all_paths=True)
    assert r.paths == [["t1", "t2", "t3"], ["t2", "t1", "t3"]]
    assert r.complete and r.length == 3


def test_mu1_first_shortest_path(blocks: Net) -> None:
    r = plan(blocks, blocks.marking("mu1"))
    assert r.paths == [["t1", "t2", "t3"]]
    assert r.explored == 4  # mu1, mu2, mu3, mu4 expanded; mu5 found in the next layer


@pytest.mark.parametrize(("start", "expected"), [
    ("mu1", ["t1", "t2", "t3"]), ("mu2", ["t2", "t3"]), ("mu3", ["t1", "t3"]),
    ("mu4", ["t3"]), ("mu5", [])])
def test_known_error_replanning(blocks: Net, start: str, expected: list[str]) -> None:
    for by in ("count", "cost"):
        r = plan(blocks, blocks.marking(start), by=by)
        assert r.paths == [expected]
        assert fires_to(blocks, blocks.marking(start), r.path, make_target(blocks))


def test_goal_to_mu1_has_no_plan(blocks: Net) -> None:
    with pytest.raises(NoPath, match="unreachable") as info:
        plan(blocks, blocks.marking("mu5"), blocks.marking("mu1"))
    assert info.value.exit_code == 1


def test_table_iii_valid_markings_are_the_reachable_ones(blocks: Net) -> None:
    table = {tuple(blocks.markings[f"mu{k}"]) for k in range(1, 6)}
    reach, complete = reference_bfs(blocks, tuple(blocks.markings["mu1"]),
                                    ids=list(blocks.transition_ids))
    assert complete and set(reach) == table
    for m in table:  # each one is a known error the planner recovers from
        assert fires_to(blocks, np.array(m), plan(blocks, np.array(m)).path,
                        make_target(blocks))
    # an exact target outside Table III is unreachable: the search says how much it saw
    with pytest.raises(NoPath, match="explored all 5 reachable markings"):
        plan(blocks, blocks.marking("mu1"), cover={"p7": 1, "p1": 1})


def test_unreachable_after_full_search_counts_markings(blocks: Net) -> None:
    with pytest.raises(NoPath) as info:
        plan(blocks, blocks.marking("mu1"), cover={"p4": 1, "p7": 1})
    assert info.value.explored == 5
    assert "explored all 5 reachable markings" in str(info.value)


# ----- outcome transitions are never chosen ------------------------------------------
def test_outcome_never_chosen_on_the_vib_net() -> None:
    net = read_net(VIB)
    r = plan(net, net.marking("mu4"), all_paths=True)
    assert r.paths == [["t3"]]  # not t4 (the outcome) then t5
    # from the tilted state the learned recovery finishes the task
    tilted = net.vector({"p6": 1, "p7": 1, "p10": 1})
    assert plan(net, tilted).paths == [["t5"]]
    # the tilted state itself can only be produced by the outcome: no plan to it
    with pytest.raises(NoPath):
        plan(net, net.marking("mu4"), cover={"p10": 1})


def test_outcome_only_route_is_no_route() -> None:
    net = small_net("a=1 b c", {"act": "a -> b", "out": "a -> c"},
                    kinds={"out": "outcome of act"}, name="o")
    assert plan(net, net.initial, cover={"b": 1}).paths == [["act"]]
    with pytest.raises(NoPath):
        plan(net, net.initial, cover={"c": 1})


# ----- targets, input and budgets -----------------------------------------------------
def test_cover_forms_agree(blocks: Net) -> None:
    a = plan(blocks, blocks.initial, cover={"p9": 1}).paths
    vec = blocks.vector({"p9": 1})
    b = plan(blocks, blocks.initial, cover=vec).paths
    c = plan(blocks, blocks.initial, cover=(np.ones(9, dtype=int), vec > 0)).paths
    assert a == b == c == [["t1", "t2", "t3"]]


def test_bad_input(blocks: Net) -> None:
    with pytest.raises(InputError, match="not both"):
        plan(blocks, blocks.initial, blocks.goal, cover={"p9": 1})
    with pytest.raises(InputError, match="9 places"):
        plan(blocks, [1, 1, 1])
    with pytest.raises(InputError, match="negative"):
        plan(blocks, [-1] + [0] * 8)
    with pytest.raises(InputError, match="unknown place"):
        plan(blocks, blocks.initial, cover={"nope": 1})
    with pytest.raises(InputError):
        plan(blocks, blocks.initial, by="speed")
    with pytest.raises(InputError, match="no goal"):
        plan(small_net("a=1", {}, name="nogoal"), [1])


def test_state_budget_and_timeout() -> None:
    net = kanban(2)
    with pytest.raises(BudgetExceeded) as info:
        plan(net, net.initial, cover={"Pout1": 3}, max_states=50)
    assert info.value.exit_code == 3
    assert info.value.explored <= 50
    with pytest.raises(BudgetExceeded, match="time budget"):
        plan(net, net.initial, cover={"Pout1": 3}, timeout=0)
    with pytest.raises(BudgetExceeded):
        plan(net, net.initial, cover={"Pout1": 3}, by="cost", max_states=50)


def test_budget_is_enough_when_the_plan_fits(blocks: Net) -> None:
    assert plan(blocks, blocks.initial, max_states=4).path == ["t1", "t2", "t3"]
    with pytest.raises(BudgetExceeded):
        plan(blocks, blocks.initial, max_states=3)


# ----- real models: both engines, published state counts ------------------------------
@pytest.mark.parametrize(("n", "reachable"), [(1, 160), (2, 4600)])
def test_kanban_unreachable_explores_the_whole_space(n: int, reachable: int,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    net = kanban(n)
    for layer in (plan_mod.NUMPY_LAYER, 0, 10**9):
        monkeypatch.setattr(plan_mod, "NUMPY_LAYER", layer)
        with pytest.raises(NoPath) as info:
            plan(net, net.initial, cover={"Pout1": n + 1})
        assert info.value.explored == reachable


@pytest.mark.slow  # many generated examples: the full suite runs it
def test_kanban_engines_agree_with_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    net = kanban(2)
    src = tuple(int(x) for x in net.initial)
    dist, complete = reference_bfs(net, src, limit=10**6)
    assert complete and len(dist) == 4600
    tgt = Target(tuple(int(x) for x in net.vector({"Pout1": 2, "Pout4": 1})), exact=False)
    want = min(d for m, d in dist.items() if tgt.satisfied_by(m))
    results = []
    for layer in (0, 10**9):
        monkeypatch.setattr(plan_mod, "NUMPY_LAYER", layer)
        r = plan(net, net.initial, cover={"Pout1": 2, "Pout4": 1}, all_paths=True,
                 max_paths=50)
        assert r.length == want
        assert all(fires_to(net, net.initial, p, tgt) for p in r.paths)
        assert r.paths == sorted(r.paths, key=lambda p: [net.transition_index[t] for t in p])
        assert r.paths[0] == plan(net, net.initial, cover={"Pout1": 2, "Pout4": 1}).path
        assert ("numpy" in r.method) == (layer == 0)
        results.append((r.paths, r.explored, r.complete))
    assert results[0] == results[1]


def test_kanban4_deep_cover_stops_early() -> None:
    net = kanban(4)
    r = plan(net, net.initial, cover={"Pout1": 4})
    tgt = make_target(net, cover={"Pout1": 4})
    assert fires_to(net, net.initial, r.path, tgt)
    assert r.explored < 454_475  # stops at the layer where the target appears


def test_wide_keys_and_widening(monkeypatch: pytest.MonkeyPatch) -> None:
    """Markings that need more than one 64-bit word, and fields that must grow."""
    b = NetBuilder("wide")
    k = 9
    for i in range(k):
        b.add_place(f"p{i}", tokens=900)
    b.add_place("sink")
    for i in range(k):
        b.add_transition(f"t{i}")
        b.add_arc(f"p{i}", f"t{i}")
        b.add_arc(f"t{i}", f"p{(i + 1) % k}")
        b.add_arc(f"t{i}", "sink")
    net = b.build()
    out = []
    for layer in (0, 10**9):
        monkeypatch.setattr(plan_mod, "NUMPY_LAYER", layer)
        r = plan(net, net.initial, cover={"sink": 3, "p1": 902}, all_paths=True)
        out.append((r.paths, r.explored))
    assert out[0] == out[1]
    assert out[0][0][0] == ["t0", "t0", "t0"]
    assert all(len(p) == 3 and p.count("t0") >= 2 and "t1" not in p for p in out[0][0])
    # a generator: the count in `c` grows beyond every initial field width
    gen = small_net("c d=1", {"inc": "d -> d c", "dbl": "d -> d 7*c"}, name="gen")
    got = []
    for layer in (0, 10**9):
        monkeypatch.setattr(plan_mod, "NUMPY_LAYER", layer)
        got.append(plan(gen, gen.initial, cover={"c": 300}).path)
    assert got[0] == got[1]
    assert got[0] == ["dbl"] * 43  # 43 * 7 = 301 >= 300; fewer firings cannot reach it


# ----- properties against plain references --------------------------------------------
@st.composite
def small_nets(draw: st.DrawFn, max_places: int = 5, max_transitions: int = 5) -> Net:
    """Random small P/T nets with weights up to 2; some transitions are outcomes of t0
    (same preset as t0), some recoveries, with random costs."""
    n_p = draw(st.integers(1, max_places))
    n_t = draw(st.integers(1, max_transitions))
    weights = st.lists(st.integers(0, 2), min_size=n_p, max_size=n_p)
    pre = [draw(weights) for _ in range(n_t)]
    post = [draw(weights) for _ in range(n_t)]
    b = NetBuilder("random")
    for i in range(n_p):
        b.add_place(f"p{i}", tokens=draw(st.integers(0, 2)))
    for j in range(n_t):
        kind = "action" if j == 0 else draw(
            st.sampled_from(["action", "action", "recovery", "outcome"]))
        cost = draw(st.sampled_from([0.0, 0.5, 1.0, 2.0, 3.0]))
        b.add_transition(f"t{j}", kind=kind, cost=cost,
                         outcome_of="t0" if kind == "outcome" else None)
        row = pre[0] if kind == "outcome" else pre[j]
        for i in range(n_p):
            if row[i]:
                b.add_arc(f"p{i}", f"t{j}", row[i])
            if post[j][i]:
                b.add_arc(f"t{j}", f"p{i}", post[j][i])
    return b.build()


SETTINGS = settings(max_examples=120, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.slow  # many generated examples: the full suite runs it
@SETTINGS
@given(net=small_nets(), data=st.data())
def test_plan_length_matches_reference_bfs(net: Net, data: st.DataObject) -> None:
    src = tuple(int(x) for x in net.initial)
    dist, _ = reference_bfs(net, src, limit=400)
    marks = sorted(dist)
    m = data.draw(st.sampled_from(marks))
    exact = data.draw(st.booleans())
    tgt = Target(m, exact=True) if exact else Target(
        tuple(data.draw(st.integers(0, x)) for x in m), exact=False)
    want = min(d for k, d in dist.items() if tgt.satisfied_by(k))
    results = []
    saved = plan_mod.NUMPY_LAYER
    for layer in (0, 10**9):
        plan_mod.NUMPY_LAYER = layer
        try:
            kw = {"target": np.array(m)} if exact else {"cover": np.array(tgt.tokens)}
            r = plan(net, net.initial, all_paths=True, max_paths=200, max_states=5000, **kw)
        finally:
            plan_mod.NUMPY_LAYER = saved
        assert r.length == want
        assert all(fires_to(net, net.initial, p, tgt) for p in r.paths)
        first = plan(net, net.initial, max_states=5000, **kw).path
        assert first == r.paths[0]
        results.append((r.paths, r.explored))
    assert results[0] == results[1]
    # all shortest paths == brute force over every sequence of that length
    if want <= 3:
        ids = choosable(net)
        brute = []
        for seq in itertools.product(ids, repeat=want):
            mm = net.initial
            ok = True
            for tid in seq:
                if tid not in net.enabled(mm):
                    ok = False
                    break
                mm = net.fire(mm, tid)
            if ok and tgt.satisfied_by(mm):
                brute.append(list(seq))
        brute.sort(key=lambda p: [net.transition_index[t] for t in p])
        assert results[0][0] == brute[:200]


@pytest.mark.slow  # many generated examples: the full suite runs it
@SETTINGS
@given(net=small_nets(max_places=4, max_transitions=4), data=st.data())
def test_unreachable_when_reference_is_exhaustive(net: Net, data: st.DataObject) -> None:
    src = tuple(int(x) for x in net.initial)
    dist, complete = reference_bfs(net, src, limit=400)
    if not complete:
        return
    cover = tuple(data.draw(st.integers(0, 3)) for _ in src)
    tgt = Target(cover, exact=False)
    if any(tgt.satisfied_by(m) for m in dist):
        assert plan(net, net.initial, cover=np.array(cover)).length == min(
            d for m, d in dist.items() if tgt.satisfied_by(m))
    else:
        with pytest.raises(NoPath) as info:
            plan(net, net.initial, cover=np.array(cover))
        assert info.value.explored in (0, len(dist))


@pytest.mark.slow  # many generated examples: the full suite runs it
@SETTINGS
@given(net=small_nets(max_places=4, max_transitions=5), data=st.data())
def test_cost_matches_reference_dijkstra(net: Net, data: st.DataObject) -> None:
    src = tuple(int(x) for x in net.initial)
    dist, complete = reference_bfs(net, src, limit=300)
    if not complete:
        return  # cheapest costs on infinite nets need not be attained
    m = data.draw(st.sampled_from(sorted(dist)))
    tgt = Target(m, exact=True)
    want = reference_dijkstra(net, src, tgt)
    cost = {t.id: t.cost for t in net.transitions}
    for all_paths in (False, True):
        r = plan(net, net.initial, np.array(m), by="cost", all_paths=all_paths,
                 max_paths=100)
        assert r.cost == pytest.approx(want)
        for p in r.paths:
            assert fires_to(net, net.initial, p, tgt)
            assert sum(cost[t] for t in p) == pytest.approx(want)


def test_cost_prefers_many_cheap_actions_over_one_dear_one() -> None:
    """A* must stay exact when several cheap firings beat one that does it all at once."""
    net = small_net("src=1 out", {"big": "src -> src 3*out", "small": "src -> src out"},
                    costs={"big": 3.0, "small": 0.9}, name="cheap")
    r = plan(net, net.initial, cover={"out": 3}, by="cost")
    assert r.paths == [["small", "small", "small"]]
    assert r.cost == pytest.approx(2.7)
    assert plan(net, net.initial, cover={"out": 3}).paths == [["big"]]  # fewest actions


def test_cost_search_reports_exhaustion() -> None:
    net = small_net("a=1 b c", {"go": "a -> b", "back": "b -> a", "make": "2*a -> c"},
                    costs={"go": 1.0, "back": 2.0, "make": 1.0}, name="loop")
    with pytest.raises(NoPath, match="explored all 2 reachable markings"):
        plan(net, net.initial, cover={"c": 1}, by="cost")
    assert plan(net, net.initial, cover={"b": 1}, by="cost").paths == [["go"]]


@pytest.mark.parametrize("layer", [plan_mod.NUMPY_LAYER, 0, 10**9])
def test_fms2_unreachable_explores_the_published_state_count(
        layer: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """FMS with N = 2: the contest publishes 3,444 reachable markings."""
    net = read_net(ROOT / "tests" / "data" / "fms-2.pnml")
    monkeypatch.setattr(plan_mod, "NUMPY_LAYER", layer)
    with pytest.raises(NoPath) as info:
        plan(net, net.initial, cover={"P2s": 13})
    assert info.value.explored == 3444
    r = plan(net, net.initial, cover={"P1s": 2, "P2s": 2})
    assert fires_to(net, net.initial, r.path, make_target(net, cover={"P1s": 2, "P2s": 2}))


def test_max_paths_boundary(blocks: Net) -> None:
    whole = plan(blocks, blocks.initial, all_paths=True, max_paths=2)
    assert whole.complete and len(whole.paths) == 2
    cut = plan(blocks, blocks.initial, all_paths=True, max_paths=1)
    assert not cut.complete and cut.paths == [["t1", "t2", "t3"]]
    cut = plan(blocks, blocks.initial, all_paths=True, max_paths=1, by="cost")
    assert cut.paths == [["t1", "t2", "t3"]]


@pytest.mark.slow  # many generated examples: the full suite runs it
def test_long_plans_do_not_overflow_the_stack() -> None:
    b = NetBuilder("chain")
    n = 1100  # longer than Python's default recursion limit
    for i in range(n + 1):
        b.add_place(f"p{i}", tokens=1 if i == 0 else 0)
    for i in range(n):
        b.add_transition(f"t{i}", cost=1.0 + (i % 2))
        b.add_arc(f"p{i}", f"t{i}")
        b.add_arc(f"t{i}", f"p{i + 1}")
    net = b.build()
    want = [f"t{i}" for i in range(n)]
    assert plan(net, net.initial, cover={f"p{n}": 1}, all_paths=True).paths == [want]
    assert plan(net, net.initial, cover={f"p{n}": 1}, by="cost", all_paths=True).paths == [want]


def test_only_one_reachable_marking_is_said_so(blocks: Net) -> None:
    with pytest.raises(NoPath, match="explored the only reachable marking"):
        plan(blocks, np.zeros(9, dtype=int))
