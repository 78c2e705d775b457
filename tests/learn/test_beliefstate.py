"""The belief over object states (petrictl/learn/beliefstate.py): one look's distributions from
the pose model, their mapping onto the net, the combination over looks and the markings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT, blocks3
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.learn.abstraction import abstract_states, quat_from_yaw
from petrictl.learn.beliefstate import (
    BeliefTracker,
    LookBelief,
    LookInput,
    MarkingBelief,
    ObjectBelief,
    PoseModel,
    certain_look,
    combine,
    look_distributions,
    moved,
    on_net,
)
from petrictl.scenario.scene import load_scene

SCENE = load_scene(ROOT / "nets" / "blocks3" / "scene.yaml")
NET = blocks3()
OBJECTS = ("red", "green", "blue")


def _rest(name: str, x: float, y: float, z0: float = 0.0, yaw_deg: float = 0.0):
    """A box of the scene resting with its bottom at z0, centre (x, y)."""
    h = SCENE.object(name).size[2]
    return (np.array([x, y, z0 + h / 2]), quat_from_yaw(math.radians(yaw_deg)))


def _mu1() -> dict:
    """The initial marking's poses: red on green at R, blue at L."""
    g = SCENE.object("green").size[2]
    return {"green": _rest("green", 0.5, -0.3), "red": _rest("red", 0.5, -0.3, g),
            "blue": _rest("blue", 0.5, 0.3)}


# ----- one look ------------------------------------------------------------------------
def test_a_clear_look_is_believed_in_the_states_the_abstraction_gives():
    poses = _mu1()
    dist = look_distributions(LookInput(poses, dict.fromkeys(OBJECTS, 0.003)), SCENE)
    truth = abstract_states(poses, SCENE)
    for name in OBJECTS:
        assert dist[name][truth[name]] == pytest.approx(1 - PoseModel().model_error)
        assert sum(dist[name].values()) == pytest.approx(1.0)


def test_a_block_at_a_region_edge_is_believed_in_both_regions_only_in_part():
    poses = _mu1()
    region = SCENE.regions["L"]
    poses["blue"] = _rest("blue", region.center[0], region.center[1] + region.radius)
    dist = look_distributions(LookInput(poses, dict.fromkeys(OBJECTS, 0.005)), SCENE)
    ats = {None if s is None else s.at: p for s, p in dist["blue"].items()}
    assert 0.2 < ats.get("L", 0.0) < 0.8  # on the edge: neither sure nor excluded
    assert sum(dist["blue"].values()) == pytest.approx(1.0)


def test_the_yaw_uncertainty_of_the_depth_estimate_spreads_a_turn_near_its_threshold():
    poses = _mu1()
    poses["blue"] = _rest("blue", 0.5, 0.3, yaw_deg=6.5)  # 1.5 deg below the turn threshold
    sure = look_distributions(LookInput(poses, dict.fromkeys(OBJECTS, 0.003),
                                        angles={"blue": (0.0, 0.0, 0.1)}), SCENE)
    vague = look_distributions(LookInput(poses, dict.fromkeys(OBJECTS, 0.003),
                                         angles={"blue": (0.0, 0.0, 3.0)}), SCENE)
    top = lambda d: max(d["blue"].values())  # noqa: E731
    assert top(vague) < 0.8 < top(sure)


def test_an_unseen_object_is_unseen_unless_something_seen_rests_on_where_it_was():
    poses = _mu1()
    last = poses.pop("red"), 0.003  # red hidden: last seen on green
    alone = look_distributions(LookInput({**poses, "red": None}, {}), SCENE)
    assert alone["red"] == {}
    # green is seen at R: nothing seen rests on red, so red stays unseen
    held = look_distributions(LookInput({**poses, "red": None}, {}, carried={"red": last}),
                              SCENE)
    assert held["red"] == {}


