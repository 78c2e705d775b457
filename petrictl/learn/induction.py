"""Learning a task net from demonstrations: perception results → places and transitions.

This is section IV of Chang & Kulić: places are object states, transitions are the
demonstrated motions, and several demonstrations are summarised in one net because an
observed state that is already a place *is* that place, and a motion with the same action,
preset and postset *is* that transition.

:func:`induce` works on perception results (rest segments with symbolic states, motions
with paths) and needs no simulator, camera or file; :func:`learn_net` reads recordings
made by ``petrictl record`` (a directory, its video or its trace), checks them (with
:mod:`petrictl.scenario.recording`, the home of recordings), runs perception and calls
:func:`induce`.

Numbering is deterministic: places ``p1, p2, …`` and transitions ``t1, t2, …`` in order of
first appearance. Within one rest the objects are taken in the order in which the
demonstration has moved them so far (first moved first), then the objects not moved yet
in the scene's order (:func:`rest_order`). The paper's red-first demonstration thereby
yields its Figure 3 exactly: t1 (red), t2 (blue), t3 (green), and p1..p9 as in Table I
(the last rest: red under green p7, blue under green p8, green on both p9).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.learn.abstraction import OFF_REGION
from petrictl.learn.dmp import DMP
from petrictl.learn.occupancy import crowding_firings, shown_together
from petrictl.learn.perception import Perception, perceive_recording
from petrictl.net import Action, Net, NetBuilder, ObjectState, parse_marking
from petrictl.scenario.recording import RecordingRef, check_same_scene, resolve_recording
from petrictl.scenario.scene import Scene

__all__ = [
    "LearnedStep",
    "anchor_rests",
    "induce",
    "learn_net",
    "moved_object",
    "off_region_actions",
    "perceive",
    "rest_order",
    "rest_steps",
    "structure_differences",
]

# ----- from perception to steps ---------------------------------------------------------
@dataclass(frozen=True)
class LearnedStep:
    """One demonstrated action between two rests: who moved, states before and after."""

    before: Mapping[str, ObjectState]  # the objects whose state changed, before
    after: Mapping[str, ObjectState]  # the same objects, after
    action: Action
    motion: dict[str, Any] | None  # a DMP fitted to the moved object's path, or None
    frames: tuple[int, int]  # last frame of the rest before, first frame of the rest after
    rest: int = 0  # index (among the demonstration's rests) of the rest the step ends in


def _label(source: str | None) -> str:
    return f"{source}: " if source else ""


def clean_states(segment: Any, objects: Sequence[str], source: str | None
                 ) -> dict[str, ObjectState]:
    """The states of ``objects`` in a rest segment; InputError when one is unknown.

    Learning needs clean states: an object whose state perception could not decide (None)
    or did not report is named with the frame range, so the demonstration can be redone.
    """
    states = dict(segment.states)
    extra = [o for o in states if o not in objects]
    if extra:
        raise InputError(f"{_label(source)}frames {segment.start}-{segment.end}: the scene has "
                         f"no object {extra[0]!r} (it has: {', '.join(objects)})")
    out: dict[str, ObjectState] = {}
    for o in objects:
        st = states.get(o)
        if st is None:
            raise InputError(f"{_label(source)}frames {segment.start}-{segment.end}: the state "
                             f"of {o} is unknown (not seen or ambiguous); learning needs every "
                             f"object's state at every rest")
        if not isinstance(st, ObjectState):
            raise InputError(f"{_label(source)}frames {segment.start}-{segment.end}: the state "
                             f"of {o} is not an object state ({type(st).__name__})")
        out[o] = st
    return out


def _path_length(path: Any) -> float:
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _placed_anew(changed: Sequence[str], before: Mapping[str, ObjectState],
                 after: Mapping[str, ObjectState]) -> list[str]:
    """The changed objects whose own placement changed (region, supports, pose), not only
    what rests on them: a block something was put on did not move. All of ``changed``
    when none did (the path lengths then decide)."""
    own = [o for o in changed if replace(before[o], under=()) != replace(after[o], under=())]
    return own or list(changed)


def moved_object(candidates: Sequence[str], motions: Sequence[Any],
                 before_xyz: Mapping[str, Any], after_xyz: Mapping[str, Any]) -> str:
    """The candidate whose demonstrated path is longest (ties: the first candidate).

    Falls back to the straight displacement between the two rests' positions when the
    motions carry no path for any candidate.
    """
    best, best_len = candidates[0], -1.0
    for o in candidates:
        length = sum(_path_length(m.paths[o]) for m in motions if o in (m.paths or {}))
        if length > best_len + 1e-12:
            best, best_len = o, length
    if best_len > 0:
        return best
    best, best_d = candidates[0], -1.0
    for o in candidates:
        a, b = before_xyz.get(o), after_xyz.get(o)
        if a is None or b is None:
            continue
        d = float(np.linalg.norm(np.asarray(b, float) - np.asarray(a, float)))
        if d > best_d + 1e-12:
            best, best_d = o, d
    return best


def _fit_motion(obj: str, motions: Sequence[Any]) -> dict[str, Any] | None:
    """A DMP fitted to ``obj``'s path in the motion where it moved most (None if too short)."""
    best, best_len = None, 0.0
    for m in motions:
        path = (m.paths or {}).get(obj)
        if path is None:
            continue
        length = _path_length(path)
        if length > best_len:
            best, best_len = m, length
    if best is None:
        return None
    path = np.asarray(best.paths[obj], dtype=float)
    times = np.asarray(best.times, dtype=float).reshape(-1)
    if len(times) != len(path) or len(path) < 3:
        return None
    keep = np.concatenate([[True], np.diff(times) > 0])  # drop repeated time stamps
    try:
        return DMP.fit(times[keep], path[keep]).to_dict()
    except InputError:
        return None


