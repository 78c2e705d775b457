"""Perception on real rendered frames and on a real recording, against ground truth."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from perception_render import BoxRenderer

from petrictl.errors import InputError
from petrictl.learn.abstraction import YAW_DEG, abstract_states, quat_from_yaw, yaw_deviation
from petrictl.learn.perception import (
    colour_thresholds,
    observe_frame,
    observe_world,
    perceive_frames,
    perceive_recording,
)
from petrictl.net import ObjectState
from petrictl.scenario.recording import open_recording, read_trace
from petrictl.scenario.scene import Placement, load_scene
from petrictl.scenario.video import read_frames
from petrictl.sim.world import World

ROOT = Path(__file__).resolve().parents[2]
SCENE = load_scene(ROOT / "nets" / "blocks3" / "scene.yaml")
Q0 = (0.0, 0.0, 0.0, 1.0)

CASES = {
    "mu1": {"red": (0.5, -0.30, 0.065), "green": (0.5, -0.30, 0.02), "blue": (0.5, 0.30, 0.025)},
    "mu4": {"red": (0.5, -0.06, 0.025), "green": (0.5, -0.30, 0.02), "blue": (0.5, 0.06, 0.025)},
    "mu5": {"red": (0.5, -0.06, 0.025), "green": (0.5, 0.0, 0.07), "blue": (0.5, 0.06, 0.025)},
    "apart": {"red": (0.46, -0.12, 0.025), "green": (0.55, 0.14, 0.02),
              "blue": (0.52, 0.30, 0.025)},
}


@pytest.fixture(scope="module")
def renderer():
    r = BoxRenderer(SCENE)
    yield r
    r.close()


def _poses(centres: dict, quats: dict | None = None) -> dict:
    quats = quats or {}
    return {n: (np.array(c), quats.get(n, Q0)) for n, c in centres.items()}


def test_thresholds_separate_the_scene_colours() -> None:
    th = colour_thresholds(SCENE)
    assert set(th) == {"red", "green", "blue"}
    assert len(th["red"]) == 2  # red's hue window wraps around 0
    hues = {n: [(int(lo[0]), int(hi[0])) for lo, hi in r] for n, r in th.items()}
    for a in hues:
        for b in hues:
            if a < b:
                for lo1, hi1 in hues[a]:
                    for lo2, hi2 in hues[b]:
                        assert hi1 < lo2 or hi2 < lo1


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("with_depth", [False, True])
def test_rendered_frames_positions_and_states(renderer, case: str, with_depth: bool) -> None:
    poses = _poses(CASES[case])
    rgb, depth, _ = renderer.render(poses)
    obs = observe_frame(rgb, SCENE, depth=depth if with_depth else None)
    for name, (pos, _) in poses.items():
        assert obs.visible[name]
        est = obs.positions[name]
        assert est is not None
        assert np.linalg.norm(est[:2] - pos[:2]) < 0.01, (name, est, pos)
    assert abstract_states(obs.poses(), SCENE) == abstract_states(poses, SCENE)


@pytest.mark.parametrize("with_depth", [False, True])
def test_block_behind_another(renderer, with_depth: bool) -> None:
    """Blue stands behind green: in the image its blob sits on green's, as if it rested
    on it. Depth tells them apart; in RGB alone the box fit does (resting on green fits no
    better, and a block standing behind green would not be inside it)."""
    centres = dict(CASES["apart"], green=(0.56, 0.16, 0.02), blue=(0.51, 0.235, 0.025))
    poses = _poses(centres)
    rgb, depth, _ = renderer.render(poses)
    obs = observe_frame(rgb, SCENE, depth=depth if with_depth else None)
    assert np.linalg.norm(obs.positions["blue"][:2] - np.array(centres["blue"][:2])) < 0.01
    assert abs(obs.positions["blue"][2] - 0.025) < 0.005
    assert abstract_states(obs.poses(), SCENE) == abstract_states(poses, SCENE)


def test_turned_bar_is_seen_turned(renderer) -> None:
    centres = dict(CASES["mu4"], green=(0.5, -0.06, 0.07))
    poses = _poses(centres, {"green": quat_from_yaw(math.radians(15))})
    rgb, _, _ = renderer.render(poses)
    obs = observe_frame(rgb, SCENE)
    assert abs(math.degrees(obs.yaw["green"])) > 10
    states = abstract_states(obs.poses(), SCENE)
    assert states["green"] == ObjectState("green", "CR", ("red",), (), (("pose", "turned"),))


@pytest.mark.parametrize("case, block", [("mu4", "blue"), ("mu5", "blue"), ("mu5", "red"),
                                          ("mu1", "blue")])
@pytest.mark.parametrize("turn", [-20.0, -12.0, 0.0, 4.0, 12.0, 30.0])
def test_a_cube_turned_on_its_support_is_seen_turned(renderer, case: str, block: str,
                                                     turn: float) -> None:
    """A cube's turn is measured from depth (its top face when free, its front face under
    the bar), within 2 degrees modulo a quarter turn up to 20 degrees (beyond, a covered
    cube shows a second face and the turn is under-measured, but still past the
    threshold), and the abstraction names it: a turn past the threshold is ``pose:
    turned``, a small one is not."""
    poses = _poses(CASES[case], {block: quat_from_yaw(math.radians(turn))})
    rgb, depth, _ = renderer.render(poses)
    obs = observe_frame(rgb, SCENE, depth=depth)
    measured = yaw_deviation(math.degrees(obs.yaw[block]))
    if abs(turn) <= 20:
        assert abs(measured - yaw_deviation(turn)) < 2.0
    else:
        assert YAW_DEG < abs(measured) <= abs(turn) + 2.0
    seen = abstract_states(obs.poses(), SCENE)[block]
    truth = abstract_states(poses, SCENE)[block]
    assert seen == truth
    assert (("pose", "turned") in seen.attrs) == (abs(yaw_deviation(turn)) > YAW_DEG)


def test_lifted_block_with_depth(renderer) -> None:
    centres = dict(CASES["mu4"], green=(0.45, -0.15, 0.15))
    rgb, depth, _ = renderer.render(_poses(centres))
    obs = observe_frame(rgb, SCENE, depth=depth)
    assert np.linalg.norm(obs.positions["green"] - np.array(centres["green"])) < 0.015
    assert abstract_states(obs.poses(), SCENE)["green"] is None  # in the air: unknown


def test_hidden_object_is_reported_not_visible(renderer) -> None:
    centres = dict(CASES["mu4"])
    rgb, _, _ = renderer.render(_poses({k: v for k, v in centres.items() if k != "blue"}))
    obs = observe_frame(rgb, SCENE)
    assert obs.visible["blue"] is False and obs.positions["blue"] is None
    assert abstract_states(obs.poses(), SCENE)["blue"] is None
    # an object mostly covered (a grey plate in front of it) is not visible either
    rgb2, _, _ = renderer.render(_poses(centres))
    u, v = SCENE.camera.project([centres["blue"]])[0]
    rgb2[int(v) - 15:int(v) + 15, int(u) - 12:int(u) + 12] = (128, 128, 128)
    assert observe_frame(rgb2, SCENE).visible["blue"] is False


def test_a_block_the_hand_hides_in_part_is_not_seen(renderer) -> None:
    """A dark glove over part of a block: its blob would give a biased pose, so the block
    is unseen in that frame (never mislocated), and so is a block whose blob runs along
    the hidden one's; a block the glove does not touch is seen where it is."""
    centres = dict(CASES["mu1"])
    rgb, _, _ = renderer.render(_poses(centres))
    clean = observe_frame(rgb, SCENE)
    assert all(clean.visible.values())
    u, v = SCENE.camera.project([centres["red"]])[0]
    glove = rgb.copy()
    glove[int(v) - 14:int(v) - 2, int(u) - 14:int(u) + 14] = (77, 77, 82)  # the palm
    obs = observe_frame(glove, SCENE)
    assert obs.visible["red"] is False and obs.positions["red"] is None
    assert obs.visible["green"] is False  # red, under the glove, stands on green
    assert obs.visible["blue"] is True
    assert np.linalg.norm(obs.positions["blue"][:2] - np.array(centres["blue"][:2])) < 0.01


