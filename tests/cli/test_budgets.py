"""One exit-code contract for budgets: every budget of every command, hit, exits 3.

The contract (README, docs/formats.md, ``petrictl --help``): ``0`` success, ``1`` violated /
no plan / goal not reached, ``2`` bad input, ``3`` a budget was hit first. The budgets are
``--max-states`` and ``--timeout`` of the analysis and planning commands and ``--timeout``,
``--max-actions`` and ``--attempts`` of ``run``. The table below holds one case per
(command, budget option); a test finds every such option in the command line, so a new
command with a budget must come with its case here.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import click
import pytest
from click.testing import CliRunner
from conftest import BLOCKS3_YAML, FMS2_PNML, NETS, blocks3
from fakeworld import FakeWorld
from learn_fakes import blocks_poses, write_trace_recording

from petrictl.cli.main import COMMANDS, cli
from petrictl.run import session
from petrictl.scenario.scene import load_scene

#: The options that are budgets, wherever a command has them.
BUDGET_OPTIONS = ("--max-states", "--timeout", "--max-actions", "--attempts", "--max-memory")
SCENE = str(NETS / "blocks3" / "scene.yaml")
PERTURB = NETS / "blocks3" / "perturb"
BIG = str(FMS2_PNML)
GENERATOR = str(NETS / "classic" / "generator.yaml")
KANBAN2 = str(NETS / "mcc" / "Kanban-PT-00002.pnml")

#: (command, budget option) -> arguments that hit that budget.
CASES: dict[tuple[str, str], tuple[str, ...]] = {
    ("query", "--max-states"): ("query", BIG, "EF deadlock", "--max-states", "10"),
    ("query", "--timeout"): ("query", BIG, "EF deadlock", "--timeout", "0"),
    ("query", "--max-memory"): ("query", BIG, "EF deadlock", "--max-memory", "1K"),
    ("mcc", "--timeout"): ("mcc", BIG, "--examination", "StateSpace", "--timeout", "0"),
    ("mcc", "--max-memory"): ("mcc", BIG, "--examination", "StateSpace", "--max-memory", "1K"),
    ("reach", "--max-states"): ("reach", BIG, "--max-states", "10"),
    ("reach", "--max-memory"): ("reach", BIG, "--max-memory", "1K"),
    ("bound", "--max-memory"): ("bound", BIG, "--max-memory", "1K"),
    ("live", "--max-memory"): ("live", BIG, "--max-memory", "1K"),
    ("check", "--max-memory"): ("check", BIG, "--max-memory", "1K"),
    ("plan", "--max-memory"): ("plan", KANBAN2, "--cover", "Pout1=2", "--max-memory", "1K"),
    ("reach", "--timeout"): ("reach", BIG, "--timeout", "0"),
    ("invariants", "--timeout"): ("invariants", BIG, "--timeout", "0"),
    ("bound", "--max-states"): ("bound", BIG, "--max-states", "10"),
    ("bound", "--timeout"): ("bound", BIG, "--timeout", "0"),
    ("live", "--max-states"): ("live", BIG, "--max-states", "10"),
    ("live", "--timeout"): ("live", BIG, "--timeout", "0"),
    ("check", "--max-states"): ("check", BIG, "--max-states", "10"),
    ("check", "--timeout"): ("check", BIG, "--timeout", "0"),
    ("plan", "--max-states"): ("plan", KANBAN2, "--cover", "Pout1=2", "--max-states", "5"),
    ("plan", "--timeout"): ("plan", KANBAN2, "--cover", "Pout1=2", "--timeout", "0"),
    ("learn", "--max-states"): ("learn", "--extend", "{net}", "--failed", "t3", "{fix}",
                                "--from", "trace", "--scene", SCENE, "--max-states", "2"),
    ("learn", "--timeout"): ("learn", "--extend", "{net}", "--failed", "t3", "{fix}",
                             "--from", "trace", "--scene", SCENE, "--timeout", "0"),
    ("run", "--timeout"): ("run", str(BLOCKS3_YAML), "--scene", SCENE, "--timeout", "0"),
    ("run", "--max-actions"): ("run", str(BLOCKS3_YAML), "--scene", SCENE,
                               "--max-actions", "1"),
    ("run", "--attempts"): ("run", str(BLOCKS3_YAML), "--scene", SCENE, "--perturb",
                            str(PERTURB / "vi-a-mu3.yaml"), "--attempts", "0"),
}


def budget_options_in_cli() -> set[tuple[str, str]]:
    """Every (command, option) of the command line whose option is a budget."""
    found = set()
    ctx = click.Context(cli)
    for name in COMMANDS:
        command = cli.get_command(ctx, name)
        if command is None:
            continue
        for param in command.params:
            for opt in getattr(param, "opts", ()):
                if opt in BUDGET_OPTIONS:
                    found.add((name, opt))
    return found


def test_every_budget_of_every_command_has_a_case() -> None:
    assert budget_options_in_cli() == set(CASES)


@pytest.fixture
def fake_world(monkeypatch: pytest.MonkeyPatch) -> None:
    """``run`` acts in a FakeWorld (the exit code is the command's, not the physics')."""
    monkeypatch.setattr(session, "make_world", lambda scene, **kw: FakeWorld(blocks3()))


@pytest.fixture
def files(tmp_path: Path) -> dict[str, str]:
    scene = load_scene(SCENE)
    p = blocks_poses(scene)
    net = tmp_path / "net.yaml"
    shutil.copy(BLOCKS3_YAML, net)
    fix = write_trace_recording(tmp_path / "fix", scene, [p["green_tilted"], p["done"]])
    return {"net": str(net), "fix": str(fix)}


@pytest.mark.parametrize("key", sorted(CASES), ids=lambda k: f"{k[0]}{k[1]}")
def test_a_hit_budget_exits_3_and_says_which(key: tuple[str, str], files: dict[str, str],
                                            fake_world: None) -> None:
    args = [a.format(**files) if a.startswith("{") else a for a in CASES[key]]
    result = CliRunner().invoke(cli, [*args, "--json"])
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        repr(result.exception)
    assert result.exit_code == 3, (result.stdout, result.stderr)
    assert "Traceback" not in result.output
    if key[0] == "run":
        data = json.loads(result.stdout)
        assert data["verdict"] == "gave up"
        assert data["budget"] == key[1].removeprefix("--").replace("-", "_")


def test_run_reasons_that_are_no_budget_exit_1(fake_world: None) -> None:
    """Needs help (an unknown state, --on-unknown stop) is not a budget: exit 1."""
    result = CliRunner().invoke(cli, ["run", str(BLOCKS3_YAML), "--scene", SCENE,
                                      "--perturb", str(PERTURB / "vi-b.yaml"),
                                      "--on-unknown", "stop", "--json"])
    assert result.exit_code == 1, result.output
    assert json.loads(result.stdout)["budget"] is None


def test_an_unbounded_net_without_a_budget_is_violated_not_budget() -> None:
    """``bound`` on the generator answers (unbounded, exit 1): no budget was involved."""
    assert CliRunner().invoke(cli, ["bound", GENERATOR]).exit_code == 1


@pytest.mark.parametrize("command", sorted({c for c, _ in CASES}))
def test_help_says_exit_3_for_each_budget(command: str) -> None:
    text = " ".join(CliRunner().invoke(cli, [command, "--help"]).output.split())
    assert "exit 3" in text, command


def test_the_docs_state_the_same_contract() -> None:
    root = Path(__file__).resolve().parents[2]
    for doc in ("README.md", "docs/formats.md"):
        text = " ".join((root / doc).read_text(encoding="utf-8").split())
        for opt in BUDGET_OPTIONS:
            assert f"`{opt}`" in text, (doc, opt)
        assert "`3` a budget was hit first" in text, doc
    main_help = " ".join(CliRunner().invoke(cli, ["--help"]).output.split())
    for opt in BUDGET_OPTIONS:
        assert opt in main_help, opt
