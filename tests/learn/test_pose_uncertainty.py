"""The pose estimate's uncertainty against ground truth (issue 25): each box's tilt and yaw
come with a standard error from the fit (more points or less noise: a smaller one), the
error stays within a few of them, and the pose state is right or undecided, never wrong,
for every box shape of blocks3 and blocks4 at random placements (benchmarks/_poses.py,
the placements of ``python benchmarks/perception.py --poses``)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from perception_render import BoxRenderer

from petrictl.learn.depthpose import PoseReading, box_yaw, fit_top_plane
from petrictl.learn.perception import FrameObservation, observe_frame
from petrictl.run.simworld import belief_of
from petrictl.scenario.scene import load_scene, with_noise
from petrictl.sim.sensor import SensorNoise

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import _poses  # noqa: E402  (the benchmark's placements, from its directory)

SCENES = {p: load_scene(ROOT / p) for p in _poses.SCENES}
EYE = np.array([1.10, 0.0, 0.80])


# ----- the box fit's yaw on synthetic points: fast ----------------------------------------
def _box_points(size: tuple[float, float, float], yaw: float, noise: float, seed: int,
                step: float = 0.004) -> np.ndarray:
    """Points on the faces of an upright box at (0.5, 0) on the table that face the
    scene's camera, ``step`` apart, moved along the view ray by Gaussian noise."""
    half = np.asarray(size) / 2
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    centre = np.array([0.5, 0.0, half[2]])
    out = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            normal = rot[:, axis] * sign
            if normal @ (EYE - centre) <= 0:
                continue
            j, k = (axis + 1) % 3, (axis + 2) % 3
            a, b = np.meshgrid(np.arange(-half[j], half[j], step) + step / 2,
                               np.arange(-half[k], half[k], step) + step / 2)
            local = np.zeros((a.size, 3))
            local[:, axis], local[:, j], local[:, k] = sign * half[axis], a.ravel(), b.ravel()
            out.append(centre + local @ rot.T)
    pts = np.concatenate(out)
    ray = (pts - EYE) / np.linalg.norm(pts - EYE, axis=1, keepdims=True)
    return pts + ray * np.random.default_rng(seed).normal(0.0, noise, (len(pts), 1))


SIZES = st.sampled_from([(0.05, 0.05, 0.05), (0.05, 0.05, 0.04), (0.05, 0.16, 0.04)])


@settings(max_examples=40, deadline=None)
@given(size=SIZES, yaw=st.floats(-0.78, 0.78), noise=st.floats(0.0005, 0.003),
       seed=st.integers(0, 2 ** 16))
def test_the_box_fit_finds_the_yaw_within_its_standard_error(size, yaw, noise, seed) -> None:
    pts = _box_points(size, yaw, noise, seed)
    got = box_yaw(pts, size, (0.5, 0.0, size[2] / 2), [0.0, math.pi / 4])
    assert got is not None
    period = 180.0 if size[1] > 1.5 * size[0] else 90.0
    err = (math.degrees(got[0] - yaw) + period / 2) % period - period / 2
    assert abs(err) <= 4.0 * got[1], (err, got[1])


@settings(max_examples=25, deadline=None)
@given(size=SIZES, yaw=st.floats(-0.78, 0.78), seed=st.integers(0, 2 ** 16))
def test_the_yaw_is_less_sure_with_more_noise_or_fewer_points(size, yaw, seed) -> None:
    """Not a constant: the standard error follows the residuals and the point count."""
    centre, starts = (0.5, 0.0, size[2] / 2), [yaw]
    calm = box_yaw(_box_points(size, yaw, 0.0005, seed), size, centre, starts)
    rough = box_yaw(_box_points(size, yaw, 0.004, seed), size, centre, starts)
    sparse = box_yaw(_box_points(size, yaw, 0.004, seed, step=0.008), size, centre, starts)
    assert calm is not None and rough is not None and sparse is not None
    assert calm[1] < rough[1] < sparse[1]


@settings(max_examples=30, deadline=None)
@given(tilt=st.floats(0.0, 35.0), noise=st.floats(0.0, 0.002), seed=st.integers(0, 2 ** 16))
def test_a_faces_tilt_lies_within_three_standard_errors(tilt, noise, seed) -> None:
    xs, ys = np.meshgrid(np.arange(-0.025, 0.025, 0.004), np.arange(-0.08, 0.08, 0.004))
    x, y = xs.ravel(), ys.ravel()
    z = 0.05 + y * math.tan(math.radians(tilt)) + \
        np.random.default_rng(seed).normal(0.0, noise, x.size)
    plane = fit_top_plane(np.stack([x + 0.5, y, z], axis=1))
    assert plane is not None
    assert abs(plane.tilt_deg - tilt) <= 3.0 * plane.tilt_se


def test_the_belief_carries_the_pose_and_its_uncertainty() -> None:
    """What the belief work consumes: :func:`belief_of` puts each reading on its Seen."""
    scene = SCENES["nets/blocks3/scene.yaml"]
    reading = PoseReading("upright", 2, 1.2, 0.7, 0.05, 0.9, 120, 0.001)
    obs = FrameObservation(positions={"red": np.array([0.5, -0.06, 0.025]), "green": None,
                                      "blue": np.array([0.5, 0.06, 0.025])},
                           visible={"red": True, "green": False, "blue": True},
                           yaw={"red": 0.05}, readings={"red": reading})
    belief = belief_of(obs, scene)
    red = belief.seen["red"]
    assert red is not None and (red.pose, red.up_axis) == ("upright", 2)
    assert (red.tilt, red.tilt_sigma, red.yaw_sigma) == (1.2, 0.7, 0.9)
    blue = belief.seen["blue"]
    assert blue is not None and blue.tilt is None and math.isinf(blue.yaw_sigma)
    assert belief.seen["green"] is None


