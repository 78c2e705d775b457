"""Recordings: video, trace and metadata of the paper's demonstrations, written safely."""

from __future__ import annotations

import fcntl
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from petrictl.errors import FormatError, InputError
from petrictl.scenario.scene import Placement, load_scene
from petrictl.scenario.script import load_script, parse_script
from petrictl.scenario.video import VideoReader, read_frames
from petrictl.sim.recorder import record, record_in_world
from petrictl.sim.world import World

SCENE = "nets/blocks3/scene.yaml"
DEMOS = "nets/blocks3/demos"


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


@pytest.fixture(scope="module")
def recordings(recording_red_first, recording_blue_first, recording_fix_green):
    """The three demonstrations of the paper (the session's recordings, see conftest.py)."""
    return {"red-first": (recording_red_first, None), "blue-first": (recording_blue_first, None),
            "fix-green": (recording_fix_green, None)}


def _trace(d: Path) -> list[dict]:
    return [json.loads(line) for line in (d / "trace.jsonl").read_text().splitlines()]


def _positions(trace: list[dict], name: str) -> np.ndarray:
    return np.array([f["objects"][name]["pos"] for f in trace])


@pytest.mark.slow  # the simulator
@pytest.mark.parametrize("name", ["red-first", "blue-first", "fix-green"])
def test_files_agree_frame_for_frame(recordings, scene, name):
    d, _info = recordings[name]
    assert sorted(p.name for p in d.iterdir()) == ["meta.json", "trace.jsonl", "video.mp4"]
    meta = json.loads((d / "meta.json").read_text())
    trace = _trace(d)
    with VideoReader(d / "video.mp4") as video:
        assert (video.width, video.height) == (scene.camera.width, scene.camera.height)
        assert video.fps == pytest.approx(scene.camera.fps)
        n_video = sum(1 for _ in video)
    assert n_video == len(trace) == meta["frames"]
    assert [f["frame"] for f in trace] == list(range(len(trace)))
    times = np.array([f["t"] for f in trace])
    assert times[0] == 0.0
    assert np.allclose(np.diff(times), 1.0 / scene.camera.fps, atol=1e-6)
    assert meta["petrictl_recording"] == 1 and meta["fps"] == scene.camera.fps
    assert meta["scene"]["name"] == "blocks3" and meta["seed"] == scene.seed
    assert set(meta["versions"]) == {"petrictl", "pybullet", "opencv", "numpy", "scipy", "python"}
    assert meta["script"] == load_script(f"{DEMOS}/{name}.yaml").to_dict()
    assert len(meta["moves"]) == len(meta["script"]["moves"])
    # short: ~2-3 s per move plus rests
    assert len(trace) < 30 * (1 + 3.5 * len(meta["moves"]))


@pytest.mark.slow  # the simulator
@pytest.mark.parametrize("name", ["red-first", "blue-first", "fix-green"])
def test_starts_and_ends_at_rest_with_rests_between_moves(recordings, scene, name):
    d, _info = recordings[name]
    trace = _trace(d)
    meta = json.loads((d / "meta.json").read_text())
    still = np.ones(len(trace) - 1, bool)
    for obj in scene.object_names:
        p = _positions(trace, obj)
        still &= np.linalg.norm(np.diff(p, axis=0), axis=1) < 2e-4
    half = scene.camera.fps // 2
    assert still[:half].all() and still[-half:].all()
    for a, b in zip(meta["moves"], meta["moves"][1:], strict=False):
        gap = still[a["end_frame"] - half:b["start_frame"] - 1]
        assert gap.all(), (a, b)
    # the hand is in the trace only while a block is carried
    hands = [f["hand"] for f in trace]
    assert hands[0] is None and hands[-1] is None
    assert sum(h is not None for h in hands) > 30 * len(meta["moves"])


def _final_check(trace, scene, expected):
    last = {n: np.array(v["pos"]) for n, v in trace[-1]["objects"].items()}
    for name, region in expected.items():
        centre = scene.regions[region].center
        assert math.dist(last[name][:2], centre) < 0.01, (name, last[name])
    return last


@pytest.mark.slow  # the simulator
@pytest.mark.parametrize("name", ["red-first", "blue-first", "fix-green"])
def test_final_poses_match_the_script(recordings, scene, name):
    d, _info = recordings[name]
    last = _final_check(_trace(d), scene, {"red": "CR", "blue": "CL", "green": "C"})
    assert last["red"][2] == pytest.approx(0.025, abs=1e-3)
    assert last["blue"][2] == pytest.approx(0.025, abs=1e-3)
    assert last["green"][2] == pytest.approx(0.05 + 0.02, abs=2e-3)  # on both, level


