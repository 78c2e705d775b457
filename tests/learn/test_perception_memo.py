"""Perception's speed-ups decide nothing differently: a frame equal to the last one gives
the last observation again (whatever buffer it comes in), and the unprojection with the
camera's matrices computed once gives the camera's own numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from perception_render import BoxRenderer

from petrictl.learn import perception
from petrictl.learn.perception import Perceiver, perceive_frames
from petrictl.scenario.scene import load_scene

ROOT = Path(__file__).resolve().parents[2]
SCENE = load_scene(ROOT / "nets" / "blocks3" / "scene.yaml")
Q0 = (0.0, 0.0, 0.0, 1.0)


@settings(max_examples=200, deadline=None)
@given(u=st.floats(0, 320), v=st.floats(0, 240), z=st.floats(-0.2, 0.5))
def test_unproject_gives_the_cameras_numbers(u: float, v: float, z: float) -> None:
    per = perception._perceiver(SCENE)
    assert np.array_equal(per._unproject(u, v, z), SCENE.camera.unproject_to_plane(u, v, z))


class _NoMemo(perception._LastFrame):
    """The plain pipeline: every frame observed."""

    def observe(self, rgb, **kw):  # type: ignore[override]
        return self.per.observe(rgb, **kw)


def _frames() -> list[np.ndarray]:
    """A still scene filmed for a while, red carried across, still again: the still
    stretches repeat frames exactly, as a filmed rest does."""
    r = BoxRenderer(SCENE)
    try:
        rest = {"green": ((0.5, -0.30, 0.02), Q0), "blue": ((0.5, 0.30, 0.025), Q0)}
        out = []
        path = [(0.5, -0.30 + 0.24 * s, 0.065 + 0.05 * np.sin(np.pi * s))
                for s in np.linspace(0, 1, 12)]
        for k, red in enumerate([path[0]] * 15 + path + [path[-1]] * 15):
            out.append(r.render({**rest, "red": (red, Q0)})[0])
            if k % 5 == 0:
                out.append(out[-1].copy())
        return out
    finally:
        r.close()


def _same(a, b) -> bool:
    return all(np.array_equal(x[n], y[n], equal_nan=True) for x, y in zip(a, b, strict=True)
               for n in x)


@pytest.mark.slow  # renders with PyBullet
def test_repeated_frames_are_perceived_as_every_frame_is(monkeypatch) -> None:
    frames = _frames()
    memo = perceive_frames(list(frames), SCENE)
    monkeypatch.setattr(perception, "_LastFrame", _NoMemo)
    plain = perceive_frames(list(frames), SCENE)
    assert _same(memo, plain)
    monkeypatch.undo()

    def refilled():  # one buffer, refilled with each frame (a camera driver might)
        buf = np.empty_like(frames[0])
        for f in frames:
            buf[...] = f
            yield buf
    assert _same(perceive_frames(refilled(), SCENE, reopen=refilled), plain)


@pytest.mark.slow  # renders with PyBullet
def test_the_memo_observes_again_when_anything_differs() -> None:
    frames = _frames()
    per = Perceiver(SCENE)
    seen = perception._LastFrame(per)
    first = seen.observe(frames[0])
    assert seen.observe(frames[0].copy()) is first  # the same pixels: the same observation
    assert seen.observe(frames[0], moving={"red"}) is not first  # other arguments
    moved = next(f for f in frames if not np.array_equal(f, frames[0]))
    assert seen.observe(moved) is not seen.observe(frames[0])


@settings(max_examples=60, deadline=None)
@given(u0=st.floats(40, 260), v0=st.floats(30, 190), w=st.floats(4, 40), h=st.floats(4, 40),
       use=st.lists(st.booleans(), min_size=4, max_size=4), free_z=st.booleans(),
       fit_yaw=st.booleans(), name=st.sampled_from(["red", "green", "blue"]),
       x=st.floats(0.3, 0.7), y=st.floats(-0.3, 0.3))
def test_a_remembered_fit_is_the_fit_solved_again(u0, v0, w, h, use, free_z, fit_yaw,
                                                 name, x, y) -> None:
    per = Perceiver(SCENE)
    obs = np.array([u0, u0 + w, v0, v0 + h])
    use_a = np.array(use if sum(use) >= 2 else [True] * 4)
    x0 = np.array([x, y, 0.045])
    args = dict(x0=x0, free_z=free_z, fit_yaw=fit_yaw, area=None)
    solved = per._solve_fit(name, obs, use_a, **args)
    first = per._fit(name, obs, use_a, **args)
    first[0][:] = 99.0  # a caller's change to its result does not reach the memo
    again = per._fit(name, obs.copy(), use_a.copy(), **args)
    assert np.array_equal(again[0], solved[0]) and again[1:] == solved[1:]
    other = per._fit(name, obs + 0.5, use_a, **args)
    assert np.array_equal(other[0], per._solve_fit(name, obs + 0.5, use_a, **args)[0])


@pytest.mark.slow  # renders with PyBullet
def test_remembered_fits_perceive_as_fits_solved_every_time(monkeypatch) -> None:
    frames = _frames()
    perception._PERCEIVERS.clear()
    memo = perceive_frames(list(frames), SCENE)
    assert perception._perceiver(SCENE)._fits  # the memo was used
    perception._PERCEIVERS.clear()
    monkeypatch.setattr(Perceiver, "_fit", Perceiver._solve_fit)
    plain = perceive_frames(list(frames), SCENE)
    perception._PERCEIVERS.clear()
    assert _same(memo, plain)