@pytest.mark.slow  # its own renderer
def test_a_block_the_frame_cuts_off_is_not_seen() -> None:
    """A camera whose image's edge cuts a block (a wrist camera looking at its neighbour;
    the bar at R here): its blob would give a biased centre (32 mm off, from the wrist,
    in soak seed 1 episode 49, where the robot then grasped beside it), so it is unseen in
    that frame, as one a hand hides in part; the blocks inside the frame are seen."""
    import dataclasses

    camera = dataclasses.replace(SCENE.camera, eye=(0.8, 0.0, 0.5), target=(0.5, 0.0, 0.02))
    scene = dataclasses.replace(SCENE, camera=camera)
    centres = dict(CASES["mu4"])
    u, _v = camera.project([centres["green"]])[0]
    assert 0 < u < 40  # the bar's centre in the frame, its far end beyond its edge
    r = BoxRenderer(scene)
    try:
        rgb, depth, _ = r.render(_poses(centres))
    finally:
        r.close()
    obs = observe_frame(rgb, scene, depth=depth)
    assert obs.visible["green"] is False and obs.positions["green"] is None
    for name in ("red", "blue"):
        assert np.linalg.norm(obs.positions[name] - np.array(centres[name])) < 0.005


def test_a_block_mostly_hidden_under_the_bar_is_not_located_below_the_table(renderer
                                                                             ) -> None:
    """Red under the bar, off its centre (soak seed 1, episode 49): only the lower part of
    its sides is seen, whose highest point is no top; its bottom, from it, fell 2 cm below
    the table and its centre 13 mm off. Nothing rests below the table: it is located on it,
    where it is."""
    centres = {"red": (0.485, -0.026, 0.025), "green": (0.494, 0.015, 0.07),
               "blue": (0.501, 0.06, 0.025)}
    rgb, depth, _ = renderer.render(_poses(centres))
    obs = observe_frame(rgb, SCENE, depth=depth)
    assert obs.positions["red"] is not None
    assert np.linalg.norm(obs.positions["red"] - np.array(centres["red"])) < 0.005
    assert obs.states(SCENE)["red"] is not None  # at rest, on the table, under the bar
    assert obs.states(SCENE)["red"].under == ("green",)


