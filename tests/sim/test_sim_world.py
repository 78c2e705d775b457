"""The PyBullet world: construction from a scene, stepping, rendering, state, placing."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.errors import InputError
from petrictl.scenario.scene import Placement, RobotSpec, load_scene
from petrictl.sim.world import World, WorldError, quat_from_yaw, rects_overlap, yaw_of

SCENE = "nets/blocks3/scene.yaml"


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


@pytest.fixture()
def world(scene):
    with World(scene) as w:
        yield w


@pytest.mark.slow  # the simulator
def test_start_placements_build_stacks_bottom_up(world):
    poses = world.poses()
    red, green, blue = (poses[n][0] for n in ("red", "green", "blue"))
    # green (4 cm tall) on the table at R, red (5 cm) on green, blue on the table at L
    assert green[2] == pytest.approx(0.02, abs=1e-3)
    assert red[2] == pytest.approx(0.04 + 0.025, abs=1e-3)
    assert blue[2] == pytest.approx(0.025, abs=1e-3)
    assert world.scene.region_of(red[:2]) == "R"
    assert world.scene.region_of(green[:2]) == "R"
    assert world.scene.region_of(blue[:2]) == "L"
    world.step(10)
    assert world.contacts("red") == ["green"]
    assert set(world.contacts("green")) == {"red", "table"}
    assert world.contacts("blue") == ["table"]


@pytest.mark.slow  # the simulator
def test_the_start_scene_is_stable(world):
    before = world.poses()
    world.step(480)  # 2 s
    after = world.poses()
    for name in before:
        assert np.linalg.norm(after[name][0] - before[name][0]) < 1e-3
    assert world.is_still()


@pytest.mark.slow  # the simulator
def test_render_gives_rgb_depth_in_metres_and_segmentation(world, scene):
    rgb, depth, seg = world.render()
    cam = scene.camera
    assert rgb.shape == (cam.height, cam.width, 3) and rgb.dtype == np.uint8
    assert depth.shape == (cam.height, cam.width) and depth.dtype == np.float32
    assert seg.shape == (cam.height, cam.width)
    # the top face centre of blue, through the scene's camera model
    pos = world.pose("blue")[0]
    top = pos + np.array([0.0, 0.0, 0.025])
    u, v = cam.project([top])[0]
    iu, iv = int(u), int(v)
    assert seg[iv, iu] == world.object_id("blue")
    eye, target = np.array(cam.eye), np.array(cam.target)
    axis = (target - eye) / np.linalg.norm(target - eye)
    assert float(depth[iv, iu]) == pytest.approx(float(np.dot(top - eye, axis)), abs=0.01)
    r, g, b = (int(c) for c in rgb[iv, iu])
    assert b > 2 * max(r, g)  # blue looks blue
    # every block is in view at the start, and the table and robot are not block-coloured
    for name in world.object_names:
        assert (seg == world.object_id(name)).sum() > 50, name
    assert (seg == world.plane).sum() > 0.5 * seg.size
    for body in (world.plane, world.robot):
        px = rgb[seg == body].astype(int)
        saturation = px.max(axis=1) - px.min(axis=1)
        assert np.percentile(saturation, 99) < 40, body


@pytest.mark.slow  # the simulator
def test_save_and_restore_state(world):
    sid = world.save_state()
    before = world.poses()
    world.place_object("blue", Placement("C"))
    world.settle(240)
    assert world.scene.region_of(world.pose("blue")[0][:2]) == "C"
    world.restore_state(sid)
    for name, (pos, _q) in world.poses().items():
        assert np.allclose(pos, before[name][0], atol=1e-6)


@pytest.mark.slow  # the simulator
def test_settle_is_bounded_and_reports(world):
    world.p.resetBaseVelocity(world.object_id("blue"), [0.5, 0, 0], [0, 0, 0])
    assert world.settle(2) is False
    assert world.settle(960) is True
    assert world.is_still()


@pytest.mark.slow  # the simulator
def test_same_seed_same_world(scene):
    with World(scene, seed=3) as a, World(scene, seed=3) as b, World(scene, seed=4) as c:
        assert a.rng.random() == b.rng.random() != c.rng.random()
        for w in (a, b):
            w.p.resetBaseVelocity(w.object_id("red"), [0.3, 0.1, 0], [0, 0, 2])
            w.step(300)
        for name in a.object_names:
            assert np.array_equal(a.pose(name)[0], b.pose(name)[0])


@pytest.mark.slow  # the simulator
def test_place_object_on_supports_and_turned(world):
    world.place_object("red", Placement("CR"))
    world.place_object("blue", Placement("CL"))
    world.place_object("green", Placement("C", on=("blue", "red")))
    assert world.settle(720)
    green, _q = world.pose("green")
    assert green[2] == pytest.approx(0.05 + 0.02, abs=2e-3)
    assert world.scene.region_of(green[:2]) == "C"
    assert sorted(world.contacts("green")) == ["blue", "red"]
    world.place_object("green", Placement("CR", on=("red",), yaw=15))
    assert world.settle(720)
    assert math.degrees(yaw_of(world.pose("green")[1])) == pytest.approx(15, abs=0.5)
    assert world.contacts("green") == ["red"]


@pytest.mark.slow  # the simulator
def test_in_workspace(world):
    assert all(world.in_workspace(n) for n in world.object_names)
    world.p.resetBasePositionAndOrientation(world.object_id("blue"), [2.0, 2.0, 0.025],
                                            [0, 0, 0, 1])
    assert not world.in_workspace("blue")
    world.p.resetBasePositionAndOrientation(world.object_id("blue"), [0.5, 0.3, -0.2],
                                            [0, 0, 0, 1])
    assert not world.in_workspace("blue")


@pytest.mark.slow  # the simulator
def test_unknown_names_are_input_errors(world):
    with pytest.raises(InputError, match="no object 'yellow'"):
        world.place_object("yellow", Placement("C"))
    with pytest.raises(InputError, match="unknown region 'X'"):
        world.place_object("red", Placement("X"))
    with pytest.raises(KeyError):
        world.object_id("yellow")


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=-3.1, max_value=3.1))
def test_yaw_round_trip(yaw):
    q = quat_from_yaw(yaw)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    assert yaw_of(q) == pytest.approx(yaw, abs=1e-9)


def _corners(c, h, yaw):
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [(c[0] + cy * u - sy * v, c[1] + sy * u + cy * v)
            for u, v in ((-h[0], -h[1]), (h[0], -h[1]), (h[0], h[1]), (-h[0], h[1]))]


def _clip_area(p, q):
    """Plain reference: the area of convex polygon ``p`` clipped by convex polygon ``q``
    (Sutherland-Hodgman, both counter-clockwise)."""
    out = list(p)
    for (ax, ay), (bx, by) in zip(q, q[1:] + q[:1], strict=True):
        def side(pt, ax=ax, ay=ay, bx=bx, by=by):
            return (bx - ax) * (pt[1] - ay) - (by - ay) * (pt[0] - ax)

        src, out = out, []
        for i, cur in enumerate(src):
            prev = src[i - 1]
            sc, sp = side(cur), side(prev)
            if sc >= 0:
                if sp < 0:
                    t = sp / (sp - sc)
                    out.append((prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])))
                out.append(cur)
            elif sp >= 0:
                t = sp / (sp - sc)
                out.append((prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])))
        if not out:
            return 0.0
    return 0.5 * abs(sum(x1 * y2 - x2 * y1
                         for (x1, y1), (x2, y2) in zip(out, out[1:] + out[:1], strict=True)))


rect = st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.floats(0.005, 0.08),
                 st.floats(0.005, 0.08), st.floats(-3.1, 3.1))


@settings(max_examples=200, deadline=None)
@given(rect, rect)
def test_rects_overlap_agrees_with_a_polygon_reference(a, b):
    c1, h1, y1 = np.array(a[:2]), np.array(a[2:4]), a[4]
    c2, h2, y2 = np.array(b[:2]), np.array(b[2:4]), b[4]
    got = rects_overlap(c1, h1, y1, c2, h2, y2)
    assert got == rects_overlap(c2, h2, y2, c1, h1, y1)  # symmetric
    if _clip_area(_corners(c1, h1, y1), _corners(c2, h2, y2)) > 1e-9:
        assert got
    if _clip_area(_corners(c1, h1 + 1e-4, y1), _corners(c2, h2 + 1e-4, y2)) == 0.0:
        assert not got  # apart by more than touching


@pytest.mark.slow  # the simulator
def test_a_second_block_in_a_region_goes_beside_the_first(world, scene):
    # blue stands on L's centre; red put "at L" goes beside it, inside L, with finger room
    world.place_object("red", Placement("L"))
    assert world.settle(480)
    red, blue = world.pose("red")[0], world.pose("blue")[0]
    assert scene.region_of(red[:2]) == "L"
    assert math.dist(red[:2], blue[:2]) >= 0.05 + 0.003
    assert "blue" not in world.contacts("red")
    # a third one still finds room in L (less of it), and C, 3 cm across, has none for two
    world.place_object("green", Placement("L"))
    assert world.settle(480)
    assert scene.region_of(world.pose("green")[0][:2]) == "L"
    assert world.contacts("green") == ["table"]
    world.place_object("red", Placement("C"))
    assert world.find_free_spot("blue", "C", scene.regions["C"].center, 0.0) is None
    assert world.blocking("blue", scene.regions["C"].center, 0.0) == ["red"]
    assert world.blocking("blue", scene.regions["CL"].center, 0.0) == []


@pytest.mark.slow  # the simulator
def test_gui_without_a_display_is_refused_cleanly(scene, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(WorldError, match="needs a display") as info:
        World(scene, gui=True)
    assert info.value.exit_code == 2


@pytest.mark.slow  # the simulator
def test_a_robot_urdf_that_is_not_there(scene):
    bad = replace(scene, robot=RobotSpec(urdf="nope/robot.urdf"))
    with pytest.raises(InputError, match=r"nope/robot\.urdf"):
        World(bad)
