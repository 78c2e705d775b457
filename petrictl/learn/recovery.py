"""Learning a correction: extend a task net with a recovery subnet from one demonstration.

Section V (case b) and VI-B of Chang & Kulić, in the P/T form of DESIGN.md, extended to
errors the robot did not cause. The robot saw a state its net does not know; a person then
showed how to put it right. The recording starts in that unknown state and ends in known
places. Its first rest is compared with the marking the robot expected
(:func:`petrictl.learn.disturbance.classify`), and :func:`extend_from_perception` adds

* an ``outcome`` transition of the failed action ``T`` when ``T``'s objects are not where
  ``T`` should have put them (same preset as ``T``; its postset holds their observed
  states — existing places where they are known, new places for the unknown ones),
* a ``disturbance`` transition when other objects changed (preset: their places in the
  expected marking; postset: their observed states) — both for a mixed error, or one
  world transition holding both when the two parts rest on each other
  (:func:`_world_parts`), and
* ``recovery`` transitions, one per demonstrated motion, from the error states of the
  objects whose state changed to their next states; the last ones must be places the net
  already had, otherwise the correction does not lead back into the task (InputError).

An outcome, disturbance or recovery that the net already has is reused and reported, not
added again. With ``generalise`` a new error state also gets its twin across the turned
threshold (:func:`_generalise`): the block seen turned, or not, is put right by the same
motion, so one lesson covers both. :func:`apply_extension` then runs the recovery check
(the five rules of DESIGN.md) and writes the extended net and its history record only
when the check passes (or when forced), in the crash-safe order of
:mod:`petrictl.learn.history`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from petrictl.analysis.soundness import recovery_check
from petrictl.errors import BudgetExceeded, InputError, NoPath, Violated
from petrictl.learn.disturbance import NO_ERROR, Classification, action_objects, classify
from petrictl.learn.history import commit, net_bytes
from petrictl.learn.induction import perceive, rest_steps
from petrictl.net import Net, ObjectState, format_marking
from petrictl.plan import plan
from petrictl.scenario.recording import check_same_scene, resolve_recording

#: Markings the search for a plan from a fully known start may expand (learn --extend
#: refuses a known error only when it finds one within this budget).
KNOWN_PLAN_STATES = 200_000

__all__ = [
    "ERROR_MARKING",
    "ApplyResult",
    "Extension",
    "ExtensionRefused",
    "apply_extension",
    "extend_from_perception",
    "extend_net",
    "twin_text",
]

#: The name a lesson gives the marking of the error it learned: ``error_<transition>``.
ERROR_MARKING = "error_"

#: The pose qualities a generalised lesson treats alike (:func:`_generalise`): a block at
#: rest upright, turned on its support or not. The robot grasps a block with its hand
#: turned to the yaw it sees, so the correction's motion does not depend on this quality
#: (a ``tilted`` or ``lying`` block is grasped differently and is never generalised).
TWIN_POSES: tuple[str | None, str | None] = (None, "turned")


class ExtensionRefused(Violated):
    """The extended net fails the recovery check; nothing was written (exit 1)."""

    def __init__(self, message: str, report: Any):
        self.report = report
        super().__init__(message)


@dataclass
class Extension:
    """What one recovery demonstration adds to a net.

    ``net`` is the extended net (the base itself when nothing is new); ``outcome``,
    ``disturbance`` and ``recovery`` name the outcome transition of the failed action,
    the disturbance of the other changed objects and the recovery transitions, new or
    reused; ``reused`` says which of them already existed. ``kind`` is the error's class
    (``outcome``, ``disturbance`` or ``mixed``), ``expected_marking`` the marking the
    robot expected; ``failed`` is None for an error before the first action.
    """

    net: Net
    base: Net
    failed: str | None
    added_places: list[str] = field(default_factory=list)
    added_transitions: list[str] = field(default_factory=list)
    outcome: str | None = None
    recovery: list[str] = field(default_factory=list)
    reused: list[str] = field(default_factory=list)
    error_marking: dict[str, int] = field(default_factory=dict)
    final_marking: dict[str, int] = field(default_factory=dict)
    recording: str | None = None
    disturbance: str | None = None
    kind: str = "outcome"
    expected_marking: dict[str, int] = field(default_factory=dict)
    generalised: dict[str, str] = field(default_factory=dict)
    #: The twins' transitions: each copy made by :func:`_generalise` -> the lesson's
    #: transition it copies (so a report can say which transitions were not taught).
    twin_transitions: dict[str, str] = field(default_factory=dict)

    @property
    def error_label(self) -> str:
        """What the recovery recovers from: the failed action and/or the disturbance."""
        parts = [t for t in (self.failed if self.outcome else None, self.disturbance) if t]
        return ", ".join(parts) or (self.failed or "the start")

    @property
    def added(self) -> bool:
        """True when the extension adds anything."""
        return bool(self.added_places or self.added_transitions)

    def describe(self) -> list[str]:
        """Readable lines: what is added or reused."""
        net = self.net
        lines = []
        for p in self.added_places:
            lines.append(f"new place {p}: {net.place(p).label}")
        for t in self.added_transitions:
            tr = net.transition(t)
            arcs = (f"{', '.join(net.preset(t))} -> {', '.join(net.postset(t))}")
            extra = f" of {tr.outcome_of}" if tr.outcome_of else ""
            lines.append(f"new {tr.kind} transition {t}{extra}: {tr.label} ({arcs})")
        for t in self.reused:
            tr = net.transition(t)
            lines.append(f"already in the net: {tr.kind} transition {t} ({tr.label})")
        for p, twin in self.generalised.items():
            lines.append(f"generalised: {twin} ({net.place(twin).label}) is put right as "
                         f"{p} is")
        if self.error_marking:
            lines.append(f"error marking: {format_marking(net, net.vector(self.error_marking))}"
                         f" ({self.kind}; expected "
                         f"{format_marking(net, net.vector(self.expected_marking))})")
        return lines

    def to_dict(self) -> dict[str, Any]:
        return {"failed": self.failed, "added_places": list(self.added_places),
                "added_transitions": list(self.added_transitions), "outcome": self.outcome,
                "recovery": list(self.recovery), "reused": list(self.reused),
                "error_marking": dict(self.error_marking),
                "final_marking": dict(self.final_marking), "recording": self.recording,
                "disturbance": self.disturbance, "kind": self.kind,
                "expected_marking": dict(self.expected_marking),
                **({"generalised": dict(self.generalised),
                    "twin_transitions": dict(self.twin_transitions)}
                   if self.generalised else {})}


def _next_id(prefix: str, taken: Sequence[str]) -> Callable[[], str]:
    """A generator of fresh ids ``prefix<k>`` continuing the net's numbering."""
    nums = [int(m.group(1)) for i in taken if (m := re.fullmatch(rf"{prefix}(\d+)", i))]
    counter = [max(nums, default=0)]
    used = set(taken)

    def fresh() -> str:
        while True:
            counter[0] += 1
            nid = f"{prefix}{counter[0]}"
            if nid not in used:
                used.add(nid)
                return nid
    return fresh