def rest_steps(perception: Any, objects: Sequence[str], *, source: str | None = None,
               seen: Mapping[str, ObjectState | None] | None = None
               ) -> tuple[list[dict[str, ObjectState]], list[LearnedStep]]:
    """The clean states of every rest and the step between each pair of consecutive rests.

    A pair of rests with the same states (a motion that changed nothing symbolic) gives no
    step. ``seen`` is what the robot saw when it asked for the demonstration: the first
    rests start from it (:func:`anchor_rests`). InputError when the perception has no rest
    at all.
    """
    segments = sorted(perception.segments, key=lambda s: s.start)
    if not segments:
        raise InputError(f"{_label(source)}no rest segment found (is the recording empty?)")
    rests = [clean_states(s, objects, source) for s in segments]
    if seen:
        anchor_rests(rests, seen)
    motions = list(getattr(perception, "motions", ()) or ())
    steps: list[LearnedStep] = []
    for k in range(len(segments) - 1):
        a, b = segments[k], segments[k + 1]
        sa, sb = rests[k], rests[k + 1]
        changed = [o for o in objects if sa[o] != sb[o]]
        if not changed:
            continue
        between = [m for m in motions if m.end >= a.end and m.start <= b.start]
        mover = moved_object(_placed_anew(changed, sa, sb), between,
                             dict(getattr(a, "positions", {}) or {}),
                             dict(getattr(b, "positions", {}) or {}))
        after = sb[mover]
        # put in a container, or down lying: the action says which, and how
        attrs = tuple((k, v) for k, v in sorted(after.attrs)
                      if k == "in" or (k, v) == ("pose", "lying"))
        action = Action(object=mover, motion="move", to=after.at, on=after.on, attrs=attrs)
        steps.append(LearnedStep(before={o: sa[o] for o in changed},
                                 after={o: sb[o] for o in changed}, action=action,
                                 motion=_fit_motion(mover, between), frames=(a.end, b.start),
                                 rest=k + 1))
    return rests, steps


