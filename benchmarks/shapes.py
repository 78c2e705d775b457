"""Perception of the shapes beyond boxes, rendered: how often the camera places each object
within 1 cm and names its state right, per shape and pose, clean and realistic.

Random arrangements of the kitchen (nets/kitchen/scene.yaml: two cups, each standing or
lying, in a container or on the table; a block in the tray or not; the tray and the bowl),
set up by teleport and settled, one camera frame each. Per object-frame of every (shape,
pose) row: the object seen (visible), its centre within 1 cm of the truth on the table
plane, its state decided and right, undecided (allowed: the camera says it cannot tell), and
**wrong** (a state believed that the truth denies: must be 0). The seed is the input, not
a tuning knob::

    python benchmarks/shapes.py --arrangements 40 --seed 1 2 3 \\
        --results benchmarks/results/shapes.txt
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from collections.abc import Mapping

import numpy as np
from _results import ROOT, add_option, recorded

from petrictl.learn.abstraction import abstract_states
from petrictl.learn.perception import FrameObservation, observe_frame
from petrictl.net import ObjectState
from petrictl.scenario.scene import Placement, Scene, load_scene, with_noise
from petrictl.sim.world import World

SCENE = ROOT / "nets" / "kitchen" / "scene.yaml"


def arrangement(rng: np.random.Generator) -> dict[str, Placement]:
    """The tray turned at random (up to 30 degrees: turned past 8), each cup standing or
    lying, in its container or at its region, turned at random; the block in the tray or
    at C. Containers first: what goes in them is placed after."""
    out = {"tray": Placement("R", yaw=float(rng.uniform(-30, 30)))}
    for cup, region, box, home in (("red", "CL", "tray", "R"), ("blue", "CR", "bowl", "L")):
        inside = box if rng.random() < 0.5 else None
        out[cup] = Placement(home if inside else region, inside=inside,
                             pose="lying" if rng.random() < 0.4 else "upright",
                             yaw=float(rng.uniform(-90, 90)))
    out["green"] = Placement("R", inside="tray") if rng.random() < 0.5 else \
        Placement("C", yaw=float(rng.uniform(-4, 4)))
    return out


def look(w: World, scene: Scene, placements: Mapping[str, Placement]
         ) -> tuple[dict[str, ObjectState | None], FrameObservation,
                    dict[str, ObjectState | None]]:
    """The objects put at ``placements`` in the reset world ``w``, settled, and looked at
    once: their true states, the camera's observation, and the states it sees (also the
    placements of tests/learn/test_shape_perception.py)."""
    w.reset()
    for name, placement in placements.items():
        w.place_object(name, placement)
    w.settle(480)
    truth = abstract_states(w.poses(), scene)
    rgb, depth, _seg = w.render()
    obs = observe_frame(rgb, scene, depth=depth)
    return truth, obs, obs.states(scene)


def row_of(scene, name: str, state) -> str:
    """The row an object-frame counts in: its shape and its true pose (and in what)."""
    shape = scene.object(name).shape
    if state is None:
        return f"{shape}, unknown"
    attrs = dict(state.attrs)
    where = f" in {scene.object(attrs['in']).shape}" if "in" in attrs else ""
    return f"{shape} {attrs.get('pose', 'upright')}{where}"


def run(noise: str, n: int, seed: int) -> Counter:
    """Counts per (row, outcome) over ``n`` arrangements."""
    scene = with_noise(load_scene(SCENE), noise)
    rng = np.random.default_rng(seed)
    counts: Counter = Counter()
    with World(scene) as w:
        for _ in range(n):
            truth, obs, seen = look(w, scene, arrangement(rng))
            for name in scene.object_names:
                row = row_of(scene, name, truth[name])
                counts[row, "frames"] += 1
                p = obs.positions[name]
                if p is None:
                    continue
                counts[row, "visible"] += 1
                if math.dist(p[:2], w.pose(name)[0][:2]) <= 0.01:
                    counts[row, "within 1 cm"] += 1
                if seen[name] is None:
                    counts[row, "undecided"] += 1
                elif seen[name] == truth[name]:
                    counts[row, "right"] += 1
                else:
                    counts[row, "wrong"] += 1
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arrangements", type=int, default=40)
    ap.add_argument("--seed", type=int, nargs="+", default=[1],
                    help="One table per seed and noise (every seed given is run).")
    ap.add_argument("--noise", action="append", choices=["clean", "realistic"])
    add_option(ap)
    args = ap.parse_args()
    with recorded(args.results):
        for seed, noise in ((s, n) for s in args.seed
                            for n in args.noise or ["clean", "realistic"]):
            counts = run(noise, args.arrangements, seed)
            print(f"noise {noise}, {args.arrangements} arrangements, seed {seed}")
            print("| shape and pose | object-frames | within 1 cm | right | undecided | wrong |")
            print("|---|---|---|---|---|---|")
            for row in sorted({r for r, _k in counts}):
                print(_row(row, counts))
            print()


def _row(row: str, counts: Counter) -> str:
    """One table row: the shares of the visible object-frames, the wrong ones counted."""
    visible = counts[row, "visible"]

    def share(kind: str) -> str:
        return f"{100 * counts[row, kind] / visible:.1f} %" if visible else "-"

    return (f"| {row} | {counts[row, 'frames']} | {share('within 1 cm')} | {share('right')} | "
            f"{share('undecided')} | {counts[row, 'wrong']} |")


if __name__ == "__main__":
    main()