def _refuse_known_error(net: Net, failed: str | None, first: Mapping[str, ObjectState],
                        by_state: Mapping[ObjectState, str], objects: Sequence[str],
                        label: str) -> None:
    """InputError when the demonstration starts in a *known* error: every object in a
    place of the net and the goal reachable from there. The robot recovers from that by
    replanning (the paper's case a); a recovery subnet is for a state the net does not know
    (or one from which no plan exists, which the executor then treats as unknown). Only
    asked for a new outcome or disturbance: the same correction again is "nothing to
    add"."""
    if net.goal is None or any(first[o] not in by_state for o in objects):
        return
    start = {by_state[first[o]]: 1 for o in objects}
    marked = [p for p in net.place_ids if p in start]
    try:
        found = plan(net, start, cover=net.marking_dict(net.goal), max_states=KNOWN_PLAN_STATES)
    except (NoPath, BudgetExceeded):
        return
    of = f" of {failed}" if failed else ""
    raise InputError(f"{label}the recording starts in known places "
                     f"({', '.join(marked)}), a known error{of} that the robot "
                     f"recovers from by replanning ({' '.join(found.path) or 'already at the goal'}"
                     f"); a recovery demonstration starts in a state the net does not know")


def _places_by_state(net: Net) -> dict[ObjectState, str]:
    """The first place of each object state: the learner's "same state = same place"."""
    by_state: dict[ObjectState, str] = {}
    for p in net.places:
        if p.state is not None:
            by_state.setdefault(p.state, p.id)
    return by_state


