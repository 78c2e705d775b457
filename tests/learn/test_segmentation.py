"""Segmentation into rests and motions, on synthetic tracks and on a real recording's trace."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.learn.segmentation import segment_rests, segment_track, still_flags
from petrictl.net import ObjectState
from petrictl.scenario.recording import read_trace
from petrictl.scenario.scene import load_scene

ROOT = Path(__file__).resolve().parents[2]
SCENE = load_scene(ROOT / "nets" / "blocks3" / "scene.yaml")
FPS = 30.0


def _min_jerk(a: np.ndarray, b: np.ndarray, n: int, lift: float = 0.1) -> np.ndarray:
    s = np.linspace(0, 1, n)
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    path = a + (b - a) * blend[:, None]
    path[:, 2] += lift * np.sin(np.pi * s)
    return path


def synthetic(rest_frames: list[int], move_frames: int, noise: float = 0.0,
              seed: int = 0) -> tuple[dict[str, np.ndarray], list[tuple[int, int]]]:
    """red moves R → CR → back to R between rests; blue and green stay still."""
    rng = np.random.default_rng(seed)
    spots = [np.array([0.5, -0.3, 0.065]), np.array([0.5, -0.06, 0.025])]
    red, truth, k = [], [], 0
    for i, n in enumerate(rest_frames):
        here = spots[i % 2]
        red.extend([here] * n)
        truth.append((k, k + n - 1))
        k += n
        if i + 1 < len(rest_frames):
            red.extend(_min_jerk(here, spots[(i + 1) % 2], move_frames))
            k += move_frames
    red_arr = np.asarray(red) + rng.normal(0, noise, (len(red), 3))
    total = len(red_arr)
    green = np.tile([0.5, -0.3, 0.02], (total, 1)) + rng.normal(0, noise, (total, 3))
    blue = np.tile([0.5, 0.3, 0.025], (total, 1)) + rng.normal(0, noise, (total, 3))
    return {"red": red_arr, "green": green, "blue": blue}, truth


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(25, 60), min_size=2, max_size=4), st.integers(30, 70),
       st.floats(0.0, 0.0007), st.integers(0, 1000))
def test_rests_match_the_construction(rests: list[int], move: int, noise: float,
                                      seed: int) -> None:
    """Every constructed rest is found once, with bounds inside a few frames of the truth
    (the slow start and end of a minimum-jerk motion count as rest)."""
    positions, truth = synthetic(rests, move, noise, seed)
    found = segment_rests(positions, FPS)
    assert len(found) == len(truth)
    for (a, b), (ta, tb) in zip(found, truth, strict=True):
        assert ta - 2 <= a <= ta + 8 or a == 0
        assert tb - 8 <= b <= tb + 8


def test_short_pause_is_not_a_rest() -> None:
    positions, _ = synthetic([30, 8, 30], 40)
    assert len(segment_rests(positions, FPS)) == 2


def test_unseen_frames_do_not_break_a_rest() -> None:
    positions, truth = synthetic([40, 40], 50)
    positions["blue"][10:20] = np.nan
    assert len(segment_rests(positions, FPS)) == len(truth)


def test_a_carry_hidden_by_the_hand_is_a_motion() -> None:
    """A block unseen for its whole carry (the demonstrator's hand over it) and seen
    elsewhere after: the gap is a motion, so the rests before and after stay apart and the
    states are the two ends'."""
    positions, _truth = synthetic([40, 40], 50)
    positions["red"][40:90] = np.nan
    assert not still_flags(positions["red"], FPS)[40:90].any()
    segments, motions = segment_track(positions, np.arange(130) / FPS, SCENE, fps=FPS)
    assert [s.states["red"] for s in segments] == [ObjectState("red", "R", ("green",)),
                                                    ObjectState("red", "CR")]
    assert motions[0].objects == ("red", "green")
    assert np.isfinite(motions[0].paths["red"]).all()  # the hidden path, interpolated


def test_hysteresis_on_a_jittering_track() -> None:
    track = np.tile([0.5, 0.3, 0.025], (90, 1))
    track[::2, 0] += 0.006  # a 6 mm flicker: between the two thresholds
    flags = still_flags(track, FPS)
    assert flags.all()


def test_states_and_motions_of_a_synthetic_demo() -> None:
    positions, _ = synthetic([30, 30, 30], 45)
    times = np.arange(len(positions["red"])) / FPS
    segments, motions = segment_track(positions, times, SCENE, fps=FPS)
    assert [s.states["red"] for s in segments] == [
        ObjectState("red", "R", ("green",)), ObjectState("red", "CR"),
        ObjectState("red", "R", ("green",))]
    assert segments[1].states["green"] == ObjectState("green", "R")
    assert [m.objects for m in motions] == [("red", "green"), ("red", "green")]
    m = motions[0]
    assert m.start == segments[0].end and m.end == segments[1].start
    assert m.paths["red"].shape == (m.end - m.start + 1, 3)
    assert len(m.times) == len(m.paths["red"])
    assert m.paths["red"][:, 2].max() > 0.1  # the lifted carry is in the path


@pytest.mark.slow  # the simulator
def test_trace_of_red_first(recording_red_first: Path) -> None:
    trace = read_trace(recording_red_first / "trace.jsonl")
    segments, motions = segment_track(trace.positions, trace.times, SCENE, fps=FPS,
                                      quats=trace.quats)
    assert len(segments) == 4 and len(motions) == 3
    assert segments[0].states["blue"] == ObjectState("blue", "L")
    assert segments[0].states["red"] == ObjectState("red", "R", ("green",))
    assert segments[-1].states["green"] == ObjectState("green", "C", ("blue", "red"))
    assert [("red" in m.objects, "blue" in m.objects) for m in motions[:2]] == [
        (True, False), (False, True)]


def test_a_hidden_support_under_a_seen_block_keeps_its_last_rest() -> None:
    """green unseen for the whole of the last rest (a stack in front of it), red seen resting
    where green last stood: green is held there, under red, and red is on it (the palletizing
    case: the lower box of a stack behind another stack)."""
    positions, _ = synthetic([30, 30, 30], 45)
    last = len(positions["green"]) - 30
    positions["green"][last - 45:] = np.nan  # hidden from the carry on
    times = np.arange(len(positions["red"])) / FPS
    segments, _motions = segment_track(positions, times, SCENE, fps=FPS)
    assert segments[-1].states["green"] == ObjectState("green", "R", under=("red",))
    assert segments[-1].states["red"] == ObjectState("red", "R", ("green",))
    assert segments[-1].positions["green"] is not None


def test_a_hidden_object_nothing_rests_on_has_no_state() -> None:
    """green unseen in the middle rest with nothing on it: it may have been taken away
    behind what hides it, so it has no state (learning then says so), not a guessed one."""
    positions, _ = synthetic([30, 30, 30], 45)
    positions["green"][75:105] = np.nan
    times = np.arange(len(positions["red"])) / FPS
    segments, _motions = segment_track(positions, times, SCENE, fps=FPS)
    assert segments[1].states["green"] is None
    assert segments[2].states["green"] == ObjectState("green", "R", under=("red",))


def test_a_rest_takes_its_orientation_from_the_frames_that_decide_it() -> None:
    """A video's quaternion is NaN in a frame whose depth left the turn undecided (a box
    half hidden behind a stack, its turn measured on what shows of its top): a rest takes
    the orientation of its frames that decided it, else that of the rest before when the
    object did not move, never a NaN or a guess."""
    from petrictl.learn.abstraction import quat_from_yaw

    positions, _ = synthetic([30, 30, 30], 45)
    n = len(positions["green"])
    turned = np.tile(quat_from_yaw(np.radians(30.0)), (n, 1))
    quats = {"red": np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), "green": turned.copy(),
             "blue": np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))}
    quats["green"][75:105] = np.nan  # the middle rest: no frame decides green's turn
    quats["blue"][150:] = np.nan  # the last rest: one frame does, turned
    quats["blue"][170] = quat_from_yaw(np.radians(30.0))
    times = np.arange(n) / FPS
    segments, _motions = segment_track(positions, times, SCENE, fps=FPS, quats=quats)
    pose = [dict(s.states["green"].attrs).get("pose") for s in segments]
    assert pose == ["turned", "turned", "turned"]
    assert dict(segments[2].states["blue"].attrs).get("pose") == "turned"
    assert dict(segments[1].states["blue"].attrs).get("pose") is None


def test_an_object_hidden_to_the_end_does_not_take_away_the_last_rest() -> None:
    """green jitters as the last carry ends (a sliver of it seen at wrong places while red
    comes down in front of it), then is hidden to the end of the video: the last rest of
    the others is still found (before, green's moving flag ran on over its hidden frames
    and the demonstration's last rest, its goal, was lost)."""
    positions, truth = synthetic([30, 30, 30], 45)
    end = truth[-1][0]
    positions["green"][end - 10:end] += np.linspace(0.0, 0.03, 10)[:, None]
    positions["green"][end:] = np.nan
    rests = segment_rests(positions, FPS)
    assert len(rests) == 3 and rests[-1][1] == len(positions["green"]) - 1
