"""The commands on hierarchical nets (issue 28): compose, show/convert --flat, check from
the parts, live on the flattened net; bad interfaces as one error line, exit 2."""

from __future__ import annotations

import json
import os

from click.testing import CliRunner
from conftest import NETS

from petrictl.cli.main import cli
from petrictl.io import read_hier_net, read_net
from petrictl.io.hier import hier_to_data

TASK = NETS / "hier" / "task.yaml"
SUB = NETS / "hier" / "sub"


def run(*args: object):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_compose_parallel_writes_the_shipped_task(tmp_path) -> None:
    out = tmp_path / "task.yaml"
    res = run("compose", "parallel", SUB / "tower.yaml", SUB / "line.yaml", "-o", out)
    assert res.exit_code == 0, res.output
    assert "parallel of 2 sub-tasks (10 places, 5 transitions flattened)" in res.stderr
    made, shipped = read_hier_net(out), read_hier_net(TASK)
    assert made.flat().same_as(shipped.flat())
    assert hier_to_data(made, inline=True) == hier_to_data(shipped, inline=True)
    # the references are relative to the written file
    assert [r.ref for r in made.refinements.values()] == [
        os.path.relpath(SUB / name, tmp_path) for name in ("tower.yaml", "line.yaml")]


def test_compose_parallel_refuses_a_shared_object(tmp_path) -> None:
    res = run("compose", "parallel", SUB / "tower.yaml", SUB / "tower.yaml", "-o",
              tmp_path / "x.yaml")
    assert res.exit_code == 2
    assert res.stderr.startswith("petrictl: error: ") and "Traceback" not in res.output
    assert "share object red (they interact; compose them in sequence)" in res.stderr
    assert not (tmp_path / "x.yaml").exists()


def _yaml(path, name: str, moves: list[tuple[str, str, str]], start: dict[str, str]) -> None:
    """A one-object-per-move task net: ``moves`` are (object, from, to)."""
    places, transitions, at = {}, {}, dict(start)
    for obj, where in start.items():
        places[f"{obj}_{where}"] = {"state": {"object": obj, "at": where}}
    for k, (obj, src, dst) in enumerate(moves):
        assert at[obj] == src
        places[f"{obj}_{dst}"] = {"state": {"object": obj, "at": dst}}
        transitions[f"m{k}"] = {"in": [f"{obj}_{src}"], "out": [f"{obj}_{dst}"]}
        at[obj] = dst
    path.write_text(json.dumps({"petrictl": 1, "name": name, "places": places,
                                "transitions": transitions,
                                "markings": {"initial": [f"{o}_{w}" for o, w in start.items()],
                                             "goal": [f"{o}_{w}" for o, w in at.items()]}}))


def test_compose_sequence_joins_exit_states_to_entry_states(tmp_path) -> None:
    _yaml(tmp_path / "a.yaml", "a", [("red", "L", "C")], {"red": "L"})
    _yaml(tmp_path / "b.yaml", "b", [("red", "C", "R")], {"red": "C"})
    res = run("compose", "sequence", tmp_path / "a.yaml", tmp_path / "b.yaml", "-o",
              tmp_path / "ab.yaml")
    assert res.exit_code == 0, res.output
    flat = read_net(tmp_path / "ab.yaml")
    assert flat.fire_sequence(flat.initial, ["a.m0", "b.m0"])[-1].tolist() == \
        flat.goal.tolist()
    check = run("check", tmp_path / "ab.yaml")
    assert check.exit_code == 0 and "hierarchy: compositional: " in check.stdout


def test_compose_sequence_refuses_seams_that_differ(tmp_path) -> None:
    _yaml(tmp_path / "a.yaml", "a", [("red", "L", "C")], {"red": "L"})
    _yaml(tmp_path / "b.yaml", "b", [("red", "R", "L")], {"red": "R"})
    res = run("compose", "sequence", tmp_path / "a.yaml", tmp_path / "b.yaml", "-o",
              tmp_path / "ab.yaml")
    assert res.exit_code == 2
    assert "'b' starts with red at R" in res.stderr and "before it red at C" in res.stderr


