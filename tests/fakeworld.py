"""A symbolic world for testing the execution loop without PyBullet.

The world keeps, for each object, the region it is at, what it rests on and its pose
qualities (``attrs``: ``pose: turned``); ``under`` is derived from the others, so the
states it reports are exactly the abstraction's ``{object, at, on, under, ...}``. Actions
apply their symbolic effect (the object goes to the action's region and supports, with
the target's qualities); every fault kind of an action does what it does in the
simulator (:meth:`petrictl.scenario.perturbation.ActionFault.of`): ``misplace`` puts the
block down on only the last of its supports (the paper's misalignment), outside every
region when it goes onto the table, or turned when it has no offset (``rotate``);
``slip`` and ``drop`` leave it in no region; ``miss`` lifts nothing (the action fails);
``skip`` does nothing and says done; ``wrong-object`` takes the named object, or the
first free one in the scene's order, to the action's target; ``no-rotate`` keeps the
block's pose as it was taken. ``reorder`` is the run loop's. The person's moves are
applied as they are; a ``knock`` leaves the object and what rests on it lying on the
table in its region; an ``occlude`` hides the object from the next ``looks`` looks (never
from :meth:`FakeWorld.truth`). ``FakeLearner`` is a small reference of the recovery
learner: it builds the recovery subnet of DESIGN.md from the states before and after the
demonstration.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from petrictl.analysis.soundness import recovery_check
from petrictl.errors import InputError
from petrictl.learn.abstraction import OFF_REGION, YAW_DEG
from petrictl.learn.recovery import Extension, _generalise
from petrictl.net import Net, ObjectState
from petrictl.run.loop import ActionOutcome, LearnedExtension, UnknownSituation
from petrictl.scenario.perturbation import ActionFault, Perturbation
from petrictl.scenario.script import DemoScript, Move


class FakeWorld:
    """Objects with symbolic placements; implements :class:`petrictl.run.WorldInterface`."""

    world_api = 1  # the protocol version (petrictl.run.world.WORLD_API)

    def __init__(self, net: Net, marking: str = "initial", *, unreachable: Sequence[str] = (),
                 always_slip: Sequence[str] = ()):
        self.placements: dict[str, tuple[str | None, tuple[str, ...]]] = {}
        #: Each object's qualities beyond where it is (``(("pose", "turned"),)``).
        self.attrs: dict[str, tuple[tuple[str, Any], ...]] = {}
        for pid in net.marking_dict(net.marking(marking)):
            st = net.place(pid).state
            assert st is not None
            self.placements[st.object] = (st.at, st.on)
            self.attrs[st.object] = st.attrs
        self.unreachable = set(unreachable)
        self.always_slip = set(always_slip)
        self.performed: list[str] = []
        self.interventions: list[Perturbation] = []
        self.taught: list[DemoScript] = []
        self.hidden: set[str] = set()
        #: The objects a hand covers, with the looks it stays for (``occlude``).
        self.covered: dict[str, int] = {}

    def __enter__(self) -> FakeWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.closed = True

    def states(self) -> dict[str, ObjectState | None]:
        out: dict[str, ObjectState | None] = {}
        for obj, (at, on) in self.placements.items():
            under = tuple(sorted(o for o, (_, s) in self.placements.items() if obj in s))
            out[obj] = None if obj in self.hidden else ObjectState(
                obj, at, on, under, self.attrs.get(obj, ()))
        return out

    def observe(self) -> Mapping[str, ObjectState | None]:
        """The states, the objects a hand covers now hidden (each look uses one up)."""
        covered = {o for o, n in self.covered.items() if n > 0}
        for o in covered:
            self.covered[o] -= 1
        hidden, self.hidden = self.hidden, self.hidden | covered
        try:
            return self.states()
        finally:
            self.hidden = hidden

    def truth(self, previous: Mapping[str, ObjectState | None] | None = None
              ) -> dict[str, ObjectState | None]:
        """The ground truth, for a referee: the states, hidden objects included."""
        hidden, self.hidden = self.hidden, set()
        try:
            return self.states()
        finally:
            self.hidden = hidden

    def _apply(self, move: Move) -> None:
        """The person's move: where it puts the object, in it, lying or turned."""
        put = move.placement
        self.placements[move.object] = (put.at, tuple(put.on))
        turn = (put.yaw + 45.0) % 90.0 - 45.0
        attrs = {"in": put.inside} if put.inside else {}
        if put.pose == "lying":
            attrs["pose"] = "lying"
        elif abs(turn) > YAW_DEG:
            attrs["pose"] = "turned"
        self.attrs[move.object] = tuple(sorted(attrs.items()))

    def perform(self, transition: Any, action: Any, motion_model: Any, *,
                perturbations: Sequence[Perturbation] = ()) -> ActionOutcome:
        self.performed.append(transition.id)
        if transition.id in self.unreachable:
            return ActionOutcome(False, "IK: the target pose is out of reach")
        fault = ActionFault.of(p for p in perturbations if p.when == "during")
        if transition.id in self.always_slip:
            fault = ActionFault(slip=True)
        outcome = self._faulty(action, fault)
        for p in perturbations:
            if p.kind == "move":
                for m in p.moves:
                    self._apply(m)
        return outcome

    def _faulty(self, action: Any, fault: ActionFault) -> ActionOutcome:
        """The action's symbolic effect under ``fault`` (see the module text)."""
        if fault.skip:
            return ActionOutcome(True)  # not done, but reported done
        obj = self._taken(action, fault)
        if fault.miss:
            return ActionOutcome(False, f"the grasp of {obj} missed (nothing lifted)")
        if fault.slip or fault.drop_at is not None:
            self.placements[obj] = (None, ())
            self.attrs[obj] = ()
            return ActionOutcome(False, "the grasp slipped during the carry" if fault.slip
                                 else "the block fell from the gripper during the carry")
        attrs, at = dict(action.attrs), action.to
        if action.motion == "grasp" and at is None:  # a grasp alone (nets/hier's
            at = "hand"  # grasp-place sub-task) leaves it in the hand
        if fault.offset != (0.0, 0.0):  # on one support only, or off its region
            on: tuple[str, ...] = tuple(action.on[-1:])
            at = at if on else OFF_REGION
        else:
            on = tuple(action.on)
            if fault.yaw:  # on target, turned (the ``rotate`` kind)
                attrs["pose"] = "turned"
        if fault.no_rotate:  # put down as it was taken
            attrs.pop("pose", None)
            attrs.update({k: v for k, v in self.attrs.get(obj, ()) if k == "pose"})
        self.placements[obj] = (at, on)
        self.attrs[obj] = tuple(sorted(attrs.items()))
        return ActionOutcome(True)

    def _taken(self, action: Any, fault: ActionFault) -> str:
        """The object the hand takes: the action's, or with ``wrong-object`` the named one,
        else the first in the world's order with nothing on it that is not a support of the
        target (the action's own when there is none)."""
        if not fault.wrong_object:
            return action.object
        if fault.instead is not None and fault.instead in self.placements:
            return fault.instead
        loaded = {s for _at, on in self.placements.values() for s in on}
        free = [o for o in self.placements
                if o != action.object and o not in action.on and o not in loaded]
        return free[0] if free else action.object

    def intervene(self, perturbation: Perturbation) -> None:
        """The person's perturbation: its moves, a knock or a hand over an object."""
        self.interventions.append(perturbation)
        obj = perturbation.object
        if perturbation.kind == "knock" and obj in self.placements:
            self._knock(obj)
        elif perturbation.kind == "occlude" and obj is not None:
            self.covered[obj] = perturbation.looks
        for m in perturbation.moves:
            self._apply(m)

    def _knock(self, obj: str) -> None:
        """``obj`` and everything resting on it, directly or not, end lying on the table
        in the region ``obj`` was in."""
        at = self.placements[obj][0]
        fallen, grew = {obj}, True
        while grew:
            above = {o for o, (_a, on) in self.placements.items() if set(on) & fallen}
            grew = not above <= fallen
            fallen |= above
        for o in fallen:
            self.placements[o] = (at, ())
            self.attrs[o] = (("pose", "lying"),)

    def teach(self, script: DemoScript) -> str:
        self.taught.append(script)
        for m in script.moves:
            self._apply(m)
        return f"fake-recording-{len(self.taught)}"


