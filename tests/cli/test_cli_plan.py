"""Tests for ``petrictl plan``: the paper's cases through the command line, exit codes,
JSON, text output and the tree picture."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli
from petrictl.io import read_net, write_net

ROOT = Path(__file__).resolve().parents[2]
BLOCKS = str(ROOT / "nets" / "blocks3" / "net.yaml")
VIB = str(ROOT / "tests" / "data" / "nets" / "blocks3-vib.yaml")
KANBAN = ROOT / "tests" / "data" / "Kanban-PT-02000.pnml"


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, ["plan", *args])
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        result.exception
    return result.exit_code, result.stdout, result.stderr


def plan_json(*args: str) -> dict:
    code, out, err = run(*args, "--json")
    assert code == 0, err
    return json.loads(out)


@pytest.fixture(scope="module")
def kanban2(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Kanban-PT-00002 as a file: the contest model with N = 2."""
    net = read_net(KANBAN)
    m = net.initial.copy()
    m[m == 2000] = 2
    path = tmp_path_factory.mktemp("kanban") / "kanban2.pnml"
    write_net(net.with_marking("initial", m), path)
    return str(path)


# ----- the paper's cases ------------------------------------------------------------------
def test_mu1_all() -> None:
    data = plan_json(BLOCKS, "--all")
    assert data["paths"] == [["t1", "t2", "t3"], ["t2", "t1", "t3"]]
    assert data["from"] == {"p1": 1, "p2": 1, "p3": 1}
    assert data["to"] == {"p7": 1, "p8": 1, "p9": 1}
    assert data["explored"] == 4


@pytest.mark.parametrize(("start", "paths"), [
    ("mu1", [["t1", "t2", "t3"]]), ("mu3", [["t1", "t3"]]), ("mu4", [["t3"]]),
    ("mu5", [[]]), ("mu2", [["t2", "t3"]])])
def test_known_errors(start: str, paths: list) -> None:
    assert plan_json(BLOCKS, "--from", start)["paths"] == paths
    assert plan_json(BLOCKS, "--from", start, "--by", "cost")["paths"] == paths


def test_goal_to_mu1_is_no_plan() -> None:
    code, out, err = run(BLOCKS, "--from", "mu5", "--to", "mu1")
    assert code == 1
    assert err.startswith("petrictl: error: target unreachable from this marking")
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    code, out, err = run(BLOCKS, "--from", "mu5", "--to", "mu1", "--json")
    assert code == 1
    data = json.loads(out)
    assert data["paths"] == [] and "unreachable" in data["reason"]


def test_cover_and_explicit_markings() -> None:
    data = plan_json(BLOCKS, "--from", "p1,p2,p6", "--cover", "p9")
    assert data["paths"] == [["t1", "t3"]] and data["match"] == "cover"
    assert data["to"] == {"p9": 1}
    code, _, err = run(BLOCKS, "--cover", "p7,p1")
    assert code == 1 and "explored all 5 reachable markings" in err


def test_outcomes_are_never_planned() -> None:
    assert plan_json(VIB, "--from", "mu4", "--all")["paths"] == [["t3"]]
    assert plan_json(VIB, "--from", "p6,p7,p10")["paths"] == [["t5"]]


# ----- text output ----------------------------------------------------------------------
def test_text_output_names_markings() -> None:
    code, out, _ = run(BLOCKS, "--all")
    assert code == 0
    assert "2 shortest paths of 3 actions" in out
    assert "path 1: t1 t2 t3" in out and "path 2: t2 t1 t3" in out
    assert re.search(r"1\. t1\s+move red to CR\s+-> mu2  p3,p4,p5", out)
    assert re.search(r"3\. t3\s+move green to C on blue and red\s+-> mu5  p7,p8,p9", out)
    code, out, _ = run(BLOCKS, "--from", "mu5")
    assert code == 0 and "the empty plan" in out


# ----- bad input and budgets ------------------------------------------------------------
@pytest.mark.parametrize("args", [
    ("--from", "p1,nowhere"),
    ("--to", "mu1", "--cover", "p9"),
    ("--cover", "p9=x"),
    ("--tree", "/tmp/tree.pdf"),
    ("--by", "speed"),
])
def test_bad_input_exits_2(args: tuple[str, ...]) -> None:
    code, _out, err = run(BLOCKS, *args)
    assert code == 2
    assert "Traceback" not in err and err.strip()


def test_unknown_place_message_names_it() -> None:
    code, _, err = run(BLOCKS, "--from", "p1,nowhere")
    assert code == 2 and "nowhere" in err


