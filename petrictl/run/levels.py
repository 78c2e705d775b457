"""Running a hierarchical net by level: planning over the top net and into a sub-task when
it is entered, recovering an error inside the sub-task first, naming the level of every
step, and keeping a lesson learned inside a sub-task in the sub-task's own file.

The loop acts on the flattened net (every refined transition replaced by its sub-net, the
sub-net's transitions named ``tower.t3``: :mod:`petrictl.io.hier`), but it plans by level
through a :class:`LevelPlanner`:

* **over the top net**: the plan of the top level fires each refined transition as one
  step (a *placeholder*, ``tower``), from the seam states it starts in to those it ends in;
* **a sub-task is expanded when it is entered**: when the next step of the plan is a
  placeholder, the sub-task's own net is planned from the marking seen then to its exit
  (its goal), its own refined transitions again as placeholders;
* **an error inside a sub-task is recovered inside it first**: the replan after an error
  starts at the level of the last action (``tower.t2`` is in ``tower``), plans over that
  sub-task's transitions alone to its exit, and then goes on at the level above from the
  marking the sub-task ends in. Only when the sub-task has no plan of its own (its
  objects are in a state its transitions cannot leave) is the error recovered at the level
  above, over the flattened net of that level (and so on up to the whole task).

Each level's plan is an ordinary plan (:func:`petrictl.run.loop.default_planner`) over a
net of all the flattened net's places and that level's transitions, so the objects of the
other sub-tasks stay where they are while it runs. A lesson learned during the run joins
the level of the action it failed after when it touches only that level's places (and the
places it adds); otherwise the top level. :func:`level_of` names the sub-task of a
flattened transition, and :func:`save_by_level` stores each lesson whose failed action is
inside a sub-task in that sub-task's file (:func:`petrictl.learn.subtask.store_lesson`),
so every task that uses the sub-task knows it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError, NoPath
from petrictl.io import read_hier_net
from petrictl.io.hier import SEP, HierNet, read_hier, write_hier
from petrictl.learn.recovery import apply_extension
from petrictl.learn.subtask import is_hierarchical, store_lesson
from petrictl.net import Net, NetBuilder

__all__ = ["TOP", "LevelPlan", "LevelPlanner", "level_of", "level_planner", "level_text",
           "levels_in", "save_by_level", "sub_task_net"]

#: The top level's name in a run log's ``level`` keys (a sub-task's is its path, ``tower``).
TOP = ""

#: Plans from a marking to (a marking covering) a target: (path, explored); NoPath if none.
Planner = Callable[[Net, np.ndarray, np.ndarray], tuple[list[str], int]]


def level_of(tid: str | None, sub_tasks: Sequence[str] = ()) -> str | None:
    """The sub-task path of flattened transition ``tid`` (``tower`` for ``tower.t3``,
    ``tower.move`` for ``tower.move.grasp``), or None at the top level. With
    ``sub_tasks`` (the refined transitions' paths) only those prefixes count, so an id
    with a dot of its own is not taken for a level."""
    if not tid or SEP not in tid:
        return None
    level = tid.rsplit(SEP, 1)[0]
    if sub_tasks and level not in sub_tasks:
        return None
    return level


def level_text(level: str | None) -> str:
    """``in sub-task tower`` or ``at the top level`` (a run log's ``level`` in words)."""
    return "at the top level" if not level else f"in sub-task {level}"


@dataclass(frozen=True)
class _Level:
    """One level of the hierarchy in the flattened net's ids: its own transitions (plain
    ones by flattened id, refined ones as placeholders with their seam arcs) and its exit
    places (its goal; none for the top level, whose goal is the run's)."""

    path: str
    plain: tuple[str, ...]
    placeholders: dict[str, tuple[dict[str, int], dict[str, int]]]
    exit: dict[str, int]


@dataclass(frozen=True)
class LevelPlan:
    """A plan by level: ``path`` (flattened ids and placeholders of sub-tasks not entered
    yet), its ``segments`` (``(level, path)`` in order: the sub-task recovered in first,
    then the levels above), the levels that had no plan of their own (``tried``, the
    error then recovered above them), and the markings explored."""

    path: list[str]
    segments: list[tuple[str, list[str]]]
    tried: list[str]
    explored: int

    @property
    def level(self) -> str:
        """The level the plan starts at (where the recovery happens)."""
        return self.segments[0][0] if self.segments else TOP

    def segments_data(self) -> list[dict[str, Any]]:
        """The segments as a run log writes them: ``[{level, path}]``."""
        return [{"level": lv, "path": list(p)} for lv, p in self.segments]


def _levels(h: HierNet) -> dict[str, _Level]:
    """Every level of ``h`` by path (:data:`TOP` for the top), in flattened ids."""
    out: dict[str, _Level] = {}

    def walk(node: HierNet, path: str, pmap: Mapping[str, str], exits: dict[str, int]) -> None:
        net, prefix = node.net, f"{path}{SEP}" if path else ""
        plain, holders = [], {}
        for t in net.transitions:
            tid = prefix + t.id
            if t.id not in node.refinements:
                plain.append(tid)
                continue
            holders[tid] = ({pmap[p]: w for p, w in net.preset(t.id).items()},
                            {pmap[p]: w for p, w in net.postset(t.id).items()})
        out[path] = _Level(path, tuple(plain), holders, exits)
        for tid, r in node.refinements.items():
            sub, child = r.sub.net, prefix + tid
            bound = {**r.entry, **r.exit}
            cmap = {p.id: pmap[bound[p.id]] if p.id in bound else f"{child}{SEP}{p.id}"
                    for p in sub.places}
            goal = sub.marking_dict(sub.goal) if sub.goal is not None else {}
            walk(r.sub, child, cmap, {cmap[p]: n for p, n in goal.items()})

    walk(h, TOP, {p.id: p.id for p in h.net.places}, {})
    return out


class LevelPlanner:
    """Plans a run of hierarchical ``h`` by level (see the module's docstring); the loop
    calls :meth:`plan` to replan, :meth:`expand` when a placeholder is next, and
    :meth:`level` to name the level of a transition in its events."""

    def __init__(self, h: HierNet, planner: Planner, flat: Net | None = None):
        self.levels = _levels(h)
        self.planner = planner
        flat = h.flat() if flat is None else flat  # (the run's net: flattening costs)
        self._of: dict[str, str] = {}
        for lv in self.levels.values():
            self._of.update(dict.fromkeys(lv.plain, lv.path))
        self._places = {path: self._places_below(flat, path) for path in self.levels}
        self._nets: dict[tuple[str, bool], tuple[Net, Net]] = {}

    # ----- what belongs where -----------------------------------------------------------
    @property
    def placeholders(self) -> set[str]:
        """The placeholder ids (the refined transitions' paths)."""
        return {p for p in self.levels if p != TOP}

    def level(self, tid: str | None) -> str:
        """The level of transition (or placeholder) ``tid``: a sub-task path, or TOP."""
        if tid is None:
            return TOP
        if tid in self.levels:  # a placeholder is a step of its parent level
            return self._parent(tid)
        return self._of.get(tid, TOP)

    @staticmethod
    def _parent(path: str) -> str:
        return path.rsplit(SEP, 1)[0] if SEP in path else TOP

    def _below(self, path: str, level: str) -> bool:
        """True when ``level`` is ``path`` or inside it."""
        return path == TOP or level == path or level.startswith(path + SEP)

    def _places_below(self, net: Net, path: str) -> set[str]:
        """The places the transitions at or below ``path`` touch."""
        out: set[str] = set()
        for tid in net.transition_ids:
            if self._below(path, self._of.get(tid, TOP)):
                out |= set(net.preset(tid)) | set(net.postset(tid))
        return out

    def _classify(self, net: Net, within: str) -> None:
        """Give each transition learned during the run a level: ``within`` (the level of
        the action it failed after) when it touches only that level's places and places
        the lesson added, else the top level."""
        for t in net.transitions:
            if t.id in self._of:
                continue
            touched = set(net.preset(t.id)) | set(net.postset(t.id))
            mine = self._places.get(within, set())
            old = touched & self._places[TOP]  # the places known before the lesson
            level = within if within != TOP and old <= mine else TOP
            self._of[t.id] = level
            for path in self.levels:
                if self._below(path, level):
                    self._places[path] |= touched

    # ----- the nets planned over --------------------------------------------------------
    def _net(self, net: Net, path: str, lazy: bool) -> Net:
        """The net a level is planned over: every place of ``net``; the level's own
        transitions with its sub-tasks as placeholders (``lazy``), or every transition
        at or below it (the level flattened)."""
        kept = self._nets.get((path, lazy))
        if kept is None or kept[0] is not net:  # the run's net grows with each lesson
            kept = (net, self._build(net, path, lazy))
            self._nets[(path, lazy)] = kept
        return kept[1]

    def _build(self, net: Net, path: str, lazy: bool) -> Net:
        b: NetBuilder = net.places_builder()
        lv = self.levels[path]
        for t in net.transitions:
            level = self._of.get(t.id, TOP)
            if (level == path) if lazy else self._below(path, level):
                _copy(b, net, t.id)
        if lazy:
            for tid, (pre, post) in lv.placeholders.items():
                b.add_transition(tid, name=f"sub-task {tid}")
                for p, w in pre.items():
                    b.add_arc(p, tid, w)
                for p, w in post.items():
                    b.add_arc(tid, p, w)
        return b.build()

    def _target(self, net: Net, path: str, goal: np.ndarray) -> np.ndarray:
        return goal if path == TOP else net.vector(self.levels[path].exit)

    # ----- planning ---------------------------------------------------------------------
    def _try(self, net: Net, m: np.ndarray, path: str, target: np.ndarray,
             lazy: bool) -> tuple[list[str], int, Net] | None:
        """A plan at level ``path`` (lazily first when ``lazy``, then the level flattened),
        or None when the level has none."""
        for as_lazy in ((True, False) if lazy else (False,)):
            lnet = self._net(net, path, as_lazy)
            try:
                steps, explored = self.planner(lnet, m, target)
            except NoPath:
                continue
            return list(steps), explored, lnet
        return None

    def plan(self, net: Net, m: np.ndarray, goal: np.ndarray,
             within: str | None = None) -> LevelPlan:
        """The plan from ``m`` to ``goal`` by level, starting at level ``within`` (the
        level of the last action; None: the top): finish that sub-task inside it, then
        each level above it from where the one below ends. A level without a plan of its
        own is left to the level above, which plans over its flattened net. NoPath when
        even the top level has none."""
        start = within if within in self.levels else TOP
        self._classify(net, start)
        chain = [start]
        while chain[-1] != TOP:
            chain.append(self._parent(chain[-1]))
        segments: list[tuple[str, list[str]]] = []
        tried: list[str] = []
        explored = 0
        for path in chain:
            target = self._target(net, path, goal)
            if bool(np.all(m >= target)):
                continue
            found = self._try(net, m, path, target, lazy=not tried)
            if found is None:
                tried.append(path)
                continue
            steps, n, lnet = found
            explored += n
            segments.append((path, steps))
            for tid in steps:
                m = lnet.fire(m, tid)
        if tried and tried[-1] == TOP:
            raise NoPath(f"no plan to the goal (none inside {', '.join(tried[:-1])} either)"
                         if len(tried) > 1 else "no plan to the goal")
        return LevelPlan([t for _, s in segments for t in s], segments, tried, explored)

    def expand(self, net: Net, m: np.ndarray, placeholder: str) -> LevelPlan | None:
        """The sub-task ``placeholder`` entered from ``m``: its own plan to its exit (its
        sub-tasks as placeholders again), or None when it has none from ``m``."""
        self._classify(net, placeholder)
        target = self._target(net, placeholder, np.zeros(net.n_places, dtype=np.int64))
        found = self._try(net, m, placeholder, target, lazy=True)
        if found is None:
            return None
        steps, explored, _ = found
        return LevelPlan(steps, [(placeholder, steps)], [], explored)


def _copy(b: NetBuilder, net: Net, tid: str) -> None:
    """Transition ``tid`` of ``net`` with its arcs into ``b`` (the places are there)."""
    t = net.transition(tid)
    b.add_transition(t.id, name=t.name, kind=t.kind, action=t.action,
                     outcome_of=t.outcome_of, cost=t.cost)
    for p, w in net.preset(tid).items():
        b.add_arc(p, tid, w)
    for p, w in net.postset(tid).items():
        b.add_arc(tid, p, w)


def levels_in(events: Sequence[Mapping[str, Any]]) -> list[str]:
    """The sub-tasks a run log names (its events' ``level`` keys, with the levels above
    them), in the order they first come."""
    out: list[str] = []
    for e in events:
        level = e.get("level")
        parts = level.split(SEP) if isinstance(level, str) and level else []
        for k in range(1, len(parts) + 1):
            path = SEP.join(parts[:k])
            if path not in out:
                out.append(path)
    return out


def sub_task_net(flat: Net, path: str) -> Net:
    """The part of flattened net ``flat`` that is sub-task ``path``: the transitions whose
    ids are inside it (``tower.t1``, ``tower.move.grasp``) and the places they touch, in
    the flattened ids (so a run's markings and fired transitions show on it as they are)."""
    mine = [t.id for t in flat.transitions if t.id.startswith(path + SEP)]
    places = {p for t in mine for p in (*flat.preset(t), *flat.postset(t))}
    b = NetBuilder(f"{flat.name}: sub-task {path}")
    for p in flat.places:
        if p.id in places:
            b.add_place(p.id, name=p.name, state=p.state)
    for tid in mine:
        _copy(b, flat, tid)
    for name in ("initial", "goal"):
        if name in flat.markings:
            b.set_marking(name, {p: n for p, n in flat.marking_dict(flat.markings[name]).items()
                                 if p in places})
    return b.build()


def level_planner(net_file: str | os.PathLike[str] | None, flat: Net,
                  planner: Planner) -> LevelPlanner | None:
    """The level planner of a run of ``net_file`` when it is hierarchical and ``flat`` is
    its flattened net (the run's net); None otherwise (the run plans flat)."""
    if net_file is None or not Path(net_file).is_file():
        return None
    try:
        h = read_hier_net(net_file)
    except InputError:  # a format without a hierarchy (the run reads it flat)
        return None
    if not h.hierarchical or set(h.flat().transition_ids) != set(flat.transition_ids):
        return None
    return LevelPlanner(h, planner, flat)


def _rebased_top(net_file: str | os.PathLike[str], out: str | os.PathLike[str]) -> None:
    """Write the hierarchy of ``net_file`` to ``out``, its sub-task references made
    relative to ``out``'s directory (the sub-task files stay where they are)."""
    h = read_hier(net_file)
    here, there = Path(net_file).parent.resolve(), Path(out).parent.resolve()
    refs = {tid: replace(r, ref=Path(os.path.relpath(here / r.ref, there)).as_posix())
            for tid, r in h.refinements.items() if r.ref is not None}
    write_hier(replace(h, refinements={**h.refinements, **refs}), out)


def save_by_level(net_file: str, lessons: Sequence[Any], out: str | Path,
                  goal: Mapping[str, int] | None = None) -> tuple[list[str], bool]:
    """Store the run's lessons of a hierarchical ``net_file``: one inside a sub-task in the
    sub-task's file, one of the top level through
    :func:`petrictl.learn.recovery.apply_extension` into ``out`` (then the flattened net;
    the top level of a hierarchy has no lesson format of its own). Returns one line per
    lesson stored in a sub-task, and whether ``out`` was written. Not hierarchical: ([],
    False), nothing done."""
    if not is_hierarchical(net_file):
        return [], False
    lines: list[str] = []
    top: list[Any] = []
    for ext in lessons:
        stored = store_lesson(net_file, ext)
        if stored is None:
            top.append(ext)
            continue
        path, level, _lesson, done = stored
        if done.written:
            lines.append(f"in sub-task {level}: lesson stored in {path}")
    written = False
    for ext in top:
        options = None if goal is None else {"goal": ext.net.vector(goal)}
        done = apply_extension(out if written else net_file, ext, out=out,
                               check_options=options)
        written = written or done.written
    if not written:
        _rebased_top(net_file, out)
    return lines, True
