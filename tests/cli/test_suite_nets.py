"""The suite's tasks (nets/suite/*/): each README's hand count of the reachability graph is
what `petrictl reach` finds, each committed net is sound (`petrictl check`), and no fault
model has the person carry a container."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli
from petrictl.scenario.faults import load_faults
from petrictl.scenario.scene import load_scene

SUITE = Path(__file__).resolve().parents[2] / "nets" / "suite"
TASKS = sorted(p.name for p in SUITE.iterdir() if (p / "net.yaml").is_file())
#: The fault kinds in which the person carries an object somewhere.
PERSON_MOVES = ("move-known", "move-off", "move-region")
HAND_COUNT = re.compile(r"Reachability graph: \*\*(\d+) markings, (\d+) edges\*\*")


def petrictl(*args: object) -> tuple[int, dict]:
    res = CliRunner().invoke(cli, [str(a) for a in args])
    return res.exit_code, json.loads(res.stdout)


def test_the_suite_has_its_tasks():
    assert {"align", "hanoi", "pyramid", "place-red-in-green", "packing"} <= set(TASKS)
    for task in TASKS:
        for name in ("scene.yaml", "faults.yaml", "README.md"):
            assert (SUITE / task / name).is_file(), (task, name)
        assert list((SUITE / task / "demos").glob("*.yaml")), task


@pytest.mark.parametrize("task", TASKS)
def test_the_hand_count_in_the_readme_is_the_reachability_graph(task):
    (count,) = HAND_COUNT.findall((SUITE / task / "README.md").read_text())
    code, data = petrictl("reach", SUITE / task / "net.yaml", "--json")
    assert code == 0
    assert (data["states"], data["edges"]) == (int(count[0]), int(count[1]))


@pytest.mark.parametrize("task", TASKS)
def test_the_suite_net_is_sound(task):
    code, data = petrictl("check", SUITE / task / "net.yaml", "--json")
    assert code == 0 and data["sound"], data["violations"]


@pytest.mark.parametrize("task", sorted(p.name for p in SUITE.iterdir()
                                        if (p / "faults.yaml").is_file()))
def test_the_person_of_a_suite_fault_model_never_carries_a_container(task):
    """A person's move of a bowl or a tray with something in it is refused by the world
    ("the person does not carry green with red in it"), so a fault model that may draw one
    turns an episode into a crash: where the scene has a container, every person's move
    names the objects it may take, and none is a container."""
    scene = load_scene(SUITE / task / "scene.yaml")
    containers = {o.name for o in scene.objects if o.container}
    for kind in load_faults(SUITE / task / "faults.yaml").kinds:
        if containers and kind.kind in PERSON_MOVES:
            assert kind.objects and not containers & set(kind.objects), (task, kind.kind)