@pytest.mark.slow  # the simulator
def test_fix_green_setup_leaves_green_on_red_only(recordings, scene):
    d, _info = recordings["fix-green"]
    first = _trace(d)[0]["objects"]
    green, red, blue = (np.array(first[n]["pos"]) for n in ("green", "red", "blue"))
    assert green[2] == pytest.approx(0.05 + 0.02, abs=2e-3)  # resting on red's top
    assert math.dist(green[:2], red[:2]) < 0.01
    # the turned bar's footprint (5 x 16 cm, yaw 15°) stays clear of blue's 5 cm box
    x, y, z, w = first["green"]["quat"]
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    assert math.degrees(yaw) == pytest.approx(15.0, abs=1.0)
    corners = [green[:2] + np.array([[math.cos(yaw), -math.sin(yaw)],
                                     [math.sin(yaw), math.cos(yaw)]]) @ np.array([sx, sy])
               for sx in (-0.025, 0.025) for sy in (-0.08, 0.08)]
    nearest = min(c[1] for c in corners) if blue[1] < green[1] else max(c[1] for c in corners)
    assert blue[1] - 0.025 - nearest > 0.005


@pytest.mark.slow  # the simulator
def test_unknown_object_or_region_in_script(scene, tmp_path):
    bad = parse_script("moves:\n  - {object: yellow, to: C}\n", source="bad.yaml")
    with pytest.raises(FormatError, match=r"bad\.yaml.*no object 'yellow'"):
        record(scene, bad, tmp_path / "x")
    bad = parse_script("moves:\n  - {object: red, to: Z}\n", source="bad2.yaml")
    with pytest.raises(FormatError, match=r"bad2\.yaml.*no region 'Z'"):
        record(scene, bad, tmp_path / "y")
    assert not (tmp_path / "x").exists()


@pytest.mark.slow  # the simulator
def test_an_interrupted_recording_leaves_no_half_recording(scene, tmp_path):
    class Stop(Exception):
        pass

    def progress(done, total):
        if done == 20:
            raise Stop

    with pytest.raises(Stop):
        record(scene, load_script(f"{DEMOS}/fix-green.yaml"), tmp_path, progress=progress)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow  # the simulator
def test_same_seed_same_recording_other_seed_other_path(recordings, scene, tmp_path):
    d, _info = recordings["fix-green"]
    script = load_script(f"{DEMOS}/fix-green.yaml")
    record(scene, script, tmp_path / "again")
    assert (tmp_path / "again" / "trace.jsonl").read_bytes() == (d / "trace.jsonl").read_bytes()
    record(scene, script, tmp_path / "other", seed=scene.seed + 1)
    other = _trace(tmp_path / "other")
    first = _trace(d)
    assert other[0]["objects"] == first[0]["objects"]  # the same setup
    assert _positions(other, "green").shape != _positions(first, "green").shape or \
        not np.allclose(_positions(other, "green"), _positions(first, "green"))


def test_video_files_that_cannot_be_read_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="no such video file"):
        VideoReader(tmp_path / "missing.mp4")
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all" * 10)
    with pytest.raises(InputError, match=r"junk\.mp4"):
        read_frames(junk)
    with pytest.raises(InputError, match="directory"):
        VideoReader(tmp_path)


@pytest.mark.slow  # the simulator
@pytest.mark.parametrize("name", ["red-first", "fix-green"])
def test_carried_blocks_move_smoothly(recordings, scene, name):
    d, _info = recordings[name]
    trace = _trace(d)
    fps = scene.camera.fps
    held = np.array([f["hand"] is not None for f in trace])
    for obj in scene.object_names:
        p = _positions(trace, obj)
        v = np.diff(p, axis=0) * fps
        a = np.diff(v, axis=0) * fps
        inside = held[1:-1] & held[:-2] & held[2:]
        assert np.linalg.norm(v, axis=1).max() < 1.0  # m/s, a hand's pace
        if inside.any():
            assert np.linalg.norm(a[inside], axis=1).max() < 8.0  # m/s², no jerks or jumps
    # the hand leads the block it carries by at most ~2 cm (the hold is a soft constraint,
    # corrected once a physics step: 120 Hz in the shipped scenes)
    for f in trace:
        if f["hand"] is not None:
            dists = [math.dist(f["hand"], o["pos"]) for o in f["objects"].values()]
            assert min(dists) < 0.025


