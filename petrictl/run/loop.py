"""The execution loop: the paper's Algorithm 1, with every loop bounded.

The robot performs a task net in a world that is handed in (py_trees style, see
:mod:`petrictl.run.world`), so the same loop runs on the PyBullet robot
(:mod:`petrictl.run.simworld`) and on a fake in the tests::

    observe -> marking M, or the objects whose state is unknown; and the belief B
    loop:
      if B's likeliest marking is below --confidence: settle, observe again (bounded);
        once the looks are used up, the camera's verdict decides (known, unknown, ask),
        but never "goal reached" without the goal's probability at the threshold
      else M := B's likeliest marking
      if an object is unseen: wait, observe again (a bounded number of times in a row)
      if M is unknown:     ask / take a demonstration -> extend the net -> check -> observe
      elif M covers goal:  done
      elif M != expected:  plan from M (a known error: replan); no plan -> as unknown
      fire the next action of the plan in the world; expected := its output marking; observe

Each step is one method of :class:`Loop` (look, decide, act, known error, unknown state,
replan); :func:`execute` builds one and drives it.

The belief (:mod:`petrictl.learn.beliefstate`) is what the world's ``belief()`` says of each
look (the PyBullet world: from the measured poses and their uncertainty), combined over the
looks since an object was touched; a world without ``belief()`` gives certain looks. Reading
the belief changes nothing; after each look the loop calls the world's ``remember_look()``
(where it has one), so the world keeps what the look saw for the next look's belief. With
``Limits.confidence`` 0 no belief is kept and the loop is the verdict loop it was.

The loop is bounded by :class:`Limits` (actions in total, attempts per error, lessons,
wall time) and always ends with a :class:`RunResult` whose verdict is ``goal reached``,
``needs help`` or ``gave up``, with the reason. It prints nothing: every step is an event
(a typed record of :mod:`petrictl.run.log`) passed to ``listener`` in its log form.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.analysis.soundness import recovery_check
from petrictl.errors import BudgetExceeded, InputError, NoPath, PetrictlError
from petrictl.io.yamlio import net_to_data
from petrictl.learn.beliefstate import BeliefTracker, LookBelief, MarkingBelief, certain_look
from petrictl.learn.recovery import Extension, extend_net
from petrictl.net import Action, Net, format_marking
from petrictl.plan import plan
from petrictl.run.levels import LevelPlanner
from petrictl.run.log import (
    ActionEvent,
    AskEvent,
    ErrorEvent,
    Event,
    LearnedEvent,
    ObservationEvent,
    PerturbationEvent,
    PlanEvent,
    StartEvent,
    TeachEvent,
    VerdictEvent,
)
from petrictl.run.world import (
    ActionOutcome,
    Observation,
    WorldInterface,
    covers,
    marking_label,
    marking_name,
    net_objects,
    observe_marking,
)
from petrictl.scenario.perturbation import Perturbation, PerturbationPlan
from petrictl.scenario.script import DemoScript

__all__ = [
    "DEFAULT_CONFIDENCE",
    "GAVE_UP",
    "GOAL_REACHED",
    "NEEDS_HELP",
    "ActionOutcome",
    "Extender",
    "LearnedExtension",
    "Limits",
    "Loop",
    "Observation",
    "Planner",
    "RunResult",
    "UnknownHandler",
    "UnknownSituation",
    "WorldInterface",
    "covers",
    "default_planner",
    "execute",
    "learning_extender",
    "net_objects",
    "observe_marking",
]

GOAL_REACHED = "goal reached"
NEEDS_HELP = "needs help"
GAVE_UP = "gave up"
#: The belief a marking needs before the robot acts on it (``--confidence``).
DEFAULT_CONFIDENCE = 0.9


# ----- unknown states, learning, planning ---------------------------------------------
@dataclass(frozen=True)
class UnknownSituation:
    """What the robot does not know how to handle, for the person (or a policy) to decide.

    ``reason`` is ``unknown`` (some object's state is not a place), ``no plan`` (the
    marking is known but the goal cannot be reached from it) or ``uncertain`` (the camera
    sees the goal, but the belief in it stays below the confidence after the looks again;
    ``unknown`` then names the objects it is least sure of). ``expected`` is the marking
    the robot expected (``{place: tokens}``): after an action, the net's prediction;
    before the first action, the initial marking; after a lesson, the marking the
    correction ended in. A lesson compares the observed states with it to tell an outcome
    of ``after`` from a disturbance of objects no action touched.
    """

    step: int
    after: str | None
    observation: Observation
    reason: str
    attempt: int
    net: Net
    goal: Mapping[str, int] = field(default_factory=dict)
    expected: Mapping[str, int] | None = None

    def describe(self) -> str:
        """One sentence naming the unknown states, or the marking without a plan."""
        obs = self.observation
        if self.reason == "uncertain":
            return "; ".join(f"I am not sure enough that {obj} is "
                             f"{'in no state' if st is None else st.describe()}"
                             for obj, st in obs.unknown.items())
        if self.reason == "no plan":
            m = marking_label(self.net, obs.marking)
            return f"the world is in marking {m}, from which I know no way to the goal"
        parts = []
        for obj, state in obs.unknown.items():
            if state is None:
                parts.append(f"{obj.capitalize()} is in no state I can name (not seen, not "
                             f"at rest, or a pose the camera cannot decide)")
            else:
                parts.append(f"{obj.capitalize()} is in a state I do not know: "
                             f"{state.describe()}")
        return "; ".join(parts)

    def question(self) -> str:
        """The prompt of ``--on-unknown ask``."""
        return f"{self.describe()}. May I learn to correct it?"


#: Decides what to do with an unknown situation: a demonstration to learn from, or None.
UnknownHandler = Callable[[UnknownSituation], DemoScript | None]


@dataclass(frozen=True)
class LearnedExtension:
    """A recovery subnet learned from a demonstration, with its recovery check.

    ``added_places`` and ``added_transitions`` are what the lesson adds; ``sound`` is the
    verdict of the five-rule recovery check (and the lesson's fit), ``violations`` why not.
    """

    net: Net
    added_places: tuple[str, ...]
    added_transitions: tuple[str, ...]
    sound: bool
    violations: tuple[str, ...] = ()
    recovery: str | None = None
    outcome: str | None = None
    recording: str | None = None
    #: The disturbance transition learned (objects no action touched), if any.
    disturbance: str | None = None
    #: The error's class: ``outcome``, ``disturbance`` or ``mixed`` (None: not classified).
    error_kind: str | None = None
    #: The marking the correction ended in (``{place: tokens}``), None when unknown.
    final_marking: Mapping[str, int] | None = None
    #: The learner's own record, which saving with history writes (None for a learner
    #: that keeps none, e.g. the tests' reference learner).
    extension: Extension | None = None
    #: A generalised lesson's pose twins, beyond what was taught: each new error place ->
    #: its twin place, and each twin transition -> the lesson's transition it copies.
    generalised: Mapping[str, str] = field(default_factory=dict)
    twin_transitions: Mapping[str, str] = field(default_factory=dict)


#: Learns a recovery: (net, failed transition, recording, situation) -> the extension.
Extender = Callable[[Net, str | None, "str | os.PathLike[str]", UnknownSituation],
                    LearnedExtension]

#: Plans from a marking to (a marking covering) the goal: returns (path, explored).
Planner = Callable[[Net, np.ndarray, np.ndarray], tuple[list[str], int]]


def default_planner(net: Net, source: np.ndarray, goal: np.ndarray) -> tuple[list[str], int]:
    """The first shortest plan from ``source`` to a marking covering ``goal``
    (:func:`petrictl.plan.plan`); NoPath when there is none."""
    result = plan(net, source, cover=goal)
    if not result.paths:
        raise NoPath("no plan to the goal")
    return list(result.paths[0]), int(getattr(result, "explored", 0) or 0)


def learning_extender(scene: Any, *, source: str = "video", goal: np.ndarray | None = None,
                      generalise: bool = False) -> Extender:
    """An extender that learns the recovery subnet from the recording
    (:func:`petrictl.learn.extend_net`, each new error state with its pose twin when
    ``generalise``) and runs the five-rule recovery check
    (:func:`petrictl.analysis.soundness.recovery_check`) against the net it came from."""

    def extend(net: Net, failed: str | None, recording: str | os.PathLike[str],
               situation: UnknownSituation) -> LearnedExtension:
        expected = None if situation.expected is None else dict(situation.expected)
        ext = extend_net(net, failed, recording, scene, source=source, expected=expected,
                         seen=situation.observation.states, generalise=generalise)
        tokens = situation.goal if goal is None else net.marking_dict(goal)
        report = recovery_check(ext.net, net, goal=ext.net.vector(tokens) if tokens else None)
        violations = tuple(f"{v.rule}: {v.message}; witness: "
                           f"{' '.join(v.witness) or '(the initial marking)'}"
                           for v in report.violations)
        violations += _lesson_misses(ext.net, situation)
        return LearnedExtension(
            net=ext.net, added_places=tuple(ext.added_places),
            added_transitions=tuple(ext.added_transitions),
            sound=bool(report.sound) and not violations,
            violations=violations, recovery=_tid(ext.recovery),
            outcome=_tid(ext.outcome), recording=str(recording),
            disturbance=ext.disturbance, error_kind=ext.kind,
            final_marking=dict(ext.final_marking) or None, extension=ext,
            generalised=dict(ext.generalised), twin_transitions=dict(ext.twin_transitions))

    return extend


def _lesson_misses(extended: Net, situation: UnknownSituation) -> tuple[str, ...]:
    """Why a lesson does not fit the state the robot is in (empty when it does).

    The simulated world records a lesson in the run's own world, from the state the robot
    saw, so it fits by construction; this stays as a guard (a world that records lessons
    elsewhere, or a perception of the lesson that disagrees with the robot's look). A
    lesson whose extended net still has no place for an object's observed state would
    never be recognised when the error comes back; it is refused rather than added.
    """
    if situation.reason != "unknown":
        return ()
    again = observe_marking(extended, situation.observation.states)
    if again.known:
        return ()
    return (f"lesson: the demonstration does not start in the state the robot saw "
            f"({again.describe_unknown()} has no place in the extended net)",)


def _tid(value: Any) -> str | None:
    """A transition id (or several, space-separated) from an id, a transition or a list."""
    if value is None:
        return None
    if isinstance(value, list | tuple):
        return " ".join(str(_tid(v)) for v in value) or None
    return value if isinstance(value, str) else getattr(value, "id", str(value))


# ----- the result ---------------------------------------------------------------------
@dataclass(frozen=True)
class Limits:
    """Bounds on a run: actions in total, attempts at the same error, lessons, wall time,
    and the looks again (after waiting ``unseen_wait`` s, when the world can wait) before
    an object seen in no state is taken as an unknown state; the belief a marking needs
    before the robot acts on it (``confidence``, 0: no belief, the camera's verdict
    decides) and the looks again (after a settle of ``unseen_wait`` s) while it is not
    reached."""

    max_actions: int = 30
    attempts_per_error: int = 3
    max_lessons: int = 3
    wall_time: float = 600.0
    unseen_looks: int = 2
    unseen_wait: float = 0.5
    confidence: float = DEFAULT_CONFIDENCE
    belief_looks: int = 2
    #: When a correction was shown but its lesson could not be learned or was refused:
    #: False, the run stops for help; True, it goes on from the world the person put
    #: right, having learned nothing (a campaign's: the person's help still counts).
    go_on_unlearned: bool = False


@dataclass
class RunResult:
    """How a run ended and what happened on the way (the ``--json`` of ``petrictl run``)."""

    verdict: str
    reason: str
    actions: list[str]
    errors: list[dict[str, Any]]
    learned: list[dict[str, Any]]
    plans: list[list[str]]
    seconds: float
    net: Net
    final: Observation | None = None
    taught: bool = False
    extensions: list[LearnedExtension] = field(default_factory=list)
    #: Descriptions of the perturbations whose moment never came in this run.
    unused_perturbations: list[str] = field(default_factory=list)
    #: The bound that ended the run (``timeout``, ``max_actions``, ``attempts``, ``lessons``,
    #: ``planner``), None when none did: the command line exits 3 for a budget.
    budget: str | None = None
    #: With a belief: each look's step, the objects it was taken again for, and its belief
    #: (:meth:`petrictl.learn.beliefstate.MarkingBelief.to_data`); empty at confidence 0.
    beliefs: list[dict[str, Any]] = field(default_factory=list)
    #: A hierarchical net's run: the level of each action (``""`` the top level).
    levels: list[str] = field(default_factory=list)

    @property
    def reached_goal(self) -> bool:
        """True when the run ended because the observed marking covers the goal."""
        return self.verdict == GOAL_REACHED

    def to_dict(self) -> dict[str, Any]:
        """The ``--json`` of ``petrictl run``: verdict, actions, errors, lessons, plans."""
        final = None
        if self.final is not None:
            final = {"marking": marking_label(self.net, self.final.marking),
                     "states": self.final.states_data(),
                     "unknown": list(self.final.unknown)}
        out = {"reached_goal": self.reached_goal, "verdict": self.verdict,
               "reason": self.reason, "actions": list(self.actions), "errors": self.errors,
               "learned": self.learned, "plans": self.plans, "taught": self.taught,
               "final": final, "unused_perturbations": list(self.unused_perturbations),
               "budget": self.budget, "seconds": round(self.seconds, 3)}
        if self.beliefs:
            out["beliefs"] = list(self.beliefs)
        if self.levels:
            out["levels"] = list(self.levels)
        return out


# ----- the loop -----------------------------------------------------------------------
class _Finished(Exception):
    """Internal: the run ends with a verdict; ``budget`` names the bound that ended it."""

    def __init__(self, verdict: str, reason: str, budget: str | None = None):
        super().__init__(reason)
        self.verdict = verdict
        self.reason = reason
        self.budget = budget


Listener = Callable[[dict[str, Any]], None]


class Loop:
    """One run of Algorithm 1: the state it keeps and one method per step.

    The state is what the steps share: the net (it grows when a lesson is learned) and the
    goal on it, the last observation, the plan being followed, the marking expected after
    the last action, and the record of the run (actions, errors, lessons, plans). A step
    ends the run by raising ``_Finished``; :meth:`run` turns that into the
    :class:`RunResult`. Build it through :func:`execute`.
    """

    def __init__(self, net: Net, world: WorldInterface, goal: np.ndarray, *,
                 on_unknown: UnknownHandler | None, extender: Extender | None,
                 planner: Planner, perturbations: PerturbationPlan, limits: Limits,
                 listener: Listener | None, clock: Callable[[], float],
                 levels: LevelPlanner | None = None):
        self.net, self.world, self.goal = net, world, goal
        #: A hierarchical net's planner by level (None: a flat net, planned flat).
        self.levels = levels
        self.action_levels: list[str] = []
        self.goal_tokens = net.marking_dict(goal)  # by place id: the net grows when it learns
        self.on_unknown, self.extender, self.planner = on_unknown, extender, planner
        self.perturbations, self.limits = perturbations, limits
        self.listener, self.clock = listener, clock
        self.t0 = clock()
        self.step = 0
        self.actions: list[str] = []
        self.errors: list[dict[str, Any]] = []
        self.learned: list[dict[str, Any]] = []
        self.extensions: list[LearnedExtension] = []
        self.plans: list[list[str]] = []
        self.counts: Counter = Counter()
        self.lessons = 0
        #: The marking the last correction ended in (what the next unknown state is
        #: compared with when no action came since).
        self.after_lesson: Mapping[str, int] | None = None
        self.final: Observation | None = None
        self.obs: Observation | None = None
        self.expected: np.ndarray | None = net.initial
        self.path: list[str] | None = None
        self.last: str | None = None
        self.pending: dict[str, Any] | None = None  # the error whose plan comes next
        self.unseen_looks = 0  # looks again in a row for objects seen in no state
        #: The belief over markings (None with ``confidence`` 0), combined over looks.
        self.tracker = BeliefTracker(net_objects(net)) if limits.confidence > 0 else None
        self.belief: MarkingBelief | None = None
        self.belief_looks = 0  # looks again, since the last action, for the belief
        self.viewed = False  # a look from a better viewpoint taken since the last action
        self.beliefs: list[dict[str, Any]] = []  # each look's belief, for the result
        #: The actions that failed from each marking (tried last from it when replanning).
        self.failed_at: dict[tuple[int, ...], set[str]] = {}

    # ----- plumbing ---------------------------------------------------------------------
    def level_of(self, tid: str | None) -> str | None:
        """The level of ``tid`` for the log (None for a flat net)."""
        return None if self.levels is None else self.levels.level(tid)

    def emit(self, event: Event) -> None:
        """Pass one event to the listener, in its log form (:meth:`Event.to_dict`)."""
        if self.listener is not None:
            self.listener(event.to_dict())

    def _world_report(self, name: str) -> Any:
        """What a world that reports it says (``seen_poses``: where it saw each object;
        ``robot_links``: the robot's link poses), in the log's pose form; None for a world
        without the method. A failing report is left out (it is for the record, not the
        run), except an error that marks itself a bug (``fatal``, see :meth:`world_call`)."""
        report = getattr(self.world, name, None)
        if not callable(report):
            return None
        try:
            return report()
        except Exception as exc:  # the run goes on without the record, unless it is a bug
            if getattr(exc, "fatal", False):
                raise
            return None

    def world_call(self, what: str, fn: Callable[[], Any]) -> Any:
        """Call the world; its failure ends the run (``gave up``, naming ``what``), except
        an error that marks itself a bug (``fatal = True``, as a sealed world's
        ``TruthRead`` does): that one propagates, so it is a crash, never an outcome."""
        try:
            return fn()
        except (KeyboardInterrupt, _Finished):
            raise
        except Exception as exc:  # the world is outside: report it as the run's end
            if getattr(exc, "fatal", False):
                raise
            raise _Finished(GAVE_UP, f"the world failed while {what}: "
                                     f"{type(exc).__name__}: {exc}") from exc

    def check_clock(self) -> None:
        """End the run when the wall-time budget is used up."""
        if self.clock() - self.t0 > self.limits.wall_time:
            raise _Finished(GAVE_UP, f"the wall-time budget of {self.limits.wall_time:g} s "
                                     f"is used up", budget="timeout")

    def intervene(self, when: str, index: int | None, tid: str | None) -> list[Perturbation]:
        """The person's perturbations due now; ``during`` ones are returned for the
        action to carry, the others are done in the world here."""
        due = self.perturbations.take(when, index, tid)
        for p in due:
            self.emit(PerturbationEvent(when=when, action=tid if index is None else index,
                                        perturbation=p.to_dict(), description=p.describe()))
            if when != "during":
                self.world_call("the person acted", lambda p=p: self.world.intervene(p))
        return due

    # ----- the steps --------------------------------------------------------------------
    def look(self, again: list[str] | None = None, camera: str | None = None) -> Observation:
        """Observe the world and map it onto the net (the run's latest observation); with
        a belief, combine the world's belief of the look into it. ``again``: the objects
        a look again is taken for, ``camera``: the better view it was taken from (the
        wrist's), both recorded with a belief: with ``confidence`` 0 the log is the one
        of the loop before the belief."""
        self.step += 1
        states = self.world_call("observing", self.world.observe)
        obs = observe_marking(self.net, states)
        net = self.net
        data = None
        if self.tracker is not None:
            self.belief = self.tracker.update(net, self._look_belief(states))
            data = self.belief.to_data()
            self.beliefs.append({"step": self.step, "again": again, **data,
                                 **({"camera": camera} if camera else {})})
        remember = getattr(self.world, "remember_look", None)
        if callable(remember):  # once a look, after its belief: what it saw, for the next
            self.world_call("remembering the look", remember)
        self.emit(ObservationEvent(
            step=self.step, states=obs.states_data(),
            marking=None if obs.marking is None else net.marking_dict(obs.marking),
            marking_name=marking_name(net, obs.marking),
            unknown={o: None if s is None else s.to_dict() for o, s in obs.unknown.items()},
            poses=self._world_report("seen_poses"), links=self._world_report("robot_links"),
            belief=data,
            again=again if self.tracker is not None else None,
            camera=camera if self.tracker is not None else None))
        self.obs = self.final = obs
        if not _unseen(obs):
            self.unseen_looks = 0
        return obs

    def _look_belief(self, states: Mapping[str, Any]) -> LookBelief:
        """What the world believes of its last look (its ``belief()``), else certain."""
        belief = getattr(self.world, "belief", None)
        if callable(belief):
            look = self.world_call("judging the look", belief)
            if look is not None:
                return look
        return certain_look(states)

    def _settle_and_look(self, what: list[str]) -> None:
        """Look again for ``what``: from a better viewpoint when the world has one (the
        wrist camera, :meth:`_better_view`), else after waiting ``unseen_wait`` s (when the
        world can wait) from where the camera is."""
        camera = self._better_view(what)
        wait = getattr(self.world, "wait", None)
        if camera is None and callable(wait) and self.limits.unseen_wait > 0:
            self.world_call(f"waiting to see {', '.join(what)}",
                            lambda: wait(self.limits.unseen_wait))
        self.look(again=what, camera=camera)

    def _better_view(self, what: list[str]) -> str | None:
        """With a belief, once since the last action: ask the world to look at ``what``
        from a better viewpoint for the next look (its ``look_from``: the arm turns the
        wrist camera to them); the camera it will look from, or None (no such world, no
        view, or used already)."""
        look_from = getattr(self.world, "look_from", None)
        if self.tracker is None or self.viewed or not callable(look_from):
            return None
        self.viewed = True
        return self.world_call(f"looking at {', '.join(what)} from the wrist",
                               lambda: look_from(what))

    def decide(self, obs: Observation) -> Observation | None:
        """The observation to act on, by the belief: its likeliest marking when that is
        sure enough; else look again (None) within ``belief_looks``; then the camera's
        verdict, except a goal the belief is not sure of (an ``uncertain`` state)."""
        belief, c = self.belief, self.limits.confidence
        assert belief is not None
        top = belief.top(1)
        if top and top[0][1] >= c:
            return self._believed(top[0][0])
        if any(max(b.other, b.unseen) >= c for b in belief.objects.values()):
            return self._sure_named(obs)  # sure of a state the net lacks, or unseen
        unsure = [o for o, b in belief.objects.items() if b.top()[1] < c] or \
            [min(belief.objects, key=lambda o: belief.objects[o].top()[1])]
        if self.belief_looks < self.limits.belief_looks:
            self.belief_looks += 1
            self._settle_and_look(unsure)
            return None
        if obs.known and covers(obs.marking, self.goal) and belief.covers(self.goal) < c:
            self.unknown_state(self._uncertain(obs, unsure), "uncertain")
            return None
        return self._sure_named(obs)

    def _sure_named(self, obs: Observation) -> Observation:
        """The camera's verdict, with each object it could not name but the belief is sure
        of (its likeliest place at the confidence: a block under the bar, held there by
        physical consistency or seen from the wrist) in that place's state, while another
        object stays unknown: the robot then asks (or stops) about the objects it is
        unsure of only, and never acts on a marking the belief is not sure of."""
        belief, c = self.belief, self.limits.confidence
        if obs.known or belief is None:
            return obs
        states = dict(obs.states)
        for o in obs.unknown:
            pid, p = belief.objects[o].top() if o in belief.objects else (None, 0.0)
            if pid is not None and p >= c:
                states[o] = self.net.place(pid).state
        if states == dict(obs.states):
            return obs
        named = observe_marking(self.net, states)
        if named.known:
            return obs
        self.obs = self.final = named
        return named

    def _believed(self, m: np.ndarray) -> Observation:
        """The believed marking as an observation (each object in its place's state)."""
        states = {}
        for pid, n in self.net.marking_dict(m).items():
            st = self.net.place(pid).state
            if n and st is not None:
                states[st.object] = st
        obs = observe_marking(self.net, states)
        self.obs = self.final = obs
        return obs

    def _uncertain(self, obs: Observation, unsure: list[str]) -> Observation:
        """The camera's observation with the objects the belief is unsure of as unknown."""
        places = {o: p for o, p in obs.places.items() if o not in unsure}
        obs = Observation(obs.states, places, {o: obs.states.get(o) for o in unsure}, None)
        self.obs = self.final = obs
        return obs

    def look_again(self, obs: Observation) -> bool:
        """When an object is seen in no state (hidden, not at rest, or in a pose the
        camera cannot decide within its uncertainty), wait and look again (a fresh frame
        after the world settles), at most ``unseen_looks`` times in a row; True when it
        looked again. What hides a block for a moment (a hand over it) is then no unknown
        state to ask about: it is gone before the person could show a correction; a pose
        undecided again is not guessed: it becomes an unknown state (ask, or stop)."""
        unseen = _unseen(obs)
        if not unseen or self.unseen_looks >= self.limits.unseen_looks:
            return False
        self.unseen_looks += 1
        self._settle_and_look(unseen)
        return True

    def act(self, tid: str, m: np.ndarray) -> np.ndarray:
        """Perform ``tid`` in the world, with the person's ``during`` and ``after``
        perturbations; returns the marking the net expects after it."""
        index = len(self.actions) + 1
        during = self.intervene("during", index, tid)
        tr = self.net.transition(self._reordered(tid, m, during))
        self._touch(tr.action, m)
        outcome = self.world_call(f"performing {tid}", lambda: self.world.perform(
            tr, tr.action, tr.motion_model, perturbations=tuple(during)))
        self.actions.append(tid)
        if self.levels is not None:
            self.action_levels.append(self.levels.level(tid))
        if not outcome.ok:
            self.failed_at.setdefault(tuple(m), set()).add(tid)
        self.emit(ActionEvent(
            step=self.step, index=index, transition=tid,
            action=None if tr.action is None else tr.action.to_dict(), ok=outcome.ok,
            reason=outcome.reason,
            landed=None if outcome.landed is None else [float(x) for x in outcome.landed],
            level=self.level_of(tid)))
        self.intervene("after", index, tid)
        return self.net.fire(m, tid)

    def _reordered(self, tid: str, m: np.ndarray, during: Sequence[Perturbation]) -> str:
        """The transition the world performs for ``tid``: ``tid`` itself, or with a
        ``reorder`` fault the plan's next action, when it is another one and enabled at
        ``m`` already (the k-th and (k+1)-th swapped: the robot reports ``tid`` done and
        finds the difference at its next look). When the next action is not enabled
        (it needs ``tid`` first) or there is none, the actions keep their order and the
        fault does nothing."""
        if not any(p.kind == "reorder" for p in during) or not self.path:
            return tid
        nxt = self.path[0]
        return nxt if nxt != tid and nxt in self.net.enabled(m) else tid

    def _touch(self, action: Action | None, m: np.ndarray) -> None:
        """The belief forgets what the action touches: its object, where it goes, and
        the objects resting on it or under it now (their states change with it)."""
        self.belief_looks = 0
        self.viewed = False
        if self.tracker is None or action is None:
            return
        touched = {action.object, *action.on}
        for pid in self.net.marking_dict(m):
            st = self.net.place(pid).state
            if st is not None and (action.object in st.on or action.object in st.under):
                touched.add(st.object)
        self.tracker.touch(touched)

    def known_error(self, obs: Observation, expected: np.ndarray) -> dict[str, Any]:
        """Record a known error (a marking of the net, not the expected one); gives up
        when the same one has come back more often than the attempts allow."""
        net, last, m = self.net, self.last, obs.marking
        assert m is not None
        key = ("known", last, tuple(m))
        self.counts[key] += 1
        record = {"after": last, "kind": "known", "observed": marking_label(net, m),
                  "marking": format_marking(net, m), "states": obs.states_data(),
                  "unknown": [], "expected": marking_label(net, expected), "plan": None}
        self.errors.append(record)
        self.emit(ErrorEvent(step=self.step, after=last, kind="known",
                             observed=record["observed"], expected=record["expected"],
                             unknown=[], level=self._record_level(record)))
        if self.counts[key] > self.limits.attempts_per_error:
            raise _Finished(GAVE_UP, f"the same error (marking {record['observed']} after "
                                     f"{last or 'the start'}) happened {self.counts[key]} "
                                     f"times", budget="attempts")
        return record

    def _record_level(self, record: dict[str, Any]) -> str | None:
        """The level of the error ``record`` (of the action it came after), kept in it."""
        level = self.level_of(record["after"])
        if level is not None:
            record["level"] = level
        return level

    def unknown_state(self, obs: Observation, reason: str) -> None:
        """An unknown state (or a marking with no plan): ask, learn and check the
        correction, then look again. Raises ``_Finished`` when it cannot."""
        failed, expected_tokens = self.expectation()
        sit, record = self._unknown_error(obs, reason, expected_tokens)
        script = self._ask(sit)
        self._learn(sit, script, failed, record)
        self.pending = record
        self.belief_looks = 0
        self.viewed = False
        if self.tracker is not None:
            self.tracker.forget()
        self.look()
        self.path, self.expected = None, None

    def replan(self, obs: Observation, m: np.ndarray, reason: str,
               within: str | None = None) -> bool:
        """Plan from ``m`` to the goal (a hierarchy: by level, from the level of the last
        action or ``within``); False when there is no plan (then handled as an unknown
        state, and the loop starts over from the new look)."""
        by_level = None
        try:
            if self.levels is None:
                new_path, explored = self.planner(self.net, m, self.goal)
            else:
                by_level = self.levels.plan(self.net, m, self.goal,
                                            within or self.level_of(self.last))
                new_path, explored = by_level.path, by_level.explored
        except NoPath:
            self.unknown_state(obs, "no plan")
            return False
        except (KeyboardInterrupt, _Finished):
            raise
        except Exception as exc:  # a budget or a planner bug: the run's end, said
            raise _Finished(GAVE_UP, f"planning from {marking_label(self.net, m)} failed: "
                                     f"{type(exc).__name__}: {exc}",
                            budget="planner" if isinstance(exc, BudgetExceeded)
                            else None) from exc
        self.path = self._around_failed(m, list(new_path))
        self.plans.append(list(self.path))
        self.emit(PlanEvent(step=self.step, from_=self.net.marking_dict(m),
                            path=list(self.path), explored=explored, reason=reason,
                            **_plan_levels(by_level, self.path)))
        if self.pending is not None:
            self.pending["plan"] = list(self.path)
            self.pending = None
        if not self.path:
            raise _Finished(GAVE_UP, "the planner returned an empty plan but the goal is "
                                     "not covered")
        return True

    def enter(self, obs: Observation, m: np.ndarray) -> bool:
        """While the plan's next step is a sub-task (a placeholder of the level above),
        expand it: plan inside the sub-task from ``m`` to its exit. A sub-task without a
        plan from ``m`` is replanned from its level up (:meth:`replan`); False when that
        found none either."""
        assert self.levels is not None
        while self.path and self.path[0] in self.levels.placeholders:
            sub = self.path[0]
            inner = self.levels.expand(self.net, m, sub)
            if inner is None:
                if not self.replan(obs, m, f"no plan inside sub-task {sub}", within=sub):
                    return False
                continue
            self.path[:1] = inner.path
            self.plans.append(list(inner.path))
            self.emit(PlanEvent(step=self.step, from_=self.net.marking_dict(m),
                                path=list(inner.path), explored=inner.explored,
                                reason=f"entering sub-task {sub}",
                                **_plan_levels(inner, inner.path)))
        return True

    def _around_failed(self, m: np.ndarray, path: list[str]) -> list[str]:
        """``path``, or a plan that starts otherwise when its first action already failed
        from ``m`` (the skill refused: no room at the target, no grasp): another enabled
        action first, then a plan from there, the shortest such. Doing the others first
        may clear the way (the block lying where the refused one goes is moved first).
        ``path`` itself when every other start has no plan."""
        failed = self.failed_at.get(tuple(m), set())
        if not path or path[0] not in failed:
            return path
        best: list[str] | None = None
        for tid in self.net.enabled(m):
            if tid in failed or not self.net.transition(tid).choosable:
                continue
            try:
                rest, _ = self.planner(self.net, self.net.fire(m, tid), self.goal)
            except (NoPath, BudgetExceeded):
                continue
            if best is None or len(rest) + 1 < len(best):
                best = [tid, *rest]
        return path if best is None else best

    # ----- the parts of an unknown state ------------------------------------------------
    def expectation(self) -> tuple[str | None, Mapping[str, int] | None]:
        """What an unknown state is compared with: (the action just performed, the marking
        expected after it); after a lesson, (None, the marking the correction ended in).
        The action is the one a lesson may learn an outcome of."""
        if self.expected is not None:
            return self.last, self.net.marking_dict(self.expected)
        return None, self.after_lesson

    def _unknown_error(self, obs: Observation, reason: str,
                       expected_tokens: Mapping[str, int] | None
                       ) -> tuple[UnknownSituation, dict[str, Any]]:
        """Count, record and announce the unknown state; returns the situation to decide
        about and the error record (its plan and lesson are filled in later)."""
        net, last = self.net, self.last
        key = (reason, last, tuple(sorted((o, s) for o, s in obs.unknown.items()
                                          if s is not None)),
               None if obs.marking is None else tuple(obs.marking))
        self.counts[key] += 1
        sit = UnknownSituation(self.step, last, obs, reason, self.counts[key], net,
                               dict(self.goal_tokens), expected=expected_tokens)
        record = {"after": last, "kind": "unknown",
                  "observed": marking_label(net, obs.marking) if reason == "no plan"
                  else f"unknown: {obs.describe_unknown()}",
                  "marking": None if obs.marking is None else format_marking(net, obs.marking),
                  "states": obs.states_data(), "unknown": list(obs.unknown), "reason": reason,
                  "description": sit.describe(), "plan": None, "learned": None}
        self.errors.append(record)
        self.emit(ErrorEvent(step=self.step, after=last, kind="unknown", reason=reason,
                             observed=record["observed"], expected=None,
                             unknown=list(obs.unknown), description=sit.describe(),
                             level=self._record_level(record)))
        return sit, record

    def _ask(self, sit: UnknownSituation) -> DemoScript:
        """Ask ``on_unknown`` for a demonstration, within the bounds; returns it, or ends
        the run (``needs help`` or, for a bound, ``gave up``)."""
        limits, attempt = self.limits, sit.attempt
        if self.on_unknown is None:
            raise _Finished(NEEDS_HELP, sit.describe())
        if attempt > limits.attempts_per_error:
            raise _Finished(GAVE_UP, f"{sit.describe()}, still after "
                                     f"{limits.attempts_per_error} attempt(s)", budget="attempts")
        try:
            script = self.on_unknown(sit)
        except (KeyboardInterrupt, _Finished):
            raise
        except Exception as exc:  # whoever answers failed: the run ends, with the reason
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; asking for a correction failed: "
                                        f"{type(exc).__name__}: {exc}") from exc
        self.emit(AskEvent(step=self.step, question=sit.question(),
                           answer="no" if script is None
                           else f"yes: {script.source or 'a demonstration'}"))
        if script is None:
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; no correction was taught")
        if self.lessons >= limits.max_lessons:
            raise _Finished(GAVE_UP, f"{sit.describe()}; {limits.max_lessons} corrections "
                                     f"taught already in this run", budget="lessons")
        if self.extender is None:
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; no learner to learn the correction")
        return script

    def _learn(self, sit: UnknownSituation, script: DemoScript, failed: str | None,
               record: dict[str, Any]) -> None:
        """The person demonstrates ``script``; the correction is learned and checked, and
        the net extended by it. Ends the run when it cannot be learned or is refused."""
        assert self.extender is not None
        self.lessons += 1
        recording = self.world_call("the person demonstrated", lambda: self.world.teach(script))
        self.emit(TeachEvent(step=self.step, script=script.source or script.to_dict(),
                             recording=str(recording)))
        try:
            ext = self.extender(self.net, failed, recording, sit)
        except (KeyboardInterrupt, _Finished):
            raise
        except PetrictlError as exc:
            self._unlearned(sit, record, f"the demonstration could not be learned: {exc}")
            return
        except Exception as exc:  # a learner bug must still end the run with its reason
            raise _Finished(GAVE_UP, f"{sit.describe()}; learning failed: "
                                     f"{type(exc).__name__}: {exc}") from exc
        info = {"failed": self.last, "added_places": list(ext.added_places),
                "added_transitions": list(ext.added_transitions), "recovery": ext.recovery,
                "outcome": ext.outcome, "disturbance": ext.disturbance,
                "error_kind": ext.error_kind, "recording": ext.recording}
        if ext.generalised:  # what the lesson covers beyond what it was shown
            info.update(generalised=dict(ext.generalised),
                        twin_transitions=dict(ext.twin_transitions))
        self.emit(LearnedEvent(step=self.step, **info, sound=ext.sound,
                               violations=list(ext.violations), net_data=net_to_data(ext.net)))
        if not ext.sound:
            self._unlearned(sit, record, f"the correction was refused by the recovery "
                                         f"check: {'; '.join(ext.violations)}")
            return
        self.net = ext.net
        self.goal = self.net.vector(self.goal_tokens)
        self.learned.append(info)
        self.extensions.append(ext)
        record["learned"] = info
        self.after_lesson = dict(ext.final_marking) if ext.final_marking else None

    def _unlearned(self, sit: UnknownSituation, record: dict[str, Any], why: str) -> None:
        """A correction shown but not learned (``why``): the run stops for help, or with
        ``go_on_unlearned`` goes on from the world the person put right (the error's record
        says ``unlearned``; the next look decides, within the lessons' bound)."""
        if not self.limits.go_on_unlearned:
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; {why}")
        record["unlearned"] = why

    # ----- driving ----------------------------------------------------------------------
    def _replan_reason(self, obs: Observation, m: np.ndarray) -> str | None:
        """Why a new plan is needed now (None: follow the plan), recording a known error."""
        if self.path is None and self.expected is None:
            return "after learning a correction"
        if self.expected is not None and not np.array_equal(m, self.expected):
            self.pending = self.known_error(obs, self.expected)
            return "known error"
        if self.path is None:
            return "start"
        return None

    def _iterate(self) -> None:
        """One turn of the loop: handle what the last look showed, then act once."""
        self.check_clock()
        obs = self.obs
        assert obs is not None
        if self.belief is not None:
            decided = self.decide(obs)
            if decided is None:
                return
            obs = decided
        if not obs.known:
            if not self.look_again(obs):
                self.unknown_state(obs, "unknown")
            return
        m = obs.marking
        assert m is not None
        reason = self._replan_reason(obs, m)
        if covers(m, self.goal):
            if self.pending is not None:
                self.pending["plan"] = []
            raise _Finished(GOAL_REACHED, "the observed marking covers the goal")
        if reason is not None and not self.replan(obs, m, reason):
            return
        if self.levels is not None and not self.enter(obs, m):
            return
        assert self.path
        if len(self.actions) >= self.limits.max_actions:
            raise _Finished(GAVE_UP, f"--max-actions {self.limits.max_actions} reached "
                                     f"before the goal", budget="max_actions")
        self.last = self.path.pop(0)
        self.expected = self.act(self.last, m)
        self.look()

    def run(self, start: Mapping[str, Any] | None = None) -> RunResult:
        """Drive the loop to its verdict; ``start`` is extra data for the ``start`` event."""
        try:
            self.emit(StartEvent(**{"net": self.net.name, "goal": dict(self.goal_tokens),
                                    "seed": None, "versions": None, "options": {},
                                    "net_data": net_to_data(self.net), **dict(start or {})}))
            self.intervene("before", None, None)
            self.look()
            while True:
                self._iterate()
        except KeyboardInterrupt:  # the log still ends with a verdict, then it goes on
            self.emit(VerdictEvent(reached_goal=False, verdict=GAVE_UP, reason="interrupted",
                                   actions=list(self.actions),
                                   seconds=round(self.clock() - self.t0, 3),
                                   errors=len(self.errors), learned=len(self.learned),
                                   unused_perturbations=[]))
            raise
        except _Finished as fin:
            return self._result(fin)

    def _result(self, fin: _Finished) -> RunResult:
        """The result of the run ended by ``fin``, announced as the ``verdict`` event."""
        seconds = self.clock() - self.t0
        result = RunResult(verdict=fin.verdict, reason=fin.reason, actions=self.actions,
                           errors=self.errors, learned=self.learned, plans=self.plans,
                           seconds=seconds, net=self.net, final=self.final,
                           taught=self.lessons > 0, extensions=self.extensions,
                           budget=fin.budget, beliefs=self.beliefs,
                           levels=self.action_levels,
                           unused_perturbations=[p.describe()
                                                 for p in self.perturbations.unused()])
        self.emit(VerdictEvent(reached_goal=result.reached_goal, verdict=result.verdict,
                               reason=result.reason, actions=list(self.actions),
                               seconds=round(seconds, 3), errors=len(self.errors),
                               learned=len(self.learned), budget=result.budget,
                               unused_perturbations=list(result.unused_perturbations)))
        return result


def _plan_levels(by_level: Any, path: list[str]) -> dict[str, Any]:
    """A plan event's level keys: the level it starts at, its segments by level and the
    levels that had no plan (none for a flat net, or a plan reordered around a failed
    action, whose segments are no longer the planner's)."""
    if by_level is None:
        return {}
    out: dict[str, Any] = {"level": by_level.level, "tried": list(by_level.tried) or None}
    if list(path) == list(by_level.path):
        out["segments"] = by_level.segments_data()
    return out


def _unseen(obs: Observation) -> list[str]:
    """The objects the observation saw in no state."""
    return [o for o, st in obs.unknown.items() if st is None]


def execute(net: Net, world: WorldInterface, *, goal: np.ndarray | None = None,
            on_unknown: UnknownHandler | None = None, extender: Extender | None = None,
            planner: Planner | None = None, perturbations: PerturbationPlan | None = None,
            limits: Limits | None = None,
            listener: Callable[[dict[str, Any]], None] | None = None,
            start: Mapping[str, Any] | None = None,
            clock: Callable[[], float] = time.monotonic,
            levels: LevelPlanner | None = None) -> RunResult:
    """Run the task net in ``world`` until the goal is covered or a bound ends it.

    Parameters
    ----------
    net:
        The task net; its ``initial`` marking is what the robot expects before the first
        action, its ``goal`` marking (unless ``goal`` is given) what it must reach: a
        marking covering it.
    world:
        A :class:`WorldInterface`.
    on_unknown:
        Called with an :class:`UnknownSituation`; returns the demonstration to learn the
        correction from, or None (the run ends "needs help"). None: always "needs help".
    extender:
        Learns and checks the recovery subnet (:func:`learning_extender`); required when
        ``on_unknown`` may return a demonstration.
    planner:
        :func:`default_planner` unless given.
    perturbations:
        What the person does before, during and after actions
        (:mod:`petrictl.scenario.perturbation`).
    listener:
        Receives every event (a dict with ``event`` and its data, see :mod:`petrictl.run.log`).
    start:
        Extra data for the ``start`` event (seed, versions, options).
    levels:
        A hierarchical net's :class:`~petrictl.run.levels.LevelPlanner` (``net`` is its
        flattened net): plans by level, sub-tasks expanded when entered, an error inside a
        sub-task recovered inside it first; every event names its level. None: flat.

    Returns
    -------
    RunResult
        The verdict and reason, the actions fired, the errors met (each with the plan
        made after it), the extensions learned, the plans made, seconds, the final net.
        Whatever the world or the learner does, the run ends with a result: their
        failures become the verdict's reason.

    Raises
    ------
    InputError
        The net cannot be run: no goal, a goal of another size, a place without an
        object state.
    """
    limits = limits or Limits()
    planner = planner or default_planner
    perturbations = perturbations or PerturbationPlan()
    if goal is None:
        goal = net.goal
        if goal is None:
            raise InputError(f"net {net.name!r} has no 'goal' marking; give one with --goal")
    goal = np.asarray(goal, dtype=np.int64)
    if goal.shape != (net.n_places,):
        raise InputError("the goal marking does not fit the net")
    net_objects(net)
    loop = Loop(net, world, goal, on_unknown=on_unknown, extender=extender, planner=planner,
                perturbations=perturbations, limits=limits, listener=listener, clock=clock,
                levels=levels)
    return loop.run(start)
