"""Stubborn-set deadlock search: same answers as the full search on random nets, fewer
markings on independent parts."""

from __future__ import annotations

from hypothesis import given, settings
from nets_small import independent_lines
from nets_strategies import nets

from petrictl.analysis.formula import parse_query
from petrictl.analysis.query import check
from petrictl.analysis.stubborn import find_deadlock
from petrictl.net import Net


@settings(max_examples=150, deadline=None)
@given(net=nets(annotations=False, max_places=5, max_transitions=5))
def test_same_deadlock_answer_as_full_search(net: Net) -> None:
    full = find_deadlock(net, reduce=False, max_states=300)
    red = find_deadlock(net, reduce=True, max_states=300)
    if not (full.complete and red.complete):
        return
    assert (full.deadlock is None) == (red.deadlock is None)
    if red.deadlock is not None:
        end = net.fire_sequence(net.initial, red.deadlock)[-1]
        assert net.enabled(end) == []
    assert red.states <= full.states


def test_independent_objects_explore_fewer_markings() -> None:
    net = independent_lines(5, 3)
    full = find_deadlock(net, reduce=False)
    red = find_deadlock(net, reduce=True)
    assert full.deadlock is not None and red.deadlock is not None
    assert red.states < full.states


def test_query_por_agrees() -> None:
    net = independent_lines(4, 3)
    for text in ("EF deadlock", "AG !deadlock"):
        q = parse_query(net, text)
        plain, reduced = check(net, q), check(net, q, reduce=True)
        assert plain.holds == reduced.holds
        assert reduced.states < 3**4