def anchor_rests(rests: list[dict[str, ObjectState]],
                 seen: Mapping[str, ObjectState | None]) -> None:
    """Start a correction's rests from the states the robot saw (in place).

    The robot asked about the state its own look gave, and it is that look that must
    recognise the error when it comes back; the recording's first frames are another
    perception of the same scene (another camera pass, a compressed video) and can fall on
    the other side of a region's edge or of the turned threshold. So an object's states
    from the first rest up to its first change in the recording are the robot's, when the
    two differ in region or attributes only. A difference in what rests on what is not
    reconciled: the recording then disagrees with the look about the scene itself, and
    the lesson is left to be refused.
    """
    first = rests[0]
    for obj, mine in seen.items():
        theirs = first.get(obj)
        if mine is None or theirs is None or mine == theirs or \
                (mine.on, mine.under) != (theirs.on, theirs.under):
            continue
        for rest in rests:
            if rest.get(obj) != theirs:
                break
            rest[obj] = mine


def rest_order(objects: Sequence[str], steps: Sequence[LearnedStep], rest: int) -> list[str]:
    """The order in which the objects of rest number ``rest`` get new places.

    The objects moved by the steps that end at or before this rest, in the order they were
    first moved, then the objects not moved yet, in the scene's order. For the first rest
    this is the scene's order; afterwards the states of what the person has handled come
    first, oldest handling first, which is how the paper numbers Figure 3 (Table I).
    """
    moved: list[str] = []
    for step in steps:
        if step.rest <= rest and step.action.object not in moved:
            moved.append(step.action.object)
    return moved + [o for o in objects if o not in moved]


# ----- merging into a net ---------------------------------------------------------------
#: A transition before any context: its action, preset and postset (place ids).
_Base = tuple[Action, tuple[str, ...], tuple[str, ...]]


@dataclass
class _Registry:
    """Places and transitions in order of first appearance, merged by equality.

    A transition is its action, preset, postset and context (the places of the objects
    it must find in their demonstrated states, :mod:`petrictl.learn.occupancy`): the same
    motion demonstrated in two contexts is two transitions."""

    places: dict[ObjectState, str] = field(default_factory=dict)
    transitions: dict[tuple, str] = field(default_factory=dict)
    details: dict[str, LearnedStep] = field(default_factory=dict)
    bases: dict[str, _Base] = field(default_factory=dict)
    first_place: int = 1
    first_transition: int = 1

    def place(self, state: ObjectState) -> str:
        pid = self.places.get(state)
        if pid is None:
            pid = f"p{self.first_place + len(self.places)}"
            self.places[state] = pid
        return pid

    def base(self, step: LearnedStep) -> _Base:
        pre = tuple(sorted(self.place(s) for s in step.before.values()))
        post = tuple(sorted(self.place(s) for s in step.after.values()))
        return step.action, pre, post

    def transition(self, step: LearnedStep, context: Sequence[ObjectState] = ()) -> str:
        base = self.base(step)
        key = (*base, tuple(sorted(self.place(s) for s in context)))
        tid = self.transitions.get(key)
        if tid is None:
            tid = f"t{self.first_transition + len(self.transitions)}"
            self.transitions[key] = tid
            self.details[tid] = step
            self.bases[tid] = base
        return tid

    def marking(self, states: Mapping[str, ObjectState]) -> dict[str, int]:
        return {self.place(s): 1 for s in states.values()}


_Demo = tuple[list[dict[str, ObjectState]], list[LearnedStep]]


def _register(demos: Sequence[_Demo], objects: Sequence[str],
              guards: Mapping[_Base, frozenset[str]]) -> _Registry:
    """The places and transitions of ``demos``; a step whose base transition has guard
    objects gets their states in the rest before it as its context."""
    reg = _Registry()
    for rests, steps in demos:
        # places in order of first appearance: every rest, objects in rest_order
        for k, rest in enumerate(rests):
            for o in rest_order(objects, steps, k):
                reg.place(rest[o])
        for step in steps:
            before = rests[step.rest - 1]
            context = [before[o] for o in sorted(guards.get(reg.base(step), ()))
                       if o not in step.before]
            reg.transition(step, context)
    return reg


