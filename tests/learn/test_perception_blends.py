"""Seams between two colours are not a third object (:func:`blend_pairs`): where magenta
meets yellow the codec leaves a red seam, and with six box hues 60 degrees apart (the
palletizing palette) every box's hue is the mix of two others. The seams are dropped from
the mixed colour's blob; an object seen whole keeps its pixels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from petrictl.learn.perception import Perceiver, observe_frame
from petrictl.scenario.scene import load_scene
from petrictl.scenario.video import VideoWriter, read_frames

ROOT = Path(__file__).resolve().parents[2]
PALLET = load_scene(ROOT / "nets" / "suite" / "palletizing" / "scene.yaml")
GREY = (128, 124, 118)


def _rgb(name: str) -> tuple[int, int, int]:
    r, g, b = (round(255 * c) for c in PALLET.object(name).colour)
    return r, g, b


def _through_codec(rgb: np.ndarray, tmp_path: Path) -> np.ndarray:
    """One frame as the recording's video gives it back (mp4v: chroma blurred at edges)."""
    path = tmp_path / "frame.mp4"
    with VideoWriter(path, rgb.shape[1], rgb.shape[0], 30) as out:
        for _ in range(3):
            out.write(rgb)
    return read_frames(path)[-1]


def _squares(*rows: tuple[str, int, int]) -> np.ndarray:
    """A grey frame with 16-pixel squares of the named objects' colours at (u, v)."""
    rgb = np.zeros((PALLET.camera.height, PALLET.camera.width, 3), np.uint8)
    rgb[:] = GREY
    for name, u, v in rows:
        rgb[v:v + 16, u:u + 16] = _rgb(name)
    return rgb


def test_the_pairs_whose_mix_is_a_colour() -> None:
    from petrictl.learn.perception import blend_pairs

    pairs = blend_pairs(PALLET)
    assert ("yellow", "magenta") in pairs["red"] and ("tray", "yellow") in pairs["red"]
    assert ("yellow", "cyan") in pairs["green"]
    assert all("red" not in p for p in pairs["cyan"])  # opposite hues mix to grey
    # three hues far apart: nothing changes; blocks4's yellow is red and green mixed
    assert not any(blend_pairs(load_scene(ROOT / "nets" / "blocks3" / "scene.yaml")).values())
    assert blend_pairs(load_scene(ROOT / "nets" / "blocks4" / "scene.yaml")) == {
        "red": [], "green": [], "blue": [], "yellow": [("red", "green")]}


def test_a_seam_between_magenta_and_yellow_is_not_red(tmp_path: Path) -> None:
    """Magenta on yellow (an upper box on its support, the red box they hide behind them):
    the seam the codec leaves between them has red's hue and more pixels than a visible
    object needs; it is not red."""
    # off the codec's 2 x 2 chroma grid, as a box's edge mostly is
    frame = _through_codec(_squares(("magenta", 101, 103), ("yellow", 101, 119)), tmp_path)
    per = Perceiver(PALLET)
    import cv2

    hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV)
    seam = sum(int(cv2.inRange(hsv, lo, hi).astype(bool).sum()) for lo, hi in
               per.thresholds["red"])
    assert seam >= 0.15 * per.expected_area["red"]  # without the filter: a red "object"
    assert len(per.pixels(frame)["red"][0]) == 0
    assert observe_frame(frame, PALLET).visible["red"] is False


def test_an_object_beside_its_mixing_pair_keeps_its_pixels(tmp_path: Path) -> None:
    """A red square between a magenta and a yellow one (the colours that mix to red):
    only the pixels where both meet it go, the square is red."""
    frame = _through_codec(_squares(("magenta", 85, 103), ("red", 101, 103),
                                    ("yellow", 117, 103)), tmp_path)
    us, vs = Perceiver(PALLET).pixels(frame)["red"]
    assert len(us) >= 0.6 * 16 * 16
    assert 101 <= us.mean() <= 117 and 103 <= vs.mean() <= 119


@pytest.mark.parametrize("name", ["yellow", "green", "cyan", "blue", "magenta"])
def test_every_box_colour_alone_is_whole(tmp_path: Path, name: str) -> None:
    frame = _through_codec(_squares((name, 151, 103)), tmp_path)
    assert len(Perceiver(PALLET).pixels(frame)[name][0]) >= 0.8 * 16 * 16


@pytest.mark.slow
def test_the_palletizing_goal_seen_through_the_codec(tmp_path: Path) -> None:
    """The finished pallet as the recording's camera films it: red, at G1 under cyan, is
    all but hidden by the magenta-on-yellow stack in front of it, and what the codec leaves
    of red's hue between magenta and yellow (and yellow and the tray) is a seam, not red.
    Red is not seen (never seen at G2, where the seams are: that put magenta on red and
    yellow both); the others are where they stand, magenta on yellow alone."""
    from petrictl.learn.abstraction import abstract_states
    from petrictl.sim.world import World

    assert PALLET.goal is not None
    with World(PALLET) as world:
        for name in World._bottom_up(dict(PALLET.goal)):
            world.place_object(name, PALLET.goal[name])
        world.settle(480)
        rgb, depth, _seg = world.render()
        truth = abstract_states(world.poses(), PALLET)
    obs = observe_frame(_through_codec(rgb, tmp_path), PALLET, depth=depth)
    assert obs.visible["red"] is False
    seen = abstract_states(obs.poses(), PALLET)
    for name in ("yellow", "green", "blue", "magenta"):
        assert seen[name] is not None and truth[name] is not None
        assert (seen[name].at, seen[name].on) == (truth[name].at, truth[name].on), name
    assert seen["magenta"].on == ("yellow",)
