"""The suite's tasks (nets/suite/*/): each README's hand count of the reachability graph is
what `petrictl reach` finds, and each committed net is sound (`petrictl check`)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli

SUITE = Path(__file__).resolve().parents[2] / "nets" / "suite"
TASKS = sorted(p.name for p in SUITE.iterdir() if (p / "net.yaml").is_file())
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
