"""Learning from errors the robot did not cause: classification and extension.

Hand-made observations on the paper's net (blocks3: p1 red at R on green, p2 green at R
under red, p3 blue at L; t1 red to CR -> p4, p5; t2 blue to CL -> p6; t3 green onto both
-> p7, p8, p9), fed through the real learner (:func:`extend_from_perception`) and the real
recovery check. A property-based test does the same on random small task nets.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from learn_fakes import BLOCKS_NET, OBJECTS, fake_perception, paper_states

from petrictl.analysis.soundness import recovery_check, task_soundness
from petrictl.analysis.statespace import explore
from petrictl.errors import InputError
from petrictl.io.yamlio import read_yaml
from petrictl.learn.disturbance import classify, expected_places
from petrictl.learn.recovery import ExtensionRefused, apply_extension, extend_from_perception
from petrictl.net import Net, NetBuilder, ObjectState
from petrictl.plan import plan

S = paper_states()
BLUE_AT_C = ObjectState("blue", "C")
BLUE_OFF = ObjectState("blue", "table")
RED_AT_C = ObjectState("red", "C")
GREEN_TURNED = ObjectState("green", "CR", ("red",), (), (("pose", "turned"),))
AFTER_T1 = {"p3": 1, "p4": 1, "p5": 1}
AFTER_T3 = {"p7": 1, "p8": 1, "p9": 1}


def base() -> Net:
    return read_yaml(BLOCKS_NET)


def rest(*pids: str, **odd: ObjectState) -> dict[str, ObjectState]:
    """A rest of the paper's places, some objects replaced by odd states."""
    out = {S[p].object: S[p] for p in pids}
    out.update(odd)
    return out


def extend(rests, failed=None, expected=None, net=None):
    return extend_from_perception(net or base(), failed, fake_perception(rests), OBJECTS,
                                  recording="/tmp/lesson", expected=expected)


# ----- classification on hand-made observations -----------------------------------------
def test_classify_an_outcome_of_the_failed_action() -> None:
    seen = rest("p7", "p6", green=GREEN_TURNED)
    c = classify(base(), seen, {"p7": 1, "p8": 1, "p9": 1}, "t3")
    assert c.kind == "outcome" and c.outcome_objects == ("red", "green", "blue")
    assert c.disturbed == ()


def test_classify_a_disturbance_of_an_untouched_object() -> None:
    seen = rest("p4", "p5", blue=BLUE_AT_C)
    c = classify(base(), seen, AFTER_T1, "t1")
    assert c.kind == "disturbance" and c.outcome_objects == () and c.disturbed == ("blue",)
    assert c.expected["blue"] == "p3"
    assert "a disturbance of blue" in c.describe()


def test_classify_a_mixed_error() -> None:
    seen = rest("p5", red=RED_AT_C, blue=BLUE_OFF)
    c = classify(base(), seen, AFTER_T1, "t1")
    assert c.kind == "mixed"
    assert set(c.outcome_objects) == {"red", "green"} and c.disturbed == ("blue",)
    assert c.describe() == "an outcome of t1 (red, green) and a disturbance of blue"


def test_classify_before_the_first_action_and_when_nothing_changed() -> None:
    net = base()
    initial = net.marking_dict(net.initial)
    c = classify(net, rest("p1", "p2", blue=BLUE_AT_C), initial, None)
    assert c.kind == "disturbance" and c.disturbed == ("blue",) and c.failed is None
    # a block moved to another known place is a disturbance too (a known one)
    assert classify(net, rest("p1", "p2", "p6"), initial, None).disturbed == ("blue",)
    assert classify(net, rest("p1", "p2", "p3"), initial, None).kind == "none"
    assert classify(net, rest("p4", "p5", "p3"), AFTER_T1, "t1").kind == "none"


def test_classify_refuses_an_expected_marking_that_is_not_one_per_object() -> None:
    with pytest.raises(InputError, match="blue more than once"):
        expected_places(base(), {"p3": 1, "p6": 1})
    with pytest.raises(InputError, match="no place for blue"):
        classify(base(), rest("p4", "p5", "p3"), {"p4": 1, "p5": 1}, "t1", OBJECTS)


# ----- extension ------------------------------------------------------------------------
def test_a_disturbance_mid_run_gives_a_disturbance_and_a_recovery() -> None:
    ext = extend([rest("p4", "p5", blue=BLUE_AT_C), rest("p4", "p5", "p3")], failed="t1",
                 expected=AFTER_T1)
    net = ext.net
    assert ext.kind == "disturbance" and ext.outcome is None
    assert ext.added_places == ["p10"] and ext.added_transitions == ["t4", "t5"]
    d, r = net.transition("t4"), net.transition("t5")
    assert d.kind == "disturbance" and not d.choosable and d.outcome_of is None
    assert net.preset("t4") == {"p3": 1} and net.postset("t4") == {"p10": 1}
    assert r.kind == "recovery" and net.preset("t5") == {"p10": 1}
    assert net.postset("t5") == {"p3": 1} and "recovers t4" in r.label
    assert ext.error_marking == {"p4": 1, "p5": 1, "p10": 1}
    assert net.marking_dict(net.marking("error_t4")) == ext.error_marking
    assert recovery_check(net, base()).sound
    assert plan(net, net.initial).path == ["t1", "t2", "t3"]  # never through t4
    assert plan(net, net.marking("error_t4"), cover=AFTER_T3).path == ["t5", "t2", "t3"]


