"""See a run: a self-contained HTML viewer of run logs and campaigns, afterwards or live.

``petrictl report RUN.jsonl`` writes :func:`write_run_report`'s page: the net with the
marking of the selected event, the timeline (click, or step with the arrow keys), the
plan and the reachability tree at each replanning, each lesson's subnet and check, the
run's facts and its video in step with the timeline. ``petrictl report CAMPAIGN_DIR``
writes a campaign's page (:mod:`petrictl.report.campaign`); ``petrictl run --live``
serves the viewer while the run goes on (:mod:`petrictl.report.live`). docs/formats.md,
"Run reports", describes the pages and the campaign directory they read.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from petrictl.errors import InputError
from petrictl.fsutil import atomic_write
from petrictl.report.html import render_page, run_payload, video_source
from petrictl.report.model import RunView, load_run
from petrictl.scenario.video import VideoReader, _cv2

__all__ = ["VIDEO_MODES", "ReportResult", "find_video", "to_webm", "write_run_report",
           "write_view_report"]

#: How a report carries the run's video: inside the page, as a file beside it, or not.
VIDEO_MODES = ("embed", "link", "none")


@dataclass(frozen=True)
class ReportResult:
    """A written report: its path, size in bytes, the events shown, the video used."""

    path: str
    size: int
    events: int
    video: str | None


def find_video(view: RunView, log_path: str | os.PathLike[str]) -> Path | None:
    """The run's video: its ``--record`` option, as given or beside the log; None when
    the run was not filmed or the file is gone."""
    record = (view.events[0].get("options") or {}).get("record") if view.events else None
    if not record:
        return None
    for candidate in (Path(record), Path(log_path).parent / Path(record).name):
        if candidate.is_file():
            return candidate
    return None


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence file descriptor 2 for a moment: FFmpeg inside OpenCV writes a harmless
    "tag VP80 is not supported" line there when a WebM writer is opened."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def to_webm(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> Path:
    """Re-encode a run video (``mp4v``, which browsers do not play) as VP8 WebM, frame for
    frame at the same rate, so a page's ``<video>`` can play and seek it; reproducibly
    (the muxer's random track UID is fixed)."""
    cv2 = _cv2()
    tmp = Path(f"{dst}.part.webm")
    with VideoReader(src) as reader, _quiet_stderr():
        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"VP80"),
                                 reader.fps or 10.0, (reader.width, reader.height))
        if not writer.isOpened():
            raise InputError("cannot re-encode the video as WebM (VP8)", source=str(src))
        try:
            for rgb in reader:
                writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        finally:
            writer.release()
    atomic_write(dst, _fixed_track_uid(tmp.read_bytes()))
    tmp.unlink()
    return Path(dst)


#: WebM's TrackUID element (ID 0x73C5, an 8-byte value): FFmpeg draws it at random.
_TRACK_UID = b"\x73\xc5\x88"


def _fixed_track_uid(data: bytes) -> bytes:
    """The WebM file with its random track UID (and the tags' copy of it) set to 1, so the
    same video gives the same bytes and a report with it stays reproducible."""
    at = data.find(_TRACK_UID)
    if at < 0:
        return data
    uid = data[at + 3:at + 11]
    return data.replace(uid, (1).to_bytes(8, "big"))


def write_run_report(log: str | os.PathLike[str], out: str | os.PathLike[str], *,
                     net_file: str | os.PathLike[str] | None = None, video: str = "embed",
                     video_file: str | os.PathLike[str] | None = None) -> ReportResult:
    """Write the report of the run log ``log`` to ``out`` (atomically).

    ``video`` (:data:`VIDEO_MODES`): ``embed`` puts the run's video (re-encoded as WebM)
    inside the page, ``link`` writes it beside the page as ``OUT.webm``, ``none`` leaves it
    out. ``video_file`` names the video when the log's ``--record`` path does not find it.
    Raises FormatError (exit 2) for a file that is not a whole run log.
    """
    view = load_run(log, net_file=net_file)
    found = Path(video_file) if video_file is not None else find_video(view, log)
    return write_view_report(view, out, video=video, video_file=found,
                             title=f"petrictl run report: {Path(log).name}")


def write_view_report(view: RunView, out: str | os.PathLike[str], *, video: str = "embed",
                      video_file: str | os.PathLike[str] | None = None,
                      title: str = "petrictl run report") -> ReportResult:
    """Write the report of a run already read (``run --report``: the run's own events)."""
    if video not in VIDEO_MODES:
        raise InputError(f"video mode {video!r} is not one of {', '.join(VIDEO_MODES)}")
    src = None
    found = None if video_file is None else Path(video_file)
    if found is not None and not found.is_file():
        raise InputError("no such video file", source=str(found))
    if found is not None and video != "none":
        webm = to_webm(found, f"{out}.webm")
        src = video_source(webm, out, embed=video == "embed")
        if video == "embed":
            webm.unlink()
    text = render_page(run_payload(view, video=src), title)
    atomic_write(out, text)
    return ReportResult(str(out), len(text.encode("utf-8")), len(view.events),
                        None if found is None or video == "none" else str(found))
