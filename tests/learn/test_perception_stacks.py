"""Perception of the suite's stacks on rendered frames, against the abstraction of the
true poses (issue 27): a smaller block on a larger one (the towers of Hanoi) and a block
bridging two others (the pyramid) rest on their supports; RGB alone once read them as
standing behind the supports on the table, "outside every region"."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from perception_render import BoxRenderer

from petrictl.learn.abstraction import abstract_states
from petrictl.learn.perception import observe_frame
from petrictl.scenario.scene import load_scene

SUITE = Path(__file__).resolve().parents[2] / "nets" / "suite"
Q0 = (0.0, 0.0, 0.0, 1.0)

pytestmark = pytest.mark.slow  # PyBullet renders the frames

HANOI = {
    # medium on large at C (the rest before the last move), then the full tower at C
    "two-high": {"large": (0.5, -0.2, 0.0325), "medium": (0.5, -0.2, 0.091),
                 "small": (0.5, 0.2, 0.02)},
    "three-high": {"large": (0.5, -0.2, 0.0325), "medium": (0.5, -0.2, 0.091),
                   "small": (0.5, -0.2, 0.137)},
}
PYRAMID = {
    "middle-row": {"red": (0.45, 0.0, 0.02), "yellow": (0.5, 0.0, 0.02),
                   "green": (0.55, 0.0, 0.02), "cyan": (0.475, 0.0, 0.06),
                   "blue": (0.525, 0.0, 0.06), "magenta": (0.7, 0.12, 0.02)},
    "built": {"red": (0.45, 0.0, 0.02), "yellow": (0.5, 0.0, 0.02),
              "green": (0.55, 0.0, 0.02), "cyan": (0.475, 0.0, 0.06),
              "blue": (0.525, 0.0, 0.06), "magenta": (0.5, 0.0, 0.1)},
}
CASES = [("hanoi", k, v) for k, v in HANOI.items()] + \
        [("pyramid", k, v) for k, v in PYRAMID.items()]


@pytest.mark.parametrize(("task", "case", "centres"), CASES,
                         ids=[f"{t}-{c}" for t, c, _ in CASES])
def test_a_stack_is_seen_as_it_stands(task, case, centres) -> None:
    scene = load_scene(SUITE / task / "scene.yaml")
    renderer = BoxRenderer(scene)
    try:
        poses = {n: (np.array(c), Q0) for n, c in centres.items()}
        rgb, _, _ = renderer.render(poses)
    finally:
        renderer.close()
    seen = abstract_states(observe_frame(rgb, scene).poses(), scene)
    truth = abstract_states(poses, scene)
    assert all(s is not None and s.at != "table" for s in truth.values())
    assert seen == truth
