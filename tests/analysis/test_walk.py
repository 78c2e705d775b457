"""Random walks: every marking a walker stands on is reachable (against a plain breadth-first
reference on random bounded nets), its path replays to it, a deadlock found is one, the
incremental enabling equals a full test, and a seed fixes the walk."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from nets_small import independent_lines, small_net
from nets_strategies import nets
from statespace_plain import PlainUnbounded, plain_explore

from petrictl.analysis import walk
from petrictl.analysis.walk import Walks
from petrictl.net import Net


def _reachable(net: Net) -> set[tuple[int, ...]] | None:
    """The reachable markings, or None when the net is unbounded or too large."""
    try:
        ss = plain_explore(net, max_states=400)
    except PlainUnbounded:
        return None
    if not ss.complete:
        return None
    return {tuple(int(v) for v in ss.marking(i)) for i in range(ss.n_states())}


def _walk_checked(net: Net, steps: int, **kw: object) -> tuple[Walks, list[np.ndarray]]:
    """Walk ``steps`` steps; return the walks and every marking array the visitor saw."""
    w = Walks(net, **kw)
    seen: list[np.ndarray] = []

    def visit(marks: np.ndarray) -> bool:
        seen.append(marks.copy())
        return False

    assert w.run(visit, deadline=None, max_steps=steps) is False
    return w, seen


def _check_enabling(w: Walks) -> None:
    """The kept enabled rows and block counts are those of a full test."""
    n_t = w.net.n_transitions
    full = w.net.pre_arcs.all_le_rows(w.marks)
    assert np.array_equal(w.enabled[:, :n_t], full)
    assert not w.enabled[:, n_t:].any()
    blocks = w.enabled.reshape(w.k, w._n_blocks, w._block).sum(axis=2)
    assert np.array_equal(w.counts, blocks)


@pytest.fixture(params=[False, True], ids=["adaptive", "incremental"])
def incremental(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> bool:
    """Run a test both with the adaptive choice and with the incremental retest forced
    (small nets would otherwise always take the full test)."""
    if request.param:
        monkeypatch.setattr(walk, "FULL_RETEST", -(1 << 60))
    return bool(request.param)


@settings(max_examples=80, deadline=None)
@given(net=nets(annotations=False, max_places=5, max_transitions=6))
def test_every_visited_marking_is_reachable(net: Net) -> None:
    reach = _reachable(net)
    assume(reach is not None)
    for forced in (False, True):
        old = walk.FULL_RETEST
        walk.FULL_RETEST = -(1 << 60) if forced else old
        try:
            w, seen = _walk_checked(net, 40, walkers=5, max_depth=12, seed=3)
            _check_enabling(w)
        finally:
            walk.FULL_RETEST = old
        visited = {tuple(int(v) for v in row) for marks in seen for row in marks}
        assert visited <= reach
        tops = np.max([m for m in reach], axis=0)
        assert np.all(w.max_tokens <= tops)
        assert np.all(w.min_tokens >= np.min([m for m in reach], axis=0))
        assert w.max_total <= max(sum(m) for m in reach)
        if w.deadlock is not None:
            end = net.fire_sequence(net.initial, w.deadlock)[-1]
            assert net.enabled(end) == []


@settings(max_examples=60, deadline=None)
@given(net=nets(annotations=False, max_places=5, max_transitions=6))
def test_paths_replay_to_the_walkers_markings(net: Net) -> None:
    w = Walks(net, walkers=4, max_depth=30, seed=11)
    fired_seen = np.zeros(net.n_transitions, dtype=bool)
    for _ in range(25):
        w.run(lambda marks: False, deadline=None, max_steps=1)
        for k in range(w.k):
            path = w.path(k)
            end = net.fire_sequence(net.initial, path)[-1]
            assert np.array_equal(end, w.marks[k])
            fired_seen[[net.transition_index[t] for t in path]] = True
    assert np.all(w.fired >= fired_seen)


def test_enabling_kept_up_to_date_step_by_step(incremental: bool) -> None:
    net = independent_lines(30, 4)  # 90 transitions: two blocks
    w = Walks(net, walkers=12, max_depth=90, seed=5)
    for _ in range(200):
        w.run(lambda marks: False, deadline=None, max_steps=1)
        _check_enabling(w)
    assert w.fired.all()


def test_deadlock_found_is_a_deadlock(incremental: bool) -> None:
    net = independent_lines(3, 3)  # each object stops at the end of its line
    w = Walks(net, walkers=3, seed=2)
    w.run(lambda marks: False, deadline=None, max_steps=50)
    assert w.deadlock is not None
    end = net.fire_sequence(net.initial, w.deadlock)[-1]
    assert net.enabled(end) == []
    assert len(w.deadlock) == net.n_transitions


def test_visitor_stops_at_a_witness_that_replays() -> None:
    net = independent_lines(4, 3)
    consumed = set(net.pre_arcs.index.tolist())
    last = [i for i in range(net.n_places) if i not in consumed]  # ends of the lines
    w = Walks(net, walkers=8, seed=9)

    def all_at_end(marks: np.ndarray) -> bool:
        hits = np.flatnonzero((marks[:, last] == 1).all(axis=1))
        if len(hits):
            w.found(int(hits[-1]))
        return len(hits) > 0

    assert w.run(all_at_end, deadline=None, max_steps=200)
    end = net.fire_sequence(net.initial, w.path(w.hit))[-1]
    assert (end[last] == 1).all()


@pytest.mark.parametrize("n", [40, 150])  # one block of transitions, three blocks
def test_choice_is_uniform_among_enabled(incremental: bool, n: int) -> None:
    # one place feeding n transitions that each put the token back: n choices per step
    ts = {f"t{i}": "p -> p" for i in range(n)}
    ts["off"] = "q -> q"  # never enabled
    net = small_net("p=1 q", ts)
    w = Walks(net, walkers=50, max_depth=10**9, seed=1)  # no restart in these steps
    counts = np.zeros(net.n_transitions, dtype=np.int64)
    for _ in range(7 * n):
        w.run(lambda marks: False, deadline=None, max_steps=1)
        for k in range(w.k):
            counts[w.trail[k][-1]] += 1
    assert counts[net.transition_index["off"]] == 0
    counts = counts[[net.transition_index[f"t{i}"] for i in range(n)]]
    expected = counts.sum() / n  # 350 a transition
    assert counts.min() > 0.75 * expected and counts.max() < 1.25 * expected


def test_same_seed_same_walk() -> None:
    net = independent_lines(5, 3)
    a, _ = _walk_checked(net, 30, walkers=6, seed=42)
    b, _ = _walk_checked(net, 30, walkers=6, seed=42)
    c, _ = _walk_checked(net, 30, walkers=6, seed=43)
    assert a.trail == b.trail and np.array_equal(a.marks, b.marks)
    assert a.deadlock == b.deadlock
    assert a.trail != c.trail


def test_no_transitions_is_a_deadlock_at_once() -> None:
    net = small_net("p=1", {})
    w = Walks(net, walkers=2)
    assert w.run(lambda marks: False, deadline=None, max_steps=3) is False
    assert w.deadlock == []
