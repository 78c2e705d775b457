"""Boxes packed side by side in a tray, filmed with the realistic camera (slow: records and
perceives a depth video): the video is cut into the same rests, with the same states, as
the ground truth's trace, one box moved between each two.

A box in the tray has image sides hidden by the tray's walls and by the box beside it, so
its colour fit rests on one or two edges; a compressed noisy video makes those edges
flicker by a pixel or two, which moved the fitted centre by up to 1.3 cm from one frame to
the next while the box stood still. The rests around a move were then not seen as rests:
the packing demonstration "largest first" was read as one motion moving two boxes (a net
whose "move long" also took the wide box) and "smallest first" lost its last move. Such a
box is now placed by its top face, seen whole in depth (nets/suite/packing/README.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from petrictl.learn.perception import perceive_recording
from petrictl.scenario.scene import load_scene, with_noise
from petrictl.scenario.script import load_script
from petrictl.sim.recorder import record

PACKING = Path(__file__).resolve().parents[2] / "nets" / "suite" / "packing"


@pytest.mark.slow  # records and perceives a depth video in the simulator
def test_boxes_packed_in_a_tray_rest_in_the_video_where_the_trace_says(tmp_path) -> None:
    scene = with_noise(load_scene(PACKING / "scene.yaml"), "realistic")
    rec = tmp_path / "smallest-first"
    record(scene, load_script(PACKING / "demos" / "smallest-first.yaml"), rec, depth=True)
    video = perceive_recording(rec, scene, source="video")
    trace = perceive_recording(rec, scene, source="trace")
    assert [s.states for s in video.segments] == [s.states for s in trace.segments]
    assert [m.displaced for m in video.motions] == [("small",), ("wide",), ("long",)]
    # a packed box stands still in the video while it rests: within the stillness bound
    last = video.segments[-1]
    for name in ("small", "wide", "long"):
        track = video.positions[name][last.start:last.end + 1]
        track = track[np.all(np.isfinite(track), axis=1)]
        assert float(np.max(track.max(0) - track.min(0))) < 0.008, name