def _build(reg: _Registry, name: str, first: Sequence[Mapping[str, ObjectState]],
           initial: str | None, goal: str | None) -> Net:
    """The net of a registry: a context place is an arc to the transition and back."""
    b = NetBuilder(name)
    for state, pid in reg.places.items():
        b.add_place(pid, name=state.describe(), state=state)
    for key, tid in reg.transitions.items():
        action, pre, post, context = key
        step = reg.details[tid]
        b.add_transition(tid, name=action.describe(), kind="action", action=action,
                         motion=step.motion)
        for p in (*pre, *context):
            b.add_arc(p, tid)
        for p in (*post, *context):
            b.add_arc(tid, p)
    b.set_marking("initial", reg.marking(first[0]))
    b.set_marking("goal", reg.marking(first[-1]))
    net = b.build()
    if initial is not None:
        net = net.with_marking("initial", parse_marking(net, initial))
    if goal is not None:
        net = net.with_marking("goal", parse_marking(net, goal))
    return net


def induce(perceptions: Sequence[Any], objects: Sequence[str], *, name: str,
           initial: str | None = None, goal: str | None = None,
           sources: Sequence[str | None] | None = None) -> Net:
    """Learn a task net from perception results, one per demonstration.

    ``objects`` is the scene's object order (with :func:`rest_order`, it orders the places
    within a rest). The first
    demonstration's first rest becomes the ``initial`` marking and its last rest the
    ``goal``; ``initial``/``goal`` override them with marking text over the learned places
    (``p1,p2,p3`` or a stored marking name). ``sources`` label messages (file names).

    A transition whose firing would put two objects on the table in one region where no
    demonstration had them together gets the crowding object's demonstrated state as a
    context (:mod:`petrictl.learn.occupancy`), until no firing crowds a region.
    """
    if not perceptions:
        raise InputError("no demonstrations to learn from")
    labels = list(sources) if sources is not None else [None] * len(perceptions)
    demos: list[_Demo] = [rest_steps(perception, objects, source=label)
                          for perception, label in zip(perceptions, labels, strict=True)]
    if not any(steps for _, steps in demos):
        raise InputError(f"{_label(labels[0])}no action found: every rest shows the same "
                         f"states, so there is nothing to learn")
    shown = shown_together(rest for rests, _ in demos for rest in rests)
    guards: dict[_Base, frozenset[str]] = {}
    while True:
        reg = _register(demos, objects, guards)
        net = _build(reg, name, demos[0][0], initial, goal)
        grown = False
        for c in crowding_firings(net, shown):
            base = reg.bases[c.transition]
            more = guards.get(base, frozenset()) | c.intruders
            grown |= more != guards.get(base)
            guards[base] = more
        if not grown:
            return net


def off_region_actions(net: Net) -> list[str]:
    """The transitions whose action puts an object outside every named region (``at:
    table``): a state a place may carry, but no target a run can aim at. Learned from a
    demonstration, one is almost always a rest perceived wrongly (issue 27: the top of a
    stack seen behind it on the table)."""
    return [t.id for t in net.transitions
            if t.action is not None and t.action.to == OFF_REGION]