def test_the_support_an_object_rests_on_is_believed_there_the_hidden_block_case():
    g = SCENE.object("green").size
    r = SCENE.object("red").size[2]
    c = SCENE.regions["C"].center
    poses = {"red": _rest("red", 0.5, -0.06), "blue": _rest("blue", 0.5, 0.06),
             "green": (np.array([c[0], c[1], r + g[2] / 2]), quat_from_yaw(0.0))}
    truth = abstract_states(poses, SCENE)
    hidden = {**poses, "red": None}
    look = LookInput(hidden, dict.fromkeys(OBJECTS, 0.003),
                     carried={"red": (poses["red"], 0.003)})
    dist = look_distributions(look, SCENE)
    assert dist["red"].get(truth["red"], 0.0) > 0.9  # red under the bar, believed there
    assert dist["green"].get(truth["green"], 0.0) > 0.9  # and the bar on both supports
    without = look_distributions(LookInput(hidden, dict.fromkeys(OBJECTS, 0.003)), SCENE)
    assert without["red"] == {} and without["green"].get(truth["green"], 0.0) == 0.0


def test_an_undecided_pose_keeps_only_part_of_its_mass():
    poses = _mu1()
    dist = look_distributions(LookInput(poses, dict.fromkeys(OBJECTS, 0.003),
                                        undecided=frozenset({"blue"})), SCENE)
    assert max(dist["blue"].values()) == pytest.approx(
        PoseModel().undecided_trust * (1 - PoseModel().model_error), abs=1e-9) or \
        dist["blue"][None] >= 0.5


def test_a_detected_motion_is_beyond_the_noise():
    a = ((0.5, 0.0, 0.025), (0, 0, 0, 1))
    assert not moved(a, 0.003, ((0.505, 0.0, 0.025), (0, 0, 0, 1)), 0.003)
    assert moved(a, 0.003, ((0.54, 0.0, 0.025), (0, 0, 0, 1)), 0.003)


# ----- property tests ------------------------------------------------------------------
PLACES = [p.id for p in NET.places]


@st.composite
def object_beliefs(draw) -> ObjectBelief:
    """A random object belief: a few places, other and unseen, summing to 1."""
    pids = draw(st.lists(st.sampled_from(PLACES[:5]), unique=True, max_size=3))
    weights = draw(st.lists(st.floats(0.0, 1.0), min_size=len(pids) + 2,
                            max_size=len(pids) + 2))
    z = sum(weights)
    if z <= 0:
        return ObjectBelief({}, 0.0, 1.0)
    w = [x / z for x in weights]
    return ObjectBelief(dict(zip(pids, w[:-2], strict=True)), w[-2], w[-1])


@settings(max_examples=200, deadline=None)
@given(looks=st.lists(object_beliefs(), min_size=1, max_size=5))
def test_combining_looks_never_raises_a_state_above_what_some_look_gave_it(looks):
    both = combine(looks)
    for pid in set(PLACES[:5]):
        assert both.places.get(pid, 0.0) <= max(b.places.get(pid, 0.0) for b in looks) + 1e-9
    assert both.other <= max(b.other for b in looks) + 1e-9
    assert both.unseen <= max(b.unseen for b in looks) + 1e-9
    # a state no look supported gets nothing
    assert not set(both.places) - {p for b in looks for p in b.places}


@settings(max_examples=200, deadline=None)
@given(looks=st.lists(object_beliefs(), min_size=1, max_size=5))
def test_a_combined_belief_sums_to_one(looks):
    assert combine(looks).total() == pytest.approx(1.0)


@settings(max_examples=25, deadline=None)
@given(dx=st.lists(st.floats(-0.12, 0.12), min_size=3, max_size=3),
       sigma=st.floats(0.001, 0.03), yaw=st.floats(-45.0, 45.0),
       hidden=st.sets(st.sampled_from(OBJECTS)))
def test_a_look_belief_sums_to_one_on_the_net(dx, sigma, yaw, hidden):
    poses = {n: _rest(n, 0.5, y, yaw_deg=yaw) for n, y in zip(OBJECTS, dx, strict=True)}
    poses.update(dict.fromkeys(hidden))
    dist = look_distributions(LookInput(poses, dict.fromkeys(OBJECTS, sigma)), SCENE,
                              model=PoseModel(samples=16))
    for name, b in on_net(NET, dist, OBJECTS).items():
        assert b.total() == pytest.approx(1.0)
        assert b.unseen == (1.0 if name in hidden else 0.0)
    marks = MarkingBelief(NET, on_net(NET, dist, OBJECTS)).top(5)
    assert sum(p for _, p in marks) <= 1.0 + 1e-9
    assert [p for _, p in marks] == sorted((p for _, p in marks), reverse=True)