def _check_failed(net: Net, failed: str, objects: Sequence[str]) -> None:
    """InputError unless ``failed`` is an action whose preset carries object states of the
    scene's objects."""
    t = net.transition(failed)
    if t.kind in ("outcome", "disturbance"):
        hint = f" ({t.outcome_of})" if t.outcome_of else ""
        raise InputError(f"{failed} is an {t.kind} transition, not an action the robot "
                         f"takes; name the action that failed{hint}")
    for pid in net.preset(failed):
        st = net.place(pid).state
        if st is None:
            raise InputError(f"place {pid} (in the preset of {failed}) carries no object "
                             f"state, so a demonstration cannot be matched to the net")
        if st.object not in objects:
            raise InputError(f"the net's {failed} involves object {st.object!r} that the "
                             f"scene lacks")


def _default_expected(net: Net, failed: str | None, first: Mapping[str, ObjectState],
                      by_state: Mapping[ObjectState, str], objects: Sequence[str],
                      label: str) -> dict[str, int]:
    """The marking the robot expected when none is given: before the first action the
    initial marking; after ``failed``, its output places, the other objects where the
    recording's first rest shows them (InputError when one of those is unknown: it was
    disturbed, and only the expected marking can say where it was)."""
    if failed is None:
        return net.marking_dict(net.initial)
    out = dict(net.postset(failed))
    t_objs = action_objects(net, failed)
    for o in objects:
        if o in t_objs:
            continue
        pid = by_state.get(first[o])
        if pid is None:
            raise InputError(f"{label}at the start the state of {o} ({first[o].describe()}) "
                             f"is unknown, but {failed} does not involve {o}: a disturbance "
                             f"of {o}; give the marking the robot expected (--expected M) "
                             f"so that the place {o} was in is known")
        out[pid] = 1
    return out


class _Growth:
    """The builder of one extension: fresh ids, places for states, the Extension record."""

    def __init__(self, net: Net, ext: Extension, by_state: Mapping[ObjectState, str]):
        taken = [*net.place_ids, *net.transition_ids]
        self.net, self.ext, self.by_state = net, ext, by_state
        self.new_place, self.new_trans = _next_id("p", taken), _next_id("t", taken)
        self.b = net.to_builder()
        self.added_states: dict[ObjectState, str] = {}

    def place_for(self, state: ObjectState) -> str:
        pid = self.by_state.get(state) or self.added_states.get(state)
        if pid is None:
            pid = self.new_place()
            self.added_states[state] = pid
            self.b.add_place(pid, name=state.describe(), state=state)
            self.ext.added_places.append(pid)
        return pid

    def world_transition(self, kind: str, name: str, pre: Sequence[str], post: Sequence[str],
                         **extra: Any) -> str:
        """Add an outcome or disturbance transition ``pre -> post``; returns its id."""
        tid = self.new_trans()
        self.b.add_transition(tid, name=name, kind=kind, **extra)
        for p in pre:
            self.b.add_arc(p, tid)
        for p in post:
            self.b.add_arc(tid, p)
        self.ext.added_transitions.append(tid)
        return tid


def _same_world_transition(net: Net, kind: str, pre: Sequence[str], post: Sequence[str],
                           outcome_of: str | None = None) -> str | None:
    """The id of a transition of ``kind`` with this preset and postset, or None."""
    for t in net.transitions:
        if (t.kind == kind and t.outcome_of == outcome_of
                and sorted(net.preset(t.id)) == sorted(pre)
                and sorted(net.postset(t.id)) == sorted(post)):
            return t.id
    return None


