"""Building, writing and loading a net of 50,000 nodes: seconds and peak memory per phase.

The net is ``--rings`` token rings side by side (place ``p<r>_<i>`` feeds transition
``t<r>_<i>``, which feeds the next place of its ring), so it has as many places as
transitions and two arcs per transition: a shape whose dense ``|T| x |P|`` matrices would
take gigabytes (25,000 x 25,000 x 8 bytes = 5 GB) while its arcs take a few megabytes.
Phases: :class:`~petrictl.net.NetBuilder` (add + build), writing PNML and YAML, reading
them back. Each phase prints its wall and CPU seconds (CPU is steadier on a shared machine)
and the process's peak resident size so far; ``--trace`` also runs it again under
:mod:`tracemalloc` for the peak it allocates (Python and NumPy; slower, so timed apart)::

    PYTHONPATH=$PWD python benchmarks/build.py            # 50,000 nodes
    PYTHONPATH=$PWD python benchmarks/build.py --nodes 100000
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

from petrictl.io import read_net, write_net
from petrictl.net import Net, NetBuilder


def ring_net(nodes: int, rings: int) -> Net:
    """``rings`` token rings with ``nodes`` nodes in all (half places, half transitions)."""
    per = max(1, nodes // (2 * rings))
    b = NetBuilder(f"rings-{rings}x{per}")
    for r in range(rings):
        for i in range(per):
            b.add_place(f"p{r}_{i}", tokens=1 if i == 0 else 0)
        for i in range(per):
            t = f"t{r}_{i}"
            b.add_transition(t)
            b.add_arc(f"p{r}_{i}", t)
            b.add_arc(t, f"p{r}_{(i + 1) % per}")
    return b.build()


def measure(what: str, fn: Callable[[], Any], trace: bool = False) -> Any:
    """Run ``fn``, print its seconds, CPU seconds and the peak resident size so far (and,
    with ``trace``, the peak it allocates, from a second traced run); return its result."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    extra = ""
    if trace:
        tracemalloc.start()
        fn()
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        extra = f"   allocated peak {peak / 2**20:7.1f} MB"
    print(f"  {what:<12} {seconds:7.2f} s (CPU {cpu:6.2f} s)   peak RSS {rss:7.0f} MB{extra}")
    return out


def main() -> None:
    """Build, write and read the net; one line per phase."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=50_000, help="places + transitions")
    ap.add_argument("--rings", type=int, default=100, help="independent rings")
    ap.add_argument("--trace", action="store_true", help="also trace allocations")
    args = ap.parse_args()
    print(f"net of {args.nodes:,} nodes in {args.rings} rings")
    net = measure("build", lambda: ring_net(args.nodes, args.rings), args.trace)
    print(f"  ({net.n_places:,} places, {net.n_transitions:,} transitions, "
          f"{net.n_arcs:,} arcs)")
    with tempfile.TemporaryDirectory() as tmp:
        for ext in ("pnml", "yaml"):
            path = Path(tmp) / f"net.{ext}"
            measure(f"write .{ext}", lambda p=path: write_net(net, p), args.trace)
            back = measure(f"read .{ext}", lambda p=path: read_net(p), args.trace)
            assert back.n_arcs == net.n_arcs, "the net read back differs"


if __name__ == "__main__":
    main()
