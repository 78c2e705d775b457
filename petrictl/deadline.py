"""Deadlines for loading nets, so ``--timeout`` holds while a big file is read.

A deadline is an absolute :func:`time.monotonic` value, or None for none. Readers call
:func:`check` between chunks of work (XML chunks, every few thousand nodes or arcs); past
the deadline it raises :class:`~petrictl.errors.BudgetExceeded` (exit 3) with one line
naming the file: ``the budget ran out while loading NET``.

>>> check(None, "net.pnml")  # no deadline: never raises
>>> after(None) is None
True
"""

from __future__ import annotations

import time

from petrictl.errors import BudgetExceeded

__all__ = ["after", "check", "left", "load_exceeded"]


def after(timeout: float | None) -> float | None:
    """The deadline ``timeout`` seconds from now (None for no timeout)."""
    return None if timeout is None else time.monotonic() + timeout


def left(deadline: float | None) -> float | None:
    """Seconds left before ``deadline`` (never negative; None for no deadline)."""
    return None if deadline is None else max(0.0, deadline - time.monotonic())


def load_exceeded(source: str | None) -> BudgetExceeded:
    """The error for a load cut short by its deadline (the caller raises it)."""
    return BudgetExceeded(f"the budget ran out while loading {source or 'the net'}")


def check(deadline: float | None, source: str | None) -> None:
    """Raise :func:`load_exceeded` when ``deadline`` has passed."""
    if deadline is not None and time.monotonic() >= deadline:
        raise load_exceeded(source)