def structure_differences(a: Net, b: Net) -> list[str]:
    """How two nets differ, motion models aside (empty when they are the same).

    Learning one demonstration from its video and from its trace must give the same net:
    the same place ids with the same states and names, the same transitions (ids, names,
    kinds, actions), the same arcs and markings. Only the motion models may differ, since
    they are fitted to paths perceived slightly differently.
    """
    out: list[str] = []
    if a.place_ids != b.place_ids:
        out.append(f"places {', '.join(a.place_ids)} vs {', '.join(b.place_ids)}")
    else:
        out += [f"place {p.id}: {p.state} vs {q.state}" for p, q in zip(a.places, b.places,
                                                                       strict=True)
                if (p.state, p.name) != (q.state, q.name)]
    if a.transition_ids != b.transition_ids:
        out.append(f"transitions {', '.join(a.transition_ids)} vs {', '.join(b.transition_ids)}")
    else:
        for t, u in zip(a.transitions, b.transitions, strict=True):
            if (t.name, t.kind, t.action, t.outcome_of) != (u.name, u.kind, u.action,
                                                            u.outcome_of):
                out.append(f"transition {t.id}: {t.label} vs {u.label}")
            elif a.preset(t.id) != b.preset(t.id) or a.postset(t.id) != b.postset(t.id):
                out.append(f"transition {t.id}: different arcs")
    marks_a = {k: a.marking_dict(v) for k, v in a.markings.items()}
    marks_b = {k: b.marking_dict(v) for k, v in b.markings.items()}
    if marks_a != marks_b:
        out.append(f"markings {marks_a} vs {marks_b}")
    return out


# ----- recordings to perception to a net ----------------------------------------------
def perceive(ref: RecordingRef, scene: Scene, *,
             topics: Mapping[str, str] | None = None) -> Perception:
    """Run perception on one recording (a bag's poses on ``topics``, or the convention's);
    OS and decoding failures become InputError."""
    try:
        perception = perceive_recording(ref.path, scene, source=ref.source, topics=topics)
    except (OSError, ValueError, EOFError, KeyError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"cannot read the recording: {exc}", source=ref.given) from None
    frames = ref.meta.get("frames") if ref.meta else None
    got = getattr(perception, "frames", None)
    if isinstance(frames, int) and isinstance(got, int) and got < frames:
        raise InputError(f"truncated recording: {got} frames read, the metadata says {frames}",
                         source=ref.given)
    return perception


def learn_net(recordings: Sequence[str | os.PathLike[str]], scene: Scene, *,
              source: str = "video", name: str | None = None, initial: str | None = None,
              goal: str | None = None, topics: Mapping[str, str] | None = None,
              progress: Callable[[str], None] | None = None) -> Net:
    """Learn a task net from recordings made by ``petrictl record`` or ROS 2 bags of object
    poses (see :func:`induce`).

    ``source`` chooses what perception reads from a recording directory: the ``video``
    (camera frames, as a robot would see them) or the ``trace`` (simulator poses). A bag is
    a trace of poses: ``topics`` maps objects to their pose topics (default
    ``/objects/<name>/pose``; docs/formats.md, "ROS 2 bags").
    """
    if not recordings:
        raise InputError("no recordings given")
    perceptions, sources = perceive_recordings(recordings, scene, source=source, topics=topics,
                                               progress=progress)
    return induce(perceptions, list(scene.object_names), name=name or scene.name,
                  initial=initial, goal=goal, sources=sources)


def perceive_recordings(recordings: Sequence[str | os.PathLike[str]], scene: Scene, *,
                        source: str, topics: Mapping[str, str] | None = None,
                        progress: Callable[[str], None] | None = None
                        ) -> tuple[list[Perception], list[str]]:
    """Each recording perceived from its ``source`` (``video`` or ``trace``), after checking
    they were all made in ``scene``: the perceptions and the recordings as given."""
    if source not in ("video", "trace"):
        raise InputError(f"unknown source {source!r} (use video or trace)")
    objects = list(scene.object_names)
    refs = [resolve_recording(r, objects, source=source) for r in recordings]
    check_same_scene(refs, scene)
    perceptions = []
    for ref in refs:
        if progress:
            progress(f"perceiving {ref.given} ({ref.source})")
        perceptions.append(perceive(ref, scene, topics=topics))
    return perceptions, [r.given for r in refs]