def test_no_goal_exits_2(tmp_path: Path) -> None:
    net = tmp_path / "nogoal.yaml"
    net.write_text("petrictl: 1\nname: nogoal\nplaces: {a: {}, b: {}}\n"
                   "transitions: {t: {in: [a], out: [b]}}\nmarkings: {initial: [a]}\n")
    code, _, err = run(str(net))
    assert code == 2 and "no goal" in err
    assert plan_json(str(net), "--to", "b")["paths"] == [["t"]]


def test_missing_file_exits_2(tmp_path: Path) -> None:
    code, _, err = run(str(tmp_path / "nope.yaml"))
    assert code == 2 and "nope.yaml" in err


def test_budget_exits_3(kanban2: str) -> None:
    code, out, err = run(kanban2, "--cover", "Pout1=3", "--max-states", "20")
    assert code == 3 and "budget" in err
    code, out, err = run(kanban2, "--cover", "Pout1=3", "--max-states", "20", "--json")
    assert code == 3 and json.loads(out)["explored"] <= 20


def test_kanban_unreachable_and_reachable(kanban2: str) -> None:
    code, _, err = run(kanban2, "--cover", "Pout1=3")
    assert code == 1 and "explored all 4600 reachable markings" in err
    data = plan_json(kanban2, "--cover", "Pout1=2")
    assert data["explored"] < 4600 and len(data["paths"][0]) > 0


# ----- the tree -------------------------------------------------------------------------
def test_tree_svg_of_figure_4(tmp_path: Path) -> None:
    out = tmp_path / "tree.svg"
    code, _stdout, err = run(BLOCKS, "--all", "--tree", str(out))
    assert code == 0 and "wrote" in err
    svg = out.read_text()
    nodes = set(re.findall(r'id="node-(\d+)"', svg))
    repeated = set(re.findall(r'id="link-(\d+)"', svg))
    assert len(nodes) - len(repeated) == 5 and len(repeated) == 1


@pytest.mark.parametrize("ext", ["txt", "dot", "png"])
def test_tree_other_formats(tmp_path: Path, ext: str) -> None:
    out = tmp_path / f"tree.{ext}"
    code, _, _ = run(BLOCKS, "--from", "mu3", "--tree", str(out))
    assert code == 0 and out.stat().st_size > 0
    if ext == "txt":
        assert "[0] mu3 p1,p2,p6" in out.read_text()


def test_tree_is_written_even_without_a_plan(tmp_path: Path) -> None:
    out = tmp_path / "tree.txt"
    code, _, _ = run(BLOCKS, "--from", "mu5", "--to", "mu1", "--tree", str(out))
    assert code == 1 and "1 nodes, 1 distinct markings" in out.read_text()


def test_help_ends_with_examples() -> None:
    result = CliRunner().invoke(cli, ["plan", "--help"])
    assert result.exit_code == 0
    text = result.output.rstrip()
    tail = text[text.index("Examples:"):]
    assert "petrictl plan nets/blocks3/net.yaml --all" in tail
    for option in ("--from", "--to", "--cover", "--all", "--by", "--max-states", "--timeout",
                   "--tree", "--json"):
        assert option in text


def test_paper_walkthrough_output_is_real(tmp_path: Path) -> None:
    """The ``petrictl plan`` commands in docs/paper.md section VI-A print what it shows."""
    doc = (ROOT / "docs" / "paper.md").read_text()
    section = doc[doc.index("## VI-A Known errors"):doc.index("## VI-B")]
    blocks = re.findall(r"```console\n(.*?)```", section, flags=re.S)
    checked = 0
    for block in blocks:
        # split into (command, expected output) pairs
        for chunk in re.split(r"^\$ ", block, flags=re.M)[1:]:
            command, _, expected = chunk.partition("\n")
            if not command.startswith("petrictl plan "):
                continue
            args = command.split()[2:]
            args = [str(tmp_path / Path(a).name) if a.startswith("docs/img/") else a
                    for a in args]
            args = [str(ROOT / a) if a.endswith(".yaml") else a for a in args]
            result = CliRunner().invoke(cli, ["plan", *args])
            got = [line for line in (result.stdout + result.stderr).splitlines()
                   if not line.startswith("wrote ")]
            want = [line for line in expected.splitlines() if not line.startswith("wrote ")]
            assert got == want, command
            checked += 1
    assert checked >= 8


def test_unwritable_tree_exits_2(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    code, _, err = run(BLOCKS, "--tree", str(blocker / "tree.svg"))
    assert code == 2 and "Traceback" not in err
    assert f"{blocker / 'tree.svg'}: cannot write" in err
