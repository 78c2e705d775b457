"""Learning benchmark: how long learning takes and how well the motion models fit.

Prints, for the paper's demonstrations recorded in the simulator:

* the time to learn the task net from the video and from the trace of each recording,
  and whether both give the same net (motion models aside);
* how well each learned DMP reproduces its demonstrated path (the largest and the mean
  distance, in mm, of its rollout from the ground-truth trace path), fitted from the trace
  and from the video;
* the time of ``learn --extend`` (perception + recovery check) for the VI-B correction,
  and of a crash-safe history commit and undo.

Usage::

    python benchmarks/learn.py                 # records into a temporary directory
    python benchmarks/learn.py --recordings /tmp/recs   # reuse (or create) recordings there

Numbers are wall-clock on a shared machine: read them as orders of magnitude.
"""

from __future__ import annotations

import argparse
import itertools
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "nets" / "blocks3" / "scene.yaml"
DEMOS = ROOT / "nets" / "blocks3" / "demos"
NET = ROOT / "nets" / "blocks3" / "net.yaml"


def ensure(recs: Path, name: str, scene) -> Path:
    from petrictl.scenario.script import load_script
    from petrictl.sim.recorder import record

    out = recs / name
    if not (out / "meta.json").exists():
        t0 = time.perf_counter()
        record(scene, load_script(DEMOS / f"{name}.yaml"), out)
        print(f"recorded {name:10s} in {time.perf_counter() - t0:6.1f} s")
    return out


def fit_errors(net, perception_trace) -> list[tuple[str, float, float]]:
    """Per transition: how far (mm) the DMP rollout between the true path's ends strays
    from the true (trace) path: the largest and the mean distance of a rollout point to the
    path, so a different timing of the perceived motion does not count, only its shape."""
    from petrictl.learn.dmp import DMP
    from petrictl.learn.induction import rest_steps

    _, steps = rest_steps(perception_trace, list(perception_trace.positions))
    out = []
    motions = perception_trace.motions
    for tr, step in zip(net.transitions, steps, strict=False):
        model = tr.motion_model
        if not model:
            continue
        obj = tr.action.object
        best = max((m for m in motions if obj in m.paths),
                   key=lambda m: float(np.linalg.norm(np.diff(m.paths[obj], axis=0), axis=1)
                                       .sum()))
        path = np.asarray(best.paths[obj], float)
        dmp = DMP.from_data(model)
        roll = dmp.rollout(path[0], path[-1], 200)
        fine = np.concatenate([np.linspace(a, b, 10, endpoint=False)
                               for a, b in itertools.pairwise(path)] + [path[-1:]])
        err = np.linalg.norm(roll[:, None, :] - fine[None, :, :], axis=2).min(axis=1)
        out.append((tr.id, 1000 * float(err.max()), 1000 * float(err.mean())))
        del step
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--recordings", type=Path, default=None,
                    help="directory holding (or to hold) the recordings")
    args = ap.parse_args()

    from petrictl.io import read_net
    from petrictl.learn.history import commit, net_bytes, undo
    from petrictl.learn.induction import learn_net, structure_differences
    from petrictl.learn.perception import perceive_recording
    from petrictl.learn.recovery import apply_extension, extend_net
    from petrictl.scenario.scene import load_scene

    scene = load_scene(SCENE)
    tmp = Path(tempfile.mkdtemp(prefix="petrictl-bench-"))
    recs = args.recordings or tmp
    recs.mkdir(parents=True, exist_ok=True)
    names = ("red-first", "blue-first", "fix-green")
    paths = {n: ensure(recs, n, scene) for n in names}

    print("\nlearning the task net from one recording")
    for n in names[:2]:
        nets = {}
        for source in ("trace", "video"):
            t0 = time.perf_counter()
            nets[source] = learn_net([paths[n]], scene, source=source)
            dt = time.perf_counter() - t0
            print(f"  {n:10s} from {source:5s}: {dt:6.2f} s  ({nets[source].n_places} places, "
                  f"{nets[source].n_transitions} transitions)")
        diff = structure_differences(nets["video"], nets["trace"])
        print(f"  {n:10s} video vs trace: {diff if diff else 'same net'}")
        truth = perceive_recording(paths[n], scene, source="trace")
        for source in ("trace", "video"):
            for tid, emax, erms in fit_errors(nets[source], truth):
                print(f"    DMP of {tid} fitted from {source:5s}: max {emax:5.1f} mm, "
                      f"mean {erms:5.1f} mm from the true path")

    t0 = time.perf_counter()
    both = learn_net([paths["red-first"], paths["blue-first"]], scene, source="video")
    print(f"\nred-first + blue-first from video: {time.perf_counter() - t0:.2f} s, "
          f"{both.n_places} places, {both.n_transitions} transitions")

    print("\nlearning the VI-B correction (learn --extend)")
    base = read_net(NET)
    for source in ("trace", "video"):
        work = tmp / f"net-{source}.yaml"
        shutil.copy(NET, work)
        t0 = time.perf_counter()
        ext = extend_net(base, "t3", paths["fix-green"], scene, source=source)
        t1 = time.perf_counter()
        res = apply_extension(work, ext)
        t2 = time.perf_counter()
        print(f"  from {source:5s}: perception+extension {t1 - t0:5.2f} s, check+write "
              f"{t2 - t1:5.2f} s, sound={res.report.sound}, added "
              f"{', '.join(ext.added_places + ext.added_transitions)}")

    work = tmp / "hist.yaml"
    shutil.copy(NET, work)
    data = net_bytes(read_net(NET).with_marking("extra", {"p1": 1}), ".yaml")
    n = 20
    t0 = time.perf_counter()
    for _ in range(n):
        commit(work, data, {})
        undo(work)
    dt = (time.perf_counter() - t0) / (2 * n)
    print(f"\nhistory: {dt * 1000:.1f} ms per crash-safe commit or undo (fsyncs included)")
    if args.recordings is None:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
