"""Recording a demonstration: the person performs a script while the scene camera films.

``record(scene, script, out_dir)`` builds a world, performs the script's ``setup`` moves
unrecorded (objects put in place, then settled), then films the recorded ``moves``.
``record_in_world(world, moves, out_dir)`` films moves in a world that is already there,
as it is (a correction taught during a run, from the error state the robot saw). Both
film with one routine: a rest of :data:`REST_SECONDS` first, then every move followed by
its settling and another rest, so the recording starts and ends at rest and every object
is still for at least half a second between motions. It writes, in ``out_dir``:

- ``video.mp4`` — the scene camera, one frame per ``1/fps`` s of simulated time (mp4v;
  ``fps`` is the camera's, or a whole fraction of it for a lesson filmed at a lower rate:
  ``every``);
- ``trace.jsonl`` — one JSON object per video frame, same count and order:
  ``{"frame", "t", "objects": {name: {"pos", "quat"}}, "hand": [x, y, z] | null}``;
- ``depth.npz`` — with ``depth``: the camera's depth frames, one per video frame (an
  RGB-D camera's recording: a lesson taught during a run is perceived with the depth the
  robot's own look has, so the two agree about what rests on what);
- ``meta.json`` — the scene, the script, the seed, frame counts and library versions.

Files are written under temporary names and renamed when complete, ``meta.json`` last:
a directory with a ``meta.json`` holds a whole recording, and an interrupted recording
leaves no half recording under the final names.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import json
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.fsutil import atomic_write
from petrictl.scenario.recording import (
    DEPTH_NAME,
    META_NAME,
    RECORDING_FILES,
    RECORDING_FORMAT,
    TRACE_NAME,
    VIDEO_NAME,
    library_versions,
    write_depth,
)
from petrictl.scenario.scene import Scene, scene_to_data
from petrictl.scenario.script import DemoScript, Move
from petrictl.scenario.video import VideoWriter
from petrictl.sim.person import FrameClock, Person
from petrictl.sim.world import World

__all__ = [
    "RECORDING_FORMAT",
    "REST_SECONDS",
    "RecordingInfo",
    "estimate_frames",
    "record",
    "record_in_world",
]

#: Rest filmed before the first move and after every move (s; the contract asks ≥ 0.7).
REST_SECONDS = 0.8
#: Longest the world may take to settle after setup (s).
SETUP_SETTLE_SECONDS = 3.0


@dataclass(frozen=True)
class RecordingInfo:
    """What ``record`` or ``record_in_world`` wrote: where, how many frames, the moves
    and how long it took."""

    out_dir: str
    frames: int
    fps: float
    sim_seconds: float
    wall_seconds: float
    seed: int
    moves: list[dict[str, Any]] = field(default_factory=list)
    final: dict[str, list[float]] = field(default_factory=dict)
    depth: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The JSON form printed by ``petrictl record --json``."""
        return {"out_dir": self.out_dir, "frames": self.frames, "fps": self.fps,
                "sim_seconds": round(self.sim_seconds, 4),
                "wall_seconds": round(self.wall_seconds, 3), "seed": self.seed,
                "frames_per_second": round(self.frames / self.wall_seconds, 1)
                if self.wall_seconds > 0 else None,
                "moves": self.moves, "final": self.final,
                "files": [*RECORDING_FILES, *([DEPTH_NAME] if self.depth else [])]}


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
           progress: Callable[[int, int], None] | None = None,
           depth: bool = False) -> RecordingInfo:
    """Perform ``script`` in a fresh world of ``scene`` and write a recording to ``out_dir``.

    The script's ``setup`` moves are made unrecorded (objects put in place and settled),
    then its ``moves`` are filmed by :func:`_film`, the routine :func:`record_in_world`
    films with too. ``progress(frames_done, frames_estimated)`` is called after every
    frame; ``depth`` also writes the camera's depth frames (``depth.npz``). Raises
    FormatError (exit 2) when the script names objects or regions the scene lacks, and
    InputError when another process is recording into ``out_dir``.
    """
    script.check(scene)
    with _recording_dir(out_dir) as out, World(scene, gui=gui, seed=seed) as world:
        for move in script.setup:
            world.place_object(move.object, move.placement)
            world.settle(int(SETUP_SETTLE_SECONDS / scene.time_step))
        return _film(world, script, out, progress=progress, origin="setup", depth=depth)