def _coupled(cls: Classification, first: Mapping[str, ObjectState]) -> bool:
    """True when a mixed error's two parts name each other: an object of the outcome rests
    on or under a disturbed one, or the other way round (blue put on green, and green, not
    the action's, moved). Then neither part can have happened without the other."""
    def named(objs: Sequence[str]) -> set[str]:
        return {o for x in objs for o in (*first[x].on, *first[x].under)}

    outcome, disturbed = set(cls.outcome_objects), set(cls.disturbed)
    return bool(outcome and disturbed and (named(cls.outcome_objects) & disturbed
                                           or named(cls.disturbed) & outcome))


def _world_parts(g: _Growth, cls: Classification, first: Mapping[str, ObjectState]
                 ) -> list[tuple[str, list[str], list[str], str | None, tuple[str, ...]]]:
    """The world's transitions the error needs: ``(kind, preset, postset, outcome_of,
    objects)`` for the outcome of the failed action and the disturbance of the others.

    A mixed error whose parts are coupled (:func:`_coupled`) is one world transition: two
    would let the outcome happen alone, into a marking no world holds (blue on a green
    that is not there) and from which no recovery leads to the goal. It takes the failed
    action's preset and the disturbed objects' expected places to all the error states;
    its kind is ``disturbance`` (an outcome has exactly its action's preset, and this one
    also needs the others where the action left them)."""
    net, failed = g.net, cls.failed
    if _coupled(cls, first):
        assert failed is not None
        objs = (*cls.outcome_objects, *cls.disturbed)
        pre = sorted({*net.preset(failed), *(cls.expected[o] for o in cls.disturbed)})
        return [("disturbance", pre, sorted({g.place_for(first[o]) for o in objs}), None,
                 objs)]
    parts = []
    if cls.outcome_objects:
        assert failed is not None
        post = sorted({g.place_for(first[o]) for o in cls.outcome_objects})
        parts.append(("outcome", sorted(net.preset(failed)), post, failed,
                      cls.outcome_objects))
    if cls.disturbed:
        pre = sorted(cls.expected[o] for o in cls.disturbed)
        post = sorted({g.place_for(first[o]) for o in cls.disturbed})
        parts.append(("disturbance", pre, post, None, cls.disturbed))
    return parts


def _world_part(g: _Growth, cls: Classification, first: Mapping[str, ObjectState],
                objects: Sequence[str], label: str) -> None:
    """Add (or reuse) the outcome of the failed action and the disturbance of the other
    changed objects (:func:`_world_parts`); a new one from a fully known start is refused
    as a known error."""
    net, ext, failed = g.net, g.ext, cls.failed
    for kind, pre, post, of, objs in _world_parts(g, cls, first):
        old = _same_world_transition(net, kind, pre, post, of)
        if old is not None:
            ext.reused.append(old)
            setattr(ext, kind, old)
            continue
        _refuse_known_error(net, failed, first, g.by_state, objects, label)
        changes = "; ".join(first[o].describe() for o in objs)
        if kind == "outcome":
            tid = g.world_transition(kind, f"{failed} fails: {changes}", pre, post,
                                     outcome_of=of, action=net.transition(of).action)
        elif set(objs) & set(cls.outcome_objects):  # the coupled mixed error
            tid = g.world_transition(kind, f"{failed} fails, moving "
                                           f"{', '.join(cls.disturbed)} too: {changes}",
                                     pre, post)
        else:
            tid = g.world_transition(kind, f"disturbance: {changes}", pre, post)
        setattr(ext, kind, tid)


