"""The uncertainty a look gives each seen object (a model of the camera, no simulator)."""

from __future__ import annotations

import numpy as np

from petrictl.learn.perception import Blob, FrameObservation
from petrictl.run.simworld import belief_of, position_sigma
from petrictl.scenario.scene import NOISE_PROFILES, load_scene, with_noise

SCENE = "nets/blocks3/scene.yaml"


def test_a_far_or_half_hidden_block_is_less_certain_than_a_near_whole_one():
    scene = load_scene(SCENE)
    near = position_sigma(scene, "red", (0.6, 0.0, 0.025), None)
    far = position_sigma(scene, "red", (0.3, 0.0, 0.025), None)
    hidden = position_sigma(scene, "red", (0.6, 0.0, 0.025), 30)
    assert near < far and near < hidden
    assert 0.001 < near < 0.005  # a few millimetres: half a pixel at about a metre
    noisy = with_noise(scene, NOISE_PROFILES["realistic"])
    assert position_sigma(noisy, "red", (0.6, 0.0, 0.025), None) > near


def test_a_belief_of_a_frame_keeps_its_poses_and_leaves_the_unseen_unknown():
    scene = load_scene(SCENE)
    obs = FrameObservation(positions={"red": np.array([0.5, -0.06, 0.025]), "green": None,
                                      "blue": np.array([0.5, 0.06, 0.025])},
                           visible={"red": True, "green": False, "blue": True},
                           blobs={"red": Blob((1.0, 1.0), (0, 0, 2, 2), 40), "green": None,
                                  "blue": None},
                           yaw={"red": 0.3})
    b = belief_of(obs, scene)
    assert not b.located("green") and b.located_names() == ["red", "blue"]
    pos, _q = b.pose("red")
    assert np.allclose(pos, [0.5, -0.06, 0.025])
    assert b.sigma("red") > b.sigma("blue")  # 40 pixels of red seen, blue's blob unknown
