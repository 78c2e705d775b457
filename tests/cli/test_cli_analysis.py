"""The ``reach``, ``bound`` and ``live`` commands through click's CliRunner."""

from __future__ import annotations

import json
from pathlib import Path

import networkx as nx
import pytest
from click.testing import CliRunner
from conftest import BLOCKS3_YAML, FMS2_PNML, KANBAN_PNML, NETS

from petrictl.cli.main import cli
from petrictl.io import read_net

GENERATOR = NETS / "classic" / "generator.yaml"
PHILOSOPHERS = NETS / "classic" / "philosophers.yaml"


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    return r.exit_code, r.stdout, r.stderr


def kanban_file(tmp_path: Path, n: int) -> Path:
    """Kanban-PT-0000N as a PNML file: the 2000-card places set to ``n``."""
    text = KANBAN_PNML.read_text(encoding="utf-8").replace("<text>2000</text>",
                                                            f"<text>{n}</text>")
    path = tmp_path / f"kanban{n}.pnml"
    path.write_text(text, encoding="utf-8")
    return path


MCC = NETS / "mcc"


def published() -> dict[str, tuple[int, int, int, int]]:
    """The rows of nets/mcc/README.md: file stem -> (markings, edges, max tokens in one
    place, max tokens in one marking)."""
    rows = {}
    for line in (MCC / "README.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and (MCC / f"{cells[0]}.pnml").exists():
            rows[cells[0]] = tuple(int(c.replace(",", "")) for c in cells[1:])
    return rows


PUBLISHED = published()


def test_readme_lists_every_contest_net() -> None:
    assert sorted(PUBLISHED) == sorted(p.stem for p in MCC.glob("*.pnml"))


# Kanban-PT-00005 (2.5 million markings, ~1 GB) is checked by benchmarks/statespace.py
@pytest.mark.parametrize("stem", sorted(s for s in PUBLISHED if s != "Kanban-PT-00005"))
def test_reach_json_gives_the_published_figures(stem: str) -> None:
    code, out, _ = run("reach", MCC / f"{stem}.pnml", "--json")
    assert code == 0
    d = json.loads(out)
    assert (d["states"], d["edges"], d["max_tokens_in_place"],
            d["max_tokens_per_marking"]) == PUBLISHED[stem]
    assert d["deadlocks"] == 0 and d["complete"] is True and d["seconds"] >= 0


def test_reach_blocks3_text_and_json() -> None:
    code, out, _ = run("reach", BLOCKS3_YAML)
    assert code == 0
    assert "5 reachable markings, 5 edges" in out and "after t1 t2 t3" in out
    d = json.loads(run("reach", BLOCKS3_YAML, "--json")[1])
    assert d["states"] == 5 and d["deadlocks"] == 1
    assert d["deadlock_witness"] == ["t1", "t2", "t3"]
    assert d["deadlock_marking"] == {"p7": 1, "p8": 1, "p9": 1}
    d = json.loads(run("reach", BLOCKS3_YAML, "--from", "mu4", "--json")[1])
    assert d["states"] == 2 and d["deadlock_witness"] == ["t3"]


def test_reach_unbounded_exits_1_naming_places() -> None:
    code, _, err = run("reach", GENERATOR)
    assert code == 1
    assert "unbounded" in err and "Traceback" not in err
    assert "places without bound: queue, stock" in err  # every ω place, by coverability
    assert "repeat arrive" in err
    assert len(err.strip().splitlines()) == 1
    code, out, _ = run("reach", GENERATOR, "--json")
    d = json.loads(out)
    assert code == 1 and d["bounded"] is False and d["growing"] == ["queue", "stock"]
    assert d["all_growing_known"] is True and d["witness_grows"] == ["queue"]


def test_reach_budgets_exit_3_and_say_what_was_explored(tmp_path: Path) -> None:
    net = kanban_file(tmp_path, 2)
    code, out, err = run("reach", net, "--max-states", "1000", "--json")
    d = json.loads(out)
    assert code == 3 and d["complete"] is False and d["states"] == 1000
    assert d["cut"] == "max-states 1000"
    assert "explored 1,000 markings" in err and "max-states 1000" in err
    code, out, err = run("reach", net, "--timeout", "0")
    assert code == 3 and "INCOMPLETE" in out and "timeout" in err


def test_reach_writes_graphs(tmp_path: Path) -> None:
    gj = tmp_path / "g.json"
    assert run("reach", BLOCKS3_YAML, "-o", gj)[0] == 0
    d = json.loads(gj.read_text())
    assert len(d["states"]) == 5 and len(d["edges"]) == 5 and d["complete"]
    assert d["states"][0]["marking"] == {"p1": 1, "p2": 1, "p3": 1}
    assert {"from": 0, "to": 1, "transition": "t1"} in d["edges"]
    gm = tmp_path / "g.graphml"
    assert run("reach", FMS2_PNML, "-o", gm)[0] == 0
    g = nx.read_graphml(gm)
    assert g.number_of_nodes() == 3444 and g.number_of_edges() == 16311
    dot = tmp_path / "g.dot"
    assert run("reach", BLOCKS3_YAML, "-o", dot)[0] == 0
    text = dot.read_text()
    assert text.startswith("digraph") and text.count("->") == 5 and '"t3"' in text
    svg = tmp_path / "g.svg"
    assert run("reach", BLOCKS3_YAML, "-o", svg)[0] == 0
    assert "<svg" in svg.read_text()
    png = tmp_path / "g.png"
    assert run("reach", BLOCKS3_YAML, "-o", png)[0] == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    gv = tmp_path / "g.gv"
    assert run("reach", BLOCKS3_YAML, "--from", "mu4", "-o", gv)[0] == 0
    assert gv.read_text().count("->") == 1
    # a budget-cut graph is written as far as it goes, and says so
    part = tmp_path / "part.json"
    assert run("reach", FMS2_PNML, "--max-states", "10", "-o", part)[0] == 3
    d = json.loads(part.read_text())
    assert d["complete"] is False and len(d["states"]) == 10
    assert all(e["to"] < 10 for e in d["edges"])


def test_reach_refuses_big_pictures_and_unknown_formats(tmp_path: Path) -> None:
    code, _, err = run("reach", FMS2_PNML, "-o", tmp_path / "big.svg")
    assert code == 2 and "3444 states, too many to draw" in err
    assert not (tmp_path / "big.svg").exists()
    code, _, err = run("reach", BLOCKS3_YAML, "-o", tmp_path / "g.xyz")
    assert code == 2 and "g.xyz" in err


def test_bad_input_is_one_line_exit_2(tmp_path: Path) -> None:
    for cmd in ("reach", "bound", "live"):
        code, _, err = run(cmd, tmp_path / "missing.yaml")
        assert code == 2 and "missing.yaml" in err and "Traceback" not in err
    code, _, err = run("reach", BLOCKS3_YAML, "--from", "nowhere=2")
    assert code == 2 and "nowhere" in err
    bad = tmp_path / "bad.yaml"
    bad.write_text("places: [\n", encoding="utf-8")
    code, _, err = run("live", bad)
    assert code == 2 and "bad.yaml" in err


def test_bound_bounded_nets() -> None:
    code, out, _ = run("bound", FMS2_PNML, "--json")
    d = json.loads(out)
    assert code == 0 and d["bounded"] is True and d["bound"] == 3 and d["safe"] is False
    assert len(d["places"]) == 22 and max(d["places"].values()) == 3 and d["witness"] == []
    assert d["states"] == 3444
    net = read_net(FMS2_PNML)  # each place's bound is reached by its witness
    for p, w in d["witnesses"].items():
        end = net.fire_sequence(net.initial, w["witness"])[-1]
        assert end[net.place_index[p]] == w["tokens"] == d["places"][p]
        assert w["pump_from"] is None
    code, out, _ = run("bound", BLOCKS3_YAML)
    assert code == 0 and "safe" in out


def test_bound_unbounded_net_has_omega_and_witness() -> None:
    code, out, _ = run("bound", GENERATOR, "--json")
    d = json.loads(out)
    assert code == 1 and d["bounded"] is False and d["bound"] == "omega"
    assert d["places"]["queue"] == "omega" and d["witness"]
    assert set(d["growing"]) == {p for p, b in d["places"].items() if b == "omega"}
    assert set(d["witnesses"]) == {"queue", "stock"}  # one replayed pump per ω place
    assert d["witnesses"]["stock"] == {"witness": ["restock"], "pump_from": 0,
                                       "tokens": "omega"}
    code, out, _ = run("bound", GENERATOR)
    assert code == 1 and "UNBOUNDED" in out and "ω" in out and "repeat" in out


def test_bound_budget_exit_3(tmp_path: Path) -> None:
    code, out, err = run("bound", kanban_file(tmp_path, 2), "--max-states", "10", "--json")
    assert code == 3 and json.loads(out)["bounded"] is None and "explored" in err


def test_live_verdicts(tmp_path: Path) -> None:
    for net in (kanban_file(tmp_path, 2), FMS2_PNML):
        code, out, _ = run("live", net, "--json")
        d = json.loads(out)
        assert code == 0 and d["live"] is True and set(d["transitions"].values()) == {"L4"}
        assert d["reversible"] is True and d["deadlocks"] == 0
        assert d["home_markings"] == d["states"]
    code, out, _ = run("live", PHILOSOPHERS, "--json")
    d = json.loads(out)
    assert code == 1 and d["live"] is False and d["deadlocks"] >= 1
    assert "L4" not in d["transitions"].values() and d["deadlock_witness"]
    code, out, _ = run("live", BLOCKS3_YAML, "--json")
    d = json.loads(out)
    assert code == 1 and d["transitions"] == {"t1": "L1", "t2": "L1", "t3": "L1"}
    assert d["deadlocks"] == 1 and d["deadlock_witness"] == ["t1", "t2", "t3"]
    assert d["fire_witness"] == {"t1": ["t1"], "t2": ["t2"], "t3": ["t1", "t2", "t3"]}
    assert d["reversible"] is False and d["home_marking_examples"] == [
        {"p7": 1, "p8": 1, "p9": 1}]
    code, out, _ = run("live", BLOCKS3_YAML)
    assert code == 1 and "NOT live" in out and "L1" in out


def test_live_unbounded_is_unknown_exit_3() -> None:
    code, out, err = run("live", GENERATOR, "--json")
    d = json.loads(out)
    assert code == 3 and d["live"] is None and d["unbounded"]["growing"] == ["queue", "stock"]
    assert set(d["transitions"].values()) == {"unknown"}  # nothing is dead here
    assert d["fireable"] == ["arrive", "start", "finish", "restock"]
    assert "unbounded" in err and "unknown" in err
    # coverability cut by a budget: exit 3, and it says how far it got
    code, _, err = run("live", GENERATOR, "--max-states", "3")
    assert code == 3 and "explored 3 markings" in err


def test_live_budget_exit_3(tmp_path: Path) -> None:
    code, _, err = run("live", kanban_file(tmp_path, 3), "--timeout", "0")
    assert code == 3 and "timeout" in err


@pytest.mark.parametrize("cmd", ["reach", "bound", "live"])
def test_help_ends_with_examples(cmd: str) -> None:
    code, out, _ = run(cmd, "--help")
    assert code == 0
    assert "Examples:" in out and f"petrictl {cmd} " in out.split("Examples:")[1]
    for opt in ("--json", "--max-states", "--timeout", "--from"):
        assert opt in out


def test_mcc_reduce_names_the_reduction() -> None:
    """``mcc --reduce``: the net is reduced first (FMS-PT-00002 shrinks for deadlocks),
    the answer is the official one (FALSE) and names STRUCTURAL_REDUCTION; without the
    flag nothing is reduced."""
    args = ["mcc", str(FMS2_PNML), "--examination", "ReachabilityDeadlock"]
    plain = CliRunner().invoke(cli, args)
    reduced = CliRunner().invoke(cli, [*args, "--reduce"])
    assert plain.exit_code == 0 and reduced.exit_code == 0, reduced.output
    assert "FORMULA ReachabilityDeadlock FALSE" in plain.output
    assert "STRUCTURAL_REDUCTION" not in plain.output
    assert "FORMULA ReachabilityDeadlock FALSE" in reduced.output
    assert "STRUCTURAL_REDUCTION" in reduced.output
