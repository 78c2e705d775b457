"""Loading recordings: a recording directory, a video file, or a trace file.

A recording directory (written by ``petrictl record``) holds ``video.mp4`` (the scene
camera), ``trace.jsonl`` (every object's pose per video frame) and ``meta.json``. Perception
reads the video (what a robot would see) or the trace (ground truth, for checking).

Every problem is an :class:`~petrictl.errors.InputError` (exit 2) that names the file and,
for the trace, the line: a missing path, an empty or truncated trace, a line that is not
JSON or lacks fields, a corrupt ``meta.json``, a video that cannot be opened or has no
frames.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.fsutil import read_bytes_capped

__all__ = ["Recording", "Trace", "iter_video", "open_recording", "read_trace", "recording_kind"]

#: Trace files larger than this are refused (512 MiB).
MAX_TRACE_BYTES = 512 * 1024 * 1024


@dataclass(frozen=True)
class Recording:
    """Where a recording's parts are: ``video`` and/or ``trace`` paths, and ``meta``."""

    path: str
    video: str | None
    trace: str | None
    meta: dict[str, Any] | None = None

    @property
    def fps(self) -> float | None:
        """The frame rate from the metadata, when there is metadata."""
        if self.meta and isinstance(self.meta.get("fps"), int | float) and self.meta["fps"] > 0:
            return float(self.meta["fps"])
        return None


@dataclass
class Trace:
    """A trace: per frame the time, each object's centre (N, 3) and quaternion (N, 4)
    (NaN where the object is missing from a line) and the hand position (or NaN)."""

    path: str
    frames: np.ndarray
    times: np.ndarray
    positions: dict[str, np.ndarray]
    quats: dict[str, np.ndarray]
    hand: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def fps(self) -> float | None:
        """The frame rate implied by the times (None with fewer than two frames)."""
        if len(self.times) < 2:
            return None
        dt = float(np.median(np.diff(self.times)))
        return 1.0 / dt if dt > 0 else None


#: File name endings of a recording given as one file (learning and perception alike).
TRACE_SUFFIXES = (".jsonl", ".ndjson", ".json")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".m4v", ".webm")


def recording_kind(path: str | os.PathLike[str]) -> str:
    """``"trace"`` or ``"video"`` for a recording file, by its name; InputError otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix in TRACE_SUFFIXES:
        return "trace"
    if suffix in VIDEO_SUFFIXES:
        return "video"
    raise InputError(f"cannot tell what kind of recording {suffix or 'this'} is (give a "
                     f"directory, a .mp4 video or a .jsonl trace)", source=str(path))


def open_recording(path: str | os.PathLike[str]) -> Recording:
    """Classify ``path``: a recording directory, a ``.jsonl`` trace, or a video file."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such recording (expected a directory from 'petrictl record', "
                         "a video file or a trace .jsonl)", source=str(path))
    if p.is_dir():
        video = p / "video.mp4"
        trace = p / "trace.jsonl"
        if not video.exists() and not trace.exists():
            raise InputError("not a recording directory: it has neither video.mp4 nor "
                             "trace.jsonl", source=str(path))
        meta = None
        meta_path = p / "meta.json"
        if meta_path.exists():
            try:
                meta = json.loads(read_bytes_capped(meta_path))
            except (ValueError, UnicodeDecodeError) as exc:
                raise InputError(f"corrupt metadata: {exc}", source=str(meta_path)) from None
            if not isinstance(meta, dict):
                raise InputError("corrupt metadata: expected a JSON object",
                                 source=str(meta_path))
        return Recording(str(p), str(video) if video.exists() else None,
                         str(trace) if trace.exists() else None, meta)
    if recording_kind(p) == "trace":
        return Recording(str(p), None, str(p))
    return Recording(str(p), str(p), None)


def _vec(value: Any, n: int, where: str, source: str, line: int) -> np.ndarray:
    try:
        arr = np.asarray(value, float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{where}: expected {n} finite numbers", source=source, line=line)
    return arr


def read_trace(path: str | os.PathLike[str]) -> Trace:
    """Read a ``trace.jsonl``: one JSON object per frame with ``frame``, ``t``,
    ``objects: {name: {pos, quat}}`` and ``hand``."""
    source = str(path)
    data = read_bytes_capped(path, MAX_TRACE_BYTES)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("not a text trace file (invalid UTF-8)", source=source) from None
    lines = text.splitlines()
    if not any(line.strip() for line in lines):
        raise InputError("empty trace (no frames)", source=source)
    truncated = not text.endswith("\n")
    rows: list[tuple[int, dict]] = []
    for k, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except ValueError as exc:
            last = k == len(lines) and truncated
            why = "truncated (the last line is incomplete)" if last else f"not JSON: {exc}"
            raise InputError(why, source=source, line=k) from None
        if not isinstance(row, dict) or not isinstance(row.get("objects"), dict):
            raise InputError("a trace line must be an object with 'objects'", source=source,
                             line=k)
        rows.append((k, row))
    names: list[str] = []
    for _, row in rows:
        for name in row["objects"]:
            if name not in names:
                names.append(str(name))
    n = len(rows)
    pos = {name: np.full((n, 3), np.nan) for name in names}
    quat = {name: np.full((n, 4), np.nan) for name in names}
    frames = np.zeros(n, int)
    times = np.zeros(n)
    hand = np.full((n, 3), np.nan)
    for i, (k, row) in enumerate(rows):
        try:
            frames[i] = int(row.get("frame", i))
            times[i] = float(row["t"])
        except (KeyError, TypeError, ValueError):
            raise InputError("a trace line needs 'frame' and a numeric time 't'",
                             source=source, line=k) from None
        for name, obj in row["objects"].items():
            if obj is None:
                continue
            if not isinstance(obj, dict):
                raise InputError(f"object {name}: expected {{pos, quat}}", source=source,
                                 line=k)
            pos[name][i] = _vec(obj.get("pos"), 3, f"object {name} pos", source, k)
            quat[name][i] = _vec(obj.get("quat", [0, 0, 0, 1]), 4, f"object {name} quat",
                                 source, k)
        if row.get("hand") is not None:
            hand[i] = _vec(row["hand"], 3, "hand", source, k)
    if n > 1 and np.any(np.diff(times) <= 0):
        bad = int(np.flatnonzero(np.diff(times) <= 0)[0]) + 1
        raise InputError("times must increase from line to line", source=source,
                         line=rows[bad][0])
    return Trace(source, frames, times, pos, quat, hand)


def iter_video(path: str | os.PathLike[str]) -> tuple[float, int, Iterator[np.ndarray]]:
    """Open a video: ``(fps, frame count as the container says, iterator of RGB frames)``.

    The iterator raises InputError when the video yields no frame at all (a file that
    opens but cannot be decoded).
    """
    from petrictl.scenario.video import VideoReader

    reader = VideoReader(path)

    def frames() -> Iterator[np.ndarray]:
        count = 0
        try:
            for frame in reader:
                count += 1
                yield frame
        finally:
            reader.close()
        if count == 0:
            raise InputError("the video has no frames that can be decoded", source=str(path))

    return reader.fps, reader.frame_count, frames()
