"""Partial-order reduction against the plain search: ``EF deadlock`` on a net of N
independent objects (each moves along a line of L places), markings visited and seconds.

Usage: ``python benchmarks/por.py [N] [L]`` (default 10 objects, 3 places each).
"""

from __future__ import annotations

import sys
import time

from petrictl.analysis.statespace import explore
from petrictl.analysis.stubborn import find_deadlock
from tests.nets_small import independent_lines


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    length = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    net = independent_lines(n, length)
    print(f"{n} independent objects, {length} places each: {net.n_places} places, "
          f"{net.n_transitions} transitions")
    t0 = time.perf_counter()
    ss = explore(net)
    print(f"  full state space (NumPy engine): {ss.n_states():,} markings, "
          f"{len(ss.deadlocks())} deadlock(s), {time.perf_counter() - t0:.2f} s")
    for reduce in (False, True):
        t0 = time.perf_counter()
        r = find_deadlock(net, reduce=reduce)
        what = "stubborn sets" if reduce else "plain BFS    "
        print(f"  {what}: deadlock {'found' if r.deadlock else 'none'} after "
              f"{r.states:,} markings, {time.perf_counter() - t0:.2f} s; witness length "
              f"{len(r.deadlock or [])}")


if __name__ == "__main__":
    main()
