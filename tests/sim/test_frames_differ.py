"""Image differencing: the camera-only robot's test that the world is at rest."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.scenario.scene import NOISE_PROFILES
from petrictl.sim.sensor import SensorNoise, frames_differ


def _table(block_u: int, h: int = 240, w: int = 320) -> np.ndarray:
    """A table 1.1 m away with a 5 cm block about 13 pixels across at column ``block_u``."""
    depth = np.full((h, w), 1.1, np.float32)
    depth[110:124, block_u:block_u + 13] = 1.05
    return depth


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_noise_and_lost_pixels_alone_never_look_like_motion(seed):
    sensor = SensorNoise(NOISE_PROFILES["realistic"], seed=seed)
    rgb = np.zeros((240, 320, 3), np.uint8)
    a = sensor.apply(rgb, _table(150))[1]
    b = sensor.apply(rgb, _table(150))[1]
    assert not frames_differ(a, b)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), shift=st.integers(3, 40))
def test_a_block_that_moved_a_few_pixels_is_seen_moving_through_the_noise(seed, shift):
    sensor = SensorNoise(NOISE_PROFILES["realistic"], seed=seed)
    rgb = np.zeros((240, 320, 3), np.uint8)
    a = sensor.apply(rgb, _table(150))[1]
    b = sensor.apply(rgb, _table(150 + shift))[1]
    assert frames_differ(a, b)


def test_pixels_lost_in_either_frame_are_not_counted():
    a, b = _table(150), _table(180)
    assert frames_differ(a, b)
    b[:, :] = np.where(np.abs(a - b) > 0, 0.0, b)  # the sensor lost just those pixels
    assert not frames_differ(a, b)
