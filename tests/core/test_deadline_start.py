"""``--timeout`` counts from the command line's start: :func:`after_start` measures from
:func:`mark_start` once it was noted (the first note wins), from now before."""

from __future__ import annotations

import time

import pytest

from petrictl import deadline


def test_after_start_counts_from_the_mark(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(deadline, "_START", [])
    now = time.monotonic()
    d = deadline.after_start(10.0)
    assert d is not None and now + 10.0 <= d <= time.monotonic() + 10.0
    monkeypatch.setattr(deadline, "_START", [now - 4.0])
    deadline.mark_start()  # already noted: kept
    assert deadline.after_start(10.0) == pytest.approx(now + 6.0)
    assert deadline.after_start(None) is None and deadline.after_start(0) is None


def test_mark_start_notes_once(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(deadline, "_START", [])
    deadline.mark_start()
    first = deadline._START[0]
    deadline.mark_start()
    assert len(deadline._START) == 1 and deadline._START[0] == first