@pytest.mark.slow  # the simulator
def test_a_second_recorder_into_the_same_directory_is_refused(scene, tmp_path):
    """Two recorders into one directory would write the same partial files: the second is
    refused at once (the lock is on the directory itself, so no file is added to it)."""

    out = tmp_path / "busy"
    out.mkdir()
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(InputError, match="another petrictl process is recording"):
            record(scene, load_script(f"{DEMOS}/fix-green.yaml"), out)
    finally:
        os.close(fd)
    assert list(out.iterdir()) == []


def _settled_world(scene, placements):
    """A world of ``scene`` with objects teleported to ``placements`` and settled."""
    world = World(scene)
    for name, placement in placements:
        world.place_object(name, placement)
        world.settle(480)
    return world


@pytest.mark.slow  # the simulator
def test_record_in_world_films_the_world_as_it_is_without_the_setup(scene, tmp_path):
    """A lesson taught during a run: the moves are filmed from the world's own state (here
    green lying at L, not where fix-green's setup would put it), in the files and format of
    ``record``, and the world is left as the moves leave it."""
    script = load_script(f"{DEMOS}/fix-green.yaml")
    world = _settled_world(scene, [("red", Placement("CR")), ("blue", Placement("CL")),
                                   ("green", Placement("L"))])
    try:
        world.step(50)  # the world has a past: the recording's clock still starts at 0
        before = {n: p.copy() for n, (p, _q) in world.poses().items()}
        seen = []
        info = record_in_world(world, script.moves, tmp_path / "lesson", source="fix-green",
                               on_frame=seen.append)
        after = world.poses()
    finally:
        world.close()
    d = tmp_path / "lesson"
    assert sorted(p.name for p in d.iterdir()) == ["meta.json", "trace.jsonl", "video.mp4"]
    meta = json.loads((d / "meta.json").read_text())
    trace = _trace(d)
    with VideoReader(d / "video.mp4") as video:
        n_video = sum(1 for _ in video)
    assert n_video == len(trace) == meta["frames"] == info.frames
    assert seen == list(range(len(trace)))  # the caller saw every frame, once, in order
    times = np.array([f["t"] for f in trace])
    assert times[0] == 0.0 and np.allclose(np.diff(times), 1.0 / scene.camera.fps, atol=1e-6)
    assert meta["world"] == "live" and meta["script_file"] == "fix-green"
    assert meta["script"] == {"setup": [], "moves": script.to_dict()["moves"]}
    assert meta["petrictl_recording"] == 1 and len(meta["moves"]) == 1
    # the first frame is the world as it was (green at L), not fix-green's setup
    for name, pos in before.items():
        assert np.allclose(trace[0]["objects"][name]["pos"], pos, atol=2e-3), name
    assert math.dist(trace[0]["objects"]["green"]["pos"][:2], scene.regions["L"].center) < 0.01
    # it starts and ends at rest; the move happened in this world, which stays corrected
    half = scene.camera.fps // 2
    still = np.ones(len(trace) - 1, bool)
    for obj in scene.object_names:
        still &= np.linalg.norm(np.diff(_positions(trace, obj), axis=0), axis=1) < 2e-4
    assert still[:half].all() and still[-half:].all()
    _final_check(trace, scene, {"red": "CR", "blue": "CL", "green": "C"})
    assert np.allclose(after["green"][0], trace[-1]["objects"]["green"]["pos"], atol=1e-5)


@pytest.mark.slow  # the simulator
def test_record_in_world_refuses_bad_moves_and_leaves_nothing_when_interrupted(scene,
                                                                               tmp_path):
    bad = parse_script("moves:\n  - {object: purple, to: C}\n", source="bad.yaml")
    world = _settled_world(scene, [])
    try:
        with pytest.raises(FormatError, match="no object 'purple'"):
            record_in_world(world, bad.moves, tmp_path / "x")
        assert not (tmp_path / "x").exists()

        class Stop(Exception):
            pass

        def progress(done, total):
            if done == 10:
                raise Stop

        moves = load_script(f"{DEMOS}/fix-green.yaml").moves
        with pytest.raises(Stop):
            record_in_world(world, moves, tmp_path / "y", progress=progress)
        assert not (tmp_path / "y").exists()
    finally:
        world.close()


