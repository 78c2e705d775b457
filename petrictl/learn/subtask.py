"""Learning with sub-tasks: a known sub-task recognised inside a longer demonstration.

A *sub-task* is a task net already learned or written (a tower, a swap), given to
``petrictl learn --subtask NET.yaml`` (repeatable, or a directory of nets). A
demonstration of a longer task is cut into its steps (:func:`petrictl.learn.induction.
rest_steps`); a run of consecutive steps that starts in the sub-task's initial states,
moves only the sub-task's objects, fires the sub-task's own transitions one step each (same
action object, same states before and after) and ends in its goal is a *recognised span*.
The net learned around it has one transition per recognised span, refined by the sub-task's
net by file reference (:mod:`petrictl.io.hier`), from the states its objects enter in to the
states they leave in; the other steps are learned as usual. ``show --flat`` gives the
flattened net.

Why contiguous spans: a refined transition stands for the whole run of its sub-net, so the
demonstration must do the sub-task without touching other objects between its steps. Steps
of other objects that fall between (the person interleaving two sub-tasks) leave the span
unrecognised and are learned flat.

:func:`subtask_of` finds, for a transition of the flattened net (``tower.t3``), the
sub-task file it belongs to, so a lesson learned there is stored in that file and every
task that uses the sub-task knows it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from petrictl.errors import InputError
from petrictl.io.hier import SEP, HierNet, Refinement, read_hier
from petrictl.io.yamlio import data_to_net, net_to_data
from petrictl.learn.induction import LearnedStep, perceive_recordings, rest_order, rest_steps
from petrictl.learn.recovery import apply_extension
from petrictl.net import Net, NetBuilder, ObjectState
from petrictl.scenario.scene import Scene

__all__ = ["Learned", "Span", "SubTask", "find_spans", "induce_with_subtasks",
           "is_hierarchical", "learn_with_subtasks", "load_subtasks", "moved_only",
           "project_lesson", "store_lesson", "subtask_of"]


@dataclass(frozen=True)
class SubTask:
    """A known sub-task: its net (one level, refined transitions as plain ones) and the
    states of its objects at its start and at its goal."""

    name: str
    path: Path
    hier: HierNet
    initial: Mapping[str, ObjectState]
    goal: Mapping[str, ObjectState]

    @property
    def objects(self) -> frozenset[str]:
        """The objects the sub-task handles."""
        return frozenset(self.initial)


def _ends(net: Net, vec: Any, what: str, path: Path) -> dict[str, ObjectState]:
    """Object -> state of a marking of a sub-task net; InputError unless every marked place
    has an object state and each object is marked once."""
    out: dict[str, ObjectState] = {}
    for pid in net.marking_dict(vec):
        st = net.place(pid).state
        if st is None:
            raise InputError(f"sub-task {net.name!r}: {what} place {pid} has no object state "
                             f"(a sub-task is recognised by the objects' states)",
                             source=str(path))
        if st.object in out:
            raise InputError(f"sub-task {net.name!r}: object {st.object} is marked twice in "
                             f"its {what} marking", source=str(path))
        out[st.object] = st
    return out


def _load_one(path: Path) -> SubTask:
    """One sub-task file; InputError (naming it) when it cannot be a recognisable sub-task."""
    hier = read_hier(path)
    net = hier.net
    if net.goal is None:
        raise InputError(f"sub-task {net.name!r} has no goal marking", source=str(path))
    initial = _ends(net, net.initial, "initial", path)
    goal = _ends(net, net.goal, "goal", path)
    if set(initial) != set(goal):
        raise InputError(f"sub-task {net.name!r}: its initial and goal markings name different "
                         f"objects", source=str(path))
    same = sorted(o for o in initial if initial[o] == goal[o])
    if same:
        raise InputError(f"sub-task {net.name!r}: object {same[0]} is in the same state at its "
                         f"start and its goal (every object of a sub-task must change)",
                         source=str(path))
    return SubTask(net.name, path, hier, initial, goal)


def load_subtasks(paths: Sequence[str | os.PathLike[str]]) -> list[SubTask]:
    """The sub-tasks in ``paths``: net files, or directories whose ``*.yaml`` nets are
    taken in name order. InputError for a missing path, an empty directory or two sub-tasks
    of one name."""
    files: list[Path] = []
    for given in paths:
        p = Path(given)
        if p.is_dir():
            found = sorted(p.glob("*.yaml"))
            if not found:
                raise InputError("no sub-task nets (*.yaml) in this directory", source=str(p))
            files += found
        elif p.is_file():
            files.append(p)
        else:
            raise InputError("sub-task net not found", source=str(p))
    subtasks = [_load_one(f) for f in files]
    names: dict[str, Path] = {}
    for s in subtasks:
        if s.name in names:
            raise InputError(f"two sub-tasks are named {s.name!r} ({names[s.name]} and "
                             f"{s.path})", source=str(s.path))
        names[s.name] = s.path
    return subtasks


def moved_only(net: Net) -> Net:
    """``net`` without the objects none of its transitions touches (each one place, marked
    alike at the start and the goal): a net learned in a bigger scene made a sub-task
    (``learn --moved-only``), whose interface is then the objects it handles."""
    touched = {p for t in net.transitions for p in (*net.preset(t.id), *net.postset(t.id))}
    keep = [p.id for p in net.places if p.id in touched]
    data = net_to_data(net)
    data["places"] = {pid: data["places"][pid] for pid in keep}
    data["markings"] = {name: {p: n for p, n in net.marking_dict(vec).items() if p in touched}
                        for name, vec in net.markings.items()}
    return data_to_net(data)


# ----- recognising ----------------------------------------------------------------------
@dataclass(frozen=True)
class Span:
    """Steps ``start`` to ``end`` (exclusive) of a demonstration are a run of ``subtask``,
    firing its transitions ``fired`` in order."""

    subtask: SubTask
    start: int
    end: int
    fired: tuple[str, ...]


def _states(net: Net, pids: Any) -> set[ObjectState]:
    return {net.place(p).state for p in pids}


def _fires(net: Net, marking: set[str], step: LearnedStep) -> str | None:
    """The transition of ``net`` enabled in ``marking`` that does what ``step`` did (its
    action's object, the states before and after), or None."""
    before, after = set(step.before.values()), set(step.after.values())
    for t in net.transitions:
        pre, post = net.preset(t.id), net.postset(t.id)
        if not set(pre) <= marking or _states(net, pre) != before or \
                _states(net, post) != after:
            continue
        if t.action is not None and t.action.object != step.action.object:
            continue
        return t.id
    return None


def _match(sub: SubTask, rests: Sequence[Mapping[str, ObjectState]],
           steps: Sequence[LearnedStep], i: int) -> Span | None:
    """The span of ``sub`` that starts at step ``i``, or None."""
    start_rest = rests[steps[i].rest - 1]
    if any(start_rest.get(o) != st for o, st in sub.initial.items()):
        return None
    net = sub.hier.net
    marking = set(net.marking_dict(net.initial))
    goal = set(net.marking_dict(net.goal))
    fired: list[str] = []
    for j in range(i, len(steps)):
        step = steps[j]
        if not set(step.before) <= sub.objects:
            return None
        tid = _fires(net, marking, step)
        if tid is None:
            return None
        marking = (marking - set(net.preset(tid))) | set(net.postset(tid))
        fired.append(tid)
        if marking == goal:
            return Span(sub, i, j + 1, tuple(fired))
    return None


def find_spans(rests: Sequence[Mapping[str, ObjectState]], steps: Sequence[LearnedStep],
               subtasks: Sequence[SubTask]) -> list[Span]:
    """The recognised spans of one demonstration, left to right, not overlapping; where
    several sub-tasks start at one step, the longest span wins (then the first given)."""
    spans: list[Span] = []
    i = 0
    while i < len(steps):
        found = [s for s in (_match(sub, rests, steps, i) for sub in subtasks) if s]
        if found:
            best = max(found, key=lambda s: s.end)
            spans.append(best)
            i = best.end
        else:
            i += 1
    return spans


# ----- learning around the spans --------------------------------------------------------
@dataclass
class _Top:
    """The top net's places and transitions in order of first appearance (as
    :func:`petrictl.learn.induction.induce` numbers them), with the sub-task transitions."""

    places: dict[ObjectState, str] = field(default_factory=dict)
    transitions: dict[tuple, str] = field(default_factory=dict)
    steps: dict[str, LearnedStep] = field(default_factory=dict)
    subs: dict[str, SubTask] = field(default_factory=dict)

    def place(self, state: ObjectState) -> str:
        return self.places.setdefault(state, f"p{len(self.places) + 1}")

    def _pre_post(self, before: Mapping[str, ObjectState],
                  after: Mapping[str, ObjectState]) -> tuple[tuple, tuple]:
        return (tuple(sorted(self.place(s) for s in before.values())),
                tuple(sorted(self.place(s) for s in after.values())))

    def step(self, step: LearnedStep) -> None:
        key = (step.action, *self._pre_post(step.before, step.after))
        if key not in self.transitions:
            tid = f"t{1 + sum(1 for k in self.transitions if k[0] != 'sub')}"
            self.transitions[key] = tid
            self.steps[tid] = step

    def span(self, sub: SubTask, after: Mapping[str, ObjectState]) -> str:
        key = ("sub", sub.name, *self._pre_post(sub.initial, after))
        if key not in self.transitions:
            taken = set(self.transitions.values())
            tid, n = sub.name, 2
            while tid in taken:
                tid, n = f"{sub.name}_{n}", n + 1
            self.transitions[key] = tid
            self.subs[tid] = sub
        return self.transitions[key]


def _interior(rests_count: int, steps: Sequence[LearnedStep], spans: Sequence[Span]) -> set[int]:
    """The indices of the rests strictly inside a span (their states stay in the sub-net)."""
    inside: set[int] = set()
    for s in spans:
        inside |= set(range(steps[s.start].rest, steps[s.end - 1].rest))
    return inside & set(range(rests_count))


def _learn_one(top: _Top, rests: list[dict[str, ObjectState]], steps: list[LearnedStep],
               spans: Sequence[Span], objects: Sequence[str]) -> None:
    """Add one demonstration to ``top``: its rests' places (those inside a span left out),
    its plain steps, and one sub-task transition per span."""
    inside = _interior(len(rests), steps, spans)
    for k, rest in enumerate(rests):
        if k not in inside:
            for o in rest_order(objects, steps, k):
                top.place(rest[o])
    by_start = {s.start: s for s in spans}
    i = 0
    while i < len(steps):
        span = by_start.get(i)
        if span is None:
            top.step(steps[i])
            i += 1
            continue
        after = rests[steps[span.end - 1].rest]
        top.span(span.subtask, {o: after[o] for o in span.subtask.objects})
        i = span.end


def _refinement(net: Net, tid: str, sub: SubTask, base: Path) -> Refinement:
    """The refinement of top transition ``tid`` by ``sub``: its entry and exit places bound
    to the top places of equal state, the file named relative to ``base``."""
    sn = sub.hier.net
    by_state = {p.state: p.id for p in net.places}
    entry = {p: by_state[sn.place(p).state] for p in sn.marking_dict(sn.initial)}
    exit_ = {p: by_state[sn.place(p).state] for p in sn.marking_dict(sn.goal)}
    ref = os.path.relpath(sub.path.resolve(), base.resolve())
    return Refinement(tid, sub.hier, entry, exit_, Path(ref).as_posix())


def _build(top: _Top, name: str, first: tuple[Mapping[str, ObjectState], ...]) -> Net:
    """The top net from ``top``; ``first`` the first demonstration's first and last rest."""
    b = NetBuilder(name)
    for state, pid in top.places.items():
        b.add_place(pid, name=state.describe(), state=state)
    for key, tid in top.transitions.items():
        if key[0] == "sub":
            b.add_transition(tid, name=f"sub-task {key[1]}")
        else:
            step = top.steps[tid]
            b.add_transition(tid, name=key[0].describe(), kind="action", action=key[0],
                             motion=step.motion)
        for p in key[-2]:
            b.add_arc(p, tid)
        for p in key[-1]:
            b.add_arc(tid, p)
    b.set_marking("initial", {top.place(s): 1 for s in first[0].values()})
    b.set_marking("goal", {top.place(s): 1 for s in first[1].values()})
    return b.build()


@dataclass(frozen=True)
class Learned:
    """What :func:`induce_with_subtasks` learned: the hierarchy and, per demonstration,
    the spans it recognised."""

    hier: HierNet
    spans: list[list[Span]]


def induce_with_subtasks(perceptions: Sequence[Any], objects: Sequence[str],
                         subtasks: Sequence[SubTask], *, name: str, out_dir: str | Path,
                         sources: Sequence[str | None] | None = None) -> Learned:
    """Learn a net from perception results around the recognised sub-tasks.

    Each demonstration's steps are searched for sub-task spans (:func:`find_spans`); a span
    becomes one transition named after its sub-task and refined by it (the file named
    relative to ``out_dir``, where the net will be written); the other steps are learned as
    :func:`petrictl.learn.induction.induce` learns them. The first demonstration's first and
    last rests are the initial and goal markings.
    """
    if not perceptions:
        raise InputError("no demonstrations to learn from")
    labels = list(sources) if sources is not None else [None] * len(perceptions)
    top = _Top()
    all_spans: list[list[Span]] = []
    first: tuple[Mapping[str, ObjectState], ...] = ()
    for perception, label in zip(perceptions, labels, strict=True):
        rests, steps = rest_steps(perception, objects, source=label)
        if not steps:
            raise InputError("no action found: every rest shows the same states",
                             source=label)
        spans = find_spans(rests, steps, subtasks)
        _learn_one(top, rests, steps, spans, objects)
        all_spans.append(spans)
        first = first or (rests[0], rests[-1])
    net = _build(top, name, first)
    refinements = {tid: _refinement(net, tid, sub, Path(out_dir))
                   for tid, sub in top.subs.items()}
    return Learned(HierNet(net, refinements), all_spans)


# ----- a transition inside a sub-task ---------------------------------------------------
def subtask_of(hier: HierNet, base: Path, tid: str) -> tuple[Path, str, list[str]] | None:
    """Where transition ``tid`` of the flattened net lives when it is inside a sub-task
    given by file: (the deepest such sub-task file, the transition's id in it, the chain of
    refined transitions above it), or None when ``tid`` is a transition of the top net or
    not a plain transition of that file's own level (an inline sub-net's)."""
    parts = tid.split(SEP)
    found: tuple[Path, str, list[str]] | None = None
    h, here = hier, base
    for k in range(len(parts) - 1):
        r = h.refinements.get(parts[k])
        if r is None:
            break
        if r.ref is not None:
            here = here / r.ref
            found = (here, SEP.join(parts[k + 1:]), parts[:k + 1])
            here = here.parent
        h = r.sub
    if found is None or found[1] not in read_hier(found[0]).net.transition_ids:
        return None
    return found


def learn_with_subtasks(recordings: Sequence[str | os.PathLike[str]], scene: Scene,
                        subtasks: Sequence[SubTask], *, out_dir: str | Path,
                        source: str = "video", name: str | None = None,
                        topics: Mapping[str, str] | None = None,
                        progress: Callable[[str], None] | None = None) -> Learned:
    """Learn from recordings (as :func:`petrictl.learn.induction.learn_net` reads them)
    around the known ``subtasks`` (:func:`induce_with_subtasks`)."""
    perceptions, sources = perceive_recordings(recordings, scene, source=source, topics=topics,
                                               progress=progress)
    return induce_with_subtasks(perceptions, list(scene.object_names), subtasks,
                                name=name or scene.name, out_dir=out_dir, sources=sources)


# ----- a lesson learned inside a sub-task -----------------------------------------------
def _flat_ids(hier: HierNet, chain: Sequence[str]) -> dict[str, str]:
    """Place id of the level net at the end of ``chain`` -> its id in the flattened net
    (a private place prefixed by the chain, an interface place fused with its parent's)."""
    levels = [hier]
    for tid in chain:
        levels.append(levels[-1].refinements[tid].sub)

    def up(k: int, pid: str) -> str:  # place pid of levels[k] in the flattened top net
        if k == 0:
            return pid
        r = levels[k - 1].refinements[chain[k - 1]]
        bound = {**r.entry, **r.exit}
        if pid in bound:
            return up(k - 1, bound[pid])
        return up(k - 1, f"{chain[k - 1]}{SEP}{pid}")

    return {p.id: up(len(chain), p.id) for p in levels[-1].net.places}


def _fresh(wanted: str, taken: set[str]) -> str:
    out, n = wanted, 2
    while out in taken:
        out, n = f"{wanted}_{n}", n + 1
    taken.add(out)
    return out


def project_lesson(hier: HierNet, base: Path, ext: Any) -> tuple[Path, Any] | None:
    """A lesson learned on the flattened net (a :class:`petrictl.learn.recovery.Extension`
    whose failed action is inside a sub-task given by file) as a lesson of that sub-task's
    own net: (the sub-task file, the extension of its net), or None when the failed action
    is not inside one, the sub-task file is itself hierarchical, or the lesson touches a
    place outside the sub-task (an object it does not handle)."""
    where = None if ext.failed is None else subtask_of(hier, base, ext.failed)
    if where is None:
        return None
    path, local, chain = where
    sub = read_hier(path)
    if sub.refinements:
        return None
    to_flat = _flat_ids(hier, chain)
    back = {f: s for s, f in to_flat.items()}
    taken = set(sub.net.place_ids)
    for p in ext.added_places:
        back[p] = _fresh(p, taken)
    tback: dict[str, str] = {}
    ttaken = set(sub.net.transition_ids)
    for t in ext.added_transitions:
        tback[t] = _fresh(t, ttaken)
    for t in ext.added_transitions:
        if any(p not in back for p in (*ext.net.preset(t), *ext.net.postset(t))):
            return None
    b = sub.net.to_builder()
    for p in ext.added_places:
        q = ext.net.place(p)
        b.add_place(back[p], name=q.name, state=q.state)
    prefix = SEP.join(chain) + SEP
    for t in ext.added_transitions:
        tr = ext.net.transition(t)
        of = tr.outcome_of
        of = of[len(prefix):] if of and of.startswith(prefix) else of
        name = None if tr.name is None else tr.name.replace(ext.failed, local)
        b.add_transition(tback[t], name=name, kind=tr.kind, action=tr.action, outcome_of=of,
                         cost=tr.cost, motion=tr.motion_model)
        for p, w in ext.net.preset(t).items():
            b.add_arc(back[p], tback[t], w)
        for p, w in ext.net.postset(t).items():
            b.add_arc(tback[t], back[p], w)

    def mark(m: Mapping[str, int]) -> dict[str, int]:
        return {back[p]: n for p, n in m.items() if p in back}

    def tid(t: str | None) -> str | None:
        return None if t is None else tback.get(t, t[len(prefix):] if t.startswith(prefix)
                                               else t)

    for key, vec in ext.net.markings.items():
        m = mark(ext.net.marking_dict(vec))
        if key not in ext.base.markings and m:  # an error marking: its sub-task part
            for old in (ext.outcome, ext.disturbance):
                if old and key.endswith(old):
                    key = key[: -len(old)] + str(tid(old))
            b.set_marking(key, m)
    lesson = replace(ext, net=b.build(source=str(path)), base=sub.net, failed=local,
                     added_places=[back[p] for p in ext.added_places],
                     added_transitions=[tback[t] for t in ext.added_transitions],
                     outcome=tid(ext.outcome), disturbance=tid(ext.disturbance),
                     recovery=[tid(t) for t in ext.recovery],
                     reused=[tid(t) for t in ext.reused],
                     error_marking=mark(ext.error_marking),
                     final_marking=mark(ext.final_marking),
                     expected_marking=mark(ext.expected_marking), generalised={},
                     twin_transitions={})
    return path, lesson


def is_hierarchical(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is a YAML net with a refined transition."""
    p = Path(path)
    return p.suffix in (".yaml", ".yml") and p.is_file() and read_hier(p).hierarchical


def store_lesson(top: str | os.PathLike[str], ext: Any, *, force: bool = False,
                 dry_run: bool = False) -> tuple[Path, str, Any, Any] | None:
    """Store a lesson learned on the flattened net of the hierarchy ``top`` in the file of
    the sub-task its failed action belongs to (:func:`project_lesson`), checked against
    that sub-task's net and committed in its history (:func:`petrictl.learn.recovery.
    apply_extension`, atomic; ``petrictl undo SUBTASK`` takes it back): every task that
    uses the sub-task then knows it. Returns (the file, the refined transition's path in
    ``top``, the lesson as the sub-task's, the apply result), or None when the lesson is
    not inside a sub-task file."""
    if not is_hierarchical(top):
        return None
    hier = read_hier(top)
    projected = project_lesson(hier, Path(top).parent, ext)
    if projected is None:
        return None
    path, lesson = projected
    level = ext.failed[: len(ext.failed) - len(lesson.failed) - len(SEP)]
    return path, level, lesson, apply_extension(path, lesson, force=force, dry_run=dry_run)
