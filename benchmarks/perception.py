"""Frames per second of the perception pipeline on a recorded 320×240 video.

Usage::

    python benchmarks/perception.py [RECORDING_DIR] [--scene SCENE] [--repeat N]
    python benchmarks/perception.py --noise realistic    # noisy camera, the hand in view
    python benchmarks/perception.py --noise realistic \\
        --results benchmarks/results/perception-realistic.txt
    python benchmarks/perception.py --poses [--frames N] [--seed S] \\
        --results benchmarks/results/perception-poses.txt

Without a recording, one of ``nets/blocks3/demos/red-first.yaml`` is made first (into a
temporary directory, with ``petrictl record``'s library call). Prints, for the video:
decode alone, per-frame perception (:func:`observe_frame`, one pass), the whole
``perceive_recording`` (two passes + segmentation), and the accuracy against the trace
(share of visible frames within 2 cm on the table plane), so speed and quality are seen
together. The target is ≥ 100 frames per second. Wall-clock and CPU-time rates are both
printed: on a shared machine the CPU rate is the steadier figure.

``--poses``: instead of a video, the pose rows (:mod:`_poses`): each box shape of the
blocks3 and blocks4 scenes (the cube, the bar, the flat block) placed at random spots and
yaws in each pose kind (upright, turned, lying, tilted), rendered by the simulator's own
camera (``World.render``: the arm in view, the scene's sensor noise) and perceived with
depth, clean and realistic. Per row: the object-frames perceived visible; the position
error (within 1 cm, and its median); the pose state right, undecided (no state named:
allowed) and **wrong** (a wrong pose believed: never allowed); and how well the estimate's
own uncertainty covers its errors (the tilt's and the yaw's error over their standard
error: the RMS of that ratio, and the share within ``Z`` = 3 of them). The seeds are
printed; the target is right in at least 99 % and wrong in none.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _results import add_option, recorded

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", nargs="?", help="a directory from 'petrictl record'")
    parser.add_argument("--scene", default=str(ROOT / "nets/blocks3/scene.yaml"))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--noise", choices=["clean", "realistic"], default=None,
                        help="Record with this camera noise profile (realistic: a noisy "
                             "RGB-D camera and the person's hand visible).")
    parser.add_argument("--poses", action="store_true",
                        help="Measure the pose rows (shapes x poses, clean and realistic) "
                             "instead of a video.")
    parser.add_argument("--frames", type=int, default=150,
                        help="With --poses: placements per shape, pose and noise.")
    parser.add_argument("--seed", type=int, default=1,
                        help="With --poses: the first seed of the placements.")
    add_option(parser)
    args = parser.parse_args()
    with recorded(args.results):
        if args.poses:
            from _poses import measure_poses

            return measure_poses(args.frames, args.seed)
        return _measure(args)


def _measure(args: argparse.Namespace) -> int:
    """Record (unless given a recording), then time and score perception on it."""
    from petrictl.learn.perception import Perceiver, perceive_recording
    from petrictl.scenario.recording import read_trace
    from petrictl.scenario.scene import load_scene, with_noise
    from petrictl.scenario.video import read_frames

    scene = with_noise(load_scene(args.scene), args.noise)
    if args.recording:
        rec = Path(args.recording)
    else:
        from petrictl.scenario.script import load_script
        from petrictl.sim.recorder import record

        tmp = tempfile.TemporaryDirectory(prefix="petrictl-bench-")
        rec = Path(tmp.name) / "red-first"  # removed when the script ends
        t = time.perf_counter()
        record(scene, load_script(ROOT / "nets/blocks3/demos/red-first.yaml"), rec, seed=7)
        print(f"recorded {rec} in {time.perf_counter() - t:.1f} s", file=sys.stderr)

    t = time.perf_counter()
    frames = read_frames(rec / "video.mp4")
    decode = time.perf_counter() - t
    n = len(frames)
    h, w = frames[0].shape[:2]
    print(f"video: {n} frames {w}x{h}; decode {n / decode:.0f} fps")

    per = Perceiver(scene)
    per.observe(frames[0])  # warm-up (imports)
    best = cpu_best = float("inf")
    for _ in range(max(1, args.repeat)):
        per.forget_fits()  # each pass as the first: its fits are not remembered from the last
        t, c = time.perf_counter(), time.process_time()
        for f in frames:
            per.observe(f)
        best = min(best, time.perf_counter() - t)
        cpu_best = min(cpu_best, time.process_time() - c)
    print(f"observe_frame (segmentation + box fit, one pass): {n / best:.0f} fps wall, "
          f"{n / cpu_best:.0f} fps CPU ({1000 * best / n:.2f} ms/frame, best of {args.repeat})")

    t, c = time.perf_counter(), time.process_time()
    seen = perceive_recording(rec, scene, source="video")
    whole, cpu = time.perf_counter() - t, time.process_time() - c
    print(f"perceive_recording (decode + two passes + segmentation): {n / whole:.0f} fps "
          f"wall, {n / cpu:.0f} fps CPU ({whole:.2f} s)")

    trace_path = rec / "trace.jsonl"
    if trace_path.exists():
        trace = read_trace(trace_path)
        shares = []
        for name in scene.object_names:
            vis = seen.visible[name]
            err = np.linalg.norm(seen.positions[name][vis, :2] - trace.positions[name][vis, :2],
                                 axis=1)
            shares.append(err < 0.02)
            print(f"  {name}: visible {vis.mean():.0%}, within 2 cm {np.mean(err < 0.02):.1%}, "
                  f"median error {1000 * np.median(err):.1f} mm")
        print(f"  all objects: within 2 cm in {np.mean(np.concatenate(shares)):.1%} of the "
              f"visible object-frames")
    print(f"segments: {len(seen.segments)}, motions: {len(seen.motions)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
