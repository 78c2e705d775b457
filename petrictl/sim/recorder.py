"""Recording a demonstration: the person performs a script while the scene camera films.

``record(scene, script, out_dir)`` builds a world, performs the script's ``setup`` moves
unrecorded (objects put in place, then settled), then films the recorded ``moves``: a rest
of :data:`REST_SECONDS` first, then every move followed by its settling and another rest,
so the recording starts and ends at rest and every object is still for at least half a
second between motions. It writes, in ``out_dir``:

- ``video.mp4`` — the scene camera, one frame per ``1/fps`` s of simulated time (mp4v);
- ``trace.jsonl`` — one JSON object per video frame, same count and order:
  ``{"frame", "t", "objects": {name: {"pos", "quat"}}, "hand": [x, y, z] | null}``;
- ``meta.json`` — the scene, the script, the seed, frame counts and library versions.

Files are written under temporary names and renamed when complete, ``meta.json`` last:
a directory with a ``meta.json`` holds a whole recording, and an interrupted recording
leaves no half recording under the final names.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import platform
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from petrictl.errors import InputError
from petrictl.fsutil import atomic_write
from petrictl.sim.scene import Scene, scene_to_data
from petrictl.sim.script import DemoScript

__all__ = [
    "RECORDING_FORMAT",
    "REST_SECONDS",
    "RecordingInfo",
    "estimate_frames",
    "library_versions",
    "record",
]

#: ``petrictl_recording`` in meta.json.
RECORDING_FORMAT = 1
#: Rest filmed before the first move and after every move (s; the contract asks ≥ 0.7).
REST_SECONDS = 0.8
#: Longest the world may take to settle after setup (s).
SETUP_SETTLE_SECONDS = 3.0


@dataclass(frozen=True)
class RecordingInfo:
    """What ``record`` wrote: where, how many frames, the moves and how long it took."""

    out_dir: str
    frames: int
    fps: int
    sim_seconds: float
    wall_seconds: float
    seed: int
    moves: list[dict[str, Any]] = field(default_factory=list)
    final: dict[str, list[float]] = field(default_factory=dict)

    def to_data(self) -> dict[str, Any]:
        """The JSON form printed by ``petrictl record --json``."""
        return {"out_dir": self.out_dir, "frames": self.frames, "fps": self.fps,
                "sim_seconds": round(self.sim_seconds, 4),
                "wall_seconds": round(self.wall_seconds, 3), "seed": self.seed,
                "frames_per_second": round(self.frames / self.wall_seconds, 1)
                if self.wall_seconds > 0 else None,
                "moves": self.moves, "final": self.final,
                "files": ["video.mp4", "trace.jsonl", "meta.json"]}


def library_versions() -> dict[str, str]:
    """Versions of petrictl, PyBullet, OpenCV, NumPy and Python (for meta.json, run logs)."""
    from importlib import metadata

    import cv2
    import numpy as np

    from petrictl import __version__

    try:
        pybullet_version = metadata.version("pybullet")
    except metadata.PackageNotFoundError:  # pragma: no cover - installed from source
        pybullet_version = "unknown"
    return {"petrictl": __version__, "pybullet": pybullet_version, "opencv": cv2.__version__,
            "numpy": np.__version__, "python": platform.python_version()}


def estimate_frames(scene: Scene, script: DemoScript) -> int:
    """A rough frame count of a recording, for a progress bar."""
    per_move = 2.6 + REST_SECONDS
    return int(scene.camera.fps * (REST_SECONDS + per_move * len(script.moves)))


def _fsync_file(path: Path) -> None:
    """Flush a finished file to disk, so that the rename that publishes it is durable."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _r(values: Any, nd: int = 6) -> list[float]:
    return [round(float(v), nd) for v in values]


def record(scene: Scene, script: DemoScript, out_dir: str | os.PathLike[str], *,
           seed: int | None = None, gui: bool = False,
           progress: Callable[[int, int], None] | None = None) -> RecordingInfo:
    """Perform ``script`` in a world of ``scene`` and write a recording to ``out_dir``.

    ``progress(frames_done, frames_estimated)`` is called after every frame. Raises
    FormatError (exit 2) when the script names objects or regions the scene lacks, and
    InputError when another process is recording into ``out_dir``.
    """
    script.check(scene)
    out = Path(out_dir)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output directory: {exc.strerror}",
                         source=str(out)) from None
    if not out.is_dir():
        raise InputError("is not a directory", source=str(out))
    with _exclusive(out):
        return _record_into(out, created, scene, script, seed=seed, gui=gui,
                            progress=progress)


