"""End to end in the simulator: the twelve-block task of three sub-tasks (nets/hier12).

The task net (learned with ``learn --subtask`` from one demonstration of the whole task)
has three transitions refined by the sub-task nets swap, tower and pyramid. It runs clean;
a known error inside the tower is recovered inside the tower (the run plans by level); an
unknown error inside the swap is taught, and the lesson is stored in the swap's own file
(not the task's); then a second task made of the swap and the pyramid recovers from the
same error alone. The robot senses the simulator's ground truth (``--sense truth``) and
learns the lesson from the pose trace (``--learn-from trace``): with the camera, the first
look over the twelve blocks already misreads five of them (also with ``--noise clean``)
and the run stops before its first action (see docs/hierarchy.md). Each run takes 10-30 s.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli
from petrictl.io import read_net

H12 = Path(__file__).resolve().parents[2] / "nets" / "hier12"

pytestmark = pytest.mark.slow


def petrictl(*args: object) -> tuple[int, dict, str]:
    res = CliRunner().invoke(cli, [str(a) for a in args])
    data = json.loads(res.stdout) if res.stdout.strip().startswith("{") else {}
    return res.exit_code, data, res.output


def run(net: Path, *extra: object) -> tuple[int, dict, str]:
    return petrictl("run", net, "--scene", net.parent / "scene.yaml", "--sense", "truth",
                    *extra)


def test_the_twelve_block_task_runs_clean_naming_the_sub_task_level():
    code, _, out = run(H12 / "net.yaml")
    assert code == 0 and "goal reached" in out
    assert "act 1: in sub-task swap: swap.t1" in out
    assert "in sub-task tower: tower.t4" in out and "in sub-task pyramid: pyramid.t4" in out


def test_a_known_error_inside_the_tower_is_recovered_by_replanning():
    code, data, _ = run(H12 / "net.yaml", "--perturb", H12 / "perturb" / "cyan-back.yaml",
                        "--json")
    assert code == 0 and data["reached_goal"], data.get("reason")
    [error] = data["errors"]
    assert (error["kind"], error["after"], error["level"]) == ("known", "tower.t2", "tower")
    assert not data["learned"]
    # recovered inside the tower first (its remaining steps), then the level above: the
    # pyramid, a sub-task not entered yet, one step of the top net's plan
    assert error["plan"] == ["tower.t2", "tower.t3", "tower.t4", "pyramid"]
    assert data["plans"][0] == ["swap", "tower", "pyramid"]
    assert set(data["levels"]) == {"swap", "tower", "pyramid"}


def test_a_lesson_taught_inside_the_swap_is_known_to_another_task_that_uses_it(tmp_path):
    here = tmp_path / "hier12"
    shutil.copytree(H12, here)
    task, swap = here / "net.yaml", here / "sub" / "swap.yaml"
    task_before, swap_before = task.read_bytes(), read_net(swap)
    code, taught, _ = run(task, "--perturb", here / "perturb" / "red-off.yaml", "--teach",
                          here / "demos" / "fix-red.yaml", "--learn-from", "trace",
                          "--exact", "--save", task, "--json")
    assert code == 0 and taught["reached_goal"], taught.get("reason")
    assert taught["errors"][0]["kind"] == "unknown"
    assert taught["errors"][0]["after"] == "swap.t1"
    assert taught["errors"][0]["level"] == "swap"
    assert len(taught["learned"]) == 1
    # the lesson is in the swap's file (its history keeps undo), the task file is as it was
    assert task.read_bytes() == task_before
    learned = read_net(swap)
    added = [t for t in learned.transitions if t.id not in swap_before.transition_index]
    assert sorted(t.kind for t in added) == ["outcome", "recovery"]
    assert [t.outcome_of for t in added if t.kind == "outcome"] == ["t1"]
    assert (here / "sub" / "swap.yaml.history.jsonl").is_file()
    # a second task made of the swap and the pyramid: the same error, nobody to teach
    other = here / "swap-pyramid.yaml"
    code, _, out = petrictl("compose", "parallel", swap, here / "sub" / "pyramid.yaml",
                            "-o", other)
    assert code == 0, out
    code, alone, _ = run(other, "--perturb", here / "perturb" / "red-off.yaml",
                         "--on-unknown", "stop", "--json")
    assert code == 0 and alone["reached_goal"], alone.get("reason")
    assert [e["kind"] for e in alone["errors"]] == ["known"]
    assert not alone["learned"]
    # the lesson is the swap's now: the error is recovered inside the swap, by its recovery
    [error] = alone["errors"]
    assert error["level"] == "swap" and error["plan"][0].startswith("swap.")
    assert error["plan"][-1] == "pyramid"
