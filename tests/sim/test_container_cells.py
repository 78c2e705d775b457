"""A grid position inside a container (issue 27's palletizing): a region whose centre lies
over a tray's floor is a *cell* of it, and a placement ``{at: CELL, in: tray}`` goes to the
cell's centre, where the state abstraction sees the object ``at: CELL`` again; the region
the tray stands in still means "anywhere in it" (the free spot). Geometry only: the poses
come from a :class:`Belief`, no simulator."""

from __future__ import annotations

import pytest

from petrictl.learn.abstraction import abstract_states
from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim.belief import Belief

SCENE = "nets/suite/palletizing/scene.yaml"
CELLS = ("G1", "G2", "G3", "G4")


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def _start(scene) -> Belief:
    """Every object where the scene starts it (the tray at T, the boxes on the table)."""
    poses = {}
    for obj in scene.objects:
        x, y = scene.regions[obj.start.at].center
        poses[obj.name] = ((x, y, obj.size[2] / 2), 0.0)
    return Belief.from_poses(scene, poses, sigma=0.001)


@pytest.mark.parametrize("cell", CELLS)
def test_a_cell_of_the_tray_is_where_the_placement_goes(scene, cell):
    view = _start(scene)
    assert view.cell_in("tray", cell) == pytest.approx(scene.regions[cell].center)
    pos, _ = view.placement_pose("red", Placement(cell, inside="tray"))
    assert tuple(pos[:2]) == pytest.approx(scene.regions[cell].center)
    assert pos[2] == pytest.approx(view.floor_top("tray") + 0.02)


def test_the_region_the_tray_stands_in_and_a_region_outside_it_are_no_cells(scene):
    view = _start(scene)
    assert view.cell_in("tray", "T") is None  # anywhere in the tray: the free spot
    assert view.cell_in("tray", "S1") is None
    pos, _ = view.placement_pose("red", Placement("T", inside="tray"))
    assert tuple(pos[:2]) == pytest.approx(scene.regions["T"].center)


def test_a_box_put_in_a_cell_is_seen_at_the_cell_in_the_tray(scene):
    view = _start(scene)
    poses = {n: (view.pose(n)[0], view.pose(n)[1]) for n in scene.object_names}
    for box, cell in zip(("red", "yellow", "green", "blue"), CELLS, strict=True):
        poses[box] = view.placement_pose(box, Placement(cell, inside="tray"))
    states = abstract_states(poses, scene)
    for box, cell in zip(("red", "yellow", "green", "blue"), CELLS, strict=True):
        s = states[box]
        assert (s.at, s.on, dict(s.attrs).get("in")) == (cell, (), "tray"), s
    assert states["tray"].at == "T"