@contextlib.contextmanager
def _exclusive(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the recording directory itself (no file is added to it):
    a second ``petrictl record`` into the same directory is refused at once instead of
    both writing the same partial files."""
    import fcntl

    fd = os.open(out, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError("another petrictl process is recording into this directory",
                             source=str(out)) from None
        yield
    finally:
        os.close(fd)


def _record_into(out: Path, created: bool, scene: Scene, script: DemoScript, *,
                 seed: int | None, gui: bool,
                 progress: Callable[[int, int], None] | None) -> RecordingInfo:
    """The recording itself, into the existing (locked) directory ``out``; see :func:`record`."""
    from petrictl.sim.person import FrameClock, Person
    from petrictl.sim.video import VideoWriter
    from petrictl.sim.world import World

    tmp_video = out / ".partial-video.mp4"
    tmp_trace = out / ".partial-trace.jsonl"
    cam = scene.camera
    estimate = estimate_frames(scene, script)
    wall0 = time.perf_counter()
    done = False
    try:
        with World(scene, gui=gui, seed=seed) as world, \
                VideoWriter(tmp_video, cam.width, cam.height, cam.fps) as video, \
                open(tmp_trace, "w", encoding="utf-8", newline="\n") as trace:
            for move in script.setup:
                world.place_object(move.object, move.placement)
                world.settle(int(SETUP_SETTLE_SECONDS / scene.time_step))
            world.settle(int(SETUP_SETTLE_SECONDS / scene.time_step))
            person = Person(world)
            t0 = world.time
            count = [0]

            def frame(_k: int | None = None) -> None:
                rgb, _depth, _seg = world.render()
                video.write(rgb)
                poses = world.poses()
                hand = person.hand
                line = {"frame": count[0], "t": round(world.time - t0, 6),
                        "objects": {n: {"pos": _r(p), "quat": _r(q)}
                                    for n, (p, q) in poses.items()},
                        "hand": None if hand is None else _r(hand)}
                trace.write(json.dumps(line, separators=(",", ":")) + "\n")
                count[0] += 1
                if progress is not None:
                    progress(count[0], max(estimate, count[0]))

            clock = FrameClock(world, frame)
            frame()  # frame 0: the scene as it is when recording starts
            clock.wait(REST_SECONDS)
            moves = []
            for move in script.moves:
                start = count[0]
                result = person.move(move.object, move.placement, on_frame=frame)
                clock.wait(REST_SECONDS)
                moves.append({"object": move.object, "placement": move.placement.to_data(),
                              "start_frame": start, "end_frame": count[0] - 1,
                              "target": _r(result.target), "landed": _r(result.landed),
                              "settled": result.settled})
            final = {n: _r(p) for n, (p, _q) in world.poses().items()}
            sim_seconds = world.time - t0
            trace.flush()
            os.fsync(trace.fileno())
        frames = count[0]
        meta = {"petrictl_recording": RECORDING_FORMAT, "scene": scene_to_data(scene),
                "scene_file": scene.source, "script": script.to_data(),
                "script_file": script.source, "seed": world.seed, "fps": cam.fps,
                "frames": frames, "width": cam.width, "height": cam.height,
                "time_step": scene.time_step, "hand_visible": False, "moves": moves,
                "versions": library_versions(),
                "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")}
        _fsync_file(tmp_video)  # OpenCV's writer closes the file without an fsync
        with contextlib.suppress(FileNotFoundError):
            (out / "meta.json").unlink()  # the old recording is no longer whole
        os.replace(tmp_video, out / "video.mp4")
        os.replace(tmp_trace, out / "trace.jsonl")
        atomic_write(out / "meta.json", json.dumps(meta, indent=2) + "\n")
        with contextlib.suppress(OSError):
            os.chmod(out / "meta.json", 0o644)  # mkstemp makes it private; it is data
        done = True
    finally:
        if not done:
            for tmp in (tmp_video, tmp_trace):
                with contextlib.suppress(OSError):
                    tmp.unlink()
            if created:
                with contextlib.suppress(OSError):
                    out.rmdir()  # only when still empty
    return RecordingInfo(out_dir=str(out), frames=frames, fps=cam.fps, sim_seconds=sim_seconds,
                         wall_seconds=time.perf_counter() - wall0, seed=world.seed,
                         moves=moves, final=final)