# ----- markings and the tracker --------------------------------------------------------
def test_the_markings_are_products_and_the_goal_probability_covers_them():
    b = {"red": ObjectBelief({"p7": 0.9, "p4": 0.1}), "green": ObjectBelief({"p9": 0.8}, 0.2),
         "blue": ObjectBelief({"p8": 1.0})}
    belief = MarkingBelief(NET, b)
    (m, p), *_rest_of = belief.top(3)
    assert p == pytest.approx(0.72) and NET.marking_dict(m) == {"p7": 1, "p8": 1, "p9": 1}
    assert belief.covers(NET.goal) == pytest.approx(0.72)
    data = belief.to_data()
    assert data["markings"][0]["p"] == pytest.approx(0.72)
    assert data["objects"]["green"] == {"place": "p9", "p": 0.8, "other": 0.2, "unseen": 0.0}


def test_a_block_seen_at_rest_stays_where_it_was_while_unseen_until_touched():
    tracker = BeliefTracker(OBJECTS)
    states = {o: NET.place(p).state for o, p in zip(OBJECTS, ("p1", "p2", "p3"), strict=True)}
    first = tracker.update(NET, certain_look(states))
    assert first.top(1)[0][1] == pytest.approx(1.0)
    hidden = tracker.update(NET, certain_look({**states, "red": None}))
    assert hidden.objects["red"].places == {"p1": pytest.approx(1.0)}
    tracker.touch(["red"])  # the robot moved it: where it was is no longer known
    after = tracker.update(NET, certain_look({**states, "red": None}))
    assert after.objects["red"].unseen == 1.0 and not after.top(1)


def test_a_detected_motion_forgets_the_old_looks():
    tracker = BeliefTracker(OBJECTS)
    look = {o: {NET.place(p).state: 0.95} for o, p in zip(OBJECTS, ("p1", "p2", "p3"),
                                                             strict=True)}
    tracker.update(NET, LookBelief(look))
    moved_look = {**look, "blue": {NET.place("p6").state: 0.95}}
    kept = tracker.update(NET, LookBelief(moved_look))
    assert 0.0 < kept.objects["blue"].places["p3"] < 0.95  # a mixture: not sure of either
    tracker = BeliefTracker(OBJECTS)
    tracker.update(NET, LookBelief(look))
    fresh = tracker.update(NET, LookBelief(moved_look, frozenset({"blue"})))
    assert fresh.objects["blue"].places == {"p6": pytest.approx(0.95)}


def test_a_motion_also_voids_the_looks_of_what_the_moved_object_now_rests_on():
    # the person puts green on red and blue: red's own pose did not change, its state did
    tracker = BeliefTracker(OBJECTS)
    before = {"red": {NET.place("p4").state: 0.99}, "green": {NET.place("p5").state: 0.99},
              "blue": {NET.place("p6").state: 0.99}}
    tracker.update(NET, LookBelief(before))
    after = {"red": {NET.place("p7").state: 0.99}, "green": {NET.place("p9").state: 0.99},
             "blue": {NET.place("p8").state: 0.99}}
    belief = tracker.update(NET, LookBelief(after, frozenset({"green"})))
    assert belief.top(1)[0][1] == pytest.approx(0.99 ** 3)


def test_a_fresh_view_replaces_the_earlier_looks_of_what_it_saw():
    # the scene camera saw green on blue alone (red hidden): a state the net lacks; the
    # wrist then sees green on blue and red: its view replaces the worse one, and only
    # for the objects it saw afresh
    tracker = BeliefTracker(OBJECTS)
    other = NET.place("p9").state.__class__("green", "C", ("blue",), ())
    scene_look = {"red": {NET.place("p7").state: 0.99}, "green": {other: 0.99},
                  "blue": {NET.place("p8").state: 0.99}}
    tracker.update(NET, LookBelief(scene_look))
    wrist_look = {**scene_look, "green": {NET.place("p9").state: 0.99}}
    mixed = tracker.update(NET, LookBelief(wrist_look))
    assert mixed.objects["green"].places["p9"] < 0.9  # a mixture of the two views
    tracker = BeliefTracker(OBJECTS)
    tracker.update(NET, LookBelief(scene_look))
    fresh = tracker.update(NET, LookBelief(wrist_look, fresh=frozenset({"green"})))
    assert fresh.objects["green"].places == {"p9": pytest.approx(0.99)}
    assert fresh.top(1)[0][1] == pytest.approx(0.99 ** 3)
