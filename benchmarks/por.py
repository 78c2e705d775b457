"""Partial-order reduction against the plain search: ``EF deadlock`` on nets of N independent
objects, markings visited and seconds, with the answers compared.

Two nets of N objects with L places each: *lines* (each object moves along its line and
stops at the end: one deadlock, all objects at their ends) and *rings* (each object goes
round its ring for ever: no deadlock, so the search must prove there is none). Each is
answered by the plain breadth-first search and by the stubborn-set search
(:func:`petrictl.analysis.stubborn.find_deadlock`), and through ``query`` (``EF deadlock``,
``AG !deadlock``, plain and ``reduce=True``); the NumPy engine's full state space is the
reference. A differing answer is printed as DIFFERENT and the exit code is 1.

Usage: ``python benchmarks/por.py [N] [L]`` (default 10 objects, 3 places each).
"""

from __future__ import annotations

import os
import sys
import time

from petrictl.analysis.formula import parse_query
from petrictl.analysis.query import check
from petrictl.analysis.statespace import explore
from petrictl.analysis.stubborn import find_deadlock
from petrictl.net import Net
from tests.nets_small import independent_lines, small_net


def rings(n: int, length: int) -> Net:
    """``n`` objects, each going round its own ring of ``length`` places."""
    places = " ".join(f"o{k}_{i}" + ("=1" if i == 0 else "") for k in range(n)
                      for i in range(length))
    moves = {f"m{k}_{i}": f"o{k}_{i} -> o{k}_{(i + 1) % length}" for k in range(n)
             for i in range(length)}
    return small_net(places, moves, name=f"rings{n}")


def compare(net: Net) -> bool:
    """Print the figures for ``net``; True when every answer agrees with the reference."""
    print(f"{net.name}: {net.n_places} places, {net.n_transitions} transitions")
    t0 = time.perf_counter()
    ss = explore(net)
    truth = len(ss.deadlocks()) > 0
    print(f"  full state space (NumPy engine): {ss.n_states():,} markings, "
          f"{len(ss.deadlocks())} deadlock(s), {time.perf_counter() - t0:.2f} s")
    ok = True
    for reduce in (False, True):
        t0 = time.perf_counter()
        r = find_deadlock(net, reduce=reduce)
        same = (r.deadlock is not None) == truth and r.complete
        ok &= same
        what = "stubborn sets" if reduce else "plain BFS    "
        print(f"  find_deadlock, {what}: deadlock {'found' if r.deadlock else 'none'} after "
              f"{r.states:,} markings, {time.perf_counter() - t0:.2f} s; witness length "
              f"{len(r.deadlock or [])}  {'same answer' if same else 'DIFFERENT'}")
    for text in ("EF deadlock", "AG !deadlock"):
        q = parse_query(net, text)
        answers = []
        for reduce in (False, True):
            t0 = time.perf_counter()
            a = check(net, q, reduce=reduce)
            answers.append(a.holds)
            print(f"  query {text!r:15} reduce={reduce!s:5}: holds {a.holds!s:5} after "
                  f"{a.states:,} markings, {time.perf_counter() - t0:.2f} s")
        want = truth if text == "EF deadlock" else not truth
        same = answers == [want, want]
        ok &= same
        print(f"    {'same answers' if same else 'DIFFERENT answers'}")
    return ok


def main() -> int:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    length = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    print(f"{n} independent objects, {length} places each; load average "
          f"{os.getloadavg()[0]:.2f}")
    ok = all([compare(independent_lines(n, length)), compare(rings(n, length))])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
