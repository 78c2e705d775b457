"""The state-space engine against published figures, the paper's net, and a plain reference.

The reference explorer below is deliberately naive (markings are tuples in a dict, a queue,
one transition at a time), so it shares nothing with the engine but the definitions. The
property-based tests compare every figure and verdict on many small generated nets.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from conftest import blocks3, example, fms2, kanban
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from nets_small import small_net

from petrictl.analysis import statespace
from petrictl.analysis.coverability import OMEGA, coverability, pumps
from petrictl.analysis.properties import boundedness, liveness, net_liveness
from petrictl.analysis.statespace import Unbounded, explore, place_bounds_lp
from petrictl.errors import InputError, Violated
from petrictl.net import Net, NetBuilder

# ----- published figures (../shared/models/README.md) -----------------------------------------
KANBAN = {1: (160, 616, 1, 4), 2: (4600, 28120, 2, 8), 3: (58400, 446400, 3, 12),
          4: (454475, 3979850, 4, 16)}


def figures(ss: statespace.StateSpace) -> tuple[int, int, int, int]:
    m = ss.markings.astype(np.int64)
    return ss.n_states(), ss.n_edges(), int(m.max()), int(m.sum(axis=1).max())


@pytest.mark.parametrize("n", sorted(KANBAN))
def test_kanban_published_figures(n: int) -> None:
    ss = explore(kanban(n))
    assert ss.complete and ss.cut is None
    assert figures(ss) == KANBAN[n]
    assert len(ss.deadlocks()) == 0


def test_fms2_published_figures() -> None:
    ss = explore(fms2())
    assert figures(ss) == (3444, 16311, 3, 12)
    assert len(ss.deadlocks()) == 0


def test_blocks3_is_table_iii() -> None:
    net = blocks3()
    ss = explore(net)
    assert ss.n_states() == 5 and ss.n_edges() == 5
    found = {tuple(int(x) for x in m) for m in ss.markings}
    assert found == {tuple(net.markings[f"mu{i}"]) for i in range(1, 6)}
    goal = ss.index_of(net.goal)
    assert goal is not None
    assert ss.path_to(goal) == ["t1", "t2", "t3"]  # queue order: t1 before t2
    assert ss.deadlocks().tolist() == [goal]
    assert ss.index_of(net.marking("mu3")) == 2
    assert ss.index_of(np.array([1, 1, 1, 1, 1, 1, 1, 1, 1])) is None


def test_paths_replay_to_their_markings() -> None:
    net = fms2()
    ss = explore(net)
    for i in (0, 1, 17, 500, ss.n_states() - 1):
        end = net.fire_sequence(net.initial, ss.path_to(i))[-1]
        assert np.array_equal(end, ss.marking(i))
        assert ss.index_of(end) == i
        assert ss.level_of(i) == len(ss.path_to(i))
    # every edge is a real firing
    k = np.arange(0, ss.n_edges(), 97)
    for e in k:
        s, d, t = int(ss.src[e]), int(ss.dst[e]), int(ss.tr[e])
        fired = net.fire(ss.marking(s), net.transition_ids[t])
        assert np.array_equal(fired, ss.marking(d))


def test_explore_from_another_marking_and_with_a_mask() -> None:
    net = blocks3()
    ss = explore(net, net.marking("mu3"))
    assert ss.n_states() == 3 and ss.index_of(net.marking("mu1")) is None
    only_t2 = np.array([t == "t2" for t in net.transition_ids])
    ss = explore(net, transitions=only_t2)
    assert ss.n_states() == 2 and set(ss.tr.tolist()) == {1}


def test_budgets_cut_and_say_why() -> None:
    net = kanban(2)
    ss = explore(net, max_states=1000)
    assert not ss.complete and ss.cut == "max-states 1000"
    assert ss.n_states() == 1000
    full = explore(net)
    # the prefix is the same BFS order, and every edge kept is a real one
    assert np.array_equal(ss.markings, full.markings[:1000])
    assert ss.dst.max() < 1000
    # states whose successors were dropped are not reported as deadlocks
    assert len(ss.deadlocks()) == 0 and ss.expanded < 1000
    cut = explore(net, timeout=0)
    assert not cut.complete and cut.cut == "timeout 0s"
    exact = explore(net, max_states=4600)
    assert exact.complete and exact.n_states() == 4600


def test_progress_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = iter(float(i) for i in range(10**6))
    monkeypatch.setattr(statespace.time, "perf_counter", lambda: next(clock))
    seen: list[statespace.Progress] = []
    explore(kanban(1), progress=seen.append)
    assert seen and seen[-1].states == 160 and seen[-1].edges == 616
    assert all(p.rate > 0 for p in seen)


def test_bad_markings_are_input_errors() -> None:
    net = blocks3()
    with pytest.raises(InputError):
        explore(net, np.array([1, 0]))
    with pytest.raises(InputError):
        explore(net, -net.initial)


def ring(n_places: int, tokens: int) -> Net:
    """``tokens`` tokens circulating on a ring of ``n_places`` places."""
    b = NetBuilder(f"ring{n_places}")
    for i in range(n_places):
        b.add_place(f"q{i}", tokens=tokens if i == 0 else 0)
    for i in range(n_places):
        b.add_transition(f"r{i}")
        b.add_arc(f"q{i}", f"r{i}")
        b.add_arc(f"r{i}", f"q{(i + 1) % n_places}")
    return b.build()


def test_markings_wider_than_one_word() -> None:
    # 40 places of 2 bits (3 tokens) need 80 bits: two key words
    net = ring(40, 3)
    ss = explore(net)
    assert ss._packing.k == 2
    assert ss.n_states() == 11480  # C(42, 3): multisets of 3 over 40 places
    ref = reference(net)
    assert ref is not None and not ref["unbounded"]
    assert np.array_equal(ss.markings, np.array(ref["states"]))
    assert ss.index_of(ss.marking(777)) == 777


def growing_net() -> Net:
    """Bounded, but the state equation cannot prove it: ``a`` and ``b`` get 'pumps' that
    need a token in ``y``, which never comes; ``t`` turns each ``a`` into 5 ``b``."""
    return small_net("a=100 b y", {"pump_a": "a y -> 2*a y", "pump_b": "b y -> 2*b y",
                                   "t": "a -> 5*b"}, name="grow")


def test_packing_grows_when_bounds_are_unknown() -> None:
    net = growing_net()
    assert (place_bounds_lp(net, net.initial)[:2] == -1).all()
    ss = explore(net)
    assert ss.complete and ss.n_states() == 101
    assert ss.markings.max(axis=0).tolist() == [100, 500, 0]
    assert ss.method.startswith("exhaustive")
    assert ss.index_of({"b": 500}) == 100


def splitter(n: int) -> Net:
    """``n`` tokens in ``a``, each split into ``b`` and ``c`` one firing at a time: bounded,
    not conservative, with ``n + 1`` BFS levels."""
    return small_net(f"a={n} b c", {"t": "a -> b c"}, name="split")


def test_lp_bound_is_deferred_until_the_exploration_is_large() -> None:
    small = explore(splitter(10))  # 11 levels: the finite graph decides, no LP
    assert small.method.startswith("exhaustive") and small.n_states() == 11
    deep = splitter(statespace.LP_AFTER_LEVELS + 10)
    ss = explore(deep)  # past LP_AFTER_LEVELS levels the LP proves the bound
    assert ss.method.startswith("state-equation") and ss.complete
    ref = reference(deep)
    assert ref is not None and np.array_equal(ss.markings, np.array(ref["states"]))
    assert ss.markings.max(axis=0).tolist() == [deep.initial[0]] * 3


def test_unbounded_net_names_places_and_a_real_witness() -> None:
    net = example("classic/generator")
    with pytest.raises(Unbounded) as info:
        explore(net)
    u = info.value
    assert isinstance(u, Violated) and u.exit_code == 1
    check_unbounded_witness(net, net.initial, u)


def check_unbounded_witness(net: Net, m0: np.ndarray, u: Unbounded) -> None:
    """The witness is fireable; its end strictly covers the marking at ``pump_from``."""
    ms = net.fire_sequence(m0, u.witness)
    small, big = ms[u.pump_from], ms[-1]
    assert np.all(big >= small) and np.any(big > small)
    assert net.marking_dict(big) == u.marking
    assert u.places == [net.place_ids[p] for p in np.flatnonzero(big > small)]
    # repeating the pump really adds tokens again
    again = net.fire_sequence(big, u.witness[u.pump_from:])[-1]
    assert np.all(again >= big) and np.any(again > big)


# ----- the plain reference -------------------------------------------------------------------
def reference(net: Net, m0: np.ndarray | None = None, cap: int = 20000) -> dict | None:
    """Queue BFS over tuples; unbounded when a new marking strictly covers a tree ancestor.
    None when the net has more than ``cap`` markings."""
    pre = [tuple(int(x) for x in row) for row in net.pre]
    post = [tuple(int(x) for x in row) for row in net.post]
    start = tuple(int(x) for x in (net.initial if m0 is None else m0))
    n_p = len(start)
    index = {start: 0}
    states = [start]
    parent = [-1]
    ptr = [-1]
    edges: list[tuple[int, int, int]] = []
    queue = deque([0])
    while queue:
        i = queue.popleft()
        m = states[i]
        for t in range(len(pre)):
            if all(m[p] >= pre[t][p] for p in range(n_p)):
                m2 = tuple(m[p] - pre[t][p] + post[t][p] for p in range(n_p))
                if m2 not in index:
                    a = i
                    while a >= 0:
                        if all(states[a][p] <= m2[p] for p in range(n_p)):
                            return {"unbounded": True}
                        a = parent[a]
                    index[m2] = len(states)
                    states.append(m2)
                    parent.append(i)
                    ptr.append(t)
                    queue.append(index[m2])
                    if len(states) > cap:
                        return None
                edges.append((i, t, index[m2]))
    return {"unbounded": False, "states": states, "edges": edges, "parent": parent, "ptr": ptr}


def reference_verdicts(ref: dict, n_t: int) -> dict:
    """Liveness levels, deadlocks, reversibility and home markings straight from the
    definitions, by a reachability set per state."""
    s = len(ref["states"])
    succ: list[list[tuple[int, int]]] = [[] for _ in range(s)]
    for i, t, j in ref["edges"]:
        succ[i].append((t, j))
    reach = []
    for i in range(s):
        seen = {i}
        stack = [i]
        while stack:
            k = stack.pop()
            for _, j in succ[k]:
                if j not in seen:
                    seen.add(j)
                    stack.append(j)
        reach.append(seen)
    fires = [{t for t, _ in succ[i]} for i in range(s)]
    levels = []
    for t in range(n_t):
        tedges = [(i, j) for i, tt, j in ref["edges"] if tt == t]
        if all(any(t in fires[k] for k in reach[i]) for i in range(s)):
            levels.append("L4")
        elif any(i in reach[j] for i, j in tedges):
            levels.append("L3")
        elif tedges:
            levels.append("L1")
        else:
            levels.append("L0")
    return {"levels": levels,
            "deadlocks": [i for i in range(s) if not succ[i]],
            "reversible": all(0 in reach[i] for i in range(s)),
            "home": [h for h in range(s) if all(h in reach[i] for i in range(s))]}


@st.composite
def small_nets(draw: st.DrawFn, pumps: bool = False) -> Net:
    """Nets of 1-4 places and 1-4 transitions, weights 0-2, up to 2 tokens a place;
    source transitions (empty preset) happen, so some nets are unbounded.

    With ``pumps``, output weights go up to 4 and every place gets a dead 'pump'
    transition (it needs a token in ``y``, which nothing fills): the behaviour is the
    same, but the state-equation LP can no longer bound the places, so the engine must
    grow its packing as counts rise and check every new marking against its ancestors.
    """
    n_p = draw(st.integers(1, 4))
    n_t = draw(st.integers(1, 4))
    w_in_s = st.sampled_from([0, 0, 0, 1, 1, 2])
    w_out_s = st.sampled_from([0, 0, 0, 1, 1, 2, 4] if pumps else [0, 0, 0, 1, 1, 2])
    b = NetBuilder("gen")
    for p in range(n_p):
        b.add_place(f"p{p}", tokens=draw(st.integers(0, 3 if pumps else 2)))
    for t in range(n_t):
        b.add_transition(f"t{t}")
        for p in range(n_p):
            w_in, w_out = draw(w_in_s), draw(w_out_s)
            if w_in:
                b.add_arc(f"p{p}", f"t{t}", w_in)
            if w_out:
                b.add_arc(f"t{t}", f"p{p}", w_out)
    if pumps:
        b.add_place("y")
        for p in range(n_p):
            b.add_transition(f"pump{p}")
            b.add_arc("y", f"pump{p}")
            b.add_arc(f"p{p}", f"pump{p}")
            b.add_arc(f"pump{p}", "y")
            b.add_arc(f"pump{p}", f"p{p}", 2)
    return b.build()


any_nets = st.one_of(small_nets(), small_nets(pumps=True))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(any_nets)
def test_engine_matches_reference(net: Net) -> None:
    ref = reference(net)
    assume(ref is not None)
    if ref["unbounded"]:
        with pytest.raises(Unbounded) as info:
            explore(net)
        check_unbounded_witness(net, net.initial, info.value)
        r = boundedness(net)
        assert r.bounded is False and set(info.value.places) <= set(r.growing)
        assert set(r.witnesses) <= set(r.growing)
        for p, seq in r.witnesses.items():  # every reported witness really pumps its place
            assert pumps(net, None, seq, r.pumps[p], p)
        return
    ss = explore(net)
    assert ss.complete
    states = np.array(ref["states"], dtype=np.int64)
    # same markings in the same (queue) BFS order, same tree, same edges
    assert np.array_equal(ss.markings.astype(np.int64), states)
    assert ss.parent.tolist() == ref["parent"]
    assert ss.parent_tr.tolist() == ref["ptr"]
    assert sorted(zip(ss.src.tolist(), ss.tr.tolist(), ss.dst.tolist(), strict=True)) == sorted(
        ref["edges"])
    assert ss.n_edges() == len(ref["edges"])
    assert figures(ss)[2:] == (int(states.max()), int(states.sum(axis=1).max()))
    for i in range(len(states)):
        assert ss.index_of(states[i]) == i
    if len(states) > 300:
        return
    v = reference_verdicts(ref, net.n_transitions)
    lv = liveness(ss)
    assert [lv.levels[t] for t in net.transition_ids] == v["levels"]
    assert lv.live == all(x == "L4" for x in v["levels"])
    assert lv.deadlocks.tolist() == v["deadlocks"] == ss.deadlocks().tolist()
    assert lv.reversible == v["reversible"]
    assert lv.home_markings.tolist() == v["home"]

    def depth(i: int) -> int:
        """The reference BFS depth of state ``i``: its distance from M0."""
        return 0 if ref["parent"][i] < 0 else 1 + depth(ref["parent"][i])

    if v["deadlocks"]:
        end = net.fire_sequence(net.initial, lv.deadlock_witness)[-1]
        assert not net.enabled(end)
        # a shortest one: as long as the reference BFS depth of the nearest deadlock
        assert len(lv.deadlock_witness) == min(depth(d) for d in v["deadlocks"])
    # every transition that fires has a shortest sequence ending with it
    assert sorted(lv.fire_witness) == sorted(
        t for i, t in enumerate(net.transition_ids) if v["levels"][i] != "L0")
    for t, seq in lv.fire_witness.items():
        assert seq[-1] == t and len(net.fire_sequence(net.initial, seq)) == len(seq) + 1
        ti = net.transition_index[t]
        assert len(seq) == 1 + min(depth(i) for i, tt, _ in ref["edges"] if tt == ti)
    for t, seq in lv.not_live_witness.items():  # from there t never fires again
        start = ss.index_of(net.fire_sequence(net.initial, seq)[-1])
        ti = net.transition_index[t]
        reach = reference(net, states[start])
        assert reach is not None and all(tt != ti for _, tt, _ in reach["edges"])
    # the coverability graph of a bounded net has the same bounds and dead transitions
    cg = coverability(net)
    assert cg.complete and cg.bounded and cg.n_nodes() == len(states)
    assert cg.bounds() == states.max(axis=0).tolist()
    assert [net.transition_ids[t] for t in range(net.n_transitions)
            if v["levels"][t] == "L0"] == cg.dead()
    nl = net_liveness(net)
    assert nl.live == lv.live and nl.levels == lv.levels


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(any_nets, st.integers(1, 40))
def test_budget_prefix_matches_reference(net: Net, k: int) -> None:
    ref = reference(net)
    assume(ref is not None and not ref["unbounded"])
    ss = explore(net, max_states=k)
    n = len(ref["states"])
    assert ss.complete == (n <= k)
    assert ss.n_states() == min(n, k)
    assert np.array_equal(ss.markings.astype(np.int64), np.array(ref["states"][: ss.n_states()]))
    if not ss.complete:
        assert ss.cut == f"max-states {k}"
        kept = {(s, t, d) for s, t, d in ref["edges"] if d < k}
        assert set(zip(ss.src.tolist(), ss.tr.tolist(), ss.dst.tolist(), strict=True)) <= kept


@pytest.mark.slow  # many generated examples: the full suite runs it
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(any_nets)
def test_coverability_on_unbounded_nets(net: Net) -> None:
    ref = reference(net)
    assume(ref is not None and ref["unbounded"])
    cg = coverability(net, max_nodes=20000)
    assume(cg.complete)
    assert not cg.bounded
    with pytest.raises(Unbounded) as info:
        explore(net)
    om = cg.omega
    for p in info.value.places:  # a place seen growing is ω
        assert om[net.place_index[p]]
    # every exact ω witness really pumps its place
    for p, seq in cg.witness.items():
        assert om[net.place_index[p]]
        if cg.exact[p]:
            ms = net.fire_sequence(net.initial, seq)
            small, big = ms[cg.pump_from[p]], ms[-1]
            assert np.all(big >= small) and big[net.place_index[p]] > small[net.place_index[p]]
    # a transition seen firing in a bounded prefix of the real graph is not dead, and the
    # finite bounds are at least the counts seen there
    seen = prefix_firings(net, 500)
    dead = set(cg.dead())
    assert not dead & {net.transition_ids[t] for t in seen["fired"]}
    for p, b in enumerate(cg.bounds()):
        if b is not None:
            assert b >= seen["max"][p]
    assert all(cg.markings[:, p].max() == OMEGA for p in np.flatnonzero(om))


def prefix_firings(net: Net, limit: int) -> dict:
    """The transitions fired and per-place maxima among the first ``limit`` markings."""
    start = tuple(int(x) for x in net.initial)
    seen = {start}
    queue = deque([start])
    fired: set[int] = set()
    top = list(start)
    while queue and len(seen) < limit:
        m = queue.popleft()
        for t in range(net.n_transitions):
            if all(m[p] >= net.pre[t, p] for p in range(len(m))):
                fired.add(t)
                m2 = tuple(int(m[p] - net.pre[t, p] + net.post[t, p]) for p in range(len(m)))
                top = [max(a, b) for a, b in zip(top, m2, strict=True)]
                if m2 not in seen:
                    seen.add(m2)
                    queue.append(m2)
    return {"fired": fired, "max": top}
