"""Captions and the person's hand, burned into the frames of a run's video.

A run's video (``petrictl run --record``, the demo's VI-B videos) is meant for people, so
each frame carries the run's latest event in words — the action under way, an error
detected, a new plan, the question asked, the lesson learned, the verdict — in a dark band
at the bottom, and the person's hand, while it holds a block, as a ring with a "hand" tag
(the simulated hand is invisible in the scene itself). Only run videos get these: the
recordings that are perceived and learned from stay plain camera frames.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = ["caption_for", "captioned", "overlay"]

_FONT_SCALE = 0.33
_LINE_PX = 11
_MAX_LINES = 3


def _action_text(action: Mapping[str, Any] | None) -> str:
    """``move red to CR on green`` from an action event's ``action``."""
    if not action:
        return ""
    text = f"{action.get('motion', 'move')} {action.get('object', '')}"
    if action.get("to"):
        text += f" to {action['to']}"
    if action.get("on"):
        text += f" on {' and '.join(action['on'])}"
    return text


def captioned(listener: Callable[[dict[str, Any]], None],
              world: Any) -> Callable[[dict[str, Any]], None]:
    """``listener`` that also hands each event to ``world.note`` (the video's captions),
    when the world has one (a fake world does not)."""
    note = getattr(world, "note", None)
    if note is None:
        return listener

    def both(event: dict[str, Any]) -> None:
        listener(event)
        note(event)

    return both


def caption_for(event: Mapping[str, Any]) -> str | None:
    """The caption an event sets (None: the event leaves the caption as it is)."""
    kind = event.get("event")
    if kind == "action":  # the world captions an action as it starts; a failure is news
        if event.get("ok", True):
            return None
        what = _action_text(event.get("action"))
        return f"robot: {event['transition']} {what} - failed: {event.get('reason')}"
    if kind == "perturbation":
        return f"person: {event['description']}"
    if kind == "error":
        after = event.get("after") or "the start"
        if event.get("kind") == "known":
            return (f"error detected after {after}: saw {event['observed']}, expected "
                    f"{event['expected']} (a known marking)")
        return f"unknown error after {after}: {event.get('description') or event['observed']}"
    if kind == "plan":
        path = " ".join(event["path"]) or "nothing to do"
        return f"replanning ({event['reason']}): {path}" if event["reason"] != "start" \
            else f"plan: {path}"
    return _lesson_caption(event)


def _lesson_caption(event: Mapping[str, Any]) -> str | None:
    kind = event.get("event")
    if kind == "ask":
        return f"asking: may I learn to correct it? - {event['answer']}"
    if kind == "teach":
        return "the person shows the correction (filmed)"
    if kind == "learned":
        verdict = "passes the recovery check" if event.get("sound") else "refused by the check"
        return f"lesson learned: recovery {event.get('recovery')}, {verdict}"
    if kind == "verdict":
        return f"verdict: {event['verdict']} - {event['reason']}"
    return None


def overlay(rgb: np.ndarray, caption: str | None,
            hand: tuple[float, float] | None = None) -> np.ndarray:
    """A copy of ``rgb`` (H x W x 3, RGB) with ``caption`` in a band at the bottom and a
    ring at pixel ``hand`` (u, v), when given and inside the frame."""
    import cv2

    img = np.ascontiguousarray(rgb).copy()
    h, w = img.shape[:2]
    if hand is not None and 0 <= hand[0] < w and 0 <= hand[1] < h:
        u, v = round(hand[0]), round(hand[1])
        cv2.circle(img, (u, v), 9, (255, 140, 0), 2, cv2.LINE_AA)
        cv2.putText(img, "hand", (u + 11, v - 6), cv2.FONT_HERSHEY_SIMPLEX, _FONT_SCALE,
                    (255, 140, 0), 1, cv2.LINE_AA)
    if caption:
        chars = max(20, int(w / (_FONT_SCALE * 20)))
        lines = textwrap.wrap(caption, chars)[:_MAX_LINES]
        top = h - _LINE_PX * len(lines) - 6
        img[top:] = (img[top:] * 0.25).astype(np.uint8)
        for k, line in enumerate(lines):
            cv2.putText(img, line, (4, top + 10 + k * _LINE_PX), cv2.FONT_HERSHEY_SIMPLEX,
                        _FONT_SCALE, (255, 255, 255), 1, cv2.LINE_AA)
    return img
