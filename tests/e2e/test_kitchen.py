"""End to end in the simulator, with the camera: the kitchen task (nets/kitchen), objects
beyond boxes.

Two cups and a block put away into a tray and a bowl, one cup lying on its side: the
shipped net is learned from the two demonstrations of ``demos/`` (recorded with depth) and
is sound; a clean run reaches the goal; the known error of ``perturb/red-back.yaml`` is
replanned; the block taken out of the tray (``perturb/green-out.yaml``) is unknown, taught
by ``demos/fix-green.yaml``, checked, and recovered alone on the next run. The toppled cup
(``perturb/red-toppled.yaml``) is unknown and taught, but the robot has no skill that
stands a cup up: the next run refuses the recovery with that reason. Each run takes 10-60 s.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli
from petrictl.io import read_net

ROOT = Path(__file__).resolve().parents[2]
K = ROOT / "nets" / "kitchen"
NET, SCENE = K / "net.yaml", K / "scene.yaml"

pytestmark = pytest.mark.slow


def petrictl(*args: object) -> tuple[int, dict, str]:
    res = CliRunner().invoke(cli, [str(a) for a in args])
    data = json.loads(res.stdout) if res.stdout.strip().startswith("{") else {}
    return res.exit_code, data, res.output


def test_the_shipped_net_is_the_task_with_containers_and_a_lying_cup() -> None:
    net = read_net(NET)
    goal = {net.place(p).state.describe() for p in net.marking_dict(net.goal)}
    assert goal == {"tray at R on the table", "bowl at L on the table", "red at R in tray",
                    "green at R in tray", "blue at L in bowl pose=lying"}
    assert [net.transition(t).name for t in ("t1", "t2", "t3")] == \
        ["move red to R in tray", "move green to R in tray", "move blue to L in bowl lying"]
    code, check, _ = petrictl("check", NET, "--json")
    assert code == 0 and check["sound"]


@pytest.mark.parametrize("perturb", [None, "red-back"])
def test_a_clean_run_and_a_known_error_reach_the_goal(perturb) -> None:
    extra = () if perturb is None else ("--perturb", K / "perturb" / f"{perturb}.yaml")
    code, data, _ = petrictl("run", NET, "--scene", SCENE, *extra, "--on-unknown", "stop",
                             "--json")
    assert code == 0 and data["reached_goal"], data.get("reason")
    if perturb:
        assert [e["kind"] for e in data["errors"]] == ["known"]


def _taught_then_alone(tmp_path: Path, perturb: str, fix: str) -> tuple[int, dict, str]:
    """Run with ``perturb``, taught by ``fix`` (the lesson must pass the check), then the
    extended net again with the same perturbation and no teacher: its exit, JSON, text."""
    saved = tmp_path / "extended.yaml"
    perturbation = K / "perturb" / f"{perturb}.yaml"
    code, taught, _ = petrictl("run", NET, "--scene", SCENE, "--perturb", perturbation,
                               "--teach", K / "demos" / f"{fix}.yaml", "--save", saved,
                               "--exact", "--json")
    assert code == 0 and taught["reached_goal"], taught.get("reason")
    assert taught["errors"][0]["kind"] == "unknown"
    code, check, _ = petrictl("check", saved, "--against", NET, "--json")
    assert code == 0 and check["sound"], check["violations"]
    return petrictl("run", saved, "--scene", SCENE, "--perturb", perturbation,
                    "--on-unknown", "stop", "--json")


def test_a_block_taken_out_of_the_tray_is_taught_then_recovered_alone(tmp_path) -> None:
    code, alone, _ = _taught_then_alone(tmp_path, "green-out", "fix-green")
    assert code == 0 and alone["reached_goal"], alone.get("reason")
    assert alone["learned"] == [] and [e["kind"] for e in alone["errors"]] == ["known"]


def test_a_toppled_cup_is_taught_but_not_stood_up_by_the_robot(tmp_path) -> None:
    code, alone, out = _taught_then_alone(tmp_path, "red-toppled", "fix-red")
    # the recovery is refused every time: the run gives up (its attempts are a budget)
    assert code == 3 and alone["verdict"] == "gave up" and not alone["reached_goal"]
    assert "cannot stand red up: it lies on its side" in out
