"""The execution loop: the paper's Algorithm 1, with every loop bounded.

The robot performs a task net in a world that is handed in (py_trees style), so the same
loop runs on the PyBullet robot (:mod:`petrictl.run.simworld`) and on a fake in the tests::

    observe -> marking M, or the objects whose state is unknown
    loop:
      if M is unknown:     ask / take a demonstration -> extend the net -> check -> observe
      elif M covers goal:  done
      elif M != expected:  plan from M (a known error: replan); no plan -> as unknown
      fire the next action of the plan in the world; expected := its output marking; observe

An observation maps each object to its symbolic state (:class:`petrictl.net.ObjectState`)
or None. It is a marking when every object's state is the state of exactly one place of
the net; that place gets the object's token. Objects whose state is None or matches no
place are *unknown*.

The loop is bounded by :class:`Limits` (actions in total, attempts per error, lessons,
wall time) and always ends with a :class:`RunResult` whose verdict is ``goal reached``,
``needs help`` or ``gave up``, with the reason. It prints nothing: every step is an event
(a plain dict, see :mod:`petrictl.run.log`) passed to ``listener``.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from petrictl.errors import BudgetExceeded, InputError, NoPath, PetrictlError
from petrictl.io.yamlio import net_to_data
from petrictl.net import Action, Net, ObjectState, Transition, format_marking
from petrictl.scenario.perturbation import Perturbation, PerturbationPlan
from petrictl.scenario.script import DemoScript

__all__ = [
    "GAVE_UP",
    "GOAL_REACHED",
    "NEEDS_HELP",
    "ActionOutcome",
    "Extender",
    "LearnedExtension",
    "Limits",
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


# ----- what the world must offer ------------------------------------------------------
@dataclass(frozen=True)
class ActionOutcome:
    """What a skill reports about one action: did it work as far as the robot can tell.

    ``ok`` False with a ``reason`` means the skill itself failed (unreachable pose, the grasp
    did not hold, an object left the workspace). The loop still looks at the world
    afterwards: the observation, not the report, decides what happens next.
    """

    ok: bool = True
    reason: str | None = None
    landed: tuple[float, float, float] | None = None
    details: Mapping[str, Any] = field(default_factory=dict)


class WorldInterface(Protocol):
    """The world the loop acts in: a simulator with a robot and a person, or a fake."""

    def observe(self) -> Mapping[str, ObjectState | None]:
        """Each object's symbolic state, None when it is not seen or not clean."""

    def perform(self, transition: Transition, action: Action | None,
                motion_model: Mapping[str, Any] | None, *,
                perturbations: Sequence[Perturbation] = ()) -> ActionOutcome:
        """Carry out the transition's action; ``perturbations`` are the ``during`` ones."""

    def teach(self, script: DemoScript) -> str | os.PathLike[str]:
        """The person performs ``script`` in the world, recorded; returns the recording."""

    def intervene(self, perturbation: Perturbation) -> None:
        """The person acts (a ``move`` perturbation, before or after an action)."""


# ----- observations and markings ------------------------------------------------------
@dataclass(frozen=True)
class Observation:
    """One look at the world, mapped onto the net.

    ``places`` maps each recognised object to the place that holds its token; ``unknown``
    holds the objects whose state is None or matches no place. ``marking`` is the marking
    vector when nothing is unknown, else None.
    """

    states: Mapping[str, ObjectState | None]
    places: Mapping[str, str]
    unknown: Mapping[str, ObjectState | None]
    marking: np.ndarray | None

    @property
    def known(self) -> bool:
        """True when every object is in the state of a place: the observation is a marking."""
        return self.marking is not None

    def describe_unknown(self) -> str:
        """``green at CR on red; blue in no clear state`` — each unknown object in words."""
        parts = []
        for obj, state in self.unknown.items():
            parts.append(f"{obj} in no clear state" if state is None else state.describe())
        return "; ".join(parts)

    def states_data(self) -> dict[str, Any]:
        """Each object's state in its file form (None when it has none), for logs and JSON."""
        return {o: None if s is None else s.to_dict() for o, s in self.states.items()}


def net_objects(net: Net) -> tuple[str, ...]:
    """The objects of a task net, in order of their first place (InputError when a place
    carries no object state: such a net cannot be executed)."""
    out: list[str] = []
    bare = [p.id for p in net.places if p.state is None]
    if bare:
        raise InputError(f"net {net.name!r} cannot be run: place(s) {', '.join(bare[:5])} "
                         f"carry no object state")
    for p in net.places:
        assert p.state is not None
        if p.state.object not in out:
            out.append(p.state.object)
    return tuple(out)


