"""The hidden-block case (issue 26): once the bar is put on them, the camera no longer sees red
(as when the bar hides it). The belief holds red where it was last seen, nothing having
touched it, and the bar seen resting at red's height says red is there: red is believed
under the bar and the run reaches the goal. Without the belief (``confidence=0``) red is in
no state and the run stops for help."""

from __future__ import annotations

import math

import pytest
from hiding import hiding_world

from petrictl.io import read_net
from petrictl.run.loop import GOAL_REACHED, NEEDS_HELP, Limits, execute
from petrictl.scenario.scene import load_scene

pytestmark = pytest.mark.slow  # the simulated robot and its camera

NET = "nets/blocks3/net.yaml"
SCENE = "nets/blocks3/scene.yaml"


@pytest.mark.parametrize("confidence", [0.9, 0.0])
def test_the_block_under_the_bar_is_believed_there_and_the_goal_reached(confidence):
    net, scene = read_net(NET), load_scene(SCENE)
    events: list[dict] = []
    with hiding_world(scene, "red", (3, math.inf)) as world:
        result = execute(net, world, listener=events.append,
                         limits=Limits(max_actions=6, confidence=confidence))
    last = [e for e in events if e["event"] == "observation"][-1]
    # the camera's verdict: red in no state, and the bar on blue alone (red unseen)
    assert last["unknown"]["red"] is None and last["unknown"]["green"]["on"] == ["blue"]
    if confidence == 0:
        assert result.verdict == NEEDS_HELP  # as before the belief
        return
    assert result.verdict == GOAL_REACHED, result.reason
    red = last["belief"]["objects"]["red"]
    assert red["place"] == "p7" and red["p"] >= 0.9  # red at CR, under green
    assert result.final is not None and result.final.places["red"] == "p7"
