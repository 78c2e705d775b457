"""Synthetic perception results and trace recordings for the learning tests.

``fake_perception`` builds what ``perceive_recording`` returns (rest segments with
symbolic states, motions with paths) from a list of rests, so induction and recovery can be
tested without the simulator. ``write_trace_recording`` writes a recording directory in
the ``petrictl record`` layout (trace.jsonl + meta.json; no video) with physically laid out
poses, for the command-line and kill tests that run real perception on traces.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.io.yamlio import read_yaml
from petrictl.net import ObjectState
from petrictl.scenario.scene import scene_to_data

ROOT = Path(__file__).resolve().parent.parent
BLOCKS_NET = ROOT / "nets" / "blocks3" / "net.yaml"
BLOCKS_SCENE = ROOT / "nets" / "blocks3" / "scene.yaml"
OBJECTS = ("red", "green", "blue")


@dataclass
class FakeSegment:
    start: int
    end: int
    states: dict[str, ObjectState | None]
    positions: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class FakeMotion:
    start: int
    end: int
    objects: tuple[str, ...]
    paths: dict[str, np.ndarray]
    times: np.ndarray


@dataclass
class FakePerception:
    segments: list[FakeSegment]
    motions: list[FakeMotion]
    source: str = "trace"
    fps: int = 30
    frames: int = 0


def paper_states() -> dict[str, ObjectState]:
    """The place states of the paper's Figure 3 net, by place id."""
    net = read_yaml(BLOCKS_NET)
    return {p.id: p.state for p in net.places}


def min_jerk(a: np.ndarray, b: np.ndarray, n: int, lift: float = 0.1) -> np.ndarray:
    """A lifted minimum-jerk path from a to b (n x 3)."""
    s = np.linspace(0.0, 1.0, n)
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    path = a[None, :] + (b - a)[None, :] * s[:, None]
    path[:, 2] += lift * np.sin(np.pi * s)
    return path


def fake_perception(rests: Sequence[Mapping[str, ObjectState | None]],
                    positions: Sequence[Mapping[str, Sequence[float]]] | None = None,
                    *, rest_frames: int = 20, motion_frames: int = 30,
                    fps: int = 30) -> FakePerception:
    """Rests (object -> state) with motions between them.

    The object that moves in each motion is the one whose position changes most between
    the two rests (positions default to a distinct spot per object, region and support).
    """
    if positions is None:
        spots: dict[tuple, np.ndarray] = {}
        positions = []
        for rest in rests:
            pos = {}
            for o, st in rest.items():
                if st is None:
                    pos[o] = np.array([0.0, 0.0, 0.0])
                    continue
                key = (o, st.at, st.on)  # what rests on an object does not move it
                if key not in spots:
                    k = len(spots)
                    spots[key] = np.array([0.4 + 0.01 * k, -0.3 + 0.05 * k, 0.025])
                pos[o] = spots[key]
            positions.append(pos)
    segs: list[FakeSegment] = []
    motions: list[FakeMotion] = []
    frame = 0
    for k, rest in enumerate(rests):
        pos = {o: np.asarray(p, float) for o, p in positions[k].items()}
        segs.append(FakeSegment(frame, frame + rest_frames - 1, dict(rest), pos))
        frame += rest_frames
        if k + 1 < len(rests):
            nxt = {o: np.asarray(p, float) for o, p in positions[k + 1].items()}
            paths = {}
            moved = []
            for o in pos:
                a, b = pos[o], nxt.get(o, pos[o])
                if np.linalg.norm(b - a) > 1e-9:
                    paths[o] = min_jerk(a, b, motion_frames)
                    moved.append(o)
                else:
                    paths[o] = np.repeat(a[None, :], motion_frames, axis=0)
            times = (frame + np.arange(motion_frames)) / fps
            motions.append(FakeMotion(frame, frame + motion_frames - 1, tuple(moved), paths,
                                      times))
            frame += motion_frames
    return FakePerception(segs, motions, fps=fps, frames=frame)


def paper_rests(order: Sequence[Sequence[str]]) -> list[dict[str, ObjectState]]:
    """Rests from lists of the paper's place ids, e.g. [["p1", "p2", "p3"], ...]."""
    states = paper_states()
    return [{states[p].object: states[p] for p in rest} for rest in order]


RED_FIRST = [["p1", "p2", "p3"], ["p4", "p5", "p3"], ["p4", "p5", "p6"], ["p7", "p9", "p8"]]
BLUE_FIRST = [["p1", "p2", "p3"], ["p1", "p2", "p6"], ["p4", "p5", "p6"], ["p7", "p9", "p8"]]