def _recovery_part(g: _Growth, steps: Sequence[Any], first: Mapping[str, ObjectState],
                   last: Mapping[str, ObjectState], objects: Sequence[str], label: str) -> None:
    """One recovery transition per demonstrated motion (a transition the net has is
    reused); the changed objects must end in places of the base net."""
    net, ext = g.net, g.ext
    if not steps:
        raise InputError(f"{label}the recording shows no correction: every rest has the "
                         f"same states")
    for o in objects:
        if first[o] != last[o] and last[o] not in g.by_state:
            raise InputError(f"{label}the correction does not end in known places: at the "
                             f"end {last[o].describe()} is not a place of the net (a "
                             f"recovery must lead back into the task)")
    existing = {(tr.action, tuple(sorted(net.preset(tr.id))), tuple(sorted(net.postset(tr.id))))
                : tr.id for tr in net.transitions if tr.choosable}
    made: dict[tuple, str] = {}
    for step in steps:
        pre = tuple(sorted(g.place_for(s) for s in step.before.values()))
        post = tuple(sorted(g.place_for(s) for s in step.after.values()))
        key = (step.action, pre, post)
        if key in existing or key in made:
            tid = existing.get(key) or made[key]
            ext.recovery.append(tid)
            if key in existing and tid not in ext.reused:
                ext.reused.append(tid)
            continue
        rid = g.new_trans()
        g.b.add_transition(rid, name=f"{step.action.describe()} (recovers {ext.error_label})",
                           kind="recovery", action=step.action, motion=step.motion)
        for p in pre:
            g.b.add_arc(p, rid)
        for p in post:
            g.b.add_arc(rid, p)
        made[key] = rid
        ext.recovery.append(rid)
        ext.added_transitions.append(rid)


def twin_text(record: Mapping[str, Any]) -> str | None:
    """What a generalised lesson learned beyond what it was shown, in words, from a record
    that names its twins (a run log's ``learned`` event, a history record, an
    :meth:`Extension.to_dict`): ``p8 (green at R pose=turned), the pose twin of p7 (turned
    <-> not turned); t7, t8 copy t5, t6``. None when the lesson has no twin. The states in
    words come from the record's ``net_data`` when it has one."""
    generalised = record.get("generalised") or {}
    if not generalised:
        return None
    known = (record.get("net_data") or {}).get("places") or {}
    places = []
    for orig, twin in generalised.items():
        words = (known.get(twin) or {}).get("name") if isinstance(known, dict) else None
        places.append(f"{twin}{f' ({words})' if words else ''}, the pose twin of {orig}")
    text = "; ".join(places) + " (turned <-> not turned)"
    copies = dict(record.get("twin_transitions") or {})
    if copies:
        text += f"; {', '.join(copies)} copy {', '.join(copies.values())}"
    return text


def _pose_twin(state: ObjectState) -> ObjectState | None:
    """``state`` on the other side of the turned threshold (None: not a :data:`TWIN_POSES`
    pose)."""
    attrs = dict(state.attrs)
    pose = attrs.pop("pose", None)
    if pose not in TWIN_POSES:
        return None
    if pose is None:
        attrs["pose"] = "turned"
    return replace(state, attrs=tuple(sorted(attrs.items())))


def _generalise(ext: Extension) -> None:
    """Give each new place of the error marking its pose twin (:func:`_pose_twin`) when the
    net has no place for the twin yet: a new place with a copy of every new transition
    that touches the original, the twin in the original's stead.

    The twin is reached as the original is (a copy of its outcome or disturbance) and left
    as it is (a copy of its recovery, the same motion), so the recovery check judges the
    twin as it judges the lesson. A transition between two new error places is copied for
    each twin alone, not for both at once.
    """
    net = ext.net
    known = _places_by_state(net)
    twins = [(pid, twin) for pid in ext.error_marking if pid in ext.added_places
             and (twin := _pose_twin(net.place(pid).state)) is not None
             and twin not in known]
    if not twins:
        return
    taken = [*net.place_ids, *net.transition_ids]
    new_place, new_trans = _next_id("p", taken), _next_id("t", taken)
    b, lesson = net.to_builder(), list(ext.added_transitions)
    for pid, twin in twins:
        tw = new_place()
        b.add_place(tw, name=twin.describe(), state=twin)
        ext.added_places.append(tw)
        ext.generalised[pid] = tw
        old, new = net.place(pid).state.describe(), twin.describe()
        for tid in lesson:
            pre, post = net.preset(tid), net.postset(tid)
            if pid not in pre and pid not in post:
                continue
            t, nid = net.transition(tid), new_trans()
            b.add_transition(nid, name=t.name.replace(old, new) if t.name else None,
                             kind=t.kind, action=t.action, outcome_of=t.outcome_of,
                             cost=t.cost, motion=t.motion_model)
            for p, w in pre.items():
                b.add_arc(tw if p == pid else p, nid, w)
            for p, w in post.items():
                b.add_arc(nid, tw if p == pid else p, w)
            ext.added_transitions.append(nid)
            ext.twin_transitions[nid] = tid
    ext.net = b.build()


