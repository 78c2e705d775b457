"""The small things a new user trips over in the first hour (issue 16, finding 8).

A mistyped command gets the nearest names; a learned net remembers the scene it was
learned in (path and checksum), so ``run`` needs no ``--scene``, and a changed scene is
said clearly; ``record``'s progress bar raises no deprecation warning.
"""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import BLOCKS3_YAML, NETS, blocks3
from fakeworld import FakeWorld
from learn_fakes import blocks_poses, write_trace_recording

from petrictl.cli import simcmds
from petrictl.cli.main import cli
from petrictl.io import read_net, write_net
from petrictl.run import session
from petrictl.scenario.scene import load_scene
from petrictl.sim import recorder
from petrictl.sim.provenance import resolve_scene, scene_stamp, with_scene

SCENE = NETS / "blocks3" / "scene.yaml"


def invoke(*args: str):
    return CliRunner().invoke(cli, [str(a) for a in args])


# ----- did you mean --------------------------------------------------------------------
@pytest.mark.parametrize("typed, meant", [("invariant", "'invariants'"), ("pln", "'plan'"),
                                          ("recrod", "'record'"), ("demos", "'demo'")])
def test_a_mistyped_command_names_the_nearest(typed: str, meant: str) -> None:
    result = invoke(typed, str(BLOCKS3_YAML))
    assert result.exit_code == 2
    line = result.stderr.strip()
    assert line.startswith("petrictl: error: No such command")
    assert f"Did you mean {meant}" in line and "\n" not in line


def test_a_command_far_from_every_name_gets_no_guess() -> None:
    result = invoke("frobnicate")
    assert result.exit_code == 2 and "Did you mean" not in result.stderr


# ----- the scene, remembered -------------------------------------------------------------
@pytest.fixture
def learned(tmp_path: Path) -> tuple[Path, Path]:
    """A copy of the scene and the paper's net, marked as learned in that copy."""
    scene = tmp_path / "scene.yaml"
    shutil.copy(SCENE, scene)
    net = tmp_path / "net.yaml"
    write_net(with_scene(blocks3(), scene), net)
    return net, scene


@pytest.mark.parametrize("suffix", [".yaml", ".pnml"])
def test_the_scene_survives_both_formats(learned: tuple[Path, Path], tmp_path: Path,
                                         suffix: str) -> None:
    net, scene = learned
    copy = tmp_path / f"copy{suffix}"
    write_net(read_net(net), copy)
    again = read_net(copy)
    assert again.scene == (str(scene.resolve()), scene_stamp(scene)[1])
    assert again.to_builder().build().scene == again.scene  # extensions keep it


def test_a_bad_scene_annotation_is_refused_with_its_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(BLOCKS3_YAML.read_text().replace("places:", "scene: here\nplaces:", 1))
    result = invoke("validate", bad)
    assert result.exit_code == 2 and "'scene' must be" in result.stderr
    assert f"{bad}:" in result.stderr


@pytest.fixture
def fake_world(monkeypatch: pytest.MonkeyPatch) -> list:
    scenes: list = []

    def make_world(scene, **kwargs):
        scenes.append(scene)
        return FakeWorld(blocks3())

    monkeypatch.setattr(session, "make_world", make_world)
    return scenes


