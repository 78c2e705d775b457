"""A run's events in words: the one place that says what happened, three ways.

* :class:`Narrator` — ``petrictl run``'s step-by-step account, one line per event as it
  happens (markings by name and place, each action with its outcome);
* :func:`caption_for` and :func:`action_caption` — the caption a filmed run's video shows
  (:class:`~petrictl.run.simworld.SimWorld` burns it into the frames): short, the latest
  news only;
* :func:`run_story` — the demo's story of a whole run (``cases[].story``): what the person
  did, what the robot saw (objects and places, not only marking names), what it did and why.

All read the typed events of :mod:`petrictl.run.log` (or their log form, a dict, which
:func:`~petrictl.run.log.as_event` turns into one) and share the phrases below; none
prints except the narrator, through the ``echo`` it is given.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from petrictl.learn.recovery import twin_text
from petrictl.net import Action, Net, ObjectState, parse_marking
from petrictl.run.levels import level_of, level_text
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
    as_event,
)

__all__ = ["Narrator", "action_caption", "belief_text", "caption_for", "run_story", "seen_text",
           "state_text"]

AnyEvent = Event | Mapping[str, Any]


# ----- phrases the three share ----------------------------------------------------------
def state_text(state: Mapping[str, Any]) -> str:
    """An object state from a log event, in words (``green at CR on red pose=turned``)."""
    return ObjectState.from_dict(state).describe()


def belief_text(net: Net | None, belief: Mapping[str, Any] | None,
                objects: Iterable[str]) -> str:
    """What the belief says of ``objects``, in words: ``blue is at L (0.98)``; an object
    the belief puts in no place of the net is ``in a state the net lacks`` or ``unseen``."""
    per = (belief or {}).get("objects", {})
    parts = []
    for obj in objects:
        b = per.get(obj)
        if b is None:
            continue
        state = None
        if b.get("place") and net is not None and b["place"] in net.place_index:
            state = net.place(b["place"]).state
        if b.get("p", 0.0) >= max(b.get("other", 0.0), b.get("unseen", 0.0)) and b.get("place"):
            where = state.describe().removeprefix(f"{obj} ") if state is not None \
                else f"in {b['place']}"
            parts.append(f"{obj} is {where} ({b['p']:.2f})")
        elif b.get("unseen", 0.0) >= b.get("other", 0.0):
            parts.append(f"{obj} is unseen ({b['unseen']:.2f})")
        else:
            parts.append(f"{obj} is in a state the net lacks ({b['other']:.2f})")
    return "; ".join(parts)


def _looked_again(e: ObservationEvent) -> str:
    """``looked again``, with the camera when it was not the scene's: ``looked again from
    the wrist``."""
    return "looked again" if not e.camera else f"looked again from the {e.camera}"


def seen_text(states: Mapping[str, Any] | None, only: Iterable[str] | None = None) -> str:
    """Object states from a log event in words: ``red at R on green, blue at CL``.

    ``only`` restricts the text to those objects (the ones that are not where the robot
    expected them); an object without a state is "not seen clearly".
    """
    if not states:
        return "nothing"
    names = [n for n in states if only is None or n in set(only)] or list(states)
    parts = [f"{n} not seen clearly" if states[n] is None else state_text(states[n])
             for n in names]
    return ", ".join(parts)


def _after(event: ErrorEvent) -> str:
    return event.after or "the start"


def _in_level(tid: str | None, level: str | None = None) -> str:
    """``in sub-task tower: `` when the event's ``level`` (a log of a hierarchical run)
    or, for a log without one, ``tid``'s flattened id (``tower.t3``) names a sub-task;
    else nothing: the level an event happened at."""
    level = level_of(tid) if level is None else level
    return f"in sub-task {level}: " if level else ""


def _plan_steps(e: PlanEvent, step: Callable[[str], str], sep: str) -> str:
    """A plan's steps, by level when the event has its segments (``in sub-task line:
    line.t2, then at the top level: pyramid``), after the levels that had no plan."""
    if not e.segments:
        return sep.join(step(t) for t in e.path)
    if len(e.segments) == 1 and e.reason == f"entering sub-task {e.segments[0]['level']}":
        return sep.join(step(t) for t in e.path)  # the reason names the level already
    text = ", then ".join(f"{level_text(s['level'])}: {sep.join(step(t) for t in s['path'])}"
                          for s in e.segments)
    return (f"(no plan inside {', '.join(e.tried)}) " if e.tried else "") + text


def _label(net: Net | None, tid: str) -> str | None:
    """The transition's label, when the net has the transition."""
    return net.transition(tid).label if net is not None and tid in net.transition_index \
        else None


