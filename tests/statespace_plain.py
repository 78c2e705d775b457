"""A plain breadth-first explorer with the API of ``petrictl.analysis.statespace``.

Written for the soundness tests as an independent reference to compare the engine with. Markings
are tuples in a dict; an unbounded net is detected the Karp–Miller way (a new marking
strictly covers one on its own path from the initial marking).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from petrictl.errors import Violated
from petrictl.net import Net


class PlainUnbounded(Violated):
    """The net is unbounded: ``places`` grow along ``witness`` (repeatable)."""

    def __init__(self, places: list[str], witness: list[str], marking: dict[str, int]):
        self.places = places
        self.witness = witness
        self.marking = marking
        super().__init__(f"unbounded: {', '.join(places)} grow along {' '.join(witness)}")


@dataclass(frozen=True, eq=False)
class PlainStateSpace:
    net: Net
    markings: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    tr: np.ndarray
    parent: np.ndarray
    parent_tr: np.ndarray
    complete: bool
    cut: str | None
    seconds: float = 0.0

    def n_states(self) -> int:
        return int(self.markings.shape[0])

    def n_edges(self) -> int:
        return int(self.src.shape[0])

    def marking(self, i: int) -> np.ndarray:
        return self.markings[i]

    def index_of(self, m: np.ndarray) -> int | None:
        hits = np.flatnonzero(np.all(self.markings == np.asarray(m)[None, :], axis=1))
        return int(hits[0]) if len(hits) else None

    def path_to(self, i: int) -> list[str]:
        out = []
        while self.parent[i] >= 0:
            out.append(self.net.transition_ids[self.parent_tr[i]])
            i = int(self.parent[i])
        return out[::-1]

    def deadlocks(self) -> np.ndarray:
        has_out = np.zeros(self.n_states(), dtype=bool)
        has_out[self.src] = True
        return np.flatnonzero(~has_out)


def plain_explore(net: Net, m0: np.ndarray | None = None, *, max_states: int | None = None,
                  timeout: float | None = None, progress: object = None,
                  transitions: object = None) -> PlainStateSpace:
    """Breadth-first reachability graph of ``net`` from ``m0`` (default: initial)."""
    start = tuple(int(v) for v in (net.initial if m0 is None else m0))
    index = {start: 0}
    order = [start]
    parent, parent_tr = [-1], [-1]
    src, dst, tr = [], [], []
    queue = deque([0])
    complete, cut = True, None
    while queue:
        i = queue.popleft()
        m = np.array(order[i])
        for t in range(net.n_transitions):
            if np.any(net.pre[t] > m):
                continue
            n = tuple(int(v) for v in m + net.incidence[t])
            if n not in index:
                # Karp–Miller: does n strictly cover a marking on its own path?
                j = i
                path_tr = [t]
                while j >= 0:
                    a = np.array(order[j])
                    if np.all(np.array(n) >= a) and np.any(np.array(n) > a):
                        grow = np.flatnonzero(np.array(n) > a)
                        seq = [net.transition_ids[k] for k in reversed(path_tr)]
                        prefix = PlainStateSpace(net, np.array(order), np.array([]),
                                                 np.array([]), np.array([]),
                                                 np.array(parent), np.array(parent_tr),
                                                 False, None).path_to(j)
                        raise PlainUnbounded([net.place_ids[k] for k in grow],
                                             prefix + seq, net.marking_dict(n))
                    path_tr.append(parent_tr[j])
                    j = parent[j]
                if max_states is not None and len(order) >= max_states:
                    complete, cut = False, "max_states"
                    continue
                index[n] = len(order)
                order.append(n)
                parent.append(i)
                parent_tr.append(t)
                queue.append(index[n])
            src.append(i)
            dst.append(index[n])
            tr.append(t)
    return PlainStateSpace(net, np.array(order, dtype=np.int64),
                           np.array(src, dtype=np.int64), np.array(dst, dtype=np.int64),
                           np.array(tr, dtype=np.int64), np.array(parent, dtype=np.int64),
                           np.array(parent_tr, dtype=np.int64), complete, cut)

