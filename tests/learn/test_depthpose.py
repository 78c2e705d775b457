"""The pose from depth (petrictl.learn.depthpose) against ground truth: right or undecided,
never wrong, for upright, turned, lying and tilted boxes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from perception_render import BoxRenderer

from petrictl.learn.abstraction import abstract_states, quat_from_yaw, quat_to_matrix
from petrictl.learn.depthpose import (
    UNDECIDED,
    angle_undecided,
    decide_angle,
    estimate_pose,
    fit_top_plane,
    quat_from_matrix,
    rotation_for,
)
from petrictl.learn.perception import observe_frame
from petrictl.net import ObjectState
from petrictl.scenario.scene import load_scene, with_noise
from petrictl.sim.sensor import SensorNoise

ROOT = Path(__file__).resolve().parents[2]
SCENE = load_scene(ROOT / "nets" / "blocks3" / "scene.yaml")
KINDS = ("upright", "turned", "lying", "tilted")


# ----- the estimate on synthetic points -------------------------------------------------
def _face(size_xy: tuple[float, float], top: float, *, tilt_deg: float = 0.0,
          noise: float = 0.0, seed: int = 0) -> np.ndarray:
    """Points on a box's top face (a grid, 4 mm apart) at height ``top``, leaning by
    ``tilt_deg`` about the x axis, with Gaussian height noise."""
    xs = np.arange(-size_xy[0] / 2, size_xy[0] / 2, 0.004)
    ys = np.arange(-size_xy[1] / 2, size_xy[1] / 2, 0.004)
    x, y = (a.ravel() for a in np.meshgrid(xs, ys))
    z = top + y * math.tan(math.radians(tilt_deg))
    z = z + np.random.default_rng(seed).normal(0.0, noise, len(z))
    return np.stack([x + 0.5, y, z], axis=1)


@pytest.mark.parametrize("size, face, tilt, state", [
    # a cube: every face alike, so a steep face is still the cube leaning
    ((0.04, 0.04, 0.04), (0.04, 0.04), 42.0, "tilted"),
    # a flat box whose face seen is its broad top (no side is that large): its base leans
    ((0.06, 0.06, 0.03), (0.06, 0.06), 36.0, "tilted"),
    # a bar whose face seen could be a side: which axis is up is undecided
    ((0.04, 0.04, 0.12), (0.04, 0.04), 36.0, UNDECIDED),
])
def test_a_steep_face_is_tilted_when_no_side_could_be_the_face_seen(size, face, tilt,
                                                                    state) -> None:
    """A face whose tilt is within its standard errors of 40 degrees (over which a face
    may be a side): the box leans whichever of its alike faces it is (a cube), or when
    only its broad top fits the face seen (a flat box, up to 45); it is undecided only
    where a side of another size fits the face seen (a bar)."""
    seen = (face[0], face[1] * math.cos(math.radians(tilt)))  # the face, seen from above
    est = estimate_pose(_face(seen, 0.05, tilt_deg=tilt, noise=0.0003), size, [0.0])
    assert est.state == state, est.reason


def test_an_upright_bar_on_the_table() -> None:
    est = estimate_pose(_face((0.05, 0.16), 0.04, noise=0.001), (0.05, 0.16, 0.04), [0.0])
    assert est.state == "upright" and est.up_axis == 2 and est.bottom == 0.0
    assert est.plane is not None and est.plane.tilt_deg < 1.0


def test_a_bar_on_its_side_is_lying() -> None:
    # toppled onto its side: the top is the 5 cm extent above the supports, the face 4 cm wide
    est = estimate_pose(_face((0.04, 0.16), 0.10, noise=0.001), (0.05, 0.16, 0.04), [0.0, 0.05])
    assert est.state == "lying" and est.up_axis == 0 and est.bottom == 0.05


def test_a_bar_on_its_end_is_lying_and_a_lifted_bar_is_not() -> None:
    size = (0.05, 0.16, 0.04)
    assert estimate_pose(_face((0.05, 0.04), 0.16), size, [0.0]).state == "lying"
    # as high, but its top face is the whole bar: lifted flat, not standing on end
    lifted = estimate_pose(_face((0.05, 0.16), 0.16), size, [0.0])
    assert lifted.state == "upright" and lifted.bottom is None


def test_a_leaning_bar_is_tilted_and_a_slight_lean_is_undecided() -> None:
    size = (0.05, 0.16, 0.04)
    assert estimate_pose(_face((0.05, 0.16), 0.05, tilt_deg=20), size, [0.0]).state == "tilted"
    near = estimate_pose(_face((0.05, 0.16), 0.05, tilt_deg=8.5), size, [0.0])
    assert near.state == UNDECIDED and "tilt" in near.reason


def test_a_top_between_two_faces_is_undecided() -> None:
    # 4.5 cm above the table: the bar's 4 cm and 5 cm extents fit equally well
    est = estimate_pose(_face((0.04, 0.16), 0.045), (0.05, 0.16, 0.04), [0.0])
    assert est.state == UNDECIDED and "two faces" in est.reason


def test_too_few_points_or_a_rough_face_is_undecided() -> None:
    size = (0.05, 0.05, 0.05)
    assert estimate_pose(_face((0.01, 0.01), 0.05), size, [0.0]).state == UNDECIDED
    rough = estimate_pose(_face((0.05, 0.05), 0.05, noise=0.01), size, [0.0])
    assert rough.state == UNDECIDED


def test_decide_angle_and_the_hysteresis_of_angle_undecided() -> None:
    assert decide_angle(12.0, 1.0, 8.0) is True
    assert decide_angle(3.0, 1.0, 8.0) is False
    assert decide_angle(9.0, 1.0, 8.0) is None
    turned = ObjectState("green", "C", attrs=(("pose", "turned"),))
    yaw = math.radians(6.5)
    assert angle_undecided((0.0, 0.5, 0.3), yaw, None) is None  # clearly below 8
    # seen turned before: the threshold is 6, and 6.5 is within 3 errors (0.9) of it
    assert "turn" in (angle_undecided((0.0, 0.5, 0.3), yaw, turned) or "")
    assert "could not be measured" in (angle_undecided((0.0, 0.5, math.inf), 0.0, None) or "")


@pytest.mark.parametrize("up", [0, 1, 2])
@pytest.mark.parametrize("yaw", [0.0, 0.3, -2.0])
def test_rotation_for_puts_the_axis_up_and_round_trips_as_a_quaternion(up: int,
                                                                       yaw: float) -> None:
    rot = rotation_for(up, yaw)
    assert np.allclose(rot[:, up], [0, 0, 1]) and np.isclose(np.linalg.det(rot), 1.0)
    assert np.allclose(quat_to_matrix(quat_from_matrix(rot)), rot)


def test_fit_top_plane_grows_a_leaning_face_from_its_top_strip() -> None:
    plane = fit_top_plane(_face((0.05, 0.16), 0.05, tilt_deg=25))
    assert plane is not None and abs(plane.tilt_deg - 25) < 0.5
    assert plane.points > 0.9 * len(_face((0.05, 0.16), 0.05))


# ----- rendered boxes at random poses: right or undecided, never wrong --------------------
@pytest.fixture(scope="module")
def renderer():
    r = BoxRenderer(SCENE)
    yield r
    r.close()


def _pose_of(kind: str, name: str, x: float, y: float, yaw_deg: float, angle: float
             ) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """A box of ``name`` resting on the table at (x, y) in the pose ``kind``: upright
    (turned by at most 6 degrees), turned (10 to 30), lying (on a side or an end, at
    any yaw) or tilted (one edge on the table, leaning by 10 to 30 degrees)."""
    size = np.asarray(SCENE.object(name).size, float)
    yaw = math.radians(yaw_deg)
    if kind == "upright":
        rot = rotation_for(2, math.radians(angle * 6.0 / 30.0))
    elif kind == "turned":
        rot = rotation_for(2, math.copysign(math.radians(10 + abs(angle) * 20 / 30), angle))
    elif kind == "lying":
        rot = rotation_for(0 if angle >= 0 else 1, yaw)
    else:
        lean = math.radians(10 + abs(angle) * 20 / 30)
        c, s = math.cos(lean), math.sin(lean)
        rot = rotation_for(2, yaw) @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                        for sz in (-1, 1)]) * size / 2 @ rot.T
    z = SCENE.table_height - float(corners[:, 2].min())
    return np.array([x, y, z]), quat_from_matrix(rot)


@pytest.mark.slow  # renders with PyBullet
@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(KINDS), name=st.sampled_from(["green", "blue"]),
       x=st.floats(0.42, 0.58), y=st.floats(-0.32, 0.32), yaw=st.floats(-90, 90),
       angle=st.floats(-30, 30), realistic=st.booleans(), seed=st.integers(0, 2 ** 16))
def test_the_pose_is_right_or_undecided_never_wrong(renderer, kind: str, name: str,
                                                    x: float, y: float, yaw: float,
                                                    angle: float, realistic: bool,
                                                    seed: int) -> None:
    scene = with_noise(SCENE, "realistic" if realistic else "clean")
    pose = _pose_of(kind, name, x, y, yaw, angle)
    truth = abstract_states({name: pose}, scene)[name]
    assert truth is not None  # resting on the table
    rgb, depth, _ = renderer.render({name: pose})
    if realistic:
        rgb, depth = SensorNoise(scene.camera.noise, seed).apply(rgb, depth)
    seen = observe_frame(rgb, scene, depth=depth).states(scene)[name]
    if seen is None:  # undecided (or in no state at all): nothing believed
        return
    assert seen.attrs == truth.attrs, (kind, seen, truth)
    if kind in ("upright", "turned"):
        assert (seen.at, seen.on) == (truth.at, truth.on)


@pytest.mark.slow  # renders with PyBullet
@pytest.mark.parametrize("kind", KINDS)
def test_each_pose_is_seen_in_most_placements(renderer, kind: str) -> None:
    """Undecided is allowed, but not as an answer to everything: the clean camera decides
    the pose of a bar at most of a row of placements, and decides it right."""
    scene = with_noise(SCENE, "clean")
    right = 0
    rng = np.random.default_rng(7)
    for _ in range(8):
        pose = _pose_of(kind, "green", rng.uniform(0.44, 0.56), rng.uniform(-0.3, 0.3),
                        rng.uniform(-90, 90), rng.uniform(-30, 30))
        truth = abstract_states({"green": pose}, scene)["green"]
        rgb, depth, _ = renderer.render({"green": pose})
        seen = observe_frame(rgb, scene, depth=depth).states(scene)["green"]
        assert seen is None or seen.attrs == truth.attrs
        right += seen is not None
    assert right >= 6, f"{kind}: only {right} of 8 decided"


@pytest.mark.slow  # renders with PyBullet
def test_the_toppled_bar_on_its_supports_is_seen_lying(renderer) -> None:
    """Episode 7 of the seed-5 realistic soak: the bar rolled onto its side on the two
    blocks. The colour outline is nearly the placed one's; the top face is a centimetre
    higher. The old camera saw it placed (the goal)."""
    scene = with_noise(SCENE, "realistic")
    poses = {"red": ((0.49, -0.061, 0.025), quat_from_yaw(0.03)),
             "blue": ((0.492, 0.061, 0.025), quat_from_yaw(-0.035)),
             "green": ((0.5044, 0.0205, 0.075), quat_from_matrix(rotation_for(0, 0.09)))}
    truth = abstract_states(poses, scene)
    assert dict(truth["green"].attrs) == {"pose": "lying"}
    for seed in range(3):
        rgb, depth, _ = renderer.render(poses)
        rgb, depth = SensorNoise(scene.camera.noise, seed).apply(rgb, depth)
        seen = observe_frame(rgb, scene, depth=depth).states(scene)
        assert seen["green"] is None or dict(seen["green"].attrs) == {"pose": "lying"}
        assert seen["green"] is not None  # and here it is decided


def _leaning_box(size: tuple[float, float, float], lean_deg: float, step: float = 0.003
                 ) -> np.ndarray:
    """Points on the two faces a box leaning ``lean_deg`` about its x axis shows above:
    its top (``size[0]`` by ``size[1]``) and the side below its top's high edge, sampled
    ``step`` apart on each face (the side twice as densely: a camera on that side sees it
    larger), the box's lowest edge on the table at the origin."""
    t = math.radians(lean_deg)
    up = np.array([0.0, -math.sin(t), math.cos(t)])  # the top's normal
    across = np.array([0.0, math.cos(t), math.sin(t)])  # along the top, uphill
    hx, hy, hz = (s / 2 for s in size)
    centre = np.array([0.5, 0.0, 0.0]) + across * hy + up * hz
    a, b = np.meshgrid(np.arange(-hx, hx, step), np.arange(-hy, hy, step))
    top = centre + up * hz + a.ravel()[:, None] * [1, 0, 0] + b.ravel()[:, None] * across
    a, c = np.meshgrid(np.arange(-hx, hx, step / 2), np.arange(-hz, hz, step / 2))
    side = centre + across * hy + a.ravel()[:, None] * [1, 0, 0] + c.ravel()[:, None] * up
    return np.concatenate([top, side])


@pytest.mark.parametrize("lean", [15.0, 22.0, 30.0])
def test_a_leaning_top_is_not_mixed_with_the_side_below_its_high_edge(lean) -> None:
    """The highest strip of a leaning box holds its top's high edge and the side under it;
    the old fit grew from there into a plane between the two faces (too steep or too flat,
    the pose undecided or the face taken for a side). The top is the least tilted face."""
    est = estimate_pose(_leaning_box((0.05, 0.05, 0.04), lean), (0.05, 0.05, 0.04), [0.0])
    assert est.plane is not None and abs(est.plane.tilt_deg - lean) < 0.5, est.plane.tilt_deg
    assert est.state == "tilted", est.reason