def extend_from_perception(net: Net, failed: str | None, perception: Any,
                           objects: Sequence[str], *, recording: str | None = None,
                           expected: Mapping[str, int] | None = None,
                           seen: Mapping[str, ObjectState | None] | None = None,
                           generalise: bool = False) -> Extension:
    """Build the recovery subnet from a perceived recovery demonstration.

    ``failed`` is the action just performed (None: the error was there before the first
    action); ``expected`` the marking the robot expected (``{place: tokens}``; default:
    see :func:`_default_expected`). The recording's first rest is classified
    (:func:`petrictl.learn.disturbance.classify`): the failed action's objects out of
    place give an ``outcome`` of it, other changed objects a ``disturbance``, both at once
    a mixed error; then one ``recovery`` per demonstrated motion. ``objects`` is the
    scene's object order; ``seen`` the states the robot saw when it asked (the lesson
    starts from them: :func:`petrictl.learn.induction.anchor_rests`); ``generalise`` adds
    each new error state's twin across the turned threshold (:func:`_generalise`; off,
    the net learns exactly the states the recording shows, as in the paper). Raises InputError
    (exit 2) when the recording shows no error or no correction, starts in a known
    error, has an unknown state at a rest, or does not end in known places.
    """
    label = f"{recording}: " if recording else ""
    if failed is not None:
        _check_failed(net, failed, objects)
    by_state = _places_by_state(net)
    in_net = {p.state.object for p in net.places if p.state is not None}
    objs = [o for o in objects if o in in_net]
    rests, steps = rest_steps(perception, objects, source=recording, seen=seen)
    first, last = rests[0], rests[-1]
    exp = dict(expected) if expected is not None else _default_expected(
        net, failed, first, by_state, objs, label)
    cls = classify(net, first, exp, failed, objs)
    if cls.kind == NO_ERROR:
        meant = ", ".join(sorted(p for p, n in exp.items() if n))
        what = f"that {failed} is meant to produce" if failed else "the robot expected"
        raise InputError(f"{label}the recording starts in the state {what} ({meant}): "
                         f"there is no error to learn from")
    ext = Extension(net=net, base=net, failed=failed, recording=recording, kind=cls.kind,
                    expected_marking={p: n for p, n in exp.items() if n})
    g = _Growth(net, ext, by_state)
    _world_part(g, cls, first, objs, label)
    _recovery_part(g, steps, first, last, objs, label)
    ext.error_marking = {g.place_for(s): 1 for s in first.values()}
    ext.final_marking = {g.place_for(s): 1 for s in last.values()}
    if ext.added:
        new_world = [t for t in (ext.outcome, ext.disturbance) if t in ext.added_transitions]
        if new_world:
            g.b.set_marking(f"{ERROR_MARKING}{new_world[0]}", ext.error_marking)
        ext.net = g.b.build()
        if generalise:
            _generalise(ext)
    return ext


