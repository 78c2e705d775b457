"""Karp–Miller coverability graphs: finite answers about unbounded nets.

The coverability graph (Karp & Miller 1969; Murata 1989, section V-A) explores markings
over ``N ∪ {ω}``: when a new marking strictly covers a marking on its path from M0, the
places that grew become ω ("as many tokens as you like"). The graph is always finite and
decides, for any net:

* the bound of each place (an integer, or ω when the place is unbounded);
* which transitions can ever fire (a transition is dead, L0, exactly when no node of the
  graph enables it, because a node covers every reachable marking and every node's finite
  part is reachable with as many tokens in the ω places as wanted).

It is built node by node in Python: use it on unbounded nets, where the array engine of
:mod:`petrictl.analysis.statespace` stops; on bounded nets it equals the reachability
graph, which :func:`~petrictl.analysis.statespace.explore` builds much faster.

Example
-------
>>> from petrictl.net import NetBuilder
>>> b = NetBuilder("pump")
>>> b.add_place("a", tokens=1); b.add_place("b")
>>> b.add_transition("t"); b.add_arc("a", "t"); b.add_arc("t", "a"); b.add_arc("t", "b")
>>> cg = coverability(b.build())
>>> cg.bounds_by_place(), cg.witness["b"]
({'a': 1, 'b': 'omega'}, ['t'])
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.analysis.statespace import _initial, tree_path
from petrictl.errors import InputError, NotEnabled
from petrictl.net import Net
from petrictl.search import Budget, Progress

__all__ = ["OMEGA", "CoverabilityGraph", "coverability", "omega_places", "pump_witnesses",
           "pumps"]

#: The value that stands for ω in coverability markings (far above any real count).
OMEGA = np.iinfo(np.int64).max // 4


@dataclass(frozen=True, eq=False)
class CoverabilityGraph:
    """A Karp–Miller coverability graph.

    ``markings[i]`` holds node ``i`` with :data:`OMEGA` for ω; edges are ``(src, tr, dst)``
    arrays; ``witness[p]`` is, for every ω place ``p``, the firing sequence along the tree
    from M0 to the node where ``p`` first became ω, and ``pump_from[p]`` the position in it
    of the covered ancestor (repeating the rest adds tokens to ``p``). ``exact[p]`` is True
    when that sequence is fireable as is in the real net (no ω on the way).
    """

    net: Net
    markings: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    tr: np.ndarray
    parent: np.ndarray
    parent_tr: np.ndarray
    complete: bool
    cut: str | None
    seconds: float
    witness: dict[str, list[str]] = field(default_factory=dict)
    pump_from: dict[str, int] = field(default_factory=dict)
    exact: dict[str, bool] = field(default_factory=dict)

    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.markings.shape[0])

    def n_edges(self) -> int:
        """Number of edges."""
        return len(self.src)

    @property
    def omega(self) -> np.ndarray:
        """Boolean mask over places: unbounded (ω in some node)."""
        if self.n_nodes() == 0:
            return np.zeros(self.net.n_places, dtype=bool)
        return np.any(self.markings >= OMEGA, axis=0)

    @property
    def bounded(self) -> bool:
        """True when no place is ω (only meaningful when ``complete``)."""
        return not bool(self.omega.any())

    def bounds(self) -> list[int | None]:
        """Per place: the maximum token count, or None for ω."""
        om = self.omega
        top = self.markings.max(axis=0) if self.n_nodes() else np.zeros(self.net.n_places)
        return [None if om[p] else int(top[p]) for p in range(self.net.n_places)]

    def bounds_by_place(self) -> dict[str, int | str]:
        """``{place: bound or "omega"}``."""
        return {pid: ("omega" if b is None else b)
                for pid, b in zip(self.net.place_ids, self.bounds(), strict=True)}

    def fireable(self) -> np.ndarray:
        """Boolean mask over transitions: which can fire in some reachable marking."""
        out = np.zeros(self.net.n_transitions, dtype=bool)
        out[np.asarray(self.tr, dtype=np.int64)] = True
        return out

    def dead(self) -> list[str]:
        """Ids of the transitions that can never fire (L0); exact when ``complete``."""
        f = self.fireable()
        return [t for i, t in enumerate(self.net.transition_ids) if not f[i]]

    def path_to(self, i: int) -> list[str]:
        """Transition ids along the tree from M0 to node ``i``."""
        return tree_path(self.net, self.parent, self.parent_tr, i)

    def marking_dict(self, i: int) -> dict[str, int | str]:
        """Node ``i`` as ``{place: tokens or "omega"}`` (marked places only)."""
        m = self.markings[int(i)]
        return {self.net.place_ids[p]: ("omega" if m[p] >= OMEGA else int(m[p]))
                for p in np.flatnonzero(m)}


def coverability(net: Net, m0: Any = None, *, max_nodes: int | None = None,
                 timeout: float | None = None,
                 progress: Callable[[Progress], None] | None = None) -> CoverabilityGraph:
    """Build the Karp–Miller coverability graph of ``net`` from ``m0``.

    Nodes with equal ω-markings are merged (a graph, not a tree); acceleration compares a
    new marking with every ancestor on its tree path, as in Karp and Miller's tree, so the
    construction terminates. ``max_nodes``/``timeout`` stop it with ``complete=False``;
    ``progress`` is called about once a second (``level`` is the tree depth reached).
    """
    budget = Budget(max_nodes, timeout)
    vec0 = _initial(net, m0)
    if np.any(vec0 >= OMEGA // 2):
        raise InputError(f"a place holds {int(vec0.max()):,} tokens, too many for the "
                         f"coverability graph (at most {OMEGA // 2 - 1:,})")
    km = _KarpMiller(net, vec0)
    last_report, pops = budget.t_start, 0
    queue = deque([0])
    complete, cut = True, None
    while queue:
        if budget.out_of_time():
            complete, cut = False, budget.cut_text("timeout")
            break
        i = queue.popleft()
        pops += 1
        if progress is not None and pops % 64 == 0:
            now = time.perf_counter()
            if now - last_report >= 1.0:
                last_report = now
                progress(Progress(len(km.nodes), len(km.src),
                                  len(_tree_chain(km.parent, i)) - 1, now - budget.t_start))
        if not km.expand(i, queue, budget):
            complete, cut = False, budget.cut_text("states")
            break
    markings = np.array(km.nodes, dtype=np.int64).reshape(len(km.nodes), net.n_places)
    return CoverabilityGraph(
        net=net, markings=markings, src=np.array(km.src, dtype=np.int64),
        dst=np.array(km.dst, dtype=np.int64), tr=np.array(km.trs, dtype=np.int64),
        parent=np.array(km.parent, dtype=np.int64),
        parent_tr=np.array(km.ptr, dtype=np.int64), complete=complete, cut=cut,
        seconds=budget.elapsed(), witness=km.witness, pump_from=km.pump_from,
        exact=km.exact)


class _KarpMiller:
    """The growing coverability graph: ω-markings, tree, edges and pump witnesses."""

    def __init__(self, net: Net, vec0: np.ndarray):
        self.net = net
        self.pre = net.pre_arcs
        self.inc = net.inc_arcs
        self.nodes: list[np.ndarray] = [vec0.copy()]
        self.parent = [-1]
        self.ptr = [-1]
        self.index = {vec0.tobytes(): 0}
        self.src: list[int] = []
        self.dst: list[int] = []
        self.trs: list[int] = []
        self.witness: dict[str, list[str]] = {}
        self.pump_from: dict[str, int] = {}
        self.exact: dict[str, bool] = {}

    def expand(self, i: int, queue: deque[int], budget: Budget) -> bool:
        """Add the successors of node ``i`` (new ones to ``queue``); False when the node
        budget ran out (the graph then stops here)."""
        m = self.nodes[i]
        om = m >= OMEGA
        enabled = np.flatnonzero(self.pre.all_le(m[:, None])[:, 0])
        path: list[int] = []
        anc = np.zeros((0, self.net.n_places), dtype=np.int64)
        for t in enabled:
            new = m.copy()
            cols, wts = self.inc.row(int(t))
            new[cols] += wts
            new[om] = OMEGA
            if not path:
                path = _tree_chain(self.parent, i)[::-1]  # root first, i last
                anc = np.array([self.nodes[a] for a in path])
            real = new.copy()
            became = _accelerate(new, anc)
            key = new.tobytes()
            j = self.index.get(key)
            if j is None:
                if budget.max_states is not None and len(self.nodes) >= budget.max_states:
                    queue.clear()
                    return False
                j = len(self.nodes)
                self.nodes.append(new)
                self.parent.append(i)
                self.ptr.append(int(t))
                self.index[key] = j
                queue.append(j)
                if became:
                    self._record_pumps(became, path, int(t), real, finite=not bool(om.any()))
            self.src.append(i)
            self.dst.append(j)
            self.trs.append(int(t))
        return True

    def _record_pumps(self, became: dict[int, int], path: list[int], t: int,
                      real: np.ndarray, finite: bool) -> None:
        """Keep the first witness of each place that became ω; ``finite``: the whole tree
        path is real (no ω before), so the witness is exact when ``real`` covers."""
        ids = self.net.transition_ids
        seq = [ids[self.ptr[k]] for k in path[1:]] + [ids[t]]
        for p, depth in became.items():
            pid = self.net.place_ids[p]
            if pid not in self.witness:
                ma = self.nodes[path[depth]]
                self.witness[pid] = seq
                self.pump_from[pid] = depth
                self.exact[pid] = finite and bool(np.all(real >= ma)) and bool(
                    real[p] > ma[p])


def _accelerate(new: np.ndarray, anc: np.ndarray) -> dict[int, int]:
    """Karp–Miller acceleration of ``new`` (in place) against its tree path ``anc`` (rows
    root first): while some ancestor is strictly covered with a finite place grown, those
    places become ω. Returns ``{place: depth of the ancestor it was pumped from}``.

    Acceleration only raises places to ω and covering is monotone in ``new``, so the
    fixpoint does not depend on the order; taking the shallowest ancestor each time gives
    the longest pumps from the root, one vectorised comparison per step."""
    became: dict[int, int] = {}
    while True:
        cover = np.all(new[None, :] >= anc, axis=1)
        grow = (new[None, :] > anc) & (new < OMEGA)[None, :] & cover[:, None]
        rows = np.flatnonzero(grow.any(axis=1))
        if not len(rows):
            return became
        k = int(rows[0])
        for p in np.flatnonzero(grow[k]):
            became[int(p)] = k
        new[grow[k]] = OMEGA


def pumps(net: Net, m0: Any, seq: list[str], pump_from: int, place: str) -> bool:
    """True when ``seq`` fires from ``m0`` in the real net and its end ``M'`` covers the
    marking ``M`` reached after ``seq[:pump_from]`` with ``M'[place] > M[place]``: then
    ``seq[pump_from:]`` can be repeated forever, adding tokens to ``place`` each time."""
    try:
        ms = net.fire_sequence(_initial(net, m0), seq)
    except NotEnabled:
        return False
    if not 0 <= pump_from < len(ms) - 1:
        return False
    small, big = ms[pump_from], ms[-1]
    p = net.place_index[place]
    return bool(np.all(big >= small) and big[p] > small[p])


def pump_witnesses(net: Net, places: list[str], m0: Any = None, *,
                   max_states: int = 20_000, timeout: float | None = None
                   ) -> dict[str, tuple[list[str], int]]:
    """Real pumping witnesses for unbounded ``places``, found by a bounded search.

    A coverability-tree path to an ω node may not fire as it stands (it can need more
    tokens in an earlier ω place than one round of that place's pump gives). This
    breadth-first search over real markings looks, for every new marking ``M'``, for a
    BFS-tree ancestor ``M <= M'`` with more tokens in a wanted place; the nearest such
    ancestor gives the shortest pump. Returns ``{place: (sequence, pump_from)}`` for the
    places it found within ``max_states`` markings and ``timeout`` seconds (every result
    satisfies :func:`pumps`); the others are left out, never guessed.
    """
    t0 = time.perf_counter()
    vec0 = _initial(net, m0)
    want = {net.place_index[p] for p in places}
    pre, inc = net.pre_arcs, net.inc_arcs
    marks = [vec0]
    parent, ptr = [-1], [-1]
    seen = {vec0.tobytes()}
    queue = deque([0])
    found: dict[str, tuple[list[str], int]] = {}
    while queue and want and len(marks) < max_states:
        if timeout is not None and time.perf_counter() - t0 > timeout:
            break
        i = queue.popleft()
        for t in np.flatnonzero(pre.all_le(marks[i][:, None])[:, 0]):
            new = marks[i].copy()
            cols, wts = inc.row(int(t))
            new[cols] += wts
            key = new.tobytes()
            if key in seen:
                continue
            seen.add(key)
            j = len(marks)
            marks.append(new)
            parent.append(i)
            ptr.append(int(t))
            queue.append(j)
            chain = _tree_chain(parent, i)  # nearest ancestor first
            anc = np.array([marks[a] for a in chain])
            covers = np.all(anc <= new[None, :], axis=1)
            if not covers.any():
                continue
            for p in sorted(want):
                hit = np.flatnonzero(covers & (anc[:, p] < new[p]))
                if len(hit):
                    seq = tree_path(net, parent, ptr, j)
                    found[net.place_ids[p]] = (seq, len(seq) - int(hit[0]) - 1)
                    want.discard(p)
    return found


def _tree_chain(parent: list[int], i: int) -> list[int]:
    """``i`` and its ancestors along the tree, nearest first."""
    out = []
    while i >= 0:
        out.append(i)
        i = parent[i]
    return out


def omega_places(net: Net, m0: Any = None, *, max_nodes: int = 10_000,
                 timeout: float | None = None) -> list[str] | None:
    """The unbounded places of ``net`` (ω in its coverability graph), or None when the
    graph does not fit in ``max_nodes`` nodes and ``timeout`` seconds."""
    cg = coverability(net, m0, max_nodes=max_nodes, timeout=timeout)
    if not cg.complete:
        return None
    return [p for p, b in cg.bounds_by_place().items() if b == "omega"]
