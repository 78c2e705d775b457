"""Shapes beyond boxes in scenes: cylinders and open containers (bowl, tray), ``in`` and
``pose: lying`` placements, and the bad values refused with the file and line."""

from __future__ import annotations

import math

import pytest

from petrictl.errors import FormatError
from petrictl.scenario.scene import BOWL_SIDES, Placement, data_to_scene, parse_scene, scene_to_data
from petrictl.scenario.script import parse_script

KITCHEN = """\
petrictl_scene: 1
name: kitchen
objects:
  tray:  {shape: tray, colour: orange, inner: [0.14, 0.10], wall_height: 0.035,
          wall_thickness: 0.006, start: {at: R}}
  bowl:  {shape: bowl, colour: purple, inner: 0.11, wall_height: 0.04,
          wall_thickness: 0.006, start: {at: L}}
  cup:   {shape: cylinder, colour: red, radius: 0.025, height: 0.08, start: {at: C}}
  mug:   {shape: cylinder, colour: blue, radius: 0.025, height: 0.07,
          start: {at: R, in: tray, pose: lying}}
  block: {colour: green, size: 0.04, start: {at: CR}}
regions:
  L: {center: [0.5, 0.25], radius: 0.08}
  C: {center: [0.5, 0.0], radius: 0.05}
  CR: {center: [0.55, -0.10], radius: 0.05}
  R: {center: [0.5, -0.25], radius: 0.09}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], fov: 50}
goal:
  cup: {at: R, in: tray}
"""


def test_shapes_read_with_their_sizes_and_bounding_boxes() -> None:
    scene = parse_scene(KITCHEN, "k.yaml")
    tray, bowl, cup = scene.object("tray"), scene.object("bowl"), scene.object("cup")
    assert (tray.shape, bowl.shape, cup.shape, scene.object("block").shape) == \
        ("tray", "bowl", "cylinder", "box")
    assert tray.size == pytest.approx((0.152, 0.112, 0.035))
    assert tray.inner == (0.14, 0.10) and tray.wall == 0.006 and tray.container
    assert bowl.size == pytest.approx((0.122, 0.122, 0.04)) and bowl.round
    assert cup.size == pytest.approx((0.05, 0.05, 0.08)) and cup.round and not cup.container
    assert not tray.round and tray.mass == 0.2 and cup.mass == 0.1
    mug = scene.object("mug").start
    assert mug == Placement("R", (), inside="tray", pose="lying")
    assert scene.goal is not None and scene.goal["cup"].inside == "tray"


def test_a_scene_with_shapes_round_trips_through_its_data() -> None:
    scene = parse_scene(KITCHEN, "k.yaml")
    again = data_to_scene(scene_to_data(scene), "k.yaml")
    assert again.objects == scene.objects
    assert again.goal == scene.goal


def test_container_parts_wall_in_the_inner_footprint() -> None:
    scene = parse_scene(KITCHEN, "k.yaml")
    tray = scene.object("tray")
    parts = tray.parts()
    assert len(parts) == 5  # the floor and four walls
    floor = parts[0]
    assert floor.half[2] == pytest.approx(0.003)
    assert floor.centre[2] - floor.half[2] == pytest.approx(-tray.size[2] / 2)
    for wall in parts[1:]:  # each wall's inner face on the inner footprint's edge
        x, y = wall.centre[:2]
        inner_face = abs(x) - wall.half[0] if abs(x) > abs(y) else abs(y) - wall.half[1]
        assert inner_face == pytest.approx(0.07 if abs(x) > abs(y) else 0.05)
        assert wall.centre[2] + wall.half[2] == pytest.approx(tray.size[2] / 2)
    bowl = scene.object("bowl").parts()
    assert bowl[0].kind == "cylinder" and len(bowl) == 1 + BOWL_SIDES
    for wall in bowl[1:]:
        assert math.hypot(*wall.centre[:2]) - wall.half[0] == pytest.approx(0.055)
    assert scene.object("cup").parts()[0].kind == "cylinder"
    assert tray.inside_footprint((0.069, 0.049)) and not tray.inside_footprint((0.0, 0.051))
    assert scene.object("bowl").inside_footprint((0.035, 0.035))
    assert not scene.object("bowl").inside_footprint((0.045, 0.045))


@pytest.mark.parametrize("old, new, line, words", [
    ("radius: 0.025, height: 0.08", "size: 0.03", 8,
     "object cup: 'size' is not a size of a cylinder (it takes radius, height)"),
    ("radius: 0.025, height: 0.08", "radius: -1, height: 0.08", 8,
     "object cup: 'radius' must be a positive number, not -1"),
    ("colour: green, size: 0.04", "colour: green, radius: 0.04", 11,
     "object block: 'radius' is not a size of a box (it takes size)"),
    ("wall_height: 0.035", "wall_height: 0.01", 4,
     "object tray: 'wall_height' must be more than twice the 'wall_thickness'"),
    ("inner: 0.11", "inner: [0.1, 0.1]", 6,
     "object bowl: a bowl's 'inner' is its inner diameter, a positive number"),
    ("inner: [0.14, 0.10]", "inner: [0.14]", 4,
     "object tray inner (a tray's [x, y]): expected 2 numbers"),
    ("wall_thickness: 0.006, start: {at: R}}", "wall_thickness: 0, start: {at: R}}", 5,
     "object tray: 'wall_thickness' must be a positive number, not 0"),
    ("cup: {at: R, in: tray}", "cup: {at: R, in: block}", 19,
     "goal cup: 'in' names no container of the scene: 'block' (containers: tray, bowl)"),
    ("start: {at: R, in: tray, pose: lying}", "start: {at: R, in: tray, pose: flat}", 10,
     "object mug start: unknown pose 'flat' (expected one of upright, lying)"),
    ("start: {at: R}}", "start: {at: R, in: tray}}", 4,
     "object tray cannot rest on or in itself"),
])
def test_bad_shape_values_are_refused_with_file_and_line(old: str, new: str, line: int,
                                                         words: str) -> None:
    assert old in KITCHEN
    with pytest.raises(FormatError) as exc:
        parse_scene(KITCHEN.replace(old, new, 1), "k.yaml")
    assert str(exc.value).startswith(f"k.yaml:{line}: {words}"), str(exc.value)


def test_a_script_moves_into_a_container_and_refuses_a_non_container() -> None:
    scene = parse_scene(KITCHEN, "k.yaml")
    script = parse_script("moves:\n  - {object: cup, to: R, in: tray}\n"
                          "  - {object: block, to: C, pose: lying}\n", "d.yaml")
    script.check(scene)
    assert script.moves[0].placement.inside == "tray"
    assert script.moves[1].placement.pose == "lying"
    assert script.to_dict()["moves"][0] == {"object": "cup", "to": "R", "on": [], "in": "tray"}
    bad = parse_script("moves:\n  - {object: cup, to: R, in: cup}\n", "d.yaml")
    with pytest.raises(FormatError, match=r"d.yaml:2: moves #1: cup cannot go in 'cup'"):
        bad.check(scene)