def _transition_text(net: Net | None, tid: str) -> str:
    """``t1 (move red to CR)`` (the transition's label, when the net has it)."""
    label = _label(net, tid)
    return tid if label is None else f"{tid} ({label})"


def _action_data_text(action: Mapping[str, Any] | None) -> str:
    """``move red to CR on green`` from an action event's ``action``."""
    if not action:
        return ""
    return Action.from_dict(dict(action)).describe() if "object" in action else \
        str(action.get("motion", "move"))


def _check_text(event: LearnedEvent, passed: str, refused: str) -> str:
    return passed if event.sound else refused


# ----- the narrator -------------------------------------------------------------------
class Narrator:
    """Turns the loop's events into a readable account, one line per step, each handed
    to ``echo`` (``petrictl run`` prints them on stdout, on stderr under ``--json``)."""

    def __init__(self, net: Net | None, echo: Callable[[str], None]):
        self.net = net
        self.echo = echo

    @staticmethod
    def _marking(marking: Mapping[str, int] | None, name: str | None) -> str:
        """``mu3 (p1,p2,p6)`` when the marking has a name, else ``p1,p2,p6``."""
        if marking is None:
            return "unknown"
        text = ",".join(p if n == 1 else f"{p}={n}" for p, n in marking.items()) or "{}"
        return f"{name} ({text})" if name and name not in ("initial",) else text

    def __call__(self, event: AnyEvent) -> None:
        for line in self.lines(as_event(event)):
            self.echo(line)

    def lines(self, e: Event) -> list[str]:
        """The account's lines for one event."""
        if isinstance(e, StartEvent):
            return [f"run: net {e.net}, goal {self._marking(e.goal, None)}, seed {e.seed}"]
        if isinstance(e, PerturbationEvent):
            return [f"  perturbation: {e.description}"]
        if isinstance(e, ObservationEvent):
            text = self._marking(e.marking, e.marking_name)
            if e.unknown:
                text = "unknown: " + "; ".join(
                    f"{o} in no clear state" if s is None else state_text(s)
                    for o, s in e.unknown.items())
            if e.belief and e.belief.get("markings"):
                text += f" (belief {e.belief['markings'][0]['p']:.2f})"
            out = [f"observe #{e.step}: {text}"]
            if e.again and e.belief:
                out.append(f"  {_looked_again(e)}: {belief_text(self.net, e.belief, e.again)}")
            return out
        if isinstance(e, ErrorEvent):
            where = _in_level(e.after, e.level)
            if e.kind == "known":
                return [f"  {where}error after {_after(e)}: observed {e.observed}, expected "
                        f"{e.expected} -> a known error"]
            return [f"  {where}error after {_after(e)}: {e.description or e.observed} -> "
                    f"unknown"]
        if isinstance(e, PlanEvent):
            return [f"  plan ({e.reason}): {_plan_steps(e, str, ' ') or '(nothing to do)'}"]
        if isinstance(e, ActionEvent):
            status = "ok" if e.ok else f"failed: {e.reason}"
            name = _label(self.net, e.transition) or e.transition
            return [f"act {e.index}: {_in_level(e.transition, e.level)}{e.transition} ({name}) -> "
                    f"{status}"]
        return self._lesson_or_verdict(e)

    def _lesson_or_verdict(self, e: Event) -> list[str]:
        if isinstance(e, AskEvent):
            return [f"  asked: {e.question} -> {e.answer}"]
        if isinstance(e, TeachEvent):
            return [f"  the person demonstrates {e.script}, recorded in {e.recording}"]
        if isinstance(e, LearnedEvent):
            verdict = _check_text(e, "passes the recovery check",
                                  f"refused: {'; '.join(e.violations)}")
            what = f" ({e.error_kind} error)" if e.error_kind in ("disturbance", "mixed") \
                else ""
            out = [f"  learned: places {', '.join(e.added_places) or '-'}, transitions "
                   f"{', '.join(e.added_transitions) or '-'}{what}; {verdict}"]
            twin = twin_text(e.to_dict())
            if twin:
                out.append(f"  generalised beyond the lesson (not taught): {twin}")
            return out
        if isinstance(e, VerdictEvent):
            return [*(f"  never applied (its moment did not come): {text}"
                      for text in e.unused_perturbations or ()),
                    f"verdict: {e.verdict} — {e.reason} ({len(e.actions)} action(s), "
                    f"{e.seconds:.1f} s)"]
        return []


