"""The kitchen crowded round its lying cup: tall blocks every :data:`SPACING` m over the
table between the regions, none within :data:`CLEAR` m of the cup (so it can still be
taken) nor over the tray and the bowl. There is room to pick the cup up but none to stand
it up: the sideways hand touches a block at every spot and approach. The stand-up's
refusal is tested on it (tests/sim/test_shapes_skills.py) and timed by
``python benchmarks/standup.py``.

Run as part of a benchmark or a test from the ``benchmarks`` directory on ``sys.path``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from petrictl.scenario.scene import Scene, data_to_scene, load_scene, scene_to_data

KITCHEN = Path(__file__).resolve().parent.parent / "nets" / "kitchen" / "scene.yaml"
#: The grid of blocks (m), and the room left round the lying cup (blue, at CR).
SPACING = 0.08
CLEAR = 0.08
CUP = (0.55, -0.10)
#: The containers' centres and the room left round each (m).
CONTAINERS = (((0.50, 0.28), 0.12), ((0.50, -0.28), 0.14))


def crowded_kitchen() -> Scene:
    """The kitchen scene with the blocks added (``b0``, ``b1``, ... 4 x 4 x 6 cm)."""
    data = scene_to_data(load_scene(KITCHEN))
    regions = data["regions"]
    k = 0
    for x in np.arange(0.42, 0.66, SPACING):
        for y in np.arange(-0.20, 0.21, SPACING):
            if math.dist((x, y), CUP) < CLEAR or \
                    any(math.dist((x, y), c) < r for c, r in CONTAINERS):
                continue
            region = min(regions, key=lambda n: math.dist(regions[n]["center"], (x, y)))
            cx, cy = regions[region]["center"]
            data["objects"][f"b{k}"] = {
                "colour": [0.9, 0.9, 0.2], "size": [0.04, 0.04, 0.06], "mass": 0.1,
                "start": {"at": region, "offset": [round(x - cx, 3), round(y - cy, 3)]}}
            k += 1
    return data_to_scene(data, str(KITCHEN))
