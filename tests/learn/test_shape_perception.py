"""Camera perception of the shapes beyond boxes: a cylinder's pose from depth (standing,
leaning, lying, or undecided: never guessed), and, rendered in the simulator (slow), cups,
a block, a tray and a bowl seen where they are and in what, against the ground truth over
random placements, clean and realistic."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.learn.depthpose import UNDECIDED, estimate_cylinder_pose

R, H = 0.022, 0.07
ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "nets" / "kitchen" / "scene.yaml"


def _standing(base: float, tilt_deg: float = 0.0, noise: float = 0.0, seed: int = 0
              ) -> np.ndarray:
    """Points of a standing cup's top disc and the side the camera sees (N, 3)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * math.pi, 400)
    r = R * np.sqrt(rng.uniform(0, 1, 400))
    t = math.tan(math.radians(tilt_deg))
    disc = np.stack([r * np.cos(a), r * np.sin(a), base + H + t * r * np.cos(a)], axis=1)
    s = rng.uniform(-math.pi / 2, math.pi / 2, 300)  # the side facing +x
    side = np.stack([R * np.cos(s), R * np.sin(s), base + rng.uniform(0, H, 300)], axis=1)
    pts = np.vstack([disc, side])
    return pts + rng.normal(0, noise, pts.shape) if noise else pts


def _lying(base: float, noise: float = 0.0, seed: int = 0) -> np.ndarray:
    """Points of the upper half of a cup lying along y (N, 3)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, math.pi, 700)
    y = rng.uniform(-H / 2, H / 2, 700)
    pts = np.stack([R * np.cos(a), y, base + R + R * np.sin(a)], axis=1)
    return pts + rng.normal(0, noise, pts.shape) if noise else pts


@settings(max_examples=40, deadline=None)
@given(st.sampled_from([0.0, 0.006, 0.04]), st.floats(0.0, 0.0015), st.integers(0, 99))
def test_a_standing_cup_and_a_lying_one_are_told_apart_on_any_rest(base, noise, seed) -> None:
    rests = sorted({0.0, base})
    up = estimate_cylinder_pose(_standing(base, noise=noise, seed=seed), R, H, rests)
    assert up.state == "upright" and up.bottom == base and up.up_axis == 2
    down = estimate_cylinder_pose(_lying(base, noise=noise, seed=seed), R, H, rests)
    assert down.state == "lying" and down.bottom == base and down.up_axis == 0


def test_a_leaning_cup_is_tilted_and_one_near_the_threshold_undecided() -> None:
    assert estimate_cylinder_pose(_standing(0.0, tilt_deg=20.0), R, H, [0.0]).state in \
        ("tilted", UNDECIDED)  # its top higher on one side: never read as standing
    assert estimate_cylinder_pose(_standing(0.0, tilt_deg=3.0), R, H, [0.0]).state == "upright"


def test_what_height_cannot_tell_is_undecided_never_guessed() -> None:
    square = estimate_cylinder_pose(_standing(0.0), R, 2 * R, [0.0])  # as tall as wide
    assert square.state == UNDECIDED and "as tall as it is wide" in square.reason
    # standing on the table or lying on a support 2.6 cm high: the same top height
    both = estimate_cylinder_pose(_standing(0.0), R, H, [0.0, H - 2 * R])
    assert both.state == UNDECIDED and "standing and lying" in both.reason
    few = estimate_cylinder_pose(_standing(0.0)[:10], R, H, [0.0])
    assert few.state == UNDECIDED


# ----- rendered (the simulator) ----------------------------------------------------------
@pytest.mark.slow  # renders the simulator
@pytest.mark.parametrize("noise", ["clean", "realistic"])
def test_rendered_shapes_are_seen_where_and_in_what_they_are(noise) -> None:
    """Eight of the random kitchen arrangements of ``benchmarks/shapes.py`` (each cup
    standing or lying, in a container or on the table, turned; the block in the tray or
    not; the tray turned): every object seen within 1 cm, no state wrong."""
    from petrictl.scenario.scene import load_scene, with_noise
    from petrictl.sim.world import World

    sys.path.insert(0, str(ROOT / "benchmarks"))
    import shapes  # the benchmark's arrangements, from its directory

    scene = with_noise(load_scene(SCENE), noise)
    rng = np.random.default_rng(11)
    decided = frames = 0
    with World(scene) as w:
        for _ in range(8):
            truth, obs, seen = shapes.look(w, scene, shapes.arrangement(rng))
            for name in scene.object_names:
                frames += 1
                p = obs.positions[name]
                assert p is not None, name
                assert math.dist(p[:2], w.pose(name)[0][:2]) < 0.01, name
                if seen[name] is not None:  # undecided is allowed, a wrong state is not
                    decided += 1
                    assert seen[name] == truth[name], (name, seen[name], truth[name])
    assert decided >= 0.9 * frames