# ----- trace recordings on disk ---------------------------------------------------------
def _quat_yaw(deg: float) -> list[float]:
    h = np.radians(deg) / 2.0
    return [0.0, 0.0, float(np.sin(h)), float(np.cos(h))]


def write_trace_recording(out: Path, scene: Any, poses_at_rest: Sequence[Mapping[str, Any]],
                          *, rest_s: float = 0.8, move_s: float = 1.0,
                          meta_extra: Mapping[str, Any] | None = None) -> Path:
    """Write trace.jsonl + meta.json for rests given as {object: (xyz, yaw_deg)}.

    Between consecutive rests every object that moves follows a lifted minimum-jerk path.
    """
    out.mkdir(parents=True, exist_ok=True)
    fps = scene.camera.fps
    lines = []
    frame = 0

    def emit(poses: Mapping[str, Any]) -> None:
        nonlocal frame
        objs = {o: {"pos": [float(v) for v in p[0]], "quat": _quat_yaw(p[1])}
                for o, p in poses.items()}
        lines.append(json.dumps({"frame": frame, "t": frame / fps, "objects": objs,
                                 "hand": None}))
        frame += 1

    n_rest = round(rest_s * fps)
    n_move = round(move_s * fps)
    for k, rest in enumerate(poses_at_rest):
        for _ in range(n_rest):
            emit(rest)
        if k + 1 < len(poses_at_rest):
            nxt = poses_at_rest[k + 1]
            paths = {o: min_jerk(np.asarray(rest[o][0], float), np.asarray(nxt[o][0], float),
                                 n_move, lift=0.12 if np.linalg.norm(
                                     np.subtract(nxt[o][0], rest[o][0])) > 1e-6 else 0.0)
                     for o in rest}
            for i in range(n_move):
                emit({o: (paths[o][i], rest[o][1] + (nxt[o][1] - rest[o][1]) * i / (n_move - 1))
                      for o in rest})
    for _ in range(n_rest):
        emit(poses_at_rest[-1])
    (out / "trace.jsonl").write_text("\n".join(lines) + "\n", encoding="utf-8")
    meta = {"petrictl_recording": 1, "scene": scene_to_data(scene), "scene_file": str(
        scene.source), "script": {"setup": [], "moves": []}, "seed": 0, "fps": fps,
        "frames": frame, "width": scene.camera.width, "height": scene.camera.height,
        "versions": {}, "created": "2026-01-01T00:00:00Z"}
    meta.update(meta_extra or {})
    (out / "meta.json").write_text(json.dumps(meta), encoding="utf-8")
    return out


def blocks_poses(scene: Any) -> dict[str, Any]:
    """Physically laid out rest poses of the blocks world: {name: {object: (xyz, yaw)}}.

    Names: start (mu1), red_moved (mu2), both_moved (mu4), done (mu5), green_tilted (green
    bar put down turned, on red only at CR: the paper's unknown error), blue_back (the
    error with blue moved back to L).
    """
    reg = scene.regions
    size = {o.name: o.size for o in scene.objects}
    h_red, h_blue, h_green = size["red"][2], size["blue"][2], size["green"][2]

    def at(region: str, z: float) -> tuple[float, float, float]:
        x, y = reg[region].center
        return (x, y, z)

    red_r = at("R", h_green + h_red / 2)
    green_r = at("R", h_green / 2)
    blue_l = at("L", h_blue / 2)
    red_cr = at("CR", h_red / 2)
    blue_cl = at("CL", h_blue / 2)
    green_c = at("C", max(h_red, h_blue) + h_green / 2)
    green_tilt = (reg["CR"].center[0], reg["CR"].center[1], h_red + h_green / 2)
    return {
        "start": {"red": (red_r, 0.0), "green": (green_r, 0.0), "blue": (blue_l, 0.0)},
        "red_moved": {"red": (red_cr, 0.0), "green": (green_r, 0.0), "blue": (blue_l, 0.0)},
        "both_moved": {"red": (red_cr, 0.0), "green": (green_r, 0.0), "blue": (blue_cl, 0.0)},
        "blue_moved": {"red": (red_r, 0.0), "green": (green_r, 0.0), "blue": (blue_cl, 0.0)},
        "done": {"red": (red_cr, 0.0), "green": (green_c, 0.0), "blue": (blue_cl, 0.0)},
        "green_tilted": {"red": (red_cr, 0.0), "green": (green_tilt, 15.0),
                         "blue": (blue_cl, 0.0)},
        "blue_back": {"red": (red_cr, 0.0), "green": (green_tilt, 15.0),
                      "blue": (blue_l, 0.0)},
    }
