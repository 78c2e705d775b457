"""The wrist camera resolves a block the scene camera cannot see (issue 26): once the robot
has put red down, the scene camera does not see red (as when the bar, or anything, hides it
from there) until the third action. The belief is unsure of red, so the robot looks again *from the
wrist*: the arm turns the wrist camera to where it put red, the wrist sees red, and the
run goes on to the goal, the story saying so. Without a wrist camera the same run cannot
name red and stops."""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest
from hiding import hiding_world

from petrictl.io import read_net
from petrictl.run.loop import GOAL_REACHED, Limits, execute
from petrictl.run.words import run_story
from petrictl.scenario.scene import load_scene

pytestmark = pytest.mark.slow  # the simulated robot and its cameras

NET = "nets/blocks3/net.yaml"
SCENE = "nets/blocks3/scene.yaml"


def _run(scene: Any, confidence: float = 0.9) -> tuple[Any, list[dict]]:
    events: list[dict] = []
    with hiding_world(scene, "red", (1, 3)) as world:
        result = execute(read_net(NET), world, listener=events.append,
                         limits=Limits(max_actions=6, confidence=confidence))
    return result, events


def test_the_wrist_sees_the_hidden_block_and_the_run_reaches_the_goal():
    scene = load_scene(SCENE)
    assert scene.robot.wrist is not None  # blocks3 has a wrist camera
    result, events = _run(scene)
    assert result.verdict == GOAL_REACHED, result.reason
    wrist = [e for e in events if e["event"] == "observation" and e.get("camera") == "wrist"]
    assert wrist, "no look from the wrist"
    assert all(e["again"] for e in wrist)
    assert any(e["states"]["red"] is not None and e["states"]["red"]["at"] == "CR"
               for e in wrist)
    assert [b for b in result.beliefs if b.get("camera") == "wrist"]
    story = "\n".join(run_story(events, read_net(NET)))
    assert "looked again from the wrist: red is at CR" in story


def test_without_a_wrist_camera_the_hidden_block_stops_the_run():
    scene = load_scene(SCENE)
    scene = dataclasses.replace(scene, robot=dataclasses.replace(scene.robot, wrist=None))
    result, events = _run(scene)
    assert result.verdict != GOAL_REACHED
    assert not [e for e in events if e.get("camera")]
