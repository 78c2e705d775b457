"""End to end in the simulator, with the camera: the kitchen task (nets/kitchen), objects
beyond boxes, with ``--noise clean`` and ``--noise realistic``.

Two cups and a block put away into a tray and a bowl, one cup lying on its side. For each
noise, from video: the two demonstrations of ``demos/`` are recorded (with depth), the net
learned from them is the shipped one and is sound, and it plans; a run reaches the goal;
the known error of ``perturb/red-back.yaml`` is replanned; the block taken out of the tray
(``perturb/green-out.yaml``) and the cup toppled in it (``perturb/red-toppled.yaml``) are
unknown, taught by ``demos/fix-green.yaml`` and ``demos/fix-red.yaml``, checked, and
recovered alone on the next run (the robot stands the toppled cup up: sim/standup.py).
Each run takes 10-60 s.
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


#: One xdist group per noise: each noise's recordings and learned net are made once, on the
#: worker that runs all of that noise's tests, instead of on both workers.
NOISES = [pytest.param(n, marks=pytest.mark.xdist_group(f"kitchen-{n}"))
          for n in ("clean", "realistic")]


@pytest.fixture(scope="module", params=NOISES)
def learned(request, tmp_path_factory) -> tuple[str, Path]:
    """``(noise, net)``: the net learned from the two demonstrations recorded (with depth)
    with that noise, checked sound and planned."""
    noise = request.param
    tmp = tmp_path_factory.mktemp(f"kitchen-{noise}")
    for k, script in enumerate(("task", "task-2"), 1):
        code, _, out = petrictl("record", "--scene", SCENE, "--script",
                                K / "demos" / f"{script}.yaml", "--depth", "--noise", noise,
                                "-o", tmp / f"d{k}")
        assert code == 0, out
    net = tmp / "net.yaml"
    code, _, out = petrictl("learn", tmp / "d1", tmp / "d2", "--scene", SCENE,
                            "--noise", noise, "-o", net)
    assert code == 0, out
    shipped, got = read_net(NET), read_net(net)
    assert [t.name for t in got.transitions] == [t.name for t in shipped.transitions]
    assert {p.state.describe() for p in got.places} == \
        {p.state.describe() for p in shipped.places}
    code, check, _ = petrictl("check", net, "--json")
    assert code == 0 and check["sound"]
    code, _, out = petrictl("plan", net)
    assert code == 0 and "t1" in out, out
    return noise, net


@pytest.mark.parametrize("perturb", [None, "red-back"])
def test_a_clean_run_and_a_known_error_reach_the_goal(learned, perturb) -> None:
    noise, net = learned
    extra = () if perturb is None else ("--perturb", K / "perturb" / f"{perturb}.yaml")
    code, data, _ = petrictl("run", net, "--scene", SCENE, *extra, "--noise", noise,
                             "--on-unknown", "stop", "--json")
    assert code == 0 and data["reached_goal"], data.get("reason")
    assert [e["kind"] for e in data["errors"]] == ([] if perturb is None else ["known"])


def _taught_then_alone(learned: tuple[str, Path], tmp_path: Path, perturb: str,
                       fix: str) -> tuple[int, dict, str]:
    """Run with ``perturb``, taught by ``fix`` (the lesson must pass the check), then the
    extended net again with the same perturbation and no teacher: its exit, JSON, text."""
    noise, net = learned
    saved = tmp_path / "extended.yaml"
    perturbation = K / "perturb" / f"{perturb}.yaml"
    code, taught, _ = petrictl("run", net, "--scene", SCENE, "--perturb", perturbation,
                               "--noise", noise, "--teach", K / "demos" / f"{fix}.yaml",
                               "--save", saved, "--exact", "--json")
    assert code == 0 and taught["reached_goal"], taught.get("reason")
    assert taught["errors"][0]["kind"] == "unknown"
    code, check, _ = petrictl("check", saved, "--against", net, "--json")
    assert code == 0 and check["sound"], check["violations"]
    return petrictl("run", saved, "--scene", SCENE, "--perturb", perturbation,
                    "--noise", noise, "--on-unknown", "stop", "--json")


@pytest.mark.parametrize("perturb, fix", [("green-out", "fix-green"), ("red-toppled", "fix-red")])
def test_an_unknown_error_is_taught_then_recovered_alone(learned, tmp_path, perturb,
                                                         fix) -> None:
    """The block taken out of the tray, and the cup toppled in it (the robot stands it up:
    on the old main that recovery was refused, "cannot stand red up")."""
    code, alone, _ = _taught_then_alone(learned, tmp_path, perturb, fix)
    assert code == 0 and alone["reached_goal"], alone.get("reason")
    assert alone["learned"] == [] and [e["kind"] for e in alone["errors"]] == ["known"]
