"""Reading the PyBullet world's belief changes nothing; the last seen poses move on only in
``SimWorld.remember_look()``, which the loop calls once after each look (no simulator:
the world is given a look's measurement by hand, as its camera sense would make it)."""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace

import pytest
from conftest import NETS, blocks3
from fakeworld import FakeWorld

from petrictl.learn.beliefstate import LookBelief, certain_look
from petrictl.net import ObjectState
from petrictl.run.loop import GOAL_REACHED, Limits, execute
from petrictl.run.simworld import SimWorld
from petrictl.scenario.scene import load_scene
from petrictl.sim.belief import Belief

UPRIGHT = (0.0, 0.0, 0.0, 1.0)
#: Blue at L and green at R, with red on green, as the scene starts (centres in metres).
START = {"blue": (0.50, 0.30, 0.025), "green": (0.50, -0.30, 0.02),
         "red": (0.50, -0.30, 0.065)}


def _measured(world: SimWorld, centres: Mapping[str, tuple[float, float, float] | None]
              ) -> None:
    """Give ``world`` a camera look that saw each object at its centre (None: unseen)."""
    poses = {n: None if c is None else (c, UPRIGHT) for n, c in centres.items()}
    obs = SimpleNamespace(poses=lambda: dict(poses), angles={}, undecided=frozenset())
    seen = Belief.from_poses(world.scene, {n: None if c is None else (c, 0.0)
                                           for n, c in centres.items()}, sigma=0.002)
    world._look = (obs, seen, None)


@pytest.fixture
def world() -> SimWorld:
    """A SimWorld without its simulator: only what its belief reads."""
    w = SimWorld.__new__(SimWorld)
    w.scene = load_scene(NETS / "blocks3" / "scene.yaml")
    w._look, w._seen_last = None, {}
    w.sensing = None  # no sense object: no wrist view marks a look fresh
    return w


def test_reading_the_belief_twice_gives_the_same_belief(world: SimWorld) -> None:
    _measured(world, START)
    getattr(world, "remember_look", world.belief)()  # (the old code remembered on reading)
    _measured(world, {**START, "blue": (0.50, 0.06, 0.025)})  # blue seen 24 cm on
    first, again = world.belief(), world.belief()
    assert first is not None and first.moved == frozenset({"blue"})
    assert again == first  # the old belief() kept blue's new pose: "not moved" the 2nd time


def test_an_unseen_support_is_carried_from_the_remembered_look_only(world: SimWorld) -> None:
    _measured(world, START)
    assert world.belief() is not None  # only read: nothing is remembered
    _measured(world, {**START, "green": None})
    assert world.belief().objects["green"] == {}  # unseen (the old belief() carried it)
    _measured(world, START)
    world.remember_look()
    _measured(world, {**START, "green": None})
    # red is seen resting where green was last seen: green is believed there, under red
    (state, p), = world.belief().objects["green"].items()
    assert (state.at, state.under, p) == ("R", ("red",), 1.0)


class Remembering(FakeWorld):
    """A FakeWorld with a belief, that counts the loop's calls of its two belief hooks."""

    def __init__(self, net) -> None:
        super().__init__(net)
        self.calls: list[str] = []

    def observe(self) -> Mapping[str, ObjectState | None]:
        self.calls.append("observe")
        return self.states()

    def belief(self) -> LookBelief:
        self.calls.append("belief")
        return certain_look(self.states())

    def remember_look(self) -> None:
        self.calls.append("remember")


@pytest.mark.parametrize("confidence", [0.0, Limits().confidence])
def test_the_loop_remembers_each_look_once_after_its_belief(confidence: float) -> None:
    world = Remembering(blocks3())
    result = execute(blocks3(), world, limits=Limits(confidence=confidence))
    assert result.verdict == GOAL_REACHED
    look = ["observe", "belief", "remember"] if confidence else ["observe", "remember"]
    assert world.calls == look * 4  # the start and after each of t1 t2 t3


def test_the_move_to_a_wrist_view_is_checked_against_an_unseen_block_too(world: SimWorld
                                                                           ) -> None:
    """The arm's move to a wrist view is checked against the last look's objects and
    against one it did not see where a look last saw it (red hidden under the bar)."""
    from petrictl.sim.robot import view_obstacles

    _measured(world, START)
    world.remember_look()
    last = Belief.from_poses(world.scene, {"blue": (START["blue"], 0.0), "red": None,
                                           "green": (START["green"], 0.0)}, sigma=0.002)
    world.sensing = SimpleNamespace(belief=last)
    boxes = {b.name: b for b in view_obstacles(world._believed_layout())}
    assert set(boxes) == {"red", "green", "blue"}
    assert boxes["red"].centre == pytest.approx(START["red"])
    assert boxes["red"].half == pytest.approx((0.025, 0.025, 0.025))


def test_an_object_a_look_could_not_name_keeps_its_last_named_state_as_the_prior(
        world: SimWorld) -> None:
    """The hysteresis of the next look applies from each object's last named state, also
    across a look that named it in none (hidden under the bar, or undecided): soak seed 1,
    episode 49 lost red's CR there, and the next look, without it, put red on C's edge in
    C (a state the net lacks) where the referee's chain kept CR."""
    red_cr = ObjectState("red", "CR", (), ())
    green = ObjectState("green", "R", (), ())
    world._previous, world._named = None, {}
    assert world._prior() is None  # before the first look
    world._previous = {"red": red_cr, "green": green, "blue": None}
    world._named = {"red": red_cr, "green": green}
    world._previous = {"red": None, "green": green, "blue": None}  # red hidden a look
    assert world._prior() == {"red": red_cr, "green": green, "blue": None}


def test_after_the_person_acts_every_seen_object_starts_its_looks_afresh(world: SimWorld
                                                                         ) -> None:
    """The person's act makes the world forget where its looks saw the objects
    (``intervene``); a seen object with no last seen pose is then a detected motion, so
    the belief does not mix its new look with one of where it was before the person
    moved it (the soak's markings believed at 0.19 and always wrong: a moved block's old
    place, kept at the decay's weight)."""
    _measured(world, START)
    world.remember_look()
    _measured(world, START)
    assert world.belief().moved == frozenset()  # seen still: its looks combine
    world._seen_last.clear()  # what intervene() does
    _measured(world, {**START, "blue": None})
    assert world.belief().moved == frozenset({"red", "green"})  # blue unseen: no motion
