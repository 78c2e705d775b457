"""Partial-order reduction: a deadlock search that fires only a stubborn set per marking.

On a net of independent parts (a robot task with objects that do not interact) the plain
state space is the product of the parts' spaces, while interleavings of independent
firings all lead to the same deadlocks. A *stubborn set* (Valmari 1991) of a marking is
a set ``S`` of transitions, holding at least one enabled one when any is, such that

* for an enabled ``t`` in ``S``, every transition that takes tokens from a place of
  ``•t`` is in ``S`` (nothing outside ``S`` can disable ``t``);
* for a disabled ``t`` in ``S``, for one place ``p`` of ``•t`` short of tokens, every
  transition that puts tokens on ``p`` is in ``S`` (nothing outside can enable ``t``).

Firing only the enabled transitions of ``S`` keeps every reachable deadlock reachable
(and finds no false one), so :func:`find_deadlock` answers ``EF deadlock`` exactly with
far fewer markings. It is a plain breadth-first search in Python, meant for the small
concurrent nets of robot tasks; the level-wise NumPy engine remains the general tool.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from petrictl.net import Net
from petrictl.search import Budget

__all__ = ["DeadlockSearch", "NetLists", "find_deadlock"]


@dataclass(frozen=True)
class DeadlockSearch:
    """``deadlock``: a firing sequence to a deadlock, or None when there is none (when
    ``complete``); ``states``: markings visited; ``cut``: the budget that ended an
    incomplete search (``"max-memory 1KB"``)."""

    deadlock: list[str] | None
    states: int
    complete: bool
    cut: str = ""


def entry_bytes(n_places: int) -> int:
    """About what one visited marking costs the search: its tuple of ``n_places`` ints,
    its dict slot and parent link, and its queue slot (CPython, 64-bit)."""
    return 200 + 16 * n_places


#: Above this many transitions, :meth:`NetLists.enabled_all` asks NumPy.
MANY_TRANSITIONS = 64


class NetLists:
    """Presets, consumers and producers of a net as Python lists (for the search)."""

    def __init__(self, net: Net):
        n_t, n_p = net.n_transitions, net.n_places
        self.pre = [list(zip(*(a.tolist() for a in net.pre_arcs.row(t)), strict=True))
                    for t in range(n_t)]
        self.delta = [list(zip(*(a.tolist() for a in net.inc_arcs.row(t)), strict=True))
                      for t in range(n_t)]
        self.arcs = net.pre_arcs if n_t > MANY_TRANSITIONS else None
        self.takes: list[list[int]] = [[] for _ in range(n_p)]
        self.gives: list[list[int]] = [[] for _ in range(n_p)]
        for t in range(n_t):
            for p, _ in self.pre[t]:
                self.takes[p].append(t)
            for p, c in self.delta[t]:
                if c > 0:
                    self.gives[p].append(t)

    def enabled(self, m: tuple[int, ...], t: int) -> bool:
        return all(m[p] >= w for p, w in self.pre[t])

    def enabled_all(self, m: tuple[int, ...]) -> list[int]:
        """The transitions ``m`` enables, in order (one NumPy pass over the sparse
        presets on nets of many transitions, where a Python loop would cost more)."""
        if self.arcs is None:
            return [t for t in range(len(self.pre)) if self.enabled(m, t)]
        row = np.array(m, dtype=np.int64)[None, :]
        return np.flatnonzero(self.arcs.all_le_rows(row)[0]).tolist()

    def stubborn(self, m: tuple[int, ...], first: int) -> list[int]:
        """The enabled transitions of a stubborn set grown from the enabled ``first``."""
        todo, seen, out = [first], {first}, []
        while todo:
            t = todo.pop()
            if self.enabled(m, t):
                out.append(t)
                more = [u for p, _ in self.pre[t] for u in self.takes[p]]
            else:
                p = next(p for p, w in self.pre[t] if m[p] < w)
                more = self.gives[p]
            for u in more:
                if u not in seen:
                    seen.add(u)
                    todo.append(u)
        return sorted(out)


def find_deadlock(net: Net, m0: np.ndarray | None = None, *, reduce: bool = True,
                  max_states: int | None = None, timeout: float | None = None,
                  max_memory: int | None = None) -> DeadlockSearch:
    """Search for a reachable deadlock, firing stubborn sets (``reduce``) or everything;
    cut short (``complete`` False, ``cut`` naming it) by the first budget passed."""
    budget = Budget(max_states, timeout, max_memory, start=time.perf_counter())
    per_entry = entry_bytes(net.n_places)
    g = NetLists(net)
    start = tuple(int(x) for x in (net.initial if m0 is None else m0))
    parent: dict[tuple[int, ...], tuple[tuple[int, ...] | None, int]] = {start: (None, -1)}
    queue = deque([start])
    all_t = range(net.n_transitions)
    while queue:
        why = ("timeout" if budget.out_of_time() else "states" if budget.over_states(len(parent))
               else "memory" if budget.over_memory(len(parent) * per_entry) else None)
        if why is not None:
            return DeadlockSearch(None, len(parent), False, budget.cut_text(why))
        m = queue.popleft()
        enabled = [t for t in all_t if g.enabled(m, t)]
        if not enabled:
            return DeadlockSearch(_path(net, parent, m), len(parent), True)
        for t in (g.stubborn(m, enabled[0]) if reduce else enabled):
            n = list(m)
            for p, c in g.delta[t]:
                n[p] += c
            key = tuple(n)
            if key not in parent:
                parent[key] = (m, t)
                queue.append(key)
    return DeadlockSearch(None, len(parent), True)


def _path(net: Net, parent: dict, m: tuple[int, ...]) -> list[str]:
    out = []
    while parent[m][0] is not None:
        prev, t = parent[m]
        out.append(net.transition_ids[t])
        m = prev
    return out[::-1]
