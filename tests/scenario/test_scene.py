"""Scenes and demonstration scripts: reading, refusing bad files, the camera model."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.errors import FormatError, InputError
from petrictl.scenario.scene import Camera, Placement, load_scene, parse_scene
from petrictl.scenario.script import load_script, parse_script

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "nets" / "blocks3" / "scene.yaml"
DEMOS = ROOT / "nets" / "blocks3" / "demos"


def test_blocks3_scene_is_the_papers_setup() -> None:
    scene = load_scene(SCENE)
    assert scene.object_names == ("red", "green", "blue")
    assert scene.object("red").start == Placement("R", ("green",))
    assert scene.object("blue").start.at == "L"
    assert list(scene.regions) == ["L", "CL", "C", "CR", "R"]
    # the robot looks along +x, so its left (L) is +y
    y = {name: r.center[1] for name, r in scene.regions.items()}
    assert y["L"] > y["CL"] > y["C"] > y["CR"] > y["R"]
    assert scene.goal is not None and scene.goal["green"].on == ("blue", "red")


def test_region_of_uses_nearest_centre_within_radius() -> None:
    scene = load_scene(SCENE)
    assert scene.region_of((0.5, 0.06)) == "CL"
    assert scene.region_of((0.5, -0.045)) == "CR"
    assert scene.region_of((0.5, 0.01)) == "C"
    assert scene.region_of((0.5, 0.18)) is None  # between CL and L: no region
    assert scene.region_of((2.0, 2.0)) is None


def test_target_xy_bridges_supports_and_adds_offset() -> None:
    scene = load_scene(SCENE)
    p = Placement("C", ("blue", "red"), offset=(0.0, 0.01))
    assert scene.target_xy(p, [(0.5, 0.06), (0.5, -0.06)]) == pytest.approx((0.5, 0.01))
    assert scene.target_xy(Placement("L")) == pytest.approx((0.5, 0.30))


def test_camera_matches_pybullet_matrices() -> None:
    import pybullet

    cam = load_scene(SCENE).camera
    vm = pybullet.computeViewMatrix(cam.eye, cam.target, cam.up)
    pm = pybullet.computeProjectionMatrixFOV(cam.fov, cam.aspect, cam.near, cam.far)
    assert np.allclose(vm, cam.view_matrix(), atol=1e-6)
    assert np.allclose(pm, cam.projection_matrix(), atol=1e-6)


def test_camera_target_projects_to_image_centre() -> None:
    cam = load_scene(SCENE).camera
    u, v = cam.project([cam.target])[0]
    assert (u, v) == pytest.approx((cam.width / 2, cam.height / 2))


@settings(max_examples=60, deadline=None)
@given(x=st.floats(0.3, 0.7), y=st.floats(-0.35, 0.35), z=st.floats(0.0, 0.15))
def test_unproject_inverts_project(x: float, y: float, z: float) -> None:
    cam = Camera(eye=(1.1, 0.0, 0.8), target=(0.5, 0.0, 0.02), fov=50)
    u, v = cam.project([(x, y, z)])[0]
    assert cam.unproject_to_plane(u, v, z) == pytest.approx((x, y, z), abs=1e-7)


def test_depth_to_metres_inverts_the_depth_buffer() -> None:
    cam = Camera(eye=(1, 0, 1), target=(0, 0, 0), near=0.1, far=2.0)
    d = np.array([0.5, 1.0, 1.5])
    n, f = cam.near, cam.far
    buf = (f - f * n / d) / (f - n)
    assert cam.depth_to_metres(buf) == pytest.approx(d)


@pytest.mark.parametrize(("text", "needle", "line"), [
    ("regions: {}\nobjects: {a: {start: {at: X}}}\n", "regions", 1),
    ("regions: {X: {center: [0, 0]}}\nobjects:\n  red: {start: {at: Y}}\n",
     "unknown region 'Y'", 3),
    ("regions: {X: {center: [0, 0]}}\nobjects:\n  red: {start: {at: X, on: [b]}}\n",
     "unknown support object 'b'", 3),
    ("regions: {X: {center: [0, 0]}}\nobjects:\n  a: {colour: mauve, start: {at: X}}\n",
     "unknown colour", 3),
    ("regions: {X: {center: [0]}}\nobjects: {a: {start: {at: X}}}\n", "expected 2 numbers", 1),
    ("regions: {X: {center: [0, 0]}}\nobjects: {a: {start: {at: X}}}\nwheels: 3\n",
     "unknown scene key 'wheels'", 3),
])
def test_bad_scenes_are_refused_with_file_and_line(text: str, needle: str, line: int) -> None:
    with pytest.raises(FormatError) as info:
        parse_scene(text, "bad.yaml")
    assert needle in str(info.value)
    assert str(info.value).startswith(f"bad.yaml:{line}:")


def test_missing_scene_file_is_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file"):
        load_scene(tmp_path / "nope.yaml")


def test_colours_accept_names_hex_and_255_triples() -> None:
    scene = parse_scene(
        "regions: {X: {center: [0, 0]}}\nobjects:\n"
        "  a: {colour: '#ff0000', start: {at: X}}\n"
        "  b: {colour: [0, 255, 0], start: {at: X}}\n"
        "  c: {colour: blue, start: {at: X, on: [a]}}\n")
    assert scene.object("a").colour == pytest.approx((1.0, 0.0, 0.0))
    assert scene.object("b").rgb255 == (0, 255, 0)
    assert math.isclose(scene.object("c").colour[2], 0.9)


def test_demo_scripts_read_and_check_against_the_scene() -> None:
    scene = load_scene(SCENE)
    red_first = load_script(DEMOS / "red-first.yaml")
    assert [m.object for m in red_first.moves] == ["red", "blue", "green"]
    assert red_first.moves[2].placement == Placement("C", ("blue", "red"))
    fix = load_script(DEMOS / "fix-green.yaml")
    assert len(fix.setup) == 3 and len(fix.moves) == 1
    assert fix.setup[2].placement.on == ("red",)
    for script in (red_first, fix, load_script(DEMOS / "blue-first.yaml")):
        script.check(scene)


def test_script_naming_unknown_object_is_refused() -> None:
    scene = load_scene(SCENE)
    script = parse_script("moves:\n  - {object: purple, to: C}\n", "s.yaml")
    with pytest.raises(FormatError, match="no object 'purple'"):
        script.check(scene)


def test_script_without_moves_is_refused() -> None:
    with pytest.raises(FormatError, match="no recorded 'moves'"):
        parse_script("setup:\n  - {object: red, to: C}\n", "s.yaml")