def _assert_video_agrees_with_trace(recording: Path) -> None:
    """Within 2 cm on the table plane in at least 95 % of the frames where each object is
    visible (carried frames included)."""
    trace = read_trace(recording / "trace.jsonl")
    seen = perceive_recording(recording, SCENE, source="video")
    assert seen.frames == len(trace.times)
    errors = []
    for name in SCENE.object_names:
        vis = seen.visible[name]
        assert vis.mean() > 0.9
        err = np.linalg.norm(seen.positions[name][vis, :2] - trace.positions[name][vis, :2],
                             axis=1)
        assert np.mean(err < 0.02) >= 0.95, name  # each object, carried ones included
        errors.append(err)
    assert np.mean(np.concatenate(errors) < 0.02) >= 0.95


@pytest.mark.slow  # the simulator
def test_video_positions_agree_with_the_trace(recording_red_first: Path) -> None:
    """Acceptance: positions from the video against the recorder's trace."""
    _assert_video_agrees_with_trace(recording_red_first)


@pytest.mark.slow  # the simulator
def test_video_and_trace_give_the_same_states(recording_red_first: Path) -> None:
    video = perceive_recording(recording_red_first, SCENE, source="video")
    trace = perceive_recording(recording_red_first, SCENE, source="trace")
    assert [s.states for s in video.segments] == [s.states for s in trace.segments]
    assert len(video.segments) == 4
    first, last = video.segments[0].states, video.segments[-1].states
    assert first["blue"] == ObjectState("blue", "L")
    assert first["red"] == ObjectState("red", "R", ("green",))
    assert last["green"] == ObjectState("green", "C", ("blue", "red"))
    assert [m.objects for m in video.motions] == [m.objects for m in trace.motions]


