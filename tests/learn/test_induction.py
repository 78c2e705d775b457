"""Induction: perception results → task net (section IV of the paper), on synthetic input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from learn_fakes import (
    BLOCKS_NET,
    BLUE_FIRST,
    OBJECTS,
    RED_FIRST,
    fake_perception,
    paper_rests,
    paper_states,
)
from statespace_plain import plain_explore

from petrictl.errors import InputError
from petrictl.io.yamlio import dump_yaml, parse_yaml, read_yaml
from petrictl.learn.dmp import DMP
from petrictl.learn.induction import LearnedStep, induce, rest_order
from petrictl.net import Action, Net, ObjectState


def reachable(net: Net) -> set[tuple[int, ...]]:
    """The reachable markings (choosable or not), by the plain reference explorer."""
    return {tuple(int(x) for x in m) for m in plain_explore(net).markings}


def shortest_plans(net: Net) -> list[list[str]]:
    """Every shortest firing sequence from initial to goal (plain BFS over sequences)."""
    goal = tuple(int(x) for x in net.goal)
    level = [(tuple(int(x) for x in net.initial), [])]
    for _ in range(10):
        found = [seq for m, seq in level if m == goal]
        if found:
            return sorted(found)
        level = [(tuple(int(x) for x in net.fire(np.array(m), t)), [*seq, t])
                 for m, seq in level for t in net.enabled(np.array(m))]
    return []


def learn(*orders, **kw) -> Net:
    return induce([fake_perception(paper_rests(o)) for o in orders], OBJECTS, name="blocks3",
                  **kw)


def structure(net: Net) -> tuple:
    """Net structure by states: {(action, preset states, postset states)} and markings."""
    def states(ids):
        return frozenset(net.place(p).state for p in ids)
    trans = frozenset((t.action, states(net.preset(t.id)), states(net.postset(t.id)))
                      for t in net.transitions)
    return (frozenset(p.state for p in net.places), trans,
            states(net.marking_dict(net.initial)), states(net.marking_dict(net.goal)))


def test_red_first_gives_the_papers_net():
    net = learn(RED_FIRST)
    assert net.n_places == 9 and net.n_transitions == 3
    assert [t.action.object for t in net.transitions] == ["red", "blue", "green"]
    assert net.transition("t1").action == Action("red", "move", "CR", ())
    assert net.transition("t2").action == Action("blue", "move", "CL", ())
    assert net.transition("t3").action == Action("green", "move", "C", ("blue", "red"))
    assert net.transition("t3").name == "move green to C on blue and red"
    assert net.transition("t1").name == "move red to CR"
    assert structure(net) == structure(read_yaml(BLOCKS_NET))
    # first appearance, objects of a rest in the order the person moved them so far, then
    # the unmoved ones in scene order: exactly the paper's Table I, p1 .. p9
    paper = paper_states()
    assert [net.place(f"p{k}").state for k in range(1, 10)] == [paper[f"p{k}"]
                                                                for k in range(1, 10)]
    fig3 = read_yaml(BLOCKS_NET)
    assert {t.id: (net.preset(t.id), net.postset(t.id)) for t in net.transitions} == {
        t.id: (fig3.preset(t.id), fig3.postset(t.id)) for t in fig3.transitions}
    assert net.marking_dict(net.goal) == {"p7": 1, "p8": 1, "p9": 1}
    assert net.place("p1").name == "red at R on green"
    assert len(reachable(net)) == 5
    assert shortest_plans(net) == [["t1", "t2", "t3"], ["t2", "t1", "t3"]]


def test_second_order_adds_nothing():
    one = learn(RED_FIRST)
    both = learn(RED_FIRST, BLUE_FIRST)
    assert both.same_as(one)  # including the motion models, which come from the first
    assert both.n_transitions == 3


def test_blue_first_alone_numbers_blue_first():
    net = learn(BLUE_FIRST)
    assert [t.action.object for t in net.transitions] == ["blue", "red", "green"]
    assert structure(net) == structure(read_yaml(BLOCKS_NET))
    # the moved objects' states first (blue, then red), the unmoved after, in scene order
    paper = paper_states()
    assert [net.place(f"p{k}").state for k in range(1, 10)] == [
        paper[p] for p in ("p1", "p2", "p3", "p6", "p4", "p5", "p8", "p7", "p9")]


def test_rest_order_moved_objects_first_then_the_scene_order():
    objects = ["a", "b", "c", "d"]

    def step(obj: str, rest: int) -> LearnedStep:
        return LearnedStep(before={}, after={}, action=Action(obj, "move", "X", ()),
                           motion=None, frames=(0, 0), rest=rest)

    steps = [step("c", 1), step("a", 2), step("c", 3)]
    assert rest_order(objects, steps, 0) == ["a", "b", "c", "d"]
    assert rest_order(objects, steps, 1) == ["c", "a", "b", "d"]
    assert rest_order(objects, steps, 2) == ["c", "a", "b", "d"]
    assert rest_order(objects, steps, 3) == ["c", "a", "b", "d"]
    assert rest_order(objects, [step("d", 1), step("b", 2)], 1) == ["d", "a", "b", "c"]
    assert rest_order(objects, [step("d", 1), step("b", 2)], 2) == ["d", "b", "a", "c"]


def test_motion_models_are_fitted_and_stored():
    net = learn(RED_FIRST)
    for t in net.transitions:
        model = t.motion_model
        assert model["type"] == "dmp"
        dmp = DMP.from_data(model)
        out = dmp.rollout(dmp.y0, dmp.goal, 30)
        assert np.allclose(out[-1], dmp.goal)
        assert out[:, 2].max() > dmp.y0[2] + 0.05  # the demonstrated lift (0.1 m) is kept
    again = parse_yaml(dump_yaml(net))
    assert again.same_as(net)


def test_initial_and_goal_can_be_overridden():
    net = learn(RED_FIRST, initial="p3,p4,p5", goal="p4,p5,p6")
    assert net.marking_dict(net.initial) == {"p3": 1, "p4": 1, "p5": 1}
    assert net.marking_dict(net.goal) == {"p4": 1, "p5": 1, "p6": 1}
    with pytest.raises(InputError, match="p99"):
        learn(RED_FIRST, goal="p99")


def test_unknown_state_in_a_rest_is_refused_with_frames_and_object():
    rests = paper_rests(RED_FIRST)
    rests[2]["blue"] = None
    with pytest.raises(InputError, match=r"frames 100-119: the state of blue is unknown"):
        induce([fake_perception(rests)], OBJECTS, name="x", sources=["/tmp/d1"])


def test_object_the_scene_lacks_is_refused():
    rests = paper_rests(RED_FIRST)
    with pytest.raises(InputError, match="no object 'blue'"):
        induce([fake_perception(rests)], ("red", "green"), name="x")


def test_no_motion_or_no_change_is_refused():
    rests = paper_rests([["p1", "p2", "p3"], ["p1", "p2", "p3"]])
    with pytest.raises(InputError, match="no action found"):
        induce([fake_perception(rests)], OBJECTS, name="x")
    with pytest.raises(InputError, match="no rest"):
        induce([fake_perception([])], OBJECTS, name="x")


def test_mover_is_the_object_that_moved_most():
    # t3: green moves; red and blue change state (they get green on top) without moving
    net = learn(RED_FIRST)
    t3 = net.transition("t3")
    assert t3.action.object == "green"
    assert {net.place(p).state.object for p in net.preset("t3")} == {"red", "green", "blue"}


# ----- property: induction against a plain replay reference -----------------------------
REGIONS = ("A", "B", "C", "D")


@st.composite
def demonstrations(draw):
    """Random abstract demonstrations: each step moves one object to a random region.

    Each object has regions of its own (``A0``, ``B1``...), so no two ever share one and
    the merging is tested alone (a shared region is the occupancy rule's,
    tests/learn/test_occupancy.py)."""
    n_obj = draw(st.integers(1, 3))
    objs = [f"o{i}" for i in range(n_obj)]
    demos = []
    for _ in range(draw(st.integers(1, 3))):
        cur = {o: ObjectState(o, draw(st.sampled_from(REGIONS)) + o[1:]) for o in objs}
        if demos:  # every demonstration of one task starts from the same state
            cur = dict(demos[0][0])
        rests = [dict(cur)]
        for _ in range(draw(st.integers(1, 5))):
            o = draw(st.sampled_from(objs))
            cur[o] = ObjectState(o, draw(st.sampled_from(REGIONS)) + o[1:])
            rests.append(dict(cur))
        demos.append(rests)
    return objs, demos


@settings(max_examples=60, deadline=None)
@given(demonstrations())
def test_induction_matches_a_replay_reference(case):
    objs, demos = case
    has_step = any(a != b for rests in demos for a, b in itertools.pairwise(rests))
    if not has_step:
        with pytest.raises(InputError):
            induce([fake_perception(r) for r in demos], objs, name="prop")
        return
    net = induce([fake_perception(r) for r in demos], objs, name="prop")
    # same state = same place: one place per distinct state
    distinct = {s for rests in demos for rest in rests for s in rest.values()}
    assert {p.state for p in net.places} == distinct
    assert net.n_places == len(distinct)
    by_state = {p.state: p.id for p in net.places}
    # same action with same pre/post = same transition
    steps = set()
    for rests in demos:
        for a, b in itertools.pairwise(rests):
            ch = [o for o in objs if a[o] != b[o]]
            if ch:
                steps.add((ch[0], frozenset(a[o] for o in ch), frozenset(b[o] for o in ch)))
    assert net.n_transitions == len(steps)
    # replaying every demonstration fires learned transitions from rest to rest
    for rests in demos:
        m = net.vector({by_state[s]: 1 for s in rests[0].values()})
        for b in rests[1:]:
            want = net.vector({by_state[s]: 1 for s in b.values()})
            if np.array_equal(m, want):
                continue
            fits = [t for t in net.enabled(m) if np.array_equal(net.fire(m, t), want)]
            assert fits, "a demonstrated step has no transition"
            m = want
    # each object holds exactly one token along any firing (the invariant)
    for mk in reachable(net):
        counts = {o: 0 for o in objs}
        for i, n in enumerate(mk):
            counts[net.places[i].state.object] += n
        assert set(counts.values()) == {1}
    first = demos[0]
    assert {net.place(p).state for p in net.marking_dict(net.initial)} == set(
        first[0].values())
    assert {net.place(p).state for p in net.marking_dict(net.goal)} == set(first[-1].values())


def test_a_block_that_only_had_another_put_on_it_is_not_the_one_that_moved():
    # green is carried onto blue; blue's track jitters while the hand hides it (a longer
    # "path" than green's carry), but only green's own placement changed
    from types import SimpleNamespace

    from petrictl.learn.induction import rest_steps
    from petrictl.learn.segmentation import Motion, Segment

    def st(obj, at, on=(), under=()):
        return ObjectState(obj, at, tuple(on), tuple(under))

    before = {"blue": st("blue", "CL"), "green": st("green", "R")}
    after = {"blue": st("blue", "CL", under=("green",)), "green": st("green", "CL", ("blue",))}
    jitter = np.array([[0.5, 0.06 + 0.03 * (-1) ** k, 0.025] for k in range(20)])
    carry = np.linspace([0.5, -0.3, 0.03], [0.5, 0.06, 0.075], 20)
    motion = Motion(10, 30, ("blue", "green"), {"blue": jitter, "green": carry},
                    np.linspace(0.0, 1.0, 20))
    perception = SimpleNamespace(segments=[Segment(0, 9, before), Segment(31, 40, after)],
                                 motions=[motion])
    _rests, steps = rest_steps(perception, ("blue", "green"))
    assert [s.action.object for s in steps] == ["green"]
    assert steps[0].action.to == "CL" and steps[0].action.on == ("blue",)
