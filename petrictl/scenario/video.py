"""Video files through OpenCV, with clear errors instead of silent empty results.

OpenCV's ``VideoWriter`` and ``VideoCapture`` fail quietly (a writer that is not opened
drops every frame; a capture of a missing file reads nothing). These wrappers check and
raise :class:`~petrictl.errors.InputError` (exit 2) naming the file. Frames are RGB
``HxWx3 uint8`` arrays on our side; the BGR order of OpenCV stays inside this module.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from types import TracebackType
from typing import Any

import numpy as np

from petrictl.errors import InputError

__all__ = ["FOURCC", "VideoReader", "VideoWriter", "read_frames"]

#: The codec of recordings (NOTES.md: mp4v in .mp4 reads back frame for frame).
FOURCC = "mp4v"
#: FFmpeg's log level inside OpenCV: quiet (AV_LOG_QUIET), so a corrupt file gives our one
#: line naming it and not FFmpeg's own ("moov atom not found") before it. A user who wants
#: FFmpeg's messages back sets OPENCV_FFMPEG_LOGLEVEL (e.g. 24, warnings) themselves.
_FFMPEG_LOGLEVEL = "-8"


def _cv2() -> Any:
    """Import OpenCV with FFmpeg's logging silenced.

    OpenCV reads ``OPENCV_FFMPEG_LOGLEVEL`` when its FFmpeg backend is first used, so it is
    set here, before any capture or writer is made; a value the user set is kept.
    """
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", _FFMPEG_LOGLEVEL)
    import cv2

    return cv2


class VideoWriter:
    """Write RGB frames of one size to an ``.mp4`` file (fourcc ``mp4v``)."""

    def __init__(self, path: str | os.PathLike[str], width: int, height: int, fps: float):
        cv2 = _cv2()

        self.path = str(path)
        self.size = (int(width), int(height))
        self.frames = 0
        self._cv2 = cv2
        self._writer = cv2.VideoWriter(self.path, cv2.VideoWriter_fourcc(*FOURCC), float(fps),
                                       self.size)
        if not self._writer.isOpened():
            raise InputError(f"cannot open a video writer ({FOURCC}, {width}x{height} at "
                             f"{fps} fps)", source=self.path)

    def write(self, rgb: np.ndarray) -> None:
        """Append one frame (``HxWx3 uint8`` RGB of the writer's size)."""
        if rgb.shape != (self.size[1], self.size[0], 3):
            raise ValueError(f"frame of shape {rgb.shape}, expected "
                             f"{(self.size[1], self.size[0], 3)}")
        self._writer.write(np.ascontiguousarray(rgb[:, :, ::-1]))
        self.frames += 1

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class VideoReader:
    """Read the RGB frames of a video file, refusing one that cannot be opened.

    ``fps``, ``width``, ``height`` and ``frame_count`` (as the container reports it) are
    available after opening; iterate for the frames.
    """

    def __init__(self, path: str | os.PathLike[str]):
        cv2 = _cv2()

        self.path = str(path)
        if not os.path.exists(self.path):
            raise InputError("no such video file", source=self.path)
        if os.path.isdir(self.path):
            raise InputError("is a directory, not a video file", source=self.path)
        self._cap = cv2.VideoCapture(self.path)
        if not self._cap.isOpened():
            self._cap.release()
            raise InputError("cannot open the video (not a video file, or an unknown codec)",
                             source=self.path)
        self.fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.frame_count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))

    def __iter__(self) -> Iterator[np.ndarray]:
        # bounded: a container that never reports the end is cut off at 10x its frame count
        limit = max(10 * self.frame_count, 100_000)
        for _ in range(limit):
            ok, bgr = self._cap.read()
            if not ok:
                return
            yield bgr[:, :, ::-1].copy()

    def close(self) -> None:
        """Release the file (idempotent)."""
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def __enter__(self) -> VideoReader:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def read_frames(path: str | os.PathLike[str]) -> list[np.ndarray]:
    """Every frame of a video as RGB arrays (an InputError when it cannot be read)."""
    with VideoReader(path) as reader:
        frames = list(reader)
    if not frames:
        raise InputError("the video has no frames that can be read", source=str(path))
    return frames
