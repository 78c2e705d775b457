"""Speed of the simulated world: physics, rendering, recordings and robot actions.

Prints figures (no assertions): physics steps per second of the Panda and the blocks, the
TinyRenderer's milliseconds per 320x240 frame, seconds per recording of each paper
demonstration (and video frames per second of wall time), and seconds per robot
pick-and-place (with its simulated steps per second of wall time).

    python benchmarks/sim.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

from petrictl.scenario.scene import Placement, load_scene
from petrictl.scenario.script import load_script
from petrictl.sim.recorder import record
from petrictl.sim.robot import Robot
from petrictl.sim.world import World

SCENE = "nets/blocks3/scene.yaml"
DEMOS = ("red-first", "blue-first", "fix-green")
TASK = (("red", Placement("CR")), ("blue", Placement("CL")),
        ("green", Placement("C", on=("blue", "red"))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="repeat each measurement N times")
    args = ap.parse_args()
    scene = load_scene(SCENE)

    with World(scene) as w:
        t = time.perf_counter()
        w.step(2400)
        steps = 2400 / (time.perf_counter() - t)
        t = time.perf_counter()
        for _ in range(30):
            w.render()
        render_ms = (time.perf_counter() - t) / 30 * 1000
    print(f"physics: {steps:,.0f} steps/s (Panda + {len(scene.objects)} blocks, "
          f"dt={scene.time_step:.5f} s)")
    print(f"render:  {render_ms:.1f} ms/frame at {scene.camera.width}x{scene.camera.height} "
          "(TinyRenderer)")

    for demo in DEMOS:
        times, frames = [], 0
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as d:
                info = record(scene, load_script(f"nets/blocks3/demos/{demo}.yaml"), d)
            times.append(info.wall_seconds)
            frames = info.frames
        s = statistics.median(times)
        print(f"record {demo:10s}: {s:5.2f} s for {frames} frames "
              f"({frames / scene.camera.fps:.1f} s simulated, {frames / s:.1f} frames/s)")

    per_action, steps_per_s = [], []
    for _ in range(args.repeat):
        with World(scene) as w:
            robot = Robot(w)
            for obj, placement in TASK:
                res = robot.pick_and_place(obj, placement)
                if not res.ok:
                    print(f"robot: {obj} failed: {res.reason}")
                per_action.append(res.wall_seconds)
                steps_per_s.append(res.steps / res.wall_seconds)
    print(f"robot pick-and-place: {statistics.median(per_action):.2f} s/action median "
          f"(max {max(per_action):.2f}), {statistics.median(steps_per_s):,.0f} steps/s, "
          f"{res.steps} steps = {res.steps * scene.time_step:.1f} s simulated per action")


if __name__ == "__main__":
    main()