def test_the_correction_may_end_where_the_object_belongs_next() -> None:
    # the person puts blue straight at CL (p6): a marking from which the goal is reachable
    ext = extend([rest("p4", "p5", blue=BLUE_AT_C), rest("p4", "p5", "p6")], failed="t1",
                 expected=AFTER_T1)
    assert ext.net.postset(ext.recovery[0]) == {"p6": 1}
    assert recovery_check(ext.net, base()).sound
    assert plan(ext.net, ext.net.marking("error_t4"), cover=AFTER_T3).path == ["t5", "t3"]


def test_before_the_first_action_the_initial_marking_is_expected() -> None:
    ext = extend([rest("p1", "p2", blue=BLUE_OFF), rest("p1", "p2", "p3")])
    assert ext.failed is None and ext.kind == "disturbance"
    assert ext.expected_marking == {"p1": 1, "p2": 1, "p3": 1}
    assert ext.net.preset(ext.disturbance) == {"p3": 1}
    assert ext.net.place("p10").state == BLUE_OFF
    assert recovery_check(ext.net, base()).sound


def test_a_mixed_error_adds_an_outcome_and_a_disturbance_in_one_lesson() -> None:
    ext = extend([rest("p5", red=RED_AT_C, blue=BLUE_OFF), rest("p4", "p5", blue=BLUE_OFF),
                  rest("p4", "p5", "p3")], failed="t1", expected=AFTER_T1)
    net = ext.net
    assert ext.kind == "mixed" and ext.added_places == ["p10", "p11"]
    o, d = net.transition(ext.outcome), net.transition(ext.disturbance)
    assert (o.kind, o.outcome_of) == ("outcome", "t1") and net.preset(o.id) == net.preset("t1")
    assert set(net.postset(o.id)) == {"p5", "p10"}
    assert d.kind == "disturbance" and net.preset(d.id) == {"p3": 1}
    assert net.postset(d.id) == {"p11": 1}
    assert len(ext.recovery) == 2 and all(net.transition(t).kind == "recovery"
                                          for t in ext.recovery)
    report = recovery_check(net, base())
    assert report.sound, report.violations


def test_the_same_disturbance_twice_adds_nothing() -> None:
    lesson = [rest("p4", "p5", blue=BLUE_AT_C), rest("p4", "p5", "p3")]
    first = extend(lesson, failed="t1", expected=AFTER_T1)
    again = extend(lesson, failed="t1", expected=AFTER_T1, net=first.net)
    assert not again.added and again.net.same_as(first.net)
    assert set(again.reused) == {"t4", "t5"} and again.disturbance == "t4"
    # the same disturbance seen before the first action is the same transition too
    early = extend([rest("p1", "p2", blue=BLUE_AT_C), rest("p1", "p2", "p3")], net=first.net)
    assert not early.added and early.disturbance == "t4"


def test_a_different_correction_for_the_same_state_adds_a_second_recovery() -> None:
    first = extend([rest("p4", "p5", blue=BLUE_AT_C), rest("p4", "p5", "p3")], failed="t1",
                   expected=AFTER_T1)
    second = extend([rest("p4", "p5", blue=BLUE_AT_C), rest("p4", "p5", "p6")], failed="t1",
                    expected=AFTER_T1, net=first.net)
    assert second.added_places == [] and second.added_transitions == ["t6"]
    assert second.disturbance == "t4" and "t4" in second.reused
    net = second.net
    assert [t.id for t in net.transitions if t.kind == "recovery"] == ["t5", "t6"]
    assert recovery_check(net, base()).sound
    # the planner's usual order: fewest actions first, so the one that ends at CL
    assert plan(net, net.marking("error_t4"), cover=AFTER_T3).path == ["t6", "t3"]


def test_a_bad_correction_of_a_disturbance_is_refused_with_a_witness(tmp_path) -> None:
    # blue corrected into "blue at CL under green" while green is still at R: no plan
    ext = extend([rest("p4", "p5", blue=BLUE_AT_C), rest("p4", "p5", "p8")], failed="t1",
                 expected=AFTER_T1)
    path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, path)
    before = path.read_bytes()
    with pytest.raises(ExtensionRefused, match=r"option.to.complete") as exc:
        apply_extension(path, ext)
    assert path.read_bytes() == before
    assert not (tmp_path / "net.yaml.history.jsonl").exists()
    (v,) = [v for v in exc.value.report.violations if v.rule == "option_to_complete"]
    assert ext.disturbance in v.witness


def test_a_known_disturbance_with_a_plan_is_refused_as_a_known_error() -> None:
    # blue already moved to CL before the start: the paper's mu3, replanning handles it
    with pytest.raises(InputError, match=r"known places \(p1, p2, p6\)"):
        extend([rest("p1", "p2", "p6"), rest("p1", "p2", "p3")])


