"""``petrictl.run.session``: a whole run from a configuration, in a symbolic world.

The world factory is ``tests.fakeworld:campaign_world`` (the FakeWorld and its reference
learner), so these tests check the wiring (files read and checked, the handler, the
lessons' directory, the listeners, the log, saving) and not the physics.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from conftest import blocks3

from petrictl.errors import InputError
from petrictl.io import read_net
from petrictl.io.yamlio import load_yaml_with_lines
from petrictl.run.log import read_runlog
from petrictl.run.loop import Limits
from petrictl.run.session import (
    SessionConfig,
    check_save_path,
    choose_handler,
    config_from_files,
    lesson_dir,
    run_session,
)
from petrictl.scenario.perturbation import load_perturbations
from petrictl.scenario.scene import load_scene
from petrictl.scenario.script import load_script

ROOT = Path(__file__).resolve().parents[2]
NET = str(ROOT / "nets" / "blocks3" / "net.yaml")
SCENE = str(ROOT / "nets" / "blocks3" / "scene.yaml")
VI_B = str(ROOT / "nets" / "blocks3" / "perturb" / "vi-b.yaml")
FIX = str(ROOT / "nets" / "blocks3" / "demos" / "fix-green.yaml")
FAKE = "tests.fakeworld:campaign_world"


def test_a_scene_without_an_object_of_the_net_is_refused_naming_the_scene(tmp_path):
    # read as petrictl reads YAML (1.2: ``on`` is a key, not the boolean PyYAML's 1.1 makes)
    data = json.loads(json.dumps(load_yaml_with_lines(Path(SCENE).read_text(encoding="utf-8"))))
    del data["objects"]["blue"]
    data["goal"].pop("blue")
    data["goal"]["green"]["on"] = ["red"]
    scene = tmp_path / "two-blocks.yaml"
    scene.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(InputError) as err:
        config_from_files(NET, scene_file=str(scene), world_factory=FAKE)
    assert err.value.source == str(scene)
    assert "the scene has no object(s) blue of net" in str(err.value)


@pytest.mark.parametrize(("mode", "script", "interactive", "want"), [
    (None, "fix", False, "teach"), (None, "fix", True, "teach"), (None, None, True, "ask"),
    (None, None, False, "stop"), ("stop", "fix", True, "stop"), ("ask", None, False, "ask"),
    ("teach", "fix", False, "teach")])
def test_the_unknown_state_handler_follows_the_mode(mode, script, interactive, want):
    asked = object()
    demo = load_script(FIX) if script else None
    got, handler = choose_handler(mode, demo, interactive=interactive, ask=lambda: asked)
    assert got == want
    if want == "teach":
        assert handler is not None and handler(None) is demo
    else:
        assert handler is (asked if want == "ask" else None)


def test_teach_without_a_demonstration_is_bad_input():
    with pytest.raises(InputError, match="--on-unknown teach needs --teach DEMO"):
        choose_handler("teach", None, interactive=True, ask=lambda: None)


def test_lessons_go_beside_the_saved_net_else_beside_the_log():
    assert lesson_dir("out/net.yaml", "out/run.jsonl") == Path("out/net.yaml.lessons")
    assert lesson_dir(None, "out/run.jsonl") == Path("out/run.jsonl.lessons")
    assert lesson_dir(None, None) is None


@pytest.mark.parametrize("name", ["net.svg", "net"])
def test_save_refuses_a_format_the_next_run_cannot_read(tmp_path, name):
    with pytest.raises(InputError, match="cannot save the net as"):
        check_save_path(str(tmp_path / name))
    check_save_path(str(tmp_path / "net.pnml"))  # a net format: accepted


def test_a_run_logs_every_event_and_hands_each_to_the_listeners(tmp_path):
    seen: list[dict] = []
    log = tmp_path / "run.jsonl"
    config = SessionConfig(net=blocks3(), scene=load_scene(SCENE),
                           perturbations=load_perturbations(
                               str(ROOT / "nets" / "blocks3" / "perturb" / "vi-a-mu3.yaml")),
                           log=log, world_factory=FAKE, options={"case": "x"},
                           listeners=[seen.append])
    result = run_session(config)
    assert result.reached_goal and result.plans == [["t1", "t2", "t3"], ["t1", "t3"]]
    on_disk = read_runlog(log)
    assert on_disk == result.events == seen  # the listeners get the events as logged
    assert result.log == log
    start = on_disk[0]
    assert start["seed"] == 7  # the scene's
    assert start["options"]["case"] == "x"  # a label, after the settings


def test_the_start_options_are_built_from_the_configuration_alone(tmp_path):
    """One place builds them (SessionConfig.start_options): the settings a run has, the
    same keys for `run`, the demo and a campaign; labels come last."""
    config = SessionConfig(net=blocks3(), scene=load_scene(SCENE), world_factory=FAKE,
                           sense="truth", limits=Limits(max_actions=7, attempts_per_error=1),
                           video=tmp_path / "v.mp4", options={"case": "x"})
    options = run_session(config).events[0]["options"]
    assert options == {"sense": "truth", "learn_from": "video", "on_unknown": "stop",
                       "teach": None, "perturb": None, "scene": None, "net_file": None,
                       "max_actions": 7, "attempts": 1, "timeout": 600.0, "confidence": 0.9,
                       "record": str(tmp_path / "v.mp4"), "gui": False, "noise": None,
                       "generalise": True, "case": "x"}


def test_a_taught_run_from_files_saves_the_extended_net(tmp_path):
    out = tmp_path / "extended.yaml"
    config = config_from_files(NET, scene_file=SCENE, perturb_file=VI_B, teach_file=FIX,
                               save=str(out), log=str(tmp_path / "run.jsonl"),
                               world_factory=FAKE, limits=Limits(max_actions=10))
    assert config.teach_dir == Path(f"{out}.lessons")
    options = config.start_options()
    assert options["on_unknown"] == "teach" and options["teach"] == FIX
    result = run_session(config)
    assert result.reached_goal and result.taught
    assert result.net.n_transitions > read_net(NET).n_transitions
    assert read_net(out).same_as(result.net)


def test_a_run_that_learns_nothing_saves_the_net_as_it_was(tmp_path):
    out = tmp_path / "same.yaml"
    config = config_from_files(NET, scene_file=SCENE, save=str(out), world_factory=FAKE)
    result = run_session(config)
    assert result.reached_goal and not result.taught
    assert read_net(out).same_as(read_net(NET))


def test_a_session_refuses_a_net_whose_objects_the_scene_lacks():
    scene = load_scene(SCENE)
    b = blocks3().to_builder()
    b.add_place("p10", name="yellow at L", state={"object": "yellow", "at": "L"})
    config = SessionConfig(net=b.build(), scene=scene, world_factory=FAKE, net_file="n.yaml")
    with pytest.raises(InputError, match=r"the scene has no object\(s\) yellow of net"):
        run_session(config)
