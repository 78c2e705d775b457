"""Run logs for the report tests, made by real runs of the execution loop in a FakeWorld
(fast, no simulator): the paper's VI-B run (misaligned green, the correction taught) and a
30-action run (the person undoes t1 every time)."""

from __future__ import annotations

from pathlib import Path

from conftest import NETS, blocks3
from fakeworld import FakeLearner, FakeWorld

from petrictl.io import read_net
from petrictl.run.levels import level_planner
from petrictl.run.log import RunLog, library_versions
from petrictl.run.loop import Limits, default_planner, execute
from petrictl.scenario.perturbation import load_perturbations, perturbations_from_data
from petrictl.scenario.script import load_script

VIB = NETS / "blocks3" / "perturb" / "vi-b.yaml"
FIX = NETS / "blocks3" / "demos" / "fix-green.yaml"
#: The person puts red back on green after every t1: the robot repeats t1 until its budget.
UNDO_T1 = {"perturbations": [{"when": "after", "action": "t1", "times": 40,
                              "move": [{"object": "red", "to": "R", "on": ["green"]}]}]}


def vib_log(path: Path, *, generalise: bool = False) -> Path:
    """The VI-B run (taught, learned, goal reached) logged to ``path``; ``generalise``:
    the lesson also learns its error state's pose twin (green turned at C on red)."""
    net = blocks3()
    world = FakeWorld(net)
    fix = load_script(FIX)
    execute(net, world, on_unknown=lambda situation: fix,
            extender=FakeLearner(world, generalise=generalise),
            perturbations=load_perturbations(VIB), listener=RunLog(path),
            start={"seed": 7, "versions": library_versions(),
                   "options": {"scene": "nets/blocks3/scene.yaml", "case": "vi-b-teach"}})
    return path


def thirty_action_log(path: Path) -> Path:
    """A run that gives up after 30 actions, replanning after each, logged to ``path``."""
    net = blocks3()
    execute(net, FakeWorld(net), perturbations=perturbations_from_data(UNDO_T1, "undo-t1"),
            limits=Limits(max_actions=30, attempts_per_error=100), listener=RunLog(path),
            start={"seed": 1, "versions": library_versions(), "options": {}})
    return path


HIER = NETS / "hier" / "task.yaml"


def hier_log(path: Path) -> Path:
    """A run of the hierarchical nets/hier task by level (sub-tasks tower and line), red
    taken off the tower while the robot is in the line, logged to ``path``."""
    net = read_net(HIER)
    moved = {"perturbations": [{"when": "after", "action": "line.move_blue",
                                "move": {"object": "red", "to": "L"}}]}
    execute(net, FakeWorld(net), perturbations=perturbations_from_data(moved, "red-off"),
            listener=RunLog(path), levels=level_planner(HIER, net, default_planner),
            start={"seed": 1, "versions": library_versions(),
                   "options": {"net_file": str(HIER)}})
    return path