# ----- the video's captions -------------------------------------------------------------
def action_caption(tid: str, action: Action) -> str:
    """The caption while the robot performs ``tid`` (``robot: t1 move red to CR``)."""
    return f"robot: {tid} {action.describe()}"


def caption_for(event: AnyEvent) -> str | None:
    """The caption an event sets (None: the event leaves the caption as it is)."""
    e = as_event(event)
    if isinstance(e, ActionEvent):  # the world captions an action as it starts; a failure is news
        if e.ok:
            return None
        return f"robot: {e.transition} {_action_data_text(e.action)} - failed: {e.reason}"
    if isinstance(e, PerturbationEvent):
        return f"person: {e.description}"
    if isinstance(e, ErrorEvent):
        if e.kind == "known":
            return (f"error detected after {_after(e)}: saw {e.observed}, expected "
                    f"{e.expected} (a known marking)")
        return f"unknown error after {_after(e)}: {e.description or e.observed}"
    if isinstance(e, PlanEvent):
        path = " ".join(e.path) or "nothing to do"
        return f"replanning ({e.reason}): {path}" if e.reason != "start" else f"plan: {path}"
    if isinstance(e, AskEvent):
        return f"asking: may I learn to correct it? - {e.answer}"
    if isinstance(e, TeachEvent):
        return "the person shows the correction (filmed)"
    if isinstance(e, LearnedEvent):
        check = _check_text(e, "passes the recovery check", "refused by the check")
        return f"lesson learned: recovery {e.recovery}, {check}"
    if isinstance(e, VerdictEvent):
        return f"verdict: {e.verdict} - {e.reason}"
    return None


# ----- the story ----------------------------------------------------------------------
def _expected_states(net: Net, marking: Mapping[str, int] | str | None) -> dict[str, str]:
    """``{object: phrase}`` of the places a marking (``{place: n}`` or text) marks."""
    if marking is None:
        return {}
    try:
        vec = parse_marking(net, marking) if isinstance(marking, str) else \
            net.vector(marking)
    except Exception:  # a marking of another net (an extended one): no expectation shown
        return {}
    out = {}
    for pid, n in net.marking_dict(vec).items():
        state = net.place(pid).state
        if n and state is not None:
            out[state.object] = state.describe()
    return out


#: How the story begins a plan, by the plan's reason.
_PLAN_WHY = {"start": "it plans", "known error": "so it replans from there",
             "after learning a correction": "with the correction learned it plans"}


