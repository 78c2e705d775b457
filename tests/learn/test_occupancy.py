"""Occupancy: a net learned from a demonstration never crowds a region it never crowded.

Issue 27: a towers of Hanoi learned from its one seven-move demonstration let "move large
to C" fire while the small block still stood at C (the object states alone do not say
that C is taken). The property: in a random world of blocks over a few regions, one
demonstration of legal moves is learned, and no reachable firing puts two objects on the
table in one region unless the demonstration had exactly those there together.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from learn_fakes import fake_perception
from statespace_plain import plain_explore

from petrictl.analysis.soundness import task_soundness
from petrictl.io import read_net
from petrictl.learn.induction import induce
from petrictl.learn.occupancy import crowded, shown_together
from petrictl.net import Net, ObjectState

ROOT = Path(__file__).resolve().parents[2]
REGIONS = ("A", "B", "C")


def states_of(support: dict[str, str | None], at: dict[str, str]) -> dict[str, ObjectState]:
    """Symbolic states of a world given what each object rests on (None: the table)."""
    above = {s: o for o, s in support.items() if s is not None}
    out = {}
    for o in support:
        base = o
        while support[base] is not None:
            base = support[base]  # type: ignore[assignment]
        s = support[o]
        out[o] = ObjectState(o, at[base], (s,) if s else (),
                             (above[o],) if o in above else ())
    return out


def targets(support: dict[str, str | None], at: dict[str, str], regions: tuple[str, ...],
            mover: str | None) -> list[tuple[str, str | None]]:
    """Where ``mover`` (or a new object) may go: a free region or a clear block."""
    clear = [o for o in support if o != mover and o not in support.values()]
    taken = {at[o] for o in support if support[o] is None and o != mover}
    out: list[tuple[str, str | None]] = [(r, None) for r in regions if r not in taken]
    out += [("", o) for o in clear]
    if mover is not None and support[mover] is None:
        out = [t for t in out if t != (at[mover], None)]
    return out


@st.composite
def demonstrations(draw):
    """A start of blocks stacked or apart over two or three regions, and legal moves."""
    objs = [f"b{i}" for i in range(draw(st.integers(2, 4)))]
    regions = REGIONS[:draw(st.integers(2, 3))]
    support: dict[str, str | None] = {}
    at: dict[str, str] = {}
    for o in objs:
        region, on = draw(st.sampled_from(targets(support, at, regions, None)))
        support[o] = on
        at[o] = region or at[on]  # type: ignore[index]
    rests = [states_of(support, at)]
    for _ in range(draw(st.integers(1, 7))):
        clear = [o for o in objs if o not in support.values()]
        o = draw(st.sampled_from(clear))
        options = targets(support, at, regions, o)
        if not options:
            continue
        region, on = draw(st.sampled_from(options))
        support[o] = on
        at[o] = region or at[on]  # type: ignore[index]
        for other in objs:  # what rests on the mover's stack keeps its base's region
            base = other
            while support[base] is not None:
                base = support[base]  # type: ignore[assignment]
            at[other] = at[base]
        rests.append(states_of(support, at))
    return objs, rests


def marked_states(net: Net, m: np.ndarray) -> list[ObjectState]:
    return [net.places[i].state for i in np.flatnonzero(m)]


@settings(max_examples=80, deadline=None)
@given(demonstrations())
def test_no_learned_firing_crowds_a_region_the_demonstration_never_crowded(case):
    objs, rests = case
    if all(a == b for a, b in itertools.pairwise(rests)):
        return
    net = induce([fake_perception(rests)], objs, name="prop")
    shown = shown_together(rests)
    space = plain_explore(net)
    for m in space.markings:
        for region, together in crowded(marked_states(net, m)).items():
            assert any(together <= ok for ok in shown.get(region, ())), (
                f"{sorted(together)} together at {region}, never demonstrated")
    # the demonstration itself still fires from rest to rest
    by_state = {p.state: p.id for p in net.places}
    m = net.vector({by_state[s]: 1 for s in rests[0].values()})
    for b in rests[1:]:
        want = net.vector({by_state[s]: 1 for s in b.values()})
        if not np.array_equal(m, want):
            assert any(np.array_equal(net.fire(m, t), want) for t in net.enabled(m))
            m = want


def hanoi_rests() -> list[dict[str, ObjectState]]:
    """The seven-move tower from A to C, as states (large under medium under small)."""
    moves = [("small", "C", None), ("medium", "B", None), ("small", "B", "medium"),
             ("large", "C", None), ("small", "A", None), ("medium", "C", "large"),
             ("small", "C", "medium")]
    support: dict[str, str | None] = {"large": None, "medium": "large", "small": "medium"}
    at = dict.fromkeys(support, "A")
    rests = [states_of(support, at)]
    for o, region, on in moves:
        support[o] = on
        at[o] = at[on] if on else region
        rests.append(states_of(support, at))
    return rests


def test_hanoi_keeps_the_demonstrated_order_where_a_region_would_be_crowded():
    net = induce([fake_perception(hanoi_rests())], ["large", "medium", "small"], name="h")
    report = task_soundness(net)
    assert report.sound, [v.to_dict() for v in report.violations]
    (large_to_c,) = [t for t in net.transitions if t.label.endswith("move large to C")
                     or t.name == "move large to C"]
    context = set(net.preset(large_to_c.id)) & set(net.postset(large_to_c.id))
    assert [net.place(p).state.describe() for p in context] == ["small at B on medium"]
    space = plain_explore(net)
    assert (len(space.markings), net.n_transitions) == (8, 7)  # the demonstration alone


def test_a_motion_shown_in_two_contexts_becomes_two_transitions():
    """"move a to B" needs B free; one demonstration frees it by moving b to C, the other
    to D: the motion keeps each context (b at C, b at D), one transition each, and the
    net has no firing of it while b is still at B."""
    def rest(a: str, b: str) -> dict[str, ObjectState]:
        return {"a": ObjectState("a", a), "b": ObjectState("b", b)}

    first = [rest("A", "B"), rest("A", "C"), rest("B", "C")]
    second = [rest("A", "B"), rest("A", "D"), rest("B", "D"), rest("B", "C")]
    net = induce([fake_perception(first), fake_perception(second)], ["a", "b"], name="two")
    contexts = sorted(
        net.place(p).state.describe()
        for t in net.transitions if t.name == "move a to B"
        for p in set(net.preset(t.id)) & set(net.postset(t.id)))
    assert contexts == ["b at C on the table", "b at D on the table"]
    assert task_soundness(net).sound
    for m in plain_explore(net).markings:
        assert not crowded(marked_states(net, m))


@pytest.mark.parametrize("task", ["blocks3", "blocks4"])
def test_the_papers_nets_learn_as_before(task):
    """blocks3 and blocks4 have no firing that crowds a region: learned from the rests of
    their own demonstrated sequence, they are the committed nets (no context added)."""
    base = read_net(ROOT / "nets" / task / "net.yaml")
    objects = list(dict.fromkeys(p.state.object for p in base.places))
    m = base.initial
    sequence = [t.id for t in base.transitions]
    rests = []
    for tid in [None, *sequence]:
        if tid is not None:
            m = base.fire(m, tid)
        rests.append({net_state.object: net_state for net_state in marked_states(base, m)})
    net = induce([fake_perception(rests)], objects, name=base.name)
    assert net.n_transitions == base.n_transitions
    for t in base.transitions:
        (u,) = [u for u in net.transitions if u.action == t.action]
        states = {base.place(p).state for p in base.preset(t.id)}
        assert {net.place(p).state for p in net.preset(u.id)} == states
        assert set(net.preset(u.id)).isdisjoint(net.postset(u.id))