@pytest.mark.slow  # the simulator
def test_realistic_recording_with_the_hand_in_view(tmp_path: Path) -> None:
    """Acceptance (issue 12): a demonstration filmed by a noisy camera with the person's
    gloved hand and forearm in view. The hand really hides the block it carries (unseen in
    part of the carry), yet the positions seen agree with the trace within 2 cm in at least
    95 % of the visible object-frames and the states are the trace's."""
    from petrictl.scenario.scene import with_noise
    from petrictl.scenario.script import load_script
    from petrictl.sim.recorder import record

    scene = with_noise(SCENE, "realistic")
    rec = tmp_path / "red-first"
    record(scene, load_script(ROOT / "nets/blocks3/demos/red-first.yaml"), rec, seed=7)
    video = perceive_recording(rec, scene, source="video")
    trace = perceive_recording(rec, scene, source="trace")
    assert [s.states for s in video.segments] == [s.states for s in trace.segments]
    assert [m.objects for m in video.motions] == [m.objects for m in trace.motions]
    truth = read_trace(rec / "trace.jsonl")
    errors = []
    for name in scene.object_names:
        vis = video.visible[name]
        assert 0.5 < vis.mean() < 0.95, name  # the hand hides every block for a while
        errors.append(np.linalg.norm(video.positions[name][vis, :2]
                                     - truth.positions[name][vis, :2], axis=1))
    assert np.mean(np.concatenate(errors) < 0.02) >= 0.95


@pytest.mark.slow  # the simulator
def test_second_pass_from_a_reopened_video_equals_kept_frames(recording_fix_green: Path
                                                               ) -> None:
    """perceive_recording decodes the video twice instead of keeping every frame in memory;
    the result is the same as perceiving frames kept in a list."""
    video = recording_fix_green / "video.mp4"
    frames = read_frames(video)
    kept = perceive_frames(iter(frames), SCENE, fps=30.0)
    again = perceive_frames(iter(frames), SCENE, fps=30.0, reopen=lambda: iter(read_frames(video)))
    for a, b in zip(kept, again, strict=True):
        for name in SCENE.object_names:
            assert np.array_equal(a[name], b[name], equal_nan=True), name
    # the carried block's second-pass positions differ from a single pass (it is used)
    single = perceive_frames(iter(frames), SCENE, fps=30.0, reopen=lambda: iter(()))
    assert not np.array_equal(single[0]["green"], kept[0]["green"], equal_nan=True)


@pytest.mark.slow  # the simulator
def test_fix_green_misalignment_seen_from_video(recording_fix_green: Path) -> None:
    video = perceive_recording(recording_fix_green, SCENE, source="video")
    trace = perceive_recording(recording_fix_green, SCENE, source="trace")
    assert [s.states for s in video.segments] == [s.states for s in trace.segments]
    green = video.segments[0].states["green"]
    assert green is not None and green.at == "CR" and green.on == ("red",)
    assert video.segments[-1].states["green"] == ObjectState("green", "C", ("blue", "red"))
    _assert_video_agrees_with_trace(recording_fix_green)


