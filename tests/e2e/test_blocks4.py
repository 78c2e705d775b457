"""End to end in the simulator, with the camera: disturbances on the four-block task.

For each error of ``nets/blocks4/perturb/`` (a disturbance of an object the current action
does not touch, an unknown state before the first action, a mixed error): a run taught by
the matching script of ``nets/blocks4/demos/`` reaches the goal and saves the extended
net; ``check --against`` the original passes; a second run with the same perturbation and
``--on-unknown stop`` reaches the goal alone, by the learned recovery. A bad correction is
refused by the check with a witness and nothing is written. Each run takes 10-60 s.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli
from petrictl.io import read_net

ROOT = Path(__file__).resolve().parents[2]
B4 = ROOT / "nets" / "blocks4"
NET, SCENE = B4 / "net.yaml", B4 / "scene.yaml"

pytestmark = pytest.mark.slow


def petrictl(*args: object) -> tuple[int, dict, str]:
    res = CliRunner().invoke(cli, [str(a) for a in args])
    data = json.loads(res.stdout) if res.stdout.strip().startswith("{") else {}
    return res.exit_code, data, res.output


CASES = [
    # perturbation, teaching script, the kinds of the transitions the lesson adds
    ("yellow-off", "fix-yellow", ["disturbance", "recovery"]),
    ("blue-off-start", "fix-blue", ["disturbance", "recovery"]),
    ("mixed", "fix-mixed", ["disturbance", "outcome", "recovery", "recovery"]),
]


@pytest.mark.parametrize(("perturb", "fix", "kinds"), CASES, ids=[c[0] for c in CASES])
def test_a_taught_error_is_recovered_alone_next_time(tmp_path, perturb, fix, kinds) -> None:
    saved = tmp_path / "extended.yaml"
    # --exact: the lesson is exactly the subnet the recording shows (no pose twins)
    code, taught, _ = petrictl("run", NET, "--scene", SCENE, "--perturb",
                               B4 / "perturb" / f"{perturb}.yaml", "--teach",
                               B4 / "demos" / f"{fix}.yaml", "--save", saved, "--exact",
                               "--json")
    assert code == 0 and taught["reached_goal"], taught.get("reason")
    (lesson,) = taught["learned"]
    net = read_net(saved)
    assert sorted(net.transition(t).kind for t in lesson["added_transitions"]) == kinds
    assert taught["errors"][0]["kind"] == "unknown"
    if perturb == "blue-off-start":
        assert taught["errors"][0]["after"] is None
    code, check, _ = petrictl("check", saved, "--against", NET, "--json")
    assert code == 0 and check["sound"], check["violations"]
    assert check["kind_counts"]["disturbance"] == 1
    code, alone, _ = petrictl("run", saved, "--scene", SCENE, "--perturb",
                              B4 / "perturb" / f"{perturb}.yaml", "--on-unknown", "stop",
                              "--json")
    assert code == 0 and alone["reached_goal"], alone.get("reason")
    assert alone["learned"] == [] and [e["kind"] for e in alone["errors"]] == ["known"]
    recoveries = {t for t in lesson["added_transitions"]
                  if net.transition(t).kind == "recovery"}
    assert recoveries <= set(alone["actions"])
    # without the lesson, the same run needs help
    code, stuck, _ = petrictl("run", NET, "--scene", SCENE, "--perturb",
                              B4 / "perturb" / f"{perturb}.yaml", "--on-unknown", "stop",
                              "--json")
    assert code == 1 and stuck["verdict"] == "needs help"


def test_a_generalised_lesson_adds_each_error_state_with_its_pose_twin(tmp_path) -> None:
    saved = tmp_path / "extended.yaml"
    code, taught, _ = petrictl("run", NET, "--scene", SCENE, "--perturb",
                               B4 / "perturb" / "yellow-off.yaml", "--teach",
                               B4 / "demos" / "fix-yellow.yaml", "--save", saved, "--json")
    assert code == 0 and taught["reached_goal"], taught.get("reason")
    (lesson,) = taught["learned"]
    net = read_net(saved)
    states = [net.place(p).state for p in lesson["added_places"]]
    assert len(states) == 2
    seen, twin = states
    assert (seen.object, seen.at, seen.on) == (twin.object, twin.at, twin.on)
    assert {dict(seen.attrs).get("pose"), dict(twin.attrs).get("pose")} == {None, "turned"}
    kinds = sorted(net.transition(t).kind for t in lesson["added_transitions"])
    assert kinds == ["disturbance", "disturbance", "recovery", "recovery"]
    code, check, _ = petrictl("check", saved, "--against", NET, "--json")
    assert code == 0 and check["sound"], check["violations"]


def test_a_bad_correction_of_a_disturbance_is_refused_with_a_witness(tmp_path) -> None:
    # taught in a run: refused, the run needs help, the saved net is the original
    saved = tmp_path / "extended.yaml"
    code, data, _ = petrictl("run", NET, "--scene", SCENE, "--perturb",
                             B4 / "perturb" / "yellow-off.yaml", "--teach",
                             B4 / "demos" / "bad-fix-yellow.yaml", "--save", saved, "--json")
    assert code == 1 and data["verdict"] == "needs help"
    assert "refused by the recovery check" in data["reason"]
    assert "option_to_complete" in data["reason"] and "witness: t5" in data["reason"]
    assert read_net(saved).same_as(read_net(NET))
    # learned from a recording with learn --extend: exit 1, nothing written
    rec = tmp_path / "bad"
    code, _, out = petrictl("record", "--scene", SCENE, "--script",
                            B4 / "demos" / "bad-fix-yellow.yaml", "-o", rec)
    assert code == 0, out
    base = tmp_path / "net.yaml"
    shutil.copy(NET, base)
    before = base.read_bytes()
    code, data, _ = petrictl("learn", "--extend", base, "--failed", "t1", "--expected",
                             "p2,p3,p4,p5", rec, "--scene", SCENE, "--json")
    assert code == 1 and data["refused"] and not data["written"]
    assert data["kind"] == "disturbance"
    (v,) = [v for v in data["check"]["violations"] if v["rule"] == "option_to_complete"]
    assert data["disturbance"] in v["witness"] and v["marking"].get("p11") == 1
    assert base.read_bytes() == before and not Path(f"{base}.history.jsonl").exists()