class _Teller:
    """Walks the events once, keeping the last observation for the error that follows."""

    def __init__(self, net: Net):
        self.net = net
        self.lines: list[str] = []
        self.last_states: Mapping[str, Any] | None = None
        self.acts: list[str] = []

    def flush_actions(self) -> None:
        if self.acts:
            self.lines.append(f"the robot did {', '.join(self.acts)}")
            self.acts = []

    def event(self, e: Event) -> None:
        if isinstance(e, ObservationEvent):
            self.last_states = e.states
            if e.again and e.belief:
                self.flush_actions()
                self.lines.append(f"{_looked_again(e)}: "
                                  f"{belief_text(self.net, e.belief, e.again)}")
        elif isinstance(e, ActionEvent):
            self.acts.append(_in_level(e.transition, e.level)
                             + _transition_text(self.net, e.transition)
                             + ("" if e.ok else f" (failed: {e.reason})"))
        elif isinstance(e, PerturbationEvent):
            self.flush_actions()
            self.lines.append(e.description.replace(": the ", ", the ", 1))
        elif isinstance(e, ErrorEvent):
            self.flush_actions()
            self.lines.append(self.error_text(e))
        elif isinstance(e, PlanEvent):
            self.flush_actions()
            why = _PLAN_WHY.get(e.reason) or (f"{e.reason}, it plans"
                                              if e.reason.startswith("entering") else "it plans")
            steps = _plan_steps(e, self.step_text(e), ", ")
            self.lines.append(f"{why}: {steps or 'nothing'}")
        else:
            self.lesson_or_verdict(e)

    def step_text(self, e: PlanEvent) -> Callable[[str], str]:
        """A plan's step in words; in a plan by level, a step the flattened net lacks is
        a sub-task not entered yet."""
        def text(tid: str) -> str:
            if e.segments and tid not in self.net.transition_index:
                return f"sub-task {tid}"
            return _transition_text(self.net, tid)
        return text

    def error_text(self, e: ErrorEvent) -> str:
        return _in_level(e.after, e.level) + self._error_text(e)

    def _error_text(self, e: ErrorEvent) -> str:
        if e.kind == "known":
            expected = _expected_states(self.net, e.expected)
            seen = self.last_states or {}
            off = [o for o in seen if seen[o] is not None and o in expected
                   and state_text(seen[o]) != expected[o]]
            want = "; ".join(expected[o] for o in off) or e.expected
            return (f"after {_after(e)} the robot saw {seen_text(seen, off)} "
                    f"(marking {e.observed}) where it expected {want}: a marking its net "
                    f"knows, so this is a known error")
        return (f"after {_after(e)} the robot saw {seen_text(self.last_states, e.unknown)}: "
                f"a state no place of its net describes (an unknown error)")

    def lesson_or_verdict(self, e: Event) -> None:
        if isinstance(e, AskEvent):
            self.lines.append(f"it asked \"May I learn to correct it?\": {e.answer}")
        elif isinstance(e, TeachEvent):
            self.lines.append(f"the person showed the correction ({e.script}), filmed "
                              f"by the robot's camera")
        elif isinstance(e, LearnedEvent):
            added = ", ".join([*e.added_places, *e.added_transitions])
            check = _check_text(e, "it passed the recovery check",
                                "the recovery check refused it")
            twin = twin_text(e.to_dict())
            also = f", and beyond what it was shown {twin}" if twin else ""
            self.lines.append(f"it learned the correction as {added or 'nothing new'}"
                              f" (recovery {e.recovery}){also}; {check}")
        elif isinstance(e, VerdictEvent):
            self.flush_actions()
            self.lines.append(f"verdict: {e.verdict} — {e.reason}")


def run_story(events: Iterable[AnyEvent], net: Net) -> list[str]:
    """The run of ``events`` on ``net`` in a few sentences, one per line, in order."""
    teller = _Teller(net)
    for e in events:
        teller.event(as_event(e))
    teller.flush_actions()
    return teller.lines
