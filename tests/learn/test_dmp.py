"""Dynamic movement primitives: fit a demonstrated path, replay it between new ends."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.errors import InputError
from petrictl.learn.dmp import DMP


def carry(n: int = 61, duration: float = 2.0, a=(0.5, -0.3, 0.025), b=(0.5, -0.06, 0.025),
          lift: float = 0.12) -> tuple[np.ndarray, np.ndarray]:
    """A pick-and-place carry: minimum-jerk in the plane, a sine lift in z."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    a, b = np.asarray(a, float), np.asarray(b, float)
    path = a + (b - a) * s[:, None]
    path[:, 2] += lift * np.sin(np.pi * s)
    return t, path


def test_reproduces_the_demonstration():
    t, path = carry()
    dmp = DMP.fit(t, path)
    out = dmp.rollout(path[0], path[-1], len(t))
    assert np.abs(out - path).max() < 0.003  # 3 mm on a 24 cm carry with a 12 cm lift
    assert np.allclose(out[0], path[0]) and np.allclose(out[-1], path[-1])


def test_new_goal_ends_there_and_keeps_the_lift():
    t, path = carry()
    dmp = DMP.fit(t, path)
    start, goal = np.array([0.45, 0.30, 0.025]), np.array([0.50, 0.06, 0.065])
    out = dmp.rollout(start, goal, 80)
    assert np.allclose(out[0], start) and np.allclose(out[-1], goal)
    lift = out[:, 2].max() - max(start[2], goal[2])
    assert 0.08 < lift < 0.16  # demonstrated 0.12 m above the ends
    # the carry goes monotonically towards the goal in y (no overshoot of the shape)
    assert out[:, 1].min() >= goal[1] - 0.01 and out[:, 1].max() <= start[1] + 0.01


def test_slower_rollout_keeps_the_shape():
    t, path = carry()
    dmp = DMP.fit(t, path)
    fast = dmp.rollout(path[0], path[-1], 61)
    slow = dmp.rollout(path[0], path[-1], 61, duration=4.0)
    assert np.abs(fast - slow).max() < 0.002


def test_data_round_trip_through_json():
    t, path = carry()
    dmp = DMP.fit(t, path)
    data = json.loads(json.dumps(dmp.to_dict()))
    back = DMP.from_data(data)
    assert back.n_basis == dmp.n_basis and back.dims == 3
    a = dmp.rollout((0.4, 0.2, 0.02), (0.5, 0.0, 0.05), 40)
    b = back.rollout((0.4, 0.2, 0.02), (0.5, 0.0, 0.05), 40)
    assert np.abs(a - b).max() < 1e-4  # only the stored rounding differs
    assert all(len(row) == 3 for row in data["weights"])


@pytest.mark.parametrize("bad", [
    {"type": "spline"},
    {"type": "dmp", "tau": 1.0},
    {"type": "dmp", "tau": -1.0, "start": [0, 0, 0], "goal": [0, 0, 0],
     "weights": [[0, 0, 0], [0, 0, 0]]},
    {"type": "dmp", "tau": 1.0, "start": [0, 0], "goal": [0, 0, 0],
     "weights": [[0, 0, 0], [0, 0, 0]]},
])
def test_bad_stored_models_are_refused(bad):
    with pytest.raises(InputError, match="DMP"):
        DMP.from_data(bad)


def test_bad_demonstrations_are_refused():
    t, path = carry()
    with pytest.raises(InputError, match="at least 3"):
        DMP.fit(t[:2], path[:2])
    with pytest.raises(InputError, match="increase"):
        DMP.fit(np.zeros(len(t)), path)
    with pytest.raises(InputError, match="time stamps"):
        DMP.fit(t[:-1], path)
    bad = path.copy()
    bad[3, 1] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        DMP.fit(t, bad)
    with pytest.raises(InputError, match="2 waypoints"):
        DMP.fit(t, path).rollout(path[0], path[-1], 1)


@st.composite
def smooth_paths(draw):
    """Random smooth 3-D paths that start and end at rest (sums of sine bumps)."""
    n = draw(st.integers(30, 120))
    duration = draw(st.floats(0.5, 4.0))
    t = np.linspace(0.0, duration, n)
    s = t / duration
    ease = 10 * s**3 - 15 * s**4 + 6 * s**5
    a = np.array(draw(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3)))
    b = np.array(draw(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3)))
    path = a + (b - a) * ease[:, None]
    for axis in range(3):
        for k in (1, 2):
            amp = draw(st.floats(-0.1, 0.1))
            path[:, axis] += amp * np.sin(np.pi * k * ease) ** 2
    return t, path


@settings(max_examples=40, deadline=None)
@given(smooth_paths(), st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
def test_random_smooth_paths(case, new_goal):
    t, path = case
    dmp = DMP.fit(t, path)
    extent = max(float(np.ptp(path, axis=0).max()), 0.01)
    out = dmp.rollout(path[0], path[-1], len(t))
    # reproduction error small against the path's own extent
    assert np.abs(out - path).max() < 0.06 * extent + 0.002
    goal = np.asarray(new_goal)
    moved = dmp.rollout(path[0], goal, 50)
    assert np.allclose(moved[-1], goal) and np.allclose(moved[0], path[0])
    assert np.all(np.isfinite(moved))
    # a new goal reshapes the path in proportion to how far the goal moved: on a transport
    # axis the shape scales by new/old displacement, and the old displacement is at least
    # half the axis's extent, so the deviation stays within about twice the goal's shift
    ref = dmp.rollout(path[0], path[-1], 50)
    shift = float(np.linalg.norm(goal - path[-1]))
    assert np.abs(moved - ref).max() <= shift * 2.2 + 0.06 * extent + 0.002
