"""Running a hierarchical net by level: which sub-task a transition belongs to, and where
a lesson learned while a sub-task runs is kept.

The loop runs the flattened net (every refined transition replaced by its sub-net, the
sub-net's transitions named ``tower.t3``: :mod:`petrictl.io.hier`); flattening on entry is
what "expanding a sub-task when it is entered" comes to, since a sub-task's transitions are
enabled only once its entry places are marked. This module gives the level back:
:func:`level_of` names the sub-task of a flattened transition (for the run's words and
log), and :func:`save_by_level` stores each lesson whose failed action is inside a sub-task
in that sub-task's own file (:func:`petrictl.learn.subtask.store_lesson`), so every task
that uses the sub-task knows it; the top file written by ``run --save`` stays
hierarchical, its references rebased to where it is written.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from petrictl.io.hier import SEP, read_hier, write_hier
from petrictl.learn.recovery import apply_extension
from petrictl.learn.subtask import is_hierarchical, store_lesson

__all__ = ["level_of", "save_by_level"]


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