class FakeLearner:
    """A reference recovery learner over a FakeWorld (an :data:`petrictl.run.Extender`).

    The error states are those of the situation; the states after the demonstration are
    read from the world. It adds one place per unknown state, an outcome transition of the
    failed action (its preset; postset: the observed states of the objects it touches) and
    a recovery transition from the states that the demonstration changed to their new ones.
    """

    def __init__(self, world: FakeWorld, *, sound: bool | None = None,
                 generalise: bool = False):
        self.world = world
        self.sound = sound
        self.generalise = generalise  # each new error place also gets its pose twin
        self.calls = 0

    def __call__(self, net: Net, failed: str | None, recording: Any,
                 situation: UnknownSituation) -> LearnedExtension:
        self.calls += 1
        if failed is None:
            raise InputError("a recovery demonstration needs the action that failed")
        before = situation.observation.states
        after = self.world.states()
        b = net.to_builder()
        by_state = {p.state: p.id for p in net.places if p.state is not None}
        added_places = []
        n = net.n_places

        def place_of(state: ObjectState) -> str:
            nonlocal n
            if state in by_state:
                return by_state[state]
            n += 1
            pid = f"p{n}"
            while b.has_node(pid):
                n += 1
                pid = f"p{n}"
            b.add_place(pid, name=state.describe(), state=state)
            by_state[state] = pid
            added_places.append(pid)
            return pid

        objs = {net.place(p).state.object for p in net.preset(failed)}  # type: ignore[union-attr]
        k = net.n_transitions + 1
        out_id, rec_id = f"t{k}", f"t{k + 1}"
        b.add_transition(out_id, kind="outcome", outcome_of=failed,
                         name=f"outcome of {failed}")
        for p, w in net.preset(failed).items():
            b.add_arc(p, out_id, w)
        for obj in sorted(objs):
            st = before[obj]
            if st is None:
                raise InputError(f"{obj} was not seen in the error state")
            b.add_arc(out_id, place_of(st))
        changed = [o for o in before if before[o] != after[o]]
        if not changed or any(after[o] is None or after[o] not in by_state for o in changed):
            raise InputError("the demonstration does not end in known places")
        move = self.world.taught[-1].moves[-1]
        b.add_transition(rec_id, kind="recovery", name=f"recover {move.object}",
                         action={"object": move.object, "motion": "move",
                                 "to": move.placement.at, "on": list(move.placement.on)})
        for o in changed:
            b.add_arc(place_of(before[o]), rec_id)  # type: ignore[arg-type]
            b.add_arc(rec_id, by_state[after[o]])  # type: ignore[index]
        lesson = Extension(b.build(), net, failed, list(added_places), [out_id, rec_id],
                           error_marking=dict.fromkeys(added_places, 1))
        if self.generalise:
            _generalise(lesson)  # the learner's own step: twins of the new error places
        ext = lesson.net
        report = recovery_check(ext, net, goal=ext.vector(situation.goal))
        sound = report.sound if self.sound is None else self.sound
        return LearnedExtension(ext, tuple(lesson.added_places),
                                tuple(lesson.added_transitions), sound,
                                tuple(f"{v.rule}: {v.message}" for v in report.violations),
                                recovery=rec_id, outcome=out_id, recording=str(recording),
                                generalised=lesson.generalised,
                                twin_transitions=lesson.twin_transitions)