def extend_net(net: Net, failed: str | None, recording: str | os.PathLike[str] | Any,
               scene: Any, *, source: str = "video",
               expected: Mapping[str, int] | None = None,
               seen: Mapping[str, ObjectState | None] | None = None,
               generalise: bool = False,
               topics: Mapping[str, str] | None = None) -> Extension:
    """Perceive a recovery recording and build the extension (:func:`extend_from_perception`)
    for the failed action ``failed`` (None: before the first action), against the marking
    the robot ``expected``, starting from the states the robot ``seen`` when it asked
    (``generalise``: each new error state with its pose twin).

    ``recording`` is a path (see :func:`petrictl.scenario.recording.resolve_recording`) or
    a perception result (a ROS 2 bag's poses on ``topics``). The recording must be of
    ``scene`` (InputError otherwise).
    """
    objects = list(scene.object_names)
    if isinstance(recording, str | os.PathLike):
        ref = resolve_recording(recording, objects, source=source)
        check_same_scene([ref], scene)
        perception = perceive(ref, scene, topics=topics)
        label = ref.given
    else:
        perception, label = recording, None
    return extend_from_perception(net, failed, perception, objects, recording=label,
                                  expected=expected, seen=seen, generalise=generalise)


@dataclass
class ApplyResult:
    """What :func:`apply_extension` did: the check's report, whether it wrote, the record."""

    report: Any
    written: bool
    path: Path
    record: dict[str, Any] | None = None


def _refusal(report: Any) -> str:
    parts = []
    for v in report.violations:
        witness = " ".join(v.witness) if v.witness else "(the initial marking)"
        mark = ",".join(p if n == 1 else f"{p}={n}" for p, n in v.marking.items()) or "{}"
        parts.append(f"rule {v.rule} violated: {v.message}; witness: {witness} "
                     f"(reaching {mark})")
    unknown = [r for r, s in report.rules.items() if s == "unknown"]
    if unknown and not parts:
        parts.append(f"rules not decided: {', '.join(unknown)}")
    return "extension refused, nothing written: " + " | ".join(parts)


def apply_extension(net_path: str | os.PathLike[str], ext: Extension, *, force: bool = False,
                    out: str | os.PathLike[str] | None = None, dry_run: bool = False,
                    check: Callable[..., Any] | None = None,
                    check_options: Mapping[str, Any] | None = None) -> ApplyResult:
    """Check the extended net against its base and write it with a history record.

    The five-rule recovery check runs first; a violation raises :class:`ExtensionRefused`
    (exit 1, the rule and its witness, nothing written) unless ``force``. The net goes to
    ``out`` (default: ``net_path`` itself), replaced atomically, with a record appended to
    ``OUT.history.jsonl``. ``dry_run`` checks but writes nothing.
    """
    if check is None:
        check = recovery_check
    target = Path(out) if out is not None else Path(net_path)
    if not ext.added:
        return ApplyResult(report=None, written=False, path=target)
    report = check(ext.net, ext.base, **dict(check_options or {}))
    if not report.sound and not force:
        raise ExtensionRefused(_refusal(report), report)
    if dry_run:
        return ApplyResult(report=report, written=False, path=target)
    base_path = Path(net_path)
    suffix = target.suffix or ".yaml"
    data = net_bytes(ext.net, suffix)
    before = None
    if not target.exists():
        before = (base_path.read_bytes() if base_path.exists() and base_path.suffix == suffix
                  else net_bytes(ext.base, suffix))
    record = {
        "op": "extend",
        "failed": ext.failed,
        "added_places": list(ext.added_places),
        "added_transitions": list(ext.added_transitions),
        "outcome": ext.outcome,
        "disturbance": ext.disturbance,
        "kind": ext.kind,
        "recovery": list(ext.recovery),
        "recording": ext.recording,
        "from_net": str(base_path),
        "check": {"sound": bool(report.sound), "rules": dict(report.rules),
                  "violations": [v.to_dict() for v in report.violations]},
        "forced": bool(force and not report.sound),
        **({"generalised": dict(ext.generalised),
            "twin_transitions": dict(ext.twin_transitions)} if ext.generalised else {}),
    }
    rec = commit(target, data, record, before_data=before)
    return ApplyResult(report=report, written=True, path=target, record=rec)