def observe_marking(net: Net, states: Mapping[str, ObjectState | None]) -> Observation:
    """Map observed object states onto the net: each object's token goes to the place with
    its state; objects without such a place (or with state None) are unknown."""
    by_state: dict[ObjectState, str] = {}
    for p in net.places:
        if p.state is not None:
            by_state.setdefault(p.state, p.id)
    places: dict[str, str] = {}
    unknown: dict[str, ObjectState | None] = {}
    all_states: dict[str, ObjectState | None] = {}
    for obj in net_objects(net):
        state = states.get(obj)
        all_states[obj] = state
        pid = by_state.get(state) if state is not None else None
        if pid is None:
            unknown[obj] = state
        else:
            places[obj] = pid
    marking = None
    if not unknown:
        marking = np.zeros(net.n_places, dtype=np.int64)
        for pid in places.values():
            marking[net.place_index[pid]] += 1
    return Observation(all_states, places, unknown, marking)


def covers(marking: np.ndarray, goal: np.ndarray) -> bool:
    """True when ``marking`` holds at least the goal's tokens on every place."""
    return bool(np.all(np.asarray(marking) >= np.asarray(goal)))


def _marking_text(net: Net, m: np.ndarray | None) -> str | None:
    """A marking by its stored name (``mu3``), else as ``p1,p2``; ``initial`` and ``goal``
    are spelled out, since they are roles rather than names of the paper's table."""
    if m is None:
        return None
    name = net.marking_name(m)
    return name if name and name not in ("initial", "goal") else format_marking(net, m)


def _name_of(net: Net, m: np.ndarray | None) -> str | None:
    """The stored name of a marking, or None."""
    return None if m is None else net.marking_name(m)


# ----- unknown states, learning, planning ---------------------------------------------
@dataclass(frozen=True)
class UnknownSituation:
    """What the robot does not know how to handle, for the person (or a policy) to decide.

    ``reason`` is ``unknown`` (some object's state is not a place) or ``no plan`` (the
    marking is known but the goal cannot be reached from it). ``expected`` is the marking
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
        if self.reason == "no plan":
            m = _marking_text(self.net, obs.marking)
            return f"the world is in marking {m}, from which I know no way to the goal"
        parts = []
        for obj, state in obs.unknown.items():
            if state is None:
                parts.append(f"{obj.capitalize()} is in no state I can name (not seen, or "
                             f"not at rest)")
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
    """A recovery subnet learned from a demonstration, with its recovery check."""

    net: Net
    added_places: tuple[str, ...]
    added_transitions: tuple[str, ...]
    sound: bool
    violations: tuple[str, ...] = ()
    recovery: str | None = None
    outcome: str | None = None
    recording: str | None = None
    raw: Any = None


#: Learns a recovery: (net, failed transition, recording, situation) -> the extension.
Extender = Callable[[Net, str | None, "str | os.PathLike[str]", UnknownSituation],
                    LearnedExtension]

#: Plans from a marking to (a marking covering) the goal: returns (path, explored).
Planner = Callable[[Net, np.ndarray, np.ndarray], tuple[list[str], int]]


def default_planner(net: Net, source: np.ndarray, goal: np.ndarray) -> tuple[list[str], int]:
    """The first shortest plan from ``source`` to a marking covering ``goal``
    (:func:`petrictl.plan.plan`); NoPath when there is none."""
    from petrictl.plan import plan

    result = plan(net, source, cover=goal)
    if not result.paths:
        raise NoPath("no plan to the goal")
    return list(result.paths[0]), int(getattr(result, "explored", 0) or 0)


def learning_extender(scene: Any, *, source: str = "video",
                      goal: np.ndarray | None = None) -> Extender:
    """An extender that learns the recovery subnet from the recording
    (:func:`petrictl.learn.extend_net`) and runs the five-rule recovery check
    (:func:`petrictl.analysis.soundness.recovery_check`) against the net it came from."""

    def extend(net: Net, failed: str | None, recording: str | os.PathLike[str],
               situation: UnknownSituation) -> LearnedExtension:
        from petrictl.analysis.soundness import recovery_check
        from petrictl.learn.recovery import extend_net

        expected = None if situation.expected is None else dict(situation.expected)
        ext = extend_net(net, failed, recording, scene, source=source, expected=expected)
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
            violations=violations, recovery=_tid(getattr(ext, "recovery", None)),
            outcome=_tid(getattr(ext, "outcome", None)), recording=str(recording), raw=ext)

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
    """Bounds on a run: actions in total, attempts at the same error, lessons, wall time."""

    max_actions: int = 30
    attempts_per_error: int = 3
    max_lessons: int = 3
    wall_time: float = 600.0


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

    @property
    def reached_goal(self) -> bool:
        """True when the run ended because the observed marking covers the goal."""
        return self.verdict == GOAL_REACHED

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` of ``petrictl run``: verdict, actions, errors, lessons, plans."""
        final = None
        if self.final is not None:
            final = {"marking": _marking_text(self.net, self.final.marking),
                     "states": self.final.states_data(),
                     "unknown": list(self.final.unknown)}
        return {"reached_goal": self.reached_goal, "verdict": self.verdict,
                "reason": self.reason, "actions": list(self.actions), "errors": self.errors,
                "learned": self.learned, "plans": self.plans, "taught": self.taught,
                "final": final, "unused_perturbations": list(self.unused_perturbations),
                "budget": self.budget, "seconds": round(self.seconds, 3)}