def campaign_world(config: Any) -> tuple[FakeWorld, FakeLearner]:
    """A world factory for :func:`petrictl.run.session.run_session` (``tests.fakeworld:
    campaign_world``): the symbolic world and its reference learner."""
    world = FakeWorld(config.net)
    return world, FakeLearner(world)


class LyingWorld(FakeWorld):
    """A FakeWorld whose camera sees the goal whatever the world holds (its ``truth`` is
    the world's): a run says "goal reached" at its first look, and a referee denies it."""

    def __init__(self, net: Net, **kw: Any) -> None:
        super().__init__(net, **kw)
        assert net.goal is not None
        self.seen: dict[str, ObjectState | None] = {}
        for pid in net.marking_dict(net.goal):
            st = net.place(pid).state
            assert st is not None
            self.seen[st.object] = st

    def observe(self) -> Mapping[str, ObjectState | None]:
        return dict(self.seen)


def lying_campaign_world(config: Any) -> tuple[FakeWorld, FakeLearner]:
    """``tests.fakeworld:lying_campaign_world``: :class:`LyingWorld` and its learner."""
    world = LyingWorld(config.net)
    return world, FakeLearner(world)


class PosedWorld(FakeWorld):
    """A FakeWorld that also reports poses, as the simulator does for an MCAP log: each
    object at its region's number along x, stacked by what it rests on; two robot links."""

    def seen_poses(self) -> dict[str, dict[str, list[float]] | None]:
        regions = sorted({at for at, _ in self.placements.values() if at is not None})
        out: dict[str, dict[str, list[float]] | None] = {}
        for obj, (at, on) in self.placements.items():
            out[obj] = None if at is None or obj in self.hidden else {
                "position": [0.1 * regions.index(at), 0.0, 0.025 + 0.05 * len(on)],
                "rotation": [0.0, 0.0, 0.0, 1.0]}
        return out

    def robot_links(self) -> dict[str, dict[str, list[float]]]:
        reach = 0.1 * len(self.performed)
        return {"panda_link0": {"position": [0.0, 0.0, 0.0], "rotation": [0.0, 0.0, 0.0, 1.0]},
                "panda_hand": {"position": [reach, 0.0, 0.5],
                               "rotation": [1.0, 0.0, 0.0, 0.0]}}


def posed_world(config: Any) -> tuple[FakeWorld, FakeLearner]:
    """A world factory like :func:`campaign_world`, whose world reports poses."""
    world = PosedWorld(config.net)
    return world, FakeLearner(world)
