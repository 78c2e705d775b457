"""The camera's noise model: what a consumer RGB-D camera does to frames, seeded."""

from __future__ import annotations

import numpy as np
import pytest

from petrictl.errors import FormatError
from petrictl.scenario.scene import (
    NOISE_PROFILES,
    CameraNoise,
    data_to_scene,
    parse_scene,
    scene_to_data,
    with_noise,
)
from petrictl.sim.sensor import SensorNoise

SCENE = """
objects:
  red: {colour: red, size: [0.05, 0.05, 0.05], start: {at: A}}
regions:
  A: {center: [0.5, 0.2], radius: 0.05}
camera: {eye: [1.1, 0, 0.8], target: [0.5, 0, 0], noise: NOISE}
"""


def _frame(h: int = 120, w: int = 160) -> tuple[np.ndarray, np.ndarray]:
    """A frame with a box in front of a wall: colour 120, depth 1.2 m / 0.9 m."""
    rgb = np.full((h, w, 3), 120, np.uint8)
    depth = np.full((h, w), 1.2, np.float32)
    depth[40:80, 50:110] = 0.9
    return rgb, depth


def test_clean_is_the_default_and_changes_nothing() -> None:
    scene = parse_scene(SCENE.replace(", noise: NOISE", ""), "s.yaml")
    assert scene.camera.noise.clean and scene.camera.noise == CameraNoise()
    rgb, depth = _frame()
    out_rgb, out_depth = SensorNoise(scene.camera.noise, 1).apply(rgb, depth)
    assert out_rgb is rgb and out_depth is depth
    assert "noise" not in scene_to_data(scene)["camera"]


def test_profiles_and_overrides_parse_and_round_trip() -> None:
    scene = parse_scene(SCENE.replace("NOISE", "realistic"), "s.yaml")
    assert scene.camera.noise == NOISE_PROFILES["realistic"]
    scene = parse_scene(SCENE.replace("NOISE", "{profile: realistic, rgb_sigma: 9, seed: 4}"),
                        "s.yaml")
    assert scene.camera.noise.rgb_sigma == 9.0 and scene.camera.noise.seed == 4
    assert scene.camera.noise.depth_sigma == NOISE_PROFILES["realistic"].depth_sigma
    again = data_to_scene(scene_to_data(scene), "again")
    assert again.camera.noise == scene.camera.noise
    assert with_noise(scene, "clean").camera.noise.clean
    assert with_noise(scene, None) is scene


@pytest.mark.parametrize("noise, words", [
    ("loud", "unknown profile 'loud'"),
    ("{rgb_sigma: -1}", "must be >= 0"),
    ("{depth_missing: 1.5}", "below 1"),
    ("{speckle: 2}", "unknown key 'speckle'"),
    ("{rgb_sigma: lots}", "rgb_sigma must be a number"),
    ("[1, 2]", "a profile name or a mapping"),
])
def test_bad_noise_is_a_format_error_naming_file_and_line(noise: str, words: str) -> None:
    with pytest.raises(FormatError) as err:
        parse_scene(SCENE.replace("NOISE", noise), "s.yaml")
    assert words in str(err.value) and "s.yaml" in str(err.value)
    assert err.value.line == 6


def test_realistic_noise_has_the_documented_statistics() -> None:
    noise = NOISE_PROFILES["realistic"]
    rgb, depth = _frame(240, 320)
    out_rgb, out_depth = SensorNoise(noise, 7).apply(rgb, depth)
    # colour: one gain per frame (within 1 ± lighting, tint a third of it), then Gaussian
    diff = out_rgb.astype(float) - 120.0
    per_channel = diff.reshape(-1, 3).mean(axis=0)
    assert np.all(np.abs(per_channel) <= 120 * (noise.lighting * 4 / 3) + 1)
    assert abs(diff.reshape(-1, 3).std(axis=0).mean() - noise.rgb_sigma) < 1.0
    # depth: empty (0.0) at random and along edges; elsewhere near the truth, in steps
    lost = out_depth == 0.0
    assert noise.depth_missing / 4 < lost[:30].mean() < noise.depth_missing
    edge = np.zeros_like(lost)
    edge[39:41, 50:110] = True
    assert lost[edge].mean() > 0.3
    kept = ~lost
    err = np.abs(out_depth - depth)[kept & (depth == 1.2)]
    assert err.max() < 8 * noise.depth_sigma * 1.44 + noise.depth_step * 1.44
    assert 0.5 * noise.depth_sigma * 1.44 < err.std() + err.mean()
    steps = out_depth[kept & (depth == 1.2)] / (noise.depth_step * 1.44)
    assert np.allclose(steps, np.round(steps), atol=1e-3)


def test_the_same_seed_gives_the_same_frames() -> None:
    noise = NOISE_PROFILES["realistic"]
    rgb, depth = _frame()
    a, b, c = (SensorNoise(noise, s) for s in (3, 3, 4))
    for _ in range(3):
        (ra, da), (rb, db), (rc, _dc) = a.apply(rgb, depth), b.apply(rgb, depth), \
            c.apply(rgb, depth)
        assert np.array_equal(ra, rb) and np.array_equal(da, db)
        assert not np.array_equal(ra, rc)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_camera_perception_on_realistic_frames_matches_ground_truth(seed: int) -> None:
    """The robot's looks with a noisy camera decide the same states as ground truth, at the
    start and at the goal of blocks3, with turned and offset blocks in between."""
    from petrictl.learn.perception import observe_world
    from petrictl.scenario.scene import Placement, load_scene
    from petrictl.sim.world import World

    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    scene = with_noise(load_scene(root / "nets/blocks3/scene.yaml"), "realistic")
    layouts = [{}, dict(scene.goal or {}),
               {"red": Placement("CR", yaw=25.0), "blue": Placement("L", offset=(0.01, 0.0)),
                "green": Placement("R")}]
    with World(scene, seed=seed) as world:
        for layout in layouts:
            world.reset()
            for name in world._bottom_up(layout) if layout else ():
                world.place_object(name, layout[name])
            world.settle()
            truth = observe_world(world, scene, sense="truth")
            for _ in range(3):  # three noisy frames of the same scene
                assert observe_world(world, scene, sense="camera") == truth


def test_the_hand_in_view_is_a_scene_setting_and_part_of_realistic() -> None:
    plain = SCENE.replace(", noise: NOISE", "")
    assert not parse_scene(plain, "s.yaml").hand_visible
    shown = parse_scene(plain + "person: {hand: visible}\n", "s.yaml")
    assert shown.hand_visible and scene_to_data(shown)["person"] == {"hand": "visible"}
    assert data_to_scene(scene_to_data(shown)).hand_visible
    assert with_noise(parse_scene(plain, "s.yaml"), "realistic").hand_visible
    assert not with_noise(shown, "clean").hand_visible
    for bad in ("person: {hand: waving}", "person: {feet: visible}", "person: [hand]"):
        with pytest.raises(FormatError, match="person") as err:
            parse_scene(plain + bad + "\n", "s.yaml")
        assert err.value.line == 7
