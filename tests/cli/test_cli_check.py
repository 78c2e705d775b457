"""The ``invariants`` and ``check`` commands, through click's CliRunner."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli
from petrictl.io import read_net

ROOT = Path(__file__).resolve().parents[2]
BLOCKS3 = str(ROOT / "nets" / "blocks3" / "net.yaml")
BAD = str(ROOT / "nets" / "blocks3" / "bad-recovery.yaml")
DATA = ROOT / "tests" / "data" / "nets"
KANBAN = str(ROOT / "tests" / "data" / "Kanban-PT-02000.pnml")


def run(*args: str) -> tuple[int, str, str]:
    res = CliRunner().invoke(cli, list(args))
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, res.stdout, res.stderr


@pytest.mark.parametrize("command", ["invariants", "check"])
def test_help_ends_with_examples(command: str) -> None:
    code, out, _ = run(command, "--help")
    assert code == 0
    tail = out[out.index("Examples:"):]
    assert f"petrictl {command} nets/blocks3/" in tail


def test_invariants_json_blocks3() -> None:
    code, out, _ = run("invariants", BLOCKS3, "--json")
    assert code == 0
    data = json.loads(out)
    assert {"p1": 1, "p4": 1, "p7": 1} in data["place_invariants"]
    assert len(data["place_invariants"]) == 15
    assert data["transition_invariants"] == []
    assert data["structurally_bounded"] is True and data["conservative"] is True
    assert data["objects"]["green"]["places"] == ["p2", "p5", "p9"]
    assert all(o["holds"] for o in data["objects"].values())


def test_invariants_text_and_unbounded() -> None:
    code, out, _ = run("invariants", str(ROOT / "nets" / "classic" / "generator.yaml"))
    assert code == 0
    assert "server + busy" in out
    assert "not covered by a positive place invariant: queue, stock" in out
    assert "not structurally bounded" in out


def test_invariants_on_pnml_kanban() -> None:
    code, out, _ = run("invariants", KANBAN, "--json")
    assert code == 0
    data = json.loads(out)
    assert len(data["place_invariants"]) == 6 and data["conservative"]


def test_invariants_budget_exit_3() -> None:
    code, _, err = run("invariants", BLOCKS3, "--max-rows", "2")
    assert code == 3
    assert "intermediate rows" in err and "Traceback" not in err


def test_check_blocks3_sound() -> None:
    code, out, _ = run("check", BLOCKS3)
    assert code == 0
    assert "task soundness: sound (5 markings" in out
    code, out, _ = run("check", BLOCKS3, "--json")
    data = json.loads(out)
    assert code == 0 and data["sound"] is True and data["violations"] == []
    assert data["states"] == 5 and data["deadlocks"] == 1


def test_check_wrong_goal_violated() -> None:
    code, out, _ = run("check", BLOCKS3, "--goal", "mu2", "--json")
    assert code == 1
    data = json.loads(out)
    assert data["sound"] is False
    rules = {v["rule"] for v in data["violations"]}
    assert rules == {"option_to_complete", "no_deadlock_but_goal"}
    for v in data["violations"]:
        assert set(v) == {"rule", "message", "witness", "marking"}


def test_check_philosophers_deadlock_witness() -> None:
    phil = str(ROOT / "nets" / "classic" / "philosophers.yaml")
    code, out, _ = run("check", phil, "--goal", "initial")
    assert code == 1
    assert "deadlock at left1,left2,left3,left4,left5" in out
    assert "witness: take_left1 take_left2 take_left3 take_left4 take_left5" in out


def test_check_unbounded() -> None:
    code, out, _ = run("check", str(DATA / "producer.yaml"), "--json")
    assert code == 1
    data = json.loads(out)
    assert data["rules"]["bounded"] == "violated"
    assert data["violations"][0]["witness"]


def test_check_against_paper_extension_passes() -> None:
    code, out, _ = run("check", str(DATA / "blocks3-vib.yaml"), "--against", BLOCKS3)
    assert code == 0, out
    assert "recovery check: sound" in out
    for title in ("1. bounds kept", "2. no liveness level lost", "3. new transitions not dead",
                  "4. option to complete", "5. place invariants kept"):
        assert f"ok        {title}" in out


def test_check_against_bad_recovery_refused() -> None:
    code, out, _ = run("check", BAD, "--against", BLOCKS3, "--json")
    assert code == 1
    data = json.loads(out)
    assert data["sound"] is False and data["against"] == "blocks3"
    (v,) = data["violations"]
    assert v["rule"] == "option_to_complete"
    net = read_net(BAD)
    end = net.fire_sequence(net.initial, v["witness"])[-1]
    assert net.marking_dict(end) == v["marking"]
    code, out, _ = run("check", BAD, "--against", BLOCKS3)
    assert code == 1 and "violated  4. option to complete" in out
    assert "witness: t1 t2 t4" in out or "witness: t2 t1 t4" in out


def test_check_budget_exit_3() -> None:
    work = str(ROOT / "nets" / "classic" / "workcell.yaml")
    code, _, err = run("check", work, "--goal", "initial", "--max-states", "3")
    assert code == 3 and "not fully explored" in err
    code, out, _ = run("check", work, "--goal", "initial", "--max-states", "3", "--json")
    assert code == 3
    data = json.loads(out)
    assert data["sound"] is None and data["complete"] is False and data["explored"] >= 3


def test_check_bad_input_exit_2(tmp_path: Path) -> None:
    code, _, err = run("check", BLOCKS3, "--goal", "p99")
    assert code == 2 and "p99" in err
    bad = tmp_path / "broken.yaml"
    bad.write_text("petrictl: 1\nplaces:\n  a: {}\ntransitions:\n  t: {in: [zz]}\n")
    code, _, err = run("check", str(bad))
    assert code == 2 and "broken.yaml" in err and "Traceback" not in err
    code, _, err = run("check", BLOCKS3, "--against", str(DATA / "loop-base.yaml"))
    assert code == 2 and "not an extension" in err


MCC = ROOT / "nets" / "mcc"
CLASSIC = ROOT / "nets" / "classic"


@pytest.mark.parametrize("path", [MCC / "Kanban-PT-00002.pnml", MCC / "FMS-PT-00002.pnml",
                                  CLASSIC / "workcell.yaml"])
def test_check_without_goal_is_cyclic_and_sound(path: Path) -> None:
    code, out, _ = run("check", str(path))
    assert code == 0, out
    assert "no goal stored: checked as a cyclic net, goal = initial" in out
    assert "ok        reversible" in out and "ok        no deadlocks" in out
    code, out, _ = run("check", str(path), "--json")
    data = json.loads(out)
    assert code == 0 and data["sound"] is True and data["cyclic"] is True
    assert data["goal"] == read_net(path).marking_dict(read_net(path).initial)
    assert data["deadlocks"] == 0


def test_check_without_goal_philosophers_deadlock() -> None:
    phil = str(CLASSIC / "philosophers.yaml")
    code, out, _ = run("check", phil, "--json")
    assert code == 1
    data = json.loads(out)
    assert data["cyclic"] is True and data["sound"] is False
    assert data["rules"]["no_deadlocks"] == "violated"
    assert data["rules"]["reversible"] == "violated"
    dl = next(v for v in data["violations"] if v["rule"] == "no_deadlocks")
    assert dl["marking"] == {f"left{i}": 1 for i in range(1, 6)}
    net = read_net(phil)
    assert net.marking_dict(net.fire_sequence(net.initial, dl["witness"])[-1]) == dl["marking"]
    code, out, _ = run("check", phil)
    assert code == 1 and "violated  no deadlocks" in out


def test_check_without_goal_generator_unbounded() -> None:
    code, out, _ = run("check", str(CLASSIC / "generator.yaml"))
    assert code == 1
    assert "no goal stored: checked as a cyclic net" in out
    assert "violated  bounded" in out and "queue" in out


def test_check_explicit_goal_still_wins() -> None:
    # with --goal the cyclic default does not apply, even on a net without a stored goal
    code, out, _ = run("check", str(CLASSIC / "workcell.yaml"), "--goal", "initial", "--json")
    data = json.loads(out)
    assert code == 0 and data["cyclic"] is False
    assert set(data["rules"]) == {"bounded", "option_to_complete", "no_dead_transitions",
                                  "no_deadlock_but_goal"}
    code, out, _ = run("check", BLOCKS3, "--json")
    assert json.loads(out)["cyclic"] is False


def test_check_against_cyclic_base(tmp_path: Path) -> None:
    """No goal in either net: rule 4 asks that the initial marking stay reachable."""
    base = tmp_path / "base.yaml"
    base.write_text("petrictl: 1\nplaces:\n  a: {tokens: 1}\n  b: {}\ntransitions:\n"
                    "  go: {in: [a], out: [b]}\n  back: {in: [b], out: [a]}\n")
    good = tmp_path / "good.yaml"
    good.write_text(base.read_text() + "  slip: {kind: outcome, outcome_of: go, in: [a], "
                    "out: [c]}\n  fix: {kind: recovery, in: [c], out: [a]}\n")
    good.write_text(good.read_text().replace("  b: {}\n", "  b: {}\n  c: {}\n"))
    bad = tmp_path / "bad.yaml"
    bad.write_text(good.read_text().replace("fix: {kind: recovery, in: [c], out: [a]}",
                                            "fix: {kind: recovery, in: [c], out: [d]}")
                   .replace("  c: {}\n", "  c: {}\n  d: {}\n"))
    code, out, _ = run("check", str(good), "--against", str(base))
    assert code == 0, out
    assert "ok        4. initial marking reachable (cyclic)" in out
    code, out, _ = run("check", str(bad), "--against", str(base), "--json")
    data = json.loads(out)
    assert code == 1 and data["cyclic"] is True
    (v,) = [v for v in data["violations"] if v["rule"] == "option_to_complete"]
    assert "initial marking is no longer reachable" in v["message"]
    # after the slip, the fix leads to d, a dead end: c is the first stuck marking found
    assert v["marking"] == {"c": 1} and v["witness"] == ["slip"]
    assert "(2 of 4 reachable markings are stuck" in v["message"]