def test_run_without_scene_uses_the_remembered_one(learned, fake_world) -> None:
    net, scene = learned
    result = invoke("run", net, "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["reached_goal"] is True
    assert fake_world[0].source == str(scene.resolve())


def test_a_changed_scene_is_refused_naming_both_checksums(learned, fake_world) -> None:
    net, scene = learned
    before = scene_stamp(scene)[1]
    scene.write_text(scene.read_text() + "\n# edited\n")
    result = invoke("run", net)
    assert result.exit_code == 2 and fake_world == []
    line = result.stderr.strip()
    assert line.startswith(f"petrictl: error: {net}: the scene {scene.resolve()} changed")
    assert before[:12] in line and scene_stamp(scene)[1][:12] in line
    # --scene overrides: the run goes ahead, with a note
    result = invoke("run", net, "--scene", scene)
    assert result.exit_code == 0, result.output
    assert "differs from it" in result.stderr


def test_a_moved_scene_is_refused(learned, fake_world) -> None:
    net, scene = learned
    scene.unlink()
    result = invoke("run", net)
    assert result.exit_code == 2 and "which is not there any more" in result.stderr


def test_a_directory_moved_with_its_scene_still_runs(learned, fake_world, tmp_path) -> None:
    net, scene = learned
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.move(net, moved / net.name)
    shutil.move(scene, moved / scene.name)
    result = invoke("run", moved / net.name, "--json")
    assert result.exit_code == 0, result.output
    assert fake_world[0].source == str(moved / scene.name)
    # a file of that name with other bytes is still refused by its checksum
    (moved / scene.name).write_text((moved / scene.name).read_text() + "\n# edited\n")
    result = invoke("run", moved / net.name)
    assert result.exit_code == 2 and "changed since the net was learned" in result.stderr


def test_a_net_without_a_scene_asks_for_one(fake_world) -> None:
    result = invoke("run", BLOCKS3_YAML)
    assert result.exit_code == 2 and "give --scene SCENE" in result.stderr


def test_resolve_scene_prefers_the_given_file(learned) -> None:
    net, scene = learned
    assert resolve_scene(read_net(net), str(net), str(scene)) == (str(scene), None)


def test_learn_stores_the_scene(tmp_path: Path) -> None:
    p = blocks_poses(load_scene(SCENE))
    rec = write_trace_recording(tmp_path / "red", load_scene(SCENE),
                                [p["start"], p["red_moved"], p["both_moved"], p["done"]])
    out = tmp_path / "learned.yaml"
    result = invoke("learn", rec, "--from", "trace", "--scene", SCENE, "-o", out)
    assert result.exit_code == 0, result.output
    assert read_net(out).scene == scene_stamp(SCENE)


# ----- record's progress bar ----------------------------------------------------------------
def test_record_progress_bar_raises_no_warning(monkeypatch, tmp_path: Path) -> None:
    class Info:
        moves: tuple = ()
        frames = out_dir = fps = sim_seconds = wall_seconds = 0

    def fake_record(scene, script, out, *, progress=None, **kwargs):
        for k in range(1, 4):
            progress(k, 3)
        return Info()

    monkeypatch.setattr(simcmds, "progress_enabled", lambda: True)
    monkeypatch.setattr(recorder, "record", fake_record)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = invoke("record", "--scene", SCENE, "--script",
                        NETS / "blocks3" / "demos" / "red-first.yaml", "-o", tmp_path / "r")
    assert result.exit_code == 0, result.output
    assert "recording" in result.stderr


# ----- perceive: moving is moving ---------------------------------------------------------
def test_perceive_lists_only_what_moved_as_moving(tmp_path: Path) -> None:
    """Green put on blue and red: green moved; blue and red only changed state."""
    scene = load_scene(SCENE)
    p = blocks_poses(scene)
    rec = write_trace_recording(tmp_path / "rec", scene, [p["start"], p["red_moved"],
                                                          p["both_moved"], p["done"]])
    result = invoke("perceive", rec, "--from", "trace", "--scene", SCENE)
    assert result.exit_code == 0, result.output
    motions = [ln for ln in result.stdout.splitlines() if ln.startswith("motion:")]
    assert motions[1].endswith(": blue moved")
    assert motions[2].endswith(": green moved; state changed without moving: red, blue")
    data = json.loads(invoke("perceive", rec, "--from", "trace", "--scene", SCENE,
                             "--json").stdout)
    last = data["motions"][2]
    assert last["moved"] == ["green"] and set(last["objects"]) == {"red", "green", "blue"}


# ----- timings come from a benchmark -------------------------------------------------------
def test_the_docs_timings_name_their_benchmark_and_machine() -> None:
    root = Path(__file__).resolve().parents[2]
    doc = (root / "docs" / "paper.md").read_text(encoding="utf-8")
    section = doc[doc.index("## Timings"):]
    section = section[:section.index("\n## ")] if "\n## " in section else section
    assert "$ python benchmarks/demo.py" in section
    assert (root / "benchmarks" / "demo.py").is_file()
    assert "machine: " in section and "cores" in section
    assert "--record" in section  # its cost is said
    readme = (root / "README.md").read_text(encoding="utf-8")
    assert 'python -m pytest -m "not slow"' in readme and "python -m pytest" in readme
