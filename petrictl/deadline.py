"""Deadlines for loading nets, so ``--timeout`` holds while a big file is read.

A deadline is an absolute :func:`time.monotonic` value, or None for none. Readers call
:func:`check` between chunks of work (XML chunks, every few thousand nodes or arcs); past
the deadline it raises :class:`~petrictl.errors.BudgetExceeded` (exit 3) with one line
naming the file: ``the budget ran out while loading NET``.

>>> check(None, "net.pnml")  # no deadline: never raises
>>> after(None) is None, after(0) is None, left(None, 0.0)
(True, True, 0.0)
"""

from __future__ import annotations

import time

from petrictl.errors import BudgetExceeded

__all__ = ["after", "after_start", "check", "left", "load_exceeded", "mark_start"]

#: When the command line began (set once by its entry point, :func:`mark_start`).
_START: list[float] = []


def mark_start() -> None:
    """Note that the command line starts now: :func:`after_start` counts from here, so
    the seconds spent importing a command's modules count against ``--timeout`` too."""
    if not _START:
        _START.append(time.monotonic())


def after_start(timeout: float | None) -> float | None:
    """:func:`after`, counted from the command line's start (:func:`mark_start`) when it
    was noted, else from now: a command's ``--timeout`` covers the whole process."""
    if not timeout:
        return None
    return (_START[0] if _START else time.monotonic()) + timeout


def after(timeout: float | None) -> float | None:
    """The deadline ``timeout`` seconds from now; None for no timeout, and for
    ``--timeout 0``, which asks the search to stop at once and report what it has (the
    net is read in full for that report)."""
    return time.monotonic() + timeout if timeout else None


def left(deadline: float | None, default: float | None = None) -> float | None:
    """Seconds left before ``deadline`` (never negative); ``default`` when there is none."""
    return default if deadline is None else max(0.0, deadline - time.monotonic())


def load_exceeded(source: str | None) -> BudgetExceeded:
    """The error for a load cut short by its deadline (the caller raises it)."""
    return BudgetExceeded(f"the budget ran out while loading {source or 'the net'}")


def check(deadline: float | None, source: str | None) -> None:
    """Raise :func:`load_exceeded` when ``deadline`` has passed."""
    if deadline is not None and time.monotonic() >= deadline:
        raise load_exceeded(source)