@pytest.mark.slow  # the simulator
def test_a_lesson_filmed_at_a_lower_rate_is_the_full_rate_recording_thinned(scene,
                                                                             tmp_path):
    """``every=k`` (a run films its lessons with k = LESSON_EVERY) keeps every k-th camera
    frame of the same world: the same poses at the kept frames, a video of the lower rate
    that says so, the run's own video still told of every frame, the same rests perceived."""
    from petrictl.learn.induction import perceive, rest_steps
    from petrictl.run.simworld import LESSON_EVERY as K
    from petrictl.scenario.recording import resolve_recording

    script = load_script(f"{DEMOS}/fix-green.yaml")
    places = [("red", Placement("CR")), ("blue", Placement("CL")), ("green", Placement("L"))]
    out = {}
    for every in (1, K):
        world = _settled_world(scene, places)
        seen: list[int] = []
        try:
            info = record_in_world(world, script.moves, tmp_path / f"e{every}",
                                   on_frame=seen.append, every=every)
        finally:
            world.close()
        out[every] = (info, _trace(tmp_path / f"e{every}"), seen)
    assert K > 1 and scene.camera.fps % K == 0
    (full, full_trace, full_seen), (thin, thin_trace, thin_seen) = out[1], out[K]
    assert (full.fps, thin.fps) == (scene.camera.fps, scene.camera.fps // K)
    meta = json.loads((tmp_path / f"e{K}" / "meta.json").read_text())
    assert meta["fps"] == scene.camera.fps // K and meta["frames"] == len(thin_trace)
    assert thin_seen == full_seen  # every camera frame, as at the full rate
    assert len(thin_trace) == -(-len(full_trace) // K)
    for kept, frame in zip(full_trace[::K], thin_trace, strict=True):
        assert kept["t"] == frame["t"] and kept["objects"] == frame["objects"]
    with VideoReader(tmp_path / f"e{K}" / "video.mp4") as video:
        assert video.fps == pytest.approx(scene.camera.fps / K)
    names = list(scene.object_names)
    rests = [rest_steps(perceive(resolve_recording(str(tmp_path / f"e{e}"), names,
                                                   source="video"), scene), names)[0]
             for e in (1, K)]
    assert rests[0] == rests[1]


@pytest.mark.slow  # the simulator
def test_a_lesson_with_depth_is_perceived_as_the_robots_live_look(scene, tmp_path):
    """An RGB-D lesson (``depth=True``, as a run films its lessons): ``depth.npz`` holds
    one frame per video frame, and the lesson's first rest is what the robot's own look
    (RGB and depth) sees: here green lying with one end on red, the state an RGB video
    alone reads as green on the table."""
    from petrictl.learn.abstraction import abstract_states
    from petrictl.learn.induction import perceive, rest_steps
    from petrictl.learn.perception import observe_frame
    from petrictl.scenario.recording import read_depth, resolve_recording

    world = _settled_world(scene, [("red", Placement("CR")), ("blue", Placement("L"))])
    try:
        lean = world.p.getQuaternionFromEuler([-0.3, 0.0, 0.0])  # its -y end up, on red
        world.p.resetBasePositionAndOrientation(world.object_id("green"), [0.5, 0.035, 0.05],
                                                lean)
        world.settle(480)
        rgb, depth, _seg = world.render()
        look = abstract_states(observe_frame(rgb, scene, depth=depth).poses(), scene)
        flat = abstract_states(observe_frame(rgb, scene).poses(), scene)
        moves = parse_script("moves: [{object: blue, to: R}]").moves
        info = record_in_world(world, moves, tmp_path / "rgbd", depth=True)
    finally:
        world.close()
    d = tmp_path / "rgbd"
    assert sorted(p.name for p in d.iterdir()) == ["depth.npz", "meta.json", "trace.jsonl",
                                                   "video.mp4"]
    assert json.loads((d / "meta.json").read_text())["depth"] == "depth.npz"
    frames = read_depth(d / "depth.npz")
    assert frames.shape == (info.frames, scene.camera.height, scene.camera.width)
    # the first frame is the look's scene (the recorder lets it settle first), 0.1 mm steps
    assert np.mean(np.abs(frames[0] - depth) < 1e-4) > 0.95
    names = list(scene.object_names)
    first = rest_steps(perceive(resolve_recording(str(d), names, source="video"), scene),
                       names)[0][0]
    assert look["green"] is not None and look["green"].on == ("red",)
    assert flat["green"] is not None and flat["green"].on == ()  # RGB alone: on the table
    assert first["green"] == look["green"]