def record_in_world(world: World, moves: Sequence[Move], out_dir: str | os.PathLike[str], *,
                    person: Person | None = None, source: str | None = None,
                    progress: Callable[[int, int], None] | None = None,
                    on_frame: Callable[[int], None] | None = None,
                    every: int = 1, depth: bool = False) -> RecordingInfo:
    """Film the person performing ``moves`` in an existing ``world``, as it is now.

    This is how a correction is taught during a run (the paper's Section V-B): the world
    is already in the error state the robot saw, so there is no setup; the person
    (``person``, or a new one) makes the moves there and the scene camera records them
    into ``out_dir`` in the same files, format and rests as :func:`record` (meta.json
    has an empty ``setup`` and ``"world": "live"``). The world is left as the moves
    leave it. ``on_frame(k)`` is called after every camera frame (the run's own video);
    every ``every``-th of them is filmed (a lesson at a lower rate than the camera's);
    ``source`` names the script the moves came from; ``depth`` also writes the camera's
    depth frames (``depth.npz``). Raises FormatError for moves that
    name objects or regions the scene lacks, InputError as :func:`record` does.
    """
    script = DemoScript((), tuple(moves), source=source)
    script.check(world.scene)
    with _recording_dir(out_dir) as out:
        return _film(world, script, out, person=person, progress=progress,
                     on_frame=on_frame, origin="live", every=every, depth=depth)


@contextlib.contextmanager
def _recording_dir(out_dir: str | os.PathLike[str]) -> Iterator[Path]:
    """The output directory, created when missing and locked (see :func:`_exclusive`);
    a directory this call created is removed again when the recording fails (when still
    empty)."""
    out = Path(out_dir)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output directory: {exc.strerror}",
                         source=str(out)) from None
    if not out.is_dir():
        raise InputError("is not a directory", source=str(out))
    done = False
    try:
        with _exclusive(out):
            yield out
        done = True
    finally:
        if not done and created:
            with contextlib.suppress(OSError):
                out.rmdir()  # only when still empty


