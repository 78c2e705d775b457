"""A box whose top face is covered (something rests on it) is taken as upright only while
its own depth points stay below where its top is upright (``covered_rise``): soak seed 1,
episode 65 had blue tipped 27 degrees under the leaning bar, believed upright. No camera:
the points are sampled on the box's side faces by hand, with the depth noise's scatter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from petrictl.learn.perception import COVERED_RISE, covered_rise

SIZE = np.array([0.05, 0.05, 0.05])


def _sides(tilt_deg: float, axis: str, noise: float = 0.001, n: int = 400,
           seed: int = 0) -> np.ndarray:
    """Points on a cube's four side faces (its top covered), the cube tipped by
    ``tilt_deg`` about a horizontal ``axis`` (x or y) and resting on the table (z = 0)."""
    rng = np.random.default_rng(seed)
    u, v = rng.uniform(-0.5, 0.5, (2, n))
    face = rng.integers(0, 4, n)
    sx = np.where(face < 2, np.where(face == 0, 0.5, -0.5), u)
    sy = np.where(face < 2, u, np.where(face == 2, 0.5, -0.5))
    local = np.stack([sx, sy, v], axis=1) * SIZE
    t = math.radians(tilt_deg)
    c, s = math.cos(t), math.sin(t)
    rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) if axis == "x" else \
        np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    pts = local @ rot.T
    pts[:, 2] -= pts[:, 2].min()
    return pts + rng.normal(0.0, noise, pts.shape)


@pytest.mark.parametrize("axis", ["x", "y"])
def test_an_upright_covered_box_stays_upright(axis: str) -> None:
    for seed in range(5):
        assert covered_rise(_sides(0.0, axis, seed=seed), 0.05, 0.0) is None
        assert covered_rise(_sides(2.0, axis, seed=seed), 0.05, 0.0) is None  # a slight lean


@pytest.mark.parametrize("axis", ["x", "y"])
@pytest.mark.parametrize("tilt", [20.0, 27.0, 40.0])  # below about 20 deg: too little rises
def test_a_tipped_covered_box_is_not_taken_as_upright(axis: str, tilt: float) -> None:
    reason = covered_rise(_sides(tilt, axis), 0.05, 0.0)
    assert reason is not None and "may lean" in reason
    assert f"{1000 * COVERED_RISE:.0f} mm" in reason


def test_too_few_points_say_nothing() -> None:
    assert covered_rise(_sides(27.0, "x", n=10), 0.05, 0.0) is None


def test_a_bottom_believed_too_high_makes_no_upright_box_rise() -> None:
    """The top is measured from the lower of the believed bottom and the points' low end."""
    assert covered_rise(_sides(0.0, "x"), 0.05, 0.02) is None
    assert covered_rise(_sides(27.0, "x"), 0.05, -0.03) is not None  # believed too low