@pytest.mark.slow  # the simulator
def test_recording_errors(tmp_path: Path, recording_red_first: Path) -> None:
    with pytest.raises(InputError, match="no such recording"):
        open_recording(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match=r"neither video\.mp4 nor trace\.jsonl"):
        open_recording(tmp_path / "empty")
    bad_video = tmp_path / "bad.mp4"
    bad_video.write_bytes(b"\x00\x01 not a video")
    with pytest.raises(InputError, match="cannot open the video"):
        perceive_recording(bad_video, SCENE)
    text = (recording_red_first / "trace.jsonl").read_text()
    cut = tmp_path / "cut.jsonl"
    cut.write_text(text[: len(text) // 2])
    with pytest.raises(InputError, match="truncated") as exc:
        read_trace(cut)
    assert exc.value.line is not None
    empty = tmp_path / "e.jsonl"
    empty.write_text("")
    with pytest.raises(InputError, match="empty"):
        read_trace(empty)
    wrong = tmp_path / "w.jsonl"
    wrong.write_text(json.dumps({"frame": 0, "t": 0, "objects": {"red": {"pos": [1, 2]}}})
                     + "\n")
    with pytest.raises(InputError, match="red pos"):
        read_trace(wrong)
    rec = tmp_path / "rec"
    rec.mkdir()
    (rec / "trace.jsonl").write_text(text)
    (rec / "meta.json").write_text("{not json")
    with pytest.raises(InputError, match="corrupt recording metadata"):
        open_recording(rec)


@pytest.mark.slow  # the simulator
def test_observe_world_camera_agrees_with_truth() -> None:
    """The executor's view: the live camera (RGB + depth) and the simulator's truth give
    the same states, for the paper's start and for the misaligned bar of VI-B."""
    with World(SCENE, seed=7) as world:
        truth = observe_world(world, SCENE, sense="truth")
        assert set(truth.values()) == {ObjectState("red", "R", ("green",)),
                                       ObjectState("green", "R", (), ("red",)),
                                       ObjectState("blue", "L")}
        assert observe_world(world, SCENE, sense="camera") == truth
        world.place_object("red", Placement("CR"))
        world.place_object("blue", Placement("CL"))
        world.place_object("green", Placement("CR", ("red",), yaw=15.0))
        world.settle(480)
        truth = observe_world(world, SCENE, sense="truth")
        assert dict(truth["green"].attrs).get("pose") == "turned"  # type: ignore[union-attr]
        assert observe_world(world, SCENE, sense="camera") == truth
        with pytest.raises(ValueError):
            observe_world(world, SCENE, sense="smell")


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(st.permutations([-0.26, 0.0, 0.26]),
       st.lists(st.tuples(st.floats(0.42, 0.58), st.floats(-0.05, 0.05),
                          st.floats(-6.0, 6.0)), min_size=3, max_size=3))
def test_random_table_scenes_against_truth(renderer, lanes, spots) -> None:
    """Blocks put anywhere on the table (one per lane across the workspace, slightly
    turned): each one found within 1 cm, and the abstraction of what is seen equals the
    abstraction of the truth."""
    names = ("red", "green", "blue")
    centres = {}
    for name, lane, (x, dy, _yaw) in zip(names, lanes, spots, strict=True):
        centres[name] = (x, lane + dy, SCENE.object(name).size[2] / 2)
    for c in centres.values():  # no centre within 1 cm of a region's border
        assume(all(abs(math.dist(c[:2], r.center) - r.radius) > 0.01
                   for r in SCENE.regions.values()))
    quats = {n: quat_from_yaw(math.radians(s[2])) for n, s in zip(names, spots, strict=True)}
    poses = _poses(centres, quats)
    rgb, _, _ = renderer.render(poses)
    obs = observe_frame(rgb, SCENE)
    for name in names:
        assert obs.visible[name]
        assert np.linalg.norm(obs.positions[name][:2] - np.array(centres[name][:2])) < 0.01
    assert abstract_states(obs.poses(), SCENE) == abstract_states(poses, SCENE)