def test_compose_choice_needs_the_same_seams(tmp_path) -> None:
    _yaml(tmp_path / "a.yaml", "a", [("red", "L", "C")], {"red": "L"})
    _yaml(tmp_path / "b.yaml", "b", [("red", "L", "R"), ("red", "R", "C")], {"red": "L"})
    _yaml(tmp_path / "c.yaml", "c", [("red", "L", "R")], {"red": "L"})
    res = run("compose", "choice", tmp_path / "a.yaml", tmp_path / "b.yaml", "-o",
              tmp_path / "ab.yaml", "--flat")
    assert res.exit_code == 0, res.output
    flat = read_net(tmp_path / "ab.yaml")
    assert not read_hier_net(tmp_path / "ab.yaml").hierarchical
    assert set(flat.transition_ids) == {"a.m0", "b.m0", "b.m1"}
    bad = run("compose", "choice", tmp_path / "a.yaml", tmp_path / "c.yaml", "-o",
              tmp_path / "ac.yaml")
    assert bad.exit_code == 2 and "do not start and end in the same states" in bad.stderr


def test_show_lists_the_refinements_and_show_flat_the_flattened_net() -> None:
    res = run("show", TASK)
    assert res.exit_code == 0
    assert "net task: 8 places, 2 transitions, 8 arcs" in res.stdout
    assert "    move_green refined by grasp-place (grasp-place.yaml" in res.stdout
    flat = run("show", TASK, "--flat")
    assert "net task: 10 places, 5 transitions, 12 arcs" in flat.stdout
    assert "refined" not in flat.stdout
    data = json.loads(run("show", TASK, "--json").stdout)
    assert data["hierarchy"][0]["refinements"][0]["net"] == "grasp-place"


def test_convert_writes_the_hierarchy_or_with_flat_the_flattened_net(tmp_path) -> None:
    assert run("convert", TASK, "-o", tmp_path / "h.pnml").exit_code == 0
    assert "<referencePlace" in (tmp_path / "h.pnml").read_text()
    assert run("convert", TASK, "--flat", "-o", tmp_path / "f.pnml").exit_code == 0
    assert "<referencePlace" not in (tmp_path / "f.pnml").read_text()
    assert run("convert", TASK, "-o", tmp_path / "h.yaml").exit_code == 0
    assert read_hier_net(tmp_path / "h.yaml").hierarchical  # self-contained: sub-nets inline
    assert "refine:" in (tmp_path / "h.yaml").read_text()
    for name in ("h.pnml", "f.pnml", "h.yaml"):
        assert read_net(tmp_path / name).n_transitions == 5


def test_check_says_compositional_or_flattened_and_why() -> None:
    res = run("check", TASK)
    assert res.exit_code == 0
    assert "hierarchy: compositional: 6 parts, sound by refinement and parallel product" \
        in res.stdout
    data = json.loads(run("check", TASK, "--json").stdout)
    assert data["compositional"] and len(data["parts"]) == 4  # 6 parts, 4 structures
    goal = run("check", TASK, "--goal", "red_C")
    assert "hierarchy: flattened: --goal was given" in goal.stdout


def test_live_says_compositional_or_flattened_and_why() -> None:
    res = run("live", TASK)
    assert res.exit_code == 1
    assert "hierarchy: compositional: sound from the parts" in res.stdout
    assert "tower.move_green.grasp  L1" in res.stdout
    res = run("live", TASK, "--from", "initial")
    assert "hierarchy: flattened: --from was given" in res.stdout
    assert "tower.move_green.grasp" in res.stdout


def test_a_missing_sub_net_is_one_error_line(tmp_path) -> None:
    bad = tmp_path / "t.yaml"
    bad.write_text(TASK.read_text())  # its references are relative: now they are missing
    res = run("check", bad)
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert res.stderr.strip() == (f"petrictl: error: {bad}:35: transition tower: sub-net file "
                                  f"'sub/tower.yaml' not found (looked for "
                                  f"{tmp_path / 'sub' / 'tower.yaml'})")


def test_check_part_cache_keeps_the_verdicts_under_the_user_cache_dir(tmp_path) -> None:
    env = {"XDG_CACHE_HOME": str(tmp_path)}
    first = CliRunner().invoke(cli, ["check", str(TASK), "--part-cache"], env=env)
    assert first.exit_code == 0 and "(2 from the cache)" in first.stdout  # alike parts
    assert len(list((tmp_path / "petrictl" / "parts").glob("*.json"))) == 4
    again = CliRunner().invoke(cli, ["check", str(TASK), "--part-cache"], env=env)
    assert "compositional: 6 parts, sound by refinement and parallel product (6 from the " \
        "cache)" in again.stdout