def test_an_untouched_unknown_object_needs_the_expected_marking() -> None:
    lesson = [rest("p4", "p5", blue=BLUE_AT_C), rest("p4", "p5", "p3")]
    with pytest.raises(InputError, match="--expected"):
        extend(lesson, failed="t1")
    with pytest.raises(InputError, match="no error to learn from"):
        extend([rest("p4", "p5", "p3"), rest("p4", "p5", "p6")], failed="t1",
               expected=AFTER_T1)


# ----- random small task nets -----------------------------------------------------------
@st.composite
def task_nets(draw: st.DrawFn) -> Net:
    """2-3 objects, each with 2-3 states; each transition moves one or two objects from a
    state to another; initial = every object's state 0, goal = a marking reached by a
    random walk of the robot's own transitions."""
    n_obj = draw(st.integers(2, 3))
    n_states = [draw(st.integers(2, 3)) for _ in range(n_obj)]
    b = NetBuilder("rand")
    pid = {}
    for o in range(n_obj):
        for s in range(n_states[o]):
            pid[o, s] = f"p{len(pid) + 1}"
            b.add_place(pid[o, s], state=ObjectState(f"o{o}", f"s{s}"))
    moves = []
    for k in range(draw(st.integers(1, 5))):
        objs = draw(st.lists(st.integers(0, n_obj - 1), min_size=1, max_size=2, unique=True))
        arcs = []
        for o in objs:
            a = draw(st.integers(0, n_states[o] - 1))
            z = draw(st.integers(0, n_states[o] - 1).filter(lambda v, a=a: v != a))
            arcs.append((pid[o, a], pid[o, z]))
        moves.append(arcs)
        b.add_transition(f"t{k + 1}", action={"object": f"o{objs[0]}", "to": "x"})
        for a, z in arcs:
            b.add_arc(a, f"t{k + 1}")
            b.add_arc(f"t{k + 1}", z)
    b.set_marking("initial", {pid[o, 0]: 1 for o in range(n_obj)})
    net = b.build()
    m = net.initial
    for _ in range(draw(st.integers(0, 4))):
        en = net.enabled(m)
        if not en:
            break
        m = net.fire(m, draw(st.sampled_from(en)))
    b.set_marking("goal", net.marking_dict(m))
    return b.build()


def _bounds(net: Net, base_places) -> np.ndarray:
    ss = explore(net, net.initial)
    return ss.markings[:, [net.place_index[p] for p in base_places]].max(axis=0)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(net=task_nets(), data=st.data())
def test_extension_by_a_disturbance_keeps_bounds_and_the_option_to_complete(net, data):
    assume(task_soundness(net).rules["option_to_complete"] == "ok")
    # a reachable marking where the robot expected to be, and an object the world moves
    m = net.initial
    for _ in range(data.draw(st.integers(0, 3))):
        en = net.enabled(m)
        if not en:
            break
        m = net.fire(m, data.draw(st.sampled_from(en)))
    expected = net.marking_dict(m)
    states = {net.place(p).state.object: net.place(p).state for p in expected}
    objects = sorted(states)
    moved = data.draw(st.sampled_from(objects))
    odd = ObjectState(moved, "off", (), (), (("pose", "toppled"),))
    lesson = [{**states, moved: odd}, dict(states)]  # the person puts it back
    ext = extend_from_perception(net, None, fake_perception(lesson), objects,
                                 expected=expected)
    assert ext.kind == "disturbance" and ext.added_places
    new = ext.net
    assert not new.transition(ext.disturbance).choosable
    assert np.array_equal(_bounds(new, net.place_ids), _bounds(net, net.place_ids))
    assert task_soundness(new).rules["option_to_complete"] == "ok"
    report = recovery_check(new, net)
    assert report.sound, report.violations


def test_a_mixed_error_whose_parts_rest_on_each_other_is_one_world_transition() -> None:
    """t2 puts blue down on red (at CR) instead of at CL: blue's outcome, and red, not t2's
    object, now under blue. Two world transitions would let blue land on red while red is
    still on green at R (a marking no world holds, with no way to the goal); one outcome
    world transition that needs red at CR is what happened."""
    blue_on_red = ObjectState("blue", "CR", ("red",))
    red_under_blue = ObjectState("red", "CR", (), ("blue",))
    ext = extend([rest("p5", blue=blue_on_red, red=red_under_blue), rest("p4", "p5", "p6")],
                 failed="t2", expected={"p4": 1, "p5": 1, "p6": 1})
    net = ext.net
    assert ext.kind == "mixed" and ext.outcome is None
    (world,) = [t for t in ext.added_transitions if net.transition(t).kind != "recovery"]
    assert world == ext.disturbance and "t2 fails" in net.transition(world).label
    assert net.preset(world) == {"p3": 1, "p4": 1}  # blue at L, and red at CR already
    assert {net.place(p).state for p in net.postset(world)} == {blue_on_red, red_under_blue}
    report = recovery_check(net, base())
    assert report.sound, report.violations