# ----- rendered boxes at random placements: slow (PyBullet) --------------------------------
@pytest.fixture(scope="module")
def renderers():
    made = {p: BoxRenderer(s) for p, s in SCENES.items()}
    yield made
    for r in made.values():
        r.close()


def _seen(renderers, path: str, kind: str, index: int, realistic: bool, seed: int):
    """One random placement of ``kind`` of the scene's ``index``-th object, rendered (the
    realistic sensor's noise when asked) and perceived: (placement, observation)."""
    scene = with_noise(SCENES[path], "realistic" if realistic else "clean")
    name = scene.object_names[index % len(scene.object_names)]
    pl = _poses.place(scene, name, kind, np.random.default_rng(seed))
    rgb, depth, _ = renderers[path].render({name: (pl.pos, pl.quat)})
    if realistic:
        rgb, depth = SensorNoise(scene.camera.noise, seed).apply(rgb, depth)
    return scene, pl, observe_frame(rgb, scene, depth=depth)


@pytest.mark.slow  # renders with PyBullet
@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(sorted(SCENES)), kind=st.sampled_from(_poses.KINDS),
       index=st.integers(0, 3), realistic=st.booleans(), seed=st.integers(0, 2 ** 16))
def test_every_shape_is_right_or_undecided_and_located_within_a_centimetre(
        renderers, path, kind, index, realistic, seed) -> None:
    scene, pl, obs = _seen(renderers, path, kind, index, realistic, seed)
    assert obs.visible[pl.name]
    seen = obs.states(scene)[pl.name]
    if seen is not None:
        assert dict(seen.attrs).get("pose", "upright") == _poses.truth_pose(scene, pl)
        assert np.linalg.norm(obs.positions[pl.name] - pl.pos) <= 0.01


@pytest.mark.slow  # renders with PyBullet
@settings(max_examples=50, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(sorted(SCENES)), kind=st.sampled_from(["upright", "turned"]),
       index=st.integers(0, 3), seed=st.integers(0, 2 ** 16))
def test_the_realistic_yaw_error_stays_within_its_standard_error(
        renderers, path, kind, index, seed) -> None:
    """The old constant (1.3 degrees for a block's face) let a realistic frame's cube yaw
    err by 5 to 7 degrees, five of its standard errors: a turn near the threshold could
    be believed on the wrong side."""
    scene, pl, obs = _seen(renderers, path, kind, index, True, seed)
    reading = obs.readings[pl.name]
    assert math.isfinite(reading.yaw_sigma)
    truth = _poses.truth_angles(scene, pl)[1]
    err = (math.degrees(reading.yaw) - truth + 45.0) % 90.0 - 45.0
    assert abs(err) <= 3.5 * reading.yaw_sigma, (pl.name, err, reading.yaw_sigma)


@pytest.mark.slow  # renders with PyBullet
@pytest.mark.parametrize("index, realistic, seed", [
    (0, False, 47), (0, True, 59), (1, True, 62), (1, True, 64), (0, False, 99),
    (1, False, 99), (1, True, 99), (1, False, 122), (1, True, 126), (1, True, 127)])
def test_a_box_leaning_away_is_seen_tilted_within_a_centimetre(renderers, index, realistic,
                                                               seed) -> None:
    """blocks4's cube and flat block leaning 15-30 degrees, where the old fit grew the top
    face from the highest strip and mixed it with the side below (often larger in view):
    the tilt came out steeper or flatter than it was and the pose undecided, the centre a
    centimetre off. The top is the least tilted face split off by RANSAC, or, seen too
    foreshortened for a plane of its own, fitted square to that side."""
    scene, pl, obs = _seen(renderers, "nets/blocks4/scene.yaml", "tilted", index, realistic,
                           seed)
    seen = obs.states(scene)[pl.name]
    assert seen is not None, obs.decide(scene)[1].get(pl.name)
    assert dict(seen.attrs).get("pose") == "tilted"
    assert np.linalg.norm(obs.positions[pl.name] - pl.pos) <= 0.01
    reading = obs.readings[pl.name]
    truth = _poses.truth_angles(scene, pl)[0]
    assert reading.tilt_deg is not None and reading.tilt_sigma is not None
    assert abs(reading.tilt_deg - truth) <= 3.0 * reading.tilt_sigma


@pytest.mark.slow  # renders 150 frames with the simulator's camera
def test_the_benchmarks_lying_bar_row_is_located_within_a_centimetre_every_frame() -> None:
    """The row "blocks3 bar lying realistic" of ``python benchmarks/perception.py --poses
    --seed 1`` (its seed 19), the arm in view: the colour fit slid the lying bar 1-2 cm
    along its length in 2 of its 150 frames (98.7 % within 1 cm) though its top face was
    seen whole; the face's outline centres it."""
    from petrictl.sim.world import World

    scene = with_noise(SCENES["nets/blocks3/scene.yaml"], "realistic")
    row = _poses.Row()
    with World(scene, seed=19) as world:
        for pl in _poses.placements(scene, ["green"], "lying", 150, 19):
            _poses.score(scene, pl, _poses._look(world, scene, pl), row)
    assert row.visible == 150 and row.wrong == 0
    assert row.within_cm == row.visible, [round(1000 * e, 1) for e in row.errors if e > 0.01]
    assert row.right == row.visible, row.reasons