# ----- the loop -----------------------------------------------------------------------
class _Finished(Exception):
    """Internal: the run ends with a verdict; ``budget`` names the bound that ended it."""

    def __init__(self, verdict: str, reason: str, budget: str | None = None):
        super().__init__(reason)
        self.verdict = verdict
        self.reason = reason
        self.budget = budget


def execute(net: Net, world: WorldInterface, *, goal: np.ndarray | None = None,
            on_unknown: UnknownHandler | None = None, extender: Extender | None = None,
            planner: Planner | None = None, perturbations: PerturbationPlan | None = None,
            limits: Limits | None = None,
            listener: Callable[[dict[str, Any]], None] | None = None,
            start: Mapping[str, Any] | None = None,
            clock: Callable[[], float] = time.monotonic) -> RunResult:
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
    goal_tokens = net.marking_dict(goal)  # by place id: the net grows when it learns
    net_objects(net)

    t0 = clock()
    state: dict[str, Any] = {"step": 0}
    actions: list[str] = []
    errors: list[dict[str, Any]] = []
    learned: list[dict[str, Any]] = []
    extensions: list[LearnedExtension] = []
    plans: list[list[str]] = []
    counts: Counter = Counter()
    lessons = 0

    def emit(event: str, **data: Any) -> None:
        if listener is not None:
            listener({"event": event, **data})

    def world_call(what: str, fn: Callable[[], Any]) -> Any:
        try:
            return fn()
        except (KeyboardInterrupt, _Finished):
            raise
        except Exception as exc:  # the world is outside: report it as the run's end
            raise _Finished(GAVE_UP, f"the world failed while {what}: "
                                     f"{type(exc).__name__}: {exc}") from exc

    def look() -> Observation:
        state["step"] += 1
        states = world_call("observing", world.observe)
        obs = observe_marking(net, states)
        emit("observation", step=state["step"], states=obs.states_data(),
             marking=None if obs.marking is None else net.marking_dict(obs.marking),
             marking_name=_name_of(net, obs.marking),
             unknown={o: None if s is None else s.to_dict() for o, s in obs.unknown.items()})
        return obs

    def intervene(when: str, index: int | None, tid: str | None) -> list[Perturbation]:
        due = perturbations.take(when, index, tid)
        for p in due:
            emit("perturbation", when=when, action=tid if index is None else index,
                 perturbation=p.to_data(), description=p.describe())
            if when != "during":
                world_call("the person acted", lambda p=p: world.intervene(p))
        return due

    def check_clock() -> None:
        if clock() - t0 > limits.wall_time:
            raise _Finished(GAVE_UP, f"the wall-time budget of {limits.wall_time:g} s is used "
                                     f"up", budget="timeout")

    def handle_unknown(obs: Observation, reason: str, last: str | None, failed: str | None,
                       expected_tokens: Mapping[str, int] | None) -> dict[str, Any]:
        """Ask, learn and check; returns the error record. Raises _Finished when it cannot.
        ``failed`` is the action a lesson may learn an outcome of (``last``, unless a lesson
        came since), ``expected_tokens`` the marking the robot expected."""
        nonlocal net, goal, lessons
        key = (reason, last, tuple(sorted((o, s) for o, s in obs.unknown.items()
                                          if s is not None)),
               None if obs.marking is None else tuple(obs.marking))
        counts[key] += 1
        sit = UnknownSituation(state["step"], last, obs, reason, counts[key], net,
                               dict(goal_tokens), expected=expected_tokens)
        record = {"after": last, "kind": "unknown",
                  "observed": _marking_text(net, obs.marking) if reason == "no plan"
                  else f"unknown: {obs.describe_unknown()}",
                  "marking": None if obs.marking is None else format_marking(net, obs.marking),
                  "states": obs.states_data(), "unknown": list(obs.unknown), "reason": reason,
                  "description": sit.describe(), "plan": None, "learned": None}
        errors.append(record)
        emit("error", step=state["step"], after=last, kind="unknown", reason=reason,
             observed=record["observed"], expected=None, unknown=list(obs.unknown),
             description=sit.describe())
        if on_unknown is None:
            raise _Finished(NEEDS_HELP, sit.describe())
        if counts[key] > limits.attempts_per_error:
            raise _Finished(GAVE_UP, f"{sit.describe()}, still after "
                                     f"{limits.attempts_per_error} attempt(s)", budget="attempts")
        try:
            script = on_unknown(sit)
        except (KeyboardInterrupt, _Finished):
            raise
        except Exception as exc:  # whoever answers failed: the run ends, with the reason
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; asking for a correction failed: "
                                        f"{type(exc).__name__}: {exc}") from exc
        emit("ask", step=state["step"], question=sit.question(),
             answer="no" if script is None else f"yes: {script.source or 'a demonstration'}")
        if script is None:
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; no correction was taught")
        if lessons >= limits.max_lessons:
            raise _Finished(GAVE_UP, f"{sit.describe()}; {limits.max_lessons} corrections "
                                     f"taught already in this run", budget="lessons")
        if extender is None:
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; no learner to learn the correction")
        lessons += 1
        recording = world_call("the person demonstrated", lambda: world.teach(script))
        emit("teach", step=state["step"], script=script.source or script.to_data(),
             recording=str(recording))
        try:
            ext = extender(net, failed, recording, sit)
        except (KeyboardInterrupt, _Finished):
            raise
        except PetrictlError as exc:
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; the demonstration could not be "
                                        f"learned: {exc}") from exc
        except Exception as exc:  # a learner bug must still end the run with its reason
            raise _Finished(GAVE_UP, f"{sit.describe()}; learning failed: "
                                     f"{type(exc).__name__}: {exc}") from exc
        info = {"failed": last, "added_places": list(ext.added_places),
                "added_transitions": list(ext.added_transitions), "recovery": ext.recovery,
                "outcome": ext.outcome, "disturbance": getattr(ext.raw, "disturbance", None),
                "error_kind": getattr(ext.raw, "kind", None), "recording": ext.recording}
        emit("learned", step=state["step"], **info, sound=ext.sound,
             violations=list(ext.violations), net_data=net_to_data(ext.net))
        if not ext.sound:
            raise _Finished(NEEDS_HELP, f"{sit.describe()}; the correction was refused by the "
                                        f"recovery check: {'; '.join(ext.violations)}")
        net = ext.net
        goal = net.vector(goal_tokens)
        learned.append(info)
        extensions.append(ext)
        record["learned"] = info
        state["after_lesson"] = dict(getattr(ext.raw, "final_marking", None) or {}) or None
        return record

    def expectation(expected: np.ndarray | None, last: str | None
                    ) -> tuple[str | None, Mapping[str, int] | None]:
        """What an unknown state is compared with: (the action just performed, the marking
        expected after it); after a lesson, (None, the marking the correction ended in)."""
        if expected is not None:
            return last, net.marking_dict(expected)
        return None, state.get("after_lesson")

    def known_error(obs: Observation, expected: np.ndarray, last: str | None
                    ) -> dict[str, Any]:
        """Record a known error (a marking of the net, not the expected one); gives up
        when the same one has come back more often than the attempts allow."""
        m = obs.marking
        assert m is not None
        key = ("known", last, tuple(m))
        counts[key] += 1
        record = {"after": last, "kind": "known", "observed": _marking_text(net, m),
                  "marking": format_marking(net, m), "states": obs.states_data(),
                  "unknown": [], "expected": _marking_text(net, expected), "plan": None}
        errors.append(record)
        emit("error", step=state["step"], after=last, kind="known",
             observed=record["observed"], expected=record["expected"], unknown=[])
        if counts[key] > limits.attempts_per_error:
            raise _Finished(GAVE_UP, f"the same error (marking {record['observed']} after "
                                     f"{last or 'the start'}) happened {counts[key]} times",
                            budget="attempts")
        return record

    def act(tid: str, m: np.ndarray) -> np.ndarray:
        """Perform ``tid`` in the world, with the person's ``during`` and ``after``
        perturbations; returns the marking the net expects after it."""
        tr = net.transition(tid)
        index = len(actions) + 1
        during = intervene("during", index, tid)
        outcome = world_call(f"performing {tid}", lambda: world.perform(
            tr, tr.action, tr.motion_model, perturbations=tuple(during)))
        actions.append(tid)
        emit("action", step=state["step"], index=index, transition=tid,
             action=None if tr.action is None else tr.action.to_dict(), ok=outcome.ok,
             reason=outcome.reason,
             landed=None if outcome.landed is None else [float(x) for x in outcome.landed])
        intervene("after", index, tid)
        return net.fire(m, tid)

    final: Observation | None = None
    try:
        emit("start", **{"net": net.name, "goal": dict(goal_tokens), "seed": None,
                         "versions": None, "options": {}, "net_data": net_to_data(net),
                         **dict(start or {})})
        intervene("before", None, None)
        obs = look()
        final = obs
        expected: np.ndarray | None = net.initial
        path: list[str] | None = None
        last: str | None = None
        pending: dict[str, Any] | None = None  # the error whose plan comes next
        while True:
            check_clock()
            if not obs.known:
                pending = handle_unknown(obs, "unknown", last, *expectation(expected, last))
                obs = final = look()
                path, expected = None, None
                continue
            m = obs.marking
            assert m is not None
            replan_reason = None
            if path is None and expected is None:
                replan_reason = "after learning a correction"
            elif expected is not None and not np.array_equal(m, expected):
                replan_reason = "known error"
                pending = known_error(obs, expected, last)
            elif path is None:
                replan_reason = "start"
            if covers(m, goal):
                if pending is not None:
                    pending["plan"] = []
                raise _Finished(GOAL_REACHED, "the observed marking covers the goal")
            if replan_reason is not None:
                try:
                    new_path, explored = planner(net, m, goal)
                except NoPath:
                    pending = handle_unknown(obs, "no plan", last,
                                             *expectation(expected, last))
                    obs = final = look()
                    path, expected = None, None
                    continue
                except (KeyboardInterrupt, _Finished):
                    raise
                except Exception as exc:  # a budget or a planner bug: the run's end, said
                    raise _Finished(GAVE_UP, f"planning from {_marking_text(net, m)} failed: "
                                             f"{type(exc).__name__}: {exc}",
                                    budget="planner" if isinstance(exc, BudgetExceeded)
                                    else None) from exc
                path = list(new_path)
                plans.append(list(path))
                emit("plan", step=state["step"], **{"from": net.marking_dict(m)}, path=list(path),
                     explored=explored, reason=replan_reason)
                if pending is not None:
                    pending["plan"] = list(path)
                    pending = None
                if not path:
                    raise _Finished(GAVE_UP, "the planner returned an empty plan but the "
                                             "goal is not covered")
            assert path
            if len(actions) >= limits.max_actions:
                raise _Finished(GAVE_UP, f"--max-actions {limits.max_actions} reached "
                                         f"before the goal", budget="max_actions")
            last = path.pop(0)
            expected = act(last, m)
            obs = final = look()
    except KeyboardInterrupt:  # the log still ends with a verdict, then the interrupt goes on
        emit("verdict", reached_goal=False, verdict=GAVE_UP, reason="interrupted",
             actions=list(actions), seconds=round(clock() - t0, 3), errors=len(errors),
             learned=len(learned), unused_perturbations=[])
        raise
    except _Finished as fin:
        seconds = clock() - t0
        result = RunResult(verdict=fin.verdict, reason=fin.reason, actions=actions,
                           errors=errors, learned=learned, plans=plans, seconds=seconds,
                           net=net, final=final, taught=bool(learned),
                           extensions=extensions, budget=fin.budget,
                           unused_perturbations=[p.describe() for p in perturbations.unused()])
        emit("verdict", reached_goal=result.reached_goal, verdict=result.verdict,
             reason=result.reason, actions=list(actions), seconds=round(seconds, 3),
             errors=len(errors), learned=len(learned), budget=result.budget,
             unused_perturbations=list(result.unused_perturbations))
        return result
    raise AssertionError("unreachable")  # pragma: no cover
