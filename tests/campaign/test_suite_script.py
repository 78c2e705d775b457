"""benchmarks/suite.py: which demonstrations a task is learned from, a seed per task, and
its one table per task and failure mode (on the symbolic world: no recording, seconds)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from petrictl.report.campaign import read_campaign

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "suite.py"


@pytest.fixture(scope="module")
def suite():
    spec = importlib.util.spec_from_file_location("bench_suite", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_task_is_learned_from_its_demonstrations_without_setup(suite) -> None:
    assert [p.name for p in suite.task_demos(ROOT / "nets" / "blocks3")] == [
        "blue-first.yaml", "red-first.yaml"]
    assert [p.name for p in suite.task_demos(ROOT / "nets" / "blocks4")] == ["task.yaml"]
    tasks = suite.default_tasks()
    assert tasks[:2] == [ROOT / "nets" / "blocks3", ROOT / "nets" / "blocks4"]
    assert all((t / "scene.yaml").is_file() for t in tasks)


def test_each_task_has_its_own_seed_from_the_suite_seed_and_its_name(suite) -> None:
    assert suite.task_seed(0, "blocks3") == suite.task_seed(0, "blocks3")
    assert len({suite.task_seed(s, n) for s in (0, 1) for n in ("blocks3", "blocks4")}) == 4


def test_the_suite_prints_one_table_and_keeps_a_campaign_per_task(suite, tmp_path, capsys
                                                                  ) -> None:
    out, results = tmp_path / "suite", tmp_path / "suite.txt"
    code = suite.main(["--world", "fake", "--episodes", "6", "--rounds", "2", "--out",
                       str(out), "--results", str(results), str(ROOT / "nets" / "blocks3"),
                       str(ROOT / "nets" / "blocks4")])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert f"blocks3: seed {suite.task_seed(0, 'blocks3')}" in printed
    table = printed[printed.index("per task and failure mode"):].splitlines()[1:]
    assert table[0].split()[:3] == ["task", "mode", "episodes"]
    rows = [r.split() for r in table[1:] if r.startswith(("blocks3", "blocks4"))]
    for task in ("blocks3", "blocks4"):
        summary, episodes = read_campaign(out / task)
        assert summary["task"] == task and len(episodes) == 6
        modes = {r[1]: int(r[2]) for r in rows if r[0] == task}
        assert modes == {m["mode"]: m["episodes"] for m in summary["by_mode"]}
    assert "said goal where the truth denies it: 0" in printed
    text = results.read_text()
    assert text.startswith("# command: ") and "per task and failure mode" in text
    assert json.loads((out / "blocks3" / "summary.json").read_text())["finished"] == 6


def test_a_task_that_cannot_run_is_said_and_the_others_go_on(suite, tmp_path, capsys) -> None:
    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("net.yaml", "scene.yaml"):
        (broken / name).write_text((ROOT / "nets" / "blocks3" / name).read_text())
    (broken / "faults.yaml").write_text("petrictl_faults: 1\nkinds:\n  - {kind: explode}\n")
    code = suite.main(["--world", "fake", "--episodes", "2", "--rounds", "1", "--out",
                       str(tmp_path / "out"), str(broken), str(ROOT / "nets" / "blocks3")])
    printed = capsys.readouterr().out
    assert code == 1 and "campaign: not run:" in printed and "faults.yaml" in printed
    assert "1 task(s) could not run" in printed
    assert any(r.startswith("blocks3 ") for r in printed.splitlines())


#: The AHA failure modes a task's fault model leaves out, and why (its comments say so).
LEFT_OUT = {"align": {"wrong-object"},  # one object: no other to take
            "blocks3": {"no-rotation"}, "blocks4": {"no-rotation"},  # every block square
            "hanoi": {"no-rotation"}, "pyramid": {"no-rotation"},
            # not yet tried in the simulator: a box turned in the tray or a block in the bowl
            "packing": {"rotation", "no-rotation"}, "palletizing": {"rotation", "no-rotation"},
            # one action: no order to get wrong
            "place-red-in-green": {"rotation", "no-rotation", "wrong-sequence"}}


def test_every_shipped_fault_model_has_the_aha_modes_that_make_sense(suite) -> None:
    from petrictl.scenario.faults import FAILURE_MODES, failure_mode, load_faults

    for task in suite.default_tasks():
        modes = {failure_mode(k.kind) for k in load_faults(task / "faults.yaml").kinds}
        assert set(FAILURE_MODES) - modes == LEFT_OUT[task.name], task.name


def test_the_fake_world_suite_meets_every_mode_of_every_task(suite, tmp_path, capsys) -> None:
    """The suite on the symbolic world (each task's own net): every mode of each fault
    model is met, and no episode says goal where the truth denies it."""
    from petrictl.scenario.faults import failure_mode, load_faults

    out = tmp_path / "suite"
    tasks = [t for t in suite.default_tasks() if (t / "net.yaml").is_file()]  # the fake
    # world runs a task's own net; palletizing has none yet (nets/suite/README.md)
    code = suite.main(["--world", "fake", "--episodes", "48", "--rounds", "2", "--out",
                       str(out), *map(str, tasks)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert len(tasks) >= 7
    for task in tasks:
        summary, _ = read_campaign(out / task.name)
        met = {r["mode"] for r in summary["by_mode"]}
        wanted = {failure_mode(k.kind) for k in load_faults(task / "faults.yaml").kinds}
        assert wanted <= met, (task.name, wanted - met)
        assert all(r["false goal"] == 0 for r in summary["by_mode"])


def test_a_task_with_a_container_is_recorded_with_depth(suite) -> None:
    """As tests/e2e/test_suite_tasks.py records them: from RGB alone the packing boxes in
    the tray were read as standing on each other, and the net learned was unsound."""
    assert suite.record_options(ROOT / "nets" / "suite" / "packing") == ["--depth"]
    assert suite.record_options(ROOT / "nets" / "suite" / "place-red-in-green") == ["--depth"]
    assert suite.record_options(ROOT / "nets" / "blocks3") == []
