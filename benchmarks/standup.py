"""How long the stand-up takes to refuse a lying cup it has no room to stand up.

Usage::

    python benchmarks/standup.py [--results benchmarks/results/standup.txt]

The crowded kitchen (:mod:`_crowd`): every stage spot and approach is tried and refused
before the arm moves. Prints the verdict, the wall and CPU seconds of the refusal (the CPU
figure is the steadier one on a shared machine), and how many sideways plans were tried.
"""

from __future__ import annotations

import argparse
import sys
import time

from _results import add_option, recorded


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_option(parser)
    args = parser.parse_args()
    with recorded(args.results):
        return _measure()


def _measure() -> int:
    from _crowd import crowded_kitchen

    from petrictl.run.simworld import SimWorld
    from petrictl.scenario.scene import Placement
    from petrictl.sim import standup

    tries = 0
    plan = standup.StandUp._try_approach

    def counted(self, *a):  # type: ignore[no-untyped-def]
        nonlocal tries
        tries += 1
        return plan(self, *a)

    standup.StandUp._try_approach = counted  # type: ignore[method-assign]
    scene = crowded_kitchen()
    with SimWorld(scene, sense="truth") as sim:
        t, c = time.perf_counter(), time.process_time()
        res = sim.robot.pick_and_place("blue", Placement("CR"))
        wall, cpu = time.perf_counter() - t, time.process_time() - c
    print(f"crowded kitchen ({len(scene.object_names)} objects): "
          f"{'stood up' if res.ok else 'refused'}; phases moved: {len(res.phases)}")
    print(f"  reason: {res.reason}")
    print(f"  refusal: {wall:.1f} s wall, {cpu:.2f} s CPU; sideways plans tried: {tries}")
    return 0 if not res.ok and not res.phases else 1


if __name__ == "__main__":
    sys.exit(main())
