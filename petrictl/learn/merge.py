"""Merging lessons: what several episodes learned, into one net, each merge checked.

A campaign's episodes each grow the round's net by what their teacher showed them.
:func:`merge_lesson` adds one episode's lesson to the net merged so far: the same lesson
learned twice (the same transitions by what they do, whatever their ids) gives one subnet,
a recovery that takes the states of one in the net but gives others is a conflict and kept
out, and every merge passes the recovery check against the net before it
(:func:`petrictl.analysis.soundness.recovery_check`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from petrictl.analysis.soundness import recovery_check
from petrictl.net import Net

__all__ = ["merge_lesson"]


def _signature(net: Net, tid: str) -> tuple[Any, ...]:
    """A transition by what it does, independent of ids: kind, action, the states it takes
    and gives (so the same lesson learned in two episodes has one signature)."""
    t = net.transition(tid)

    def states(arcs: Mapping[str, int]) -> tuple[Any, ...]:
        return tuple(sorted((json.dumps(net.place(p).state.to_dict(), sort_keys=True), w)
                            for p, w in arcs.items()))

    action = None if t.action is None else json.dumps(t.action.to_dict(), sort_keys=True)
    return (t.kind, action, t.outcome_of, states(net.preset(tid)), states(net.postset(tid)))


def _fresh(prefix: str, taken: set[str]) -> str:
    """The first id ``prefix``N not in ``taken`` (and reserves it)."""
    n = 1
    while f"{prefix}{n}" in taken:
        n += 1
    taken.add(f"{prefix}{n}")
    return f"{prefix}{n}"


def merge_lesson(current: Net, base: Net, lesson: Net) -> tuple[Net, str, str]:
    """Merge what ``lesson`` (an episode's final net, grown from ``base``) added into
    ``current``: ``(net, status, detail)`` with status ``merged``, ``duplicate`` (every
    transition is in ``current`` already), ``conflict`` (a learned recovery takes the
    same states as a recovery of ``current`` but gives others) or ``refused`` (the recovery check
    fails); the net is ``current`` unless merged."""

    new = [t.id for t in lesson.transitions if t.id not in base.transition_ids]
    have = {_signature(current, t.id): t.id for t in current.transitions}
    todo = [t for t in new if _signature(lesson, t) not in have]
    if not todo:
        return current, "duplicate", "the same lesson is in the net already"
    # two recoveries from the same states to different ones: which one to plan with?
    by_input = {s[3]: (tid, s[4]) for s, tid in have.items() if s[0] == "recovery"}
    for tid in todo:
        sig = _signature(lesson, tid)
        clash = by_input.get(sig[3]) if sig[0] == "recovery" else None
        if clash is not None and clash[1] != sig[4]:
            return current, "conflict", (f"{tid} takes the states of {clash[0]} but gives "
                                         f"others")
    merged = _graft(current, lesson, todo)
    goal = None if current.goal is None else merged.vector(current.marking_dict(current.goal))
    report = recovery_check(merged, current, goal=goal)
    if not report.sound:
        return current, "refused", "; ".join(f"{v.rule}: {v.message}"
                                             for v in report.violations)
    return merged, "merged", f"added {len(todo)} transition(s)"


def _graft(current: Net, lesson: Net, tids: Sequence[str]) -> Net:
    """``current`` with the lesson's transitions ``tids`` and the places they need (by
    state), under fresh ids."""
    b = current.to_builder()
    taken = set(current.place_ids) | set(current.transition_ids)
    by_state = {p.state: p.id for p in current.places if p.state is not None}
    ids: dict[str, str] = {}

    def place(pid: str) -> str:
        st = lesson.place(pid).state
        if st not in by_state:
            by_state[st] = _fresh("p", taken)
            b.add_place(by_state[st], name=lesson.place(pid).name, state=st)
        return by_state[st]

    for tid in tids:
        t = lesson.transition(tid)
        ids[tid] = _fresh("t", taken)
        b.add_transition(ids[tid], name=t.name, kind=t.kind, action=t.action,
                         outcome_of=ids.get(t.outcome_of, t.outcome_of), cost=t.cost,
                         motion=t.motion_model)
        for p, w in lesson.preset(tid).items():
            b.add_arc(place(p), ids[tid], w)
        for p, w in lesson.postset(tid).items():
            b.add_arc(ids[tid], place(p), w)
    return b.build()