@contextlib.contextmanager
def _exclusive(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the recording directory itself (no file is added to it):
    a second ``petrictl record`` into the same directory is refused at once instead of
    both writing the same partial files."""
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


def _meta(world: World, script: DemoScript, origin: str, frames: int,
          moves: Sequence[Mapping[str, Any]], fps: float) -> dict[str, Any]:
    """The recording's ``meta.json``."""
    scene, cam = world.scene, world.scene.camera
    return {"petrictl_recording": RECORDING_FORMAT, "scene": scene_to_data(scene),
            "scene_file": scene.source, "script": script.to_dict(),
            "script_file": script.source, "world": origin, "seed": world.seed,
            "fps": fps, "frames": frames, "width": cam.width, "height": cam.height,
            "time_step": scene.time_step, "hand_visible": False, "moves": list(moves),
            "versions": library_versions(),
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")}


class _Frames:
    """The per-frame callback while filming: every ``every``-th camera frame, render the
    camera into ``video``, write one trace line and tell ``progress``; ``on_frame`` hears
    of every camera frame (the run's own video keeps its rate). ``count`` is the frames
    filmed so far."""

    def __init__(self, world: World, video: VideoWriter, trace: Any, hand_of: Person,
                 estimate: int, on_frame: Callable[[int], None] | None,
                 progress: Callable[[int, int], None] | None, every: int = 1,
                 depth: bool = False) -> None:
        self.world, self.video, self.trace, self.hand_of = world, video, trace, hand_of
        self.estimate, self.on_frame, self.progress = estimate, on_frame, progress
        self.t0 = world.time
        self.count = 0
        self.every, self.ticks = max(1, int(every)), 0
        self.depths: list[np.ndarray] | None = [] if depth else None  # an RGB-D recording

    def __call__(self, _k: int | None = None) -> None:
        self.ticks += 1
        if self.on_frame is not None:
            self.on_frame(self.ticks - 1)
        if (self.ticks - 1) % self.every:
            return
        world = self.world
        rgb, depth, _seg = world.render()
        self.video.write(rgb)
        if self.depths is not None:
            self.depths.append(np.array(depth, np.float32))
        poses = world.poses()
        hand = self.hand_of.hand
        line = {"frame": self.count, "t": round(world.time - self.t0, 6),
                "objects": {n: {"pos": _r(p), "quat": _r(q)} for n, (p, q) in poses.items()},
                "hand": None if hand is None else _r(hand)}
        self.trace.write(json.dumps(line, separators=(",", ":")) + "\n")
        self.count += 1
        if self.progress is not None:
            self.progress(self.count, max(self.estimate, self.count))


def _film_moves(world: World, script: DemoScript, person: Person,
                frame: _Frames) -> list[dict[str, Any]]:
    """Film frame 0 and a rest, then every move of ``script`` followed by a rest; the
    moves' records for ``meta.json``."""
    clock = FrameClock(world, frame)
    frame()  # frame 0: the scene as it is when recording starts
    clock.wait(REST_SECONDS)
    moves = []
    for move in script.moves:
        start = frame.count
        result = person.move(move.object, move.placement, on_frame=frame)
        clock.wait(REST_SECONDS)
        moves.append({"object": move.object, "placement": move.placement.to_dict(),
                      "start_frame": start, "end_frame": frame.count - 1,
                      "target": _r(result.target), "landed": _r(result.landed),
                      "settled": result.settled})
    return moves


def _publish(out: Path, tmp_video: Path, tmp_trace: Path, meta: dict[str, Any],
             tmp_depth: Path | None = None) -> None:
    """Rename the finished files into place, ``meta.json`` last (removed first: the old
    recording is no longer whole once a file of it is replaced); an old depth file goes
    when the new recording has none."""
    _fsync_file(tmp_video)  # OpenCV's writer closes the file without an fsync
    with contextlib.suppress(FileNotFoundError):
        (out / META_NAME).unlink()  # the old recording is no longer whole
    os.replace(tmp_video, out / VIDEO_NAME)
    os.replace(tmp_trace, out / TRACE_NAME)
    if tmp_depth is not None:
        os.replace(tmp_depth, out / DEPTH_NAME)
    else:
        with contextlib.suppress(FileNotFoundError):
            (out / DEPTH_NAME).unlink()
    atomic_write(out / META_NAME, json.dumps(meta, indent=2) + "\n")


def _film(world: World, script: DemoScript, out: Path, *, person: Person | None = None,
          progress: Callable[[int, int], None] | None = None,
          on_frame: Callable[[int], None] | None = None, origin: str,
          every: int = 1, depth: bool = False) -> RecordingInfo:
    """The one recording routine: let ``world`` settle, film a rest, then every move of
    ``script`` followed by a rest, into the existing (locked) directory ``out``; files are
    written under temporary names and published by renames, ``meta.json`` last.
    ``origin`` is how the world got into its first state: ``"setup"`` or ``"live"``;
    every ``every``-th camera frame is filmed (the recording's rate: the camera's / every);
    ``depth`` keeps the depth of every filmed frame for ``depth.npz``."""
    scene = world.scene
    tmp_video = out / ".partial-video.mp4"
    tmp_trace = out / ".partial-trace.jsonl"
    tmp_depth = out / ".partial-depth.npz" if depth else None
    cam = scene.camera
    every = max(1, int(every))
    fps = cam.fps / every if cam.fps % every else cam.fps // every
    estimate = estimate_frames(scene, script) // every
    wall0 = time.perf_counter()
    done = False
    try:
        with VideoWriter(tmp_video, cam.width, cam.height, fps) as video, \
                open(tmp_trace, "w", encoding="utf-8", newline="\n") as trace:
            world.settle(int(SETUP_SETTLE_SECONDS / scene.time_step))
            if person is None:
                person = Person(world)
            frame = _Frames(world, video, trace, person, estimate, on_frame, progress, every,
                            depth)
            moves = _film_moves(world, script, person, frame)
            final = {n: _r(p) for n, (p, _q) in world.poses().items()}
            sim_seconds = world.time - frame.t0
            trace.flush()
            os.fsync(trace.fileno())
        frames = frame.count
        meta = _meta(world, script, origin, frames, moves, fps)
        if tmp_depth is not None:
            write_depth(tmp_depth, frame.depths or [])
            meta["depth"] = DEPTH_NAME
        _publish(out, tmp_video, tmp_trace, meta, tmp_depth)
        done = True
    finally:
        if not done:
            for tmp in filter(None, (tmp_video, tmp_trace, tmp_depth)):
                with contextlib.suppress(OSError):
                    tmp.unlink()
    return RecordingInfo(out_dir=str(out), frames=frames, fps=fps, sim_seconds=sim_seconds,
                         wall_seconds=time.perf_counter() - wall0, seed=world.seed,
                         moves=moves, final=final, depth=tmp_depth is not None)
