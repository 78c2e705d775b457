"""Time of the carry planner (petrictl/sim/motion.py) per carry, and what it did.

Prints figures (no assertions), with the load average beside them (the machine is shared):

1. the paper's three-block task in the simulator, carried straight (no motion model) and
   with a motion model that sweeps low (12 cm below the line half way), and a carry past a
   9 cm stack standing in the way (the scene of tests/sim/test_motion_carry.py): per carry,
   how the planner settled it (free, raised, planned) and its milliseconds;
2. ``--random N`` carries through random walls (plain geometry, no simulator): the planner's
   milliseconds by outcome (median, 95th percentile, max).

    python benchmarks/motion.py [--random 200]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import petrictl.sim.robot as robot_module  # noqa: E402
from petrictl.scenario.scene import Placement, load_scene  # noqa: E402
from petrictl.sim.motion import Box, HandShape, held_geometry, plan_carry  # noqa: E402
from petrictl.sim.world import World, quat_from_yaw  # noqa: E402

SCENE = ROOT / "nets" / "blocks3" / "scene.yaml"
TASK = (("red", Placement("CR")), ("blue", Placement("CL")),
        ("green", Placement("C", on=("blue", "red"))))


def sagging(start: np.ndarray, goal: np.ndarray, n: int) -> np.ndarray:
    """A carry that dips 12 cm below the line from start to goal half way."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    path = start + (goal - start) * s
    path[:, 2] -= 0.12 * np.sin(np.pi * s[:, 0])
    return path


def _spy(plans: list) -> None:
    real = robot_module.plan_carry

    def spy(*args, **kwargs):
        plans.append(real(*args, **kwargs))
        return plans[-1]

    robot_module.plan_carry = spy


def sim_carries() -> list[str]:
    """The task's carries and the stack scene, one line each."""
    lines, plans = [], []
    _spy(plans)
    scene = load_scene(SCENE)
    for label, model in (("straight", None), ("low-sweeping model", sagging)):
        with World(scene) as w:
            robot = robot_module.Robot(w)
            for obj, placement in TASK:
                res = robot.pick_and_place(obj, placement, carry_path=model)
                p = plans[-1]
                lines.append(f"  task, {label:18s} {obj:5s} -> {placement.at:2s}: {p.how:7s} "
                             f"{1000 * p.seconds:6.1f} ms, {'ok' if res.ok else res.reason}")
    with World(scene) as w:
        w.p.resetBasePositionAndOrientation(w.object_id("green"), [0.5, 0.15, 0.02],
                                            quat_from_yaw(math.pi / 2).tolist())
        w.p.resetBasePositionAndOrientation(w.object_id("red"), [0.5, 0.15, 0.065],
                                            [0, 0, 0, 1])
        w.settle(240)
        for label, model in (("straight", None), ("low-sweeping model", sagging)):
            res = robot_module.Robot(w).pick_and_place("blue", Placement("R"), carry_path=model)
            p = plans[-1]
            lines.append(f"  stack in the way, {label:18s} blue -> R: {p.how:7s} "
                         f"{1000 * p.seconds:6.1f} ms (hits {', '.join(p.hits) or 'nothing'}), "
                         f"{'ok' if res.ok else res.reason}")
            robot_module.Robot(w).pick_and_place("blue", Placement("L"))
    return lines


def random_carries(n: int, seed: int) -> list[str]:
    """``n`` carries through up to three random walls: milliseconds by outcome."""
    rng = np.random.default_rng(seed)
    hand = HandShape(0.004, 0.02, 0.04, 0.04, (0.105, 0.035))
    held = held_geometry(hand, (0.0, 0.0, -0.005), (0.025, 0.025, 0.025), 0.3, 0.025)
    times: dict[str, list[float]] = {}
    for _ in range(n):
        walls = [Box((rng.uniform(0.15, 0.45), rng.uniform(-0.1, 0.1), h / 2),
                     (rng.uniform(0.01, 0.06), rng.uniform(0.01, 0.15), h / 2),
                     rng.uniform(-math.pi, math.pi), f"w{k}")
                 for k, h in enumerate(rng.uniform(0.02, 0.25, rng.integers(0, 4)))]
        s = np.linspace(0.0, 1.0, 60)[:, None]
        path = np.array([0.0, 0.0, 0.16]) + np.array([0.6, 0.0, 0.0]) * s
        path[:, 2] -= rng.uniform(0.0, 0.15) * np.sin(np.pi * s[:, 0])
        plan = plan_carry(path, 0.0, rng.uniform(-1.5, 1.5), held, walls, table_z=0.0,
                          ceiling=float(rng.choice([0.2, 0.3, 0.6])))
        times.setdefault(plan.how, []).append(1000 * plan.seconds)
    out = []
    for how, ms in sorted(times.items()):
        ms.sort()
        out.append(f"  {how:7s} {len(ms):4d} carries: median {statistics.median(ms):7.1f} ms, "
                   f"p95 {ms[int(0.95 * (len(ms) - 1))]:7.1f} ms, max {ms[-1]:7.1f} ms")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=200, help="random carries to plan")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print("carries in the simulator (planner time per carry):")
    print("\n".join(sim_carries()))
    print(f"{args.random} random carries through up to three walls (plain geometry):")
    print("\n".join(random_carries(args.random, args.seed)))
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
