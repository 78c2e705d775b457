"""The shapes beyond boxes in the simulator (nets/kitchen): cylinders and containers as
rigid bodies whose walls collide, and the person putting objects into containers, out of
them, standing a lying cup up and toppling one; a full container is not carried."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from petrictl.errors import InputError
from petrictl.learn.abstraction import abstract_states
from petrictl.net import ObjectState
from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim.person import Person
from petrictl.sim.world import World

SCENE = Path(__file__).resolve().parents[2] / "nets" / "kitchen" / "scene.yaml"
pytestmark = pytest.mark.slow  # the simulator


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def _states(w: World) -> dict[str, ObjectState | None]:
    return abstract_states(w.poses(), w.scene)


def test_the_kitchen_starts_as_its_scene_says(scene) -> None:
    with World(scene) as w:
        st = _states(w)
        assert st["blue"] == ObjectState("blue", "CR", attrs=(("pose", "lying"),))
        assert st["red"] == ObjectState("red", "CL")
        assert st["tray"] == ObjectState("tray", "R")
        assert st["bowl"] == ObjectState("bowl", "L")
        # the bodies are their shapes: the cup's box corner is empty space, the tray's middle
        # is open down to its floor
        up, down = np.array([0, 0, 0.2]), np.array([0, 0, 0.05])
        corner = w.pose("red")[0] + np.array([0.021, 0.021, 0.0])
        ray = w.p.rayTest((corner + up).tolist(), (corner - down).tolist())[0]
        assert ray[0] != w.object_id("red")
        tray = w.pose("tray")[0]
        hit = w.p.rayTest((tray + up).tolist(), (tray - down).tolist())[0]
        assert hit[0] == w.object_id("tray")
        assert hit[3][2] == pytest.approx(0.006, abs=1e-4)  # the floor's top, not the rim


def test_the_walls_of_a_container_hold_what_is_pushed_against_them(scene) -> None:
    with World(scene) as w:
        Person(w).move("green", Placement("R", inside="tray"))
        assert _states(w)["green"] == ObjectState("green", "R", attrs=(("in", "tray"),))
        # slid hard at the far wall: it stops against the wall, still in the tray
        w.p.resetBaseVelocity(w.object_id("green"), [0.0, -1.2, 0.0], [0, 0, 0])
        w.settle(480)
        assert _states(w)["green"] == ObjectState("green", "R", attrs=(("in", "tray"),))
        lo = w.aabb("green")[0][1]
        # the inner face of the tray's wall at -y
        wall = w.pose("tray")[0][1] - scene.object("tray").inner[1] / 2
        assert wall - 0.002 <= lo <= wall + 0.01  # slid to the wall, stopped by it


def test_the_person_puts_objects_in_and_takes_them_out(scene) -> None:
    with World(scene) as w:
        person = Person(w)
        person.move("red", Placement("R", inside="tray"))
        person.move("green", Placement("R", inside="tray"))
        person.move("blue", Placement("L", inside="bowl"))  # stood up from lying
        st = _states(w)
        assert st["red"] == ObjectState("red", "R", attrs=(("in", "tray"),))
        assert st["green"] == ObjectState("green", "R", attrs=(("in", "tray"),))
        assert st["blue"] == ObjectState("blue", "L", attrs=(("in", "bowl"),))
        with pytest.raises(InputError, match="does not carry tray with red, green in it"):
            person.move("tray", Placement("C"))
        person.move("red", Placement("CL"))
        assert _states(w)["red"] == ObjectState("red", "CL")
        person.move("red", Placement("CL", pose="lying"))
        assert _states(w)["red"] == ObjectState("red", "CL", attrs=(("pose", "lying"),))


def test_the_person_topples_a_cup_and_carries_an_empty_bowl(scene) -> None:
    with World(scene) as w:
        person = Person(w)
        person.knock("red", 1.2, 0.0)
        pose = dict((_states(w)["red"] or ObjectState("red")).attrs).get("pose")
        assert pose in ("lying", "tilted")
        person.move("green", Placement("R", inside="tray"))
        person.move("bowl", Placement("C"))
        assert _states(w)["bowl"] == ObjectState("bowl", "C")
