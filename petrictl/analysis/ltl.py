"""LTL on a net's reachability graph: the product with a Büchi automaton, searched for
an accepting cycle.

``A phi`` holds when no maximal path satisfies ``!phi``: the GPVW automaton of ``!phi``
(:mod:`~.buchi`) is multiplied with the explored graph (a product state is a marking
and an automaton state whose literals the marking satisfies), the part reachable from
the initial pairs is split into strongly connected components (SciPy), and a
non-trivial component that meets every acceptance set is a counterexample: a *lasso*,
the shortest firing sequence to it (the prefix) and a cycle through every acceptance
set inside it. ``E phi`` is ``!A !phi``: the lasso is then a witness. Every deadlock
marking repeats forever (a self-loop: :class:`~.ctl.Graph` with ``loops``), so a
path that ends in a deadlock is a lasso whose cycle is that marking staying put.

The product is built level by level from the graph's edges, vectorised per automaton
transition; a product larger than :data:`MAX_PRODUCT_EDGES` raises BudgetExceeded.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from petrictl.analysis.buchi import Automaton, nnf, translate
from petrictl.analysis.ctl import Graph
from petrictl.analysis.formula import PathQ, evaluate
from petrictl.analysis.statespace import StateSpace
from petrictl.errors import BudgetExceeded
from petrictl.net import ragged_take

__all__ = ["MAX_PRODUCT_EDGES", "Lasso", "check_ltl"]

#: Most edges of a product graph (beyond it: no answer, exit 3).
MAX_PRODUCT_EDGES = 40_000_000
#: Largest product (pairs) whose dense numbering is a lookup table.
RANK_LIMIT = 50_000_000
#: A firing of the cycle that is a deadlock staying put.
STAY = -1


@dataclass(frozen=True)
class Lasso:
    """A path of the graph: states ``prefix`` then ``cycle`` (repeated forever), with
    the transition indices between them (:data:`STAY` for a deadlock's loop);
    ``prefix_tr[i]`` leads into ``prefix[i + 1]`` (or ``cycle[0]``), ``cycle_tr[i]``
    from ``cycle[i]`` to the next one (around)."""

    prefix: list[int]
    prefix_tr: list[int]
    cycle: list[int]
    cycle_tr: list[int]


def check_ltl(ss: StateSpace, f: PathQ, *, deadline: float | None = None,
              graph: Graph | None = None) -> tuple[bool, Lasso | None]:
    """Whether ``A phi`` / ``E phi`` holds at the initial state of the complete ``ss``,
    with the lasso that refutes ``A phi`` or proves ``E phi`` (None otherwise)."""
    atoms: list[Any] = []
    try:
        aut = translate(nnf(f.arg, atoms, negate=f.q == "A"))
    except ValueError as exc:  # the tableau passed its size guard
        raise BudgetExceeded(f"no answer: {exc}") from None
    g = graph or Graph(ss, loops=True)
    sat = [evaluate(ss.net, a, ss.markings) for a in atoms]
    lasso = _accepting_lasso(g, aut, sat, deadline)
    return (lasso is None) if f.q == "A" else (lasso is not None), lasso


def _label_sets(aut: Automaton, sat: list[np.ndarray], n: int) -> list[np.ndarray]:
    """Per automaton state, the graph states that satisfy its literals."""
    out = []
    for lab in aut.labels:
        ok = np.ones(n, dtype=bool)
        for kind, i in lab:
            ok &= sat[i] if kind == "ap" else ~sat[i]
        out.append(ok)
    return out


class _Product:
    """The reachable product of the graph and the automaton: nodes ``state * K + q``
    (``keys``, sorted; :meth:`dense` renumbers them), edges with the graph edge each one
    follows, found breadth-first from the initial pairs."""

    def __init__(self, g: Graph, aut: Automaton, ok: list[np.ndarray],
                 deadline: float | None):
        self.g, self.aut, self.ok, self.k = g, aut, ok, aut.size
        self.by_src, self.out_at = g.by_src, g.out_at  # the graph's forward rows
        if g.n * self.k > MAX_PRODUCT_EDGES * 8:
            raise BudgetExceeded(f"no answer: the LTL product has {g.n:,} x {self.k} "
                                 f"possible states")
        self.seen = np.zeros(g.n * self.k, dtype=bool)
        self.start = np.array([q for q in aut.initial if ok[q][0]], dtype=np.int64)
        self.seen[self.start] = True
        parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        total, frontier = 0, self.start
        while len(frontier):
            if deadline is not None and time.perf_counter() > deadline:
                raise BudgetExceeded("no answer: the timeout ran out in the LTL product")
            level = self._level(frontier)
            parts += level
            total += sum(len(x[0]) for x in level)
            if total > MAX_PRODUCT_EDGES:
                raise BudgetExceeded(f"no answer: the LTL product passed "
                                     f"{MAX_PRODUCT_EDGES:,} edges")
            cand = np.concatenate([x[1] for x in level]) if level else np.zeros(0, np.int64)
            frontier = np.unique(cand[~self.seen[cand]])
            self.seen[frontier] = True
        self.src, self.dst, self.edge = (
            np.concatenate([x[i] for x in parts]) if parts else np.zeros(0, np.int64)
            for i in range(3))
        self.keys = np.flatnonzero(self.seen)  # every node reached, sorted
        self._rank: np.ndarray | None = None
        if len(self.seen) <= RANK_LIMIT:
            self._rank = (np.cumsum(self.seen, dtype=np.int64) - 1)

    def _level(self, frontier: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The product edges out of ``frontier``: (source key, target key, graph edge)
        per automaton transition that has some."""
        k, g = self.k, self.g
        st, q = frontier // k, frontier % k
        lens, idx = ragged_take(self.out_at, st)
        rep = np.repeat(np.arange(len(st)), lens)
        edge = self.by_src[idx]
        s_from, q_from, s_to = frontier[rep], q[rep], g.dst[edge]
        out = []
        for q1 in np.unique(q_from).tolist():
            here = q_from == q1
            for q2 in self.aut.succ[q1]:
                m = here & self.ok[q2][s_to]
                if m.any():
                    out.append((s_from[m], s_to[m] * k + q2, edge[m]))
        return out

    def dense(self, keys: np.ndarray) -> np.ndarray:
        """The nodes' dense numbers (their rank among the nodes reached)."""
        if self._rank is not None:
            return self._rank[keys]
        return np.searchsorted(self.keys, keys)


def _accepting_lasso(g: Graph, aut: Automaton, sat: list[np.ndarray],
                     deadline: float | None) -> Lasso | None:
    """A reachable accepting cycle of the product, as a lasso of the graph, or None."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    ok = _label_sets(aut, sat, g.n)
    p = _Product(g, aut, ok, deadline)
    if len(p.src) == 0:
        return None
    n = len(p.keys)
    s, d = p.dense(p.src), p.dense(p.dst)
    mat = csr_matrix((np.ones(len(s), dtype=np.int8), (s, d)), shape=(n, n))
    _, labels = connected_components(mat, directed=True, connection="strong")
    size = np.bincount(labels)
    loops = labels[s[s == d]]
    nontrivial = size > 1
    nontrivial[loops] = True
    q_of = p.keys % p.k
    good = nontrivial.copy()
    for acc in aut.accepting:  # components that meet every acceptance set
        hit = np.isin(q_of, np.array(sorted(acc), dtype=np.int64))
        good &= np.bincount(labels[hit], minlength=len(size)) > 0
    comps = np.flatnonzero(good)
    if len(comps) == 0:
        return None
    comp = int(comps[0])
    return _lasso(p, g, s, d, labels, comp, np.flatnonzero(labels == comp), aut)


class _Edges:
    """Product edges ``s -> d`` grouped by source, for breadth-first paths."""

    def __init__(self, s: np.ndarray, d: np.ndarray, n: int):
        self.s, self.d, self.n = s, d, n
        self.order = np.argsort(s, kind="stable")
        self.at = np.searchsorted(s[self.order], np.arange(n + 1))


def _bfs_path(e_: _Edges, sources: np.ndarray, goal: np.ndarray,
              allowed: np.ndarray | None = None) -> list[int]:
    """Edge indices of a shortest path from some of ``sources`` to a ``goal`` node (a
    path of no edge when a source is a goal), through ``allowed`` nodes."""
    s, d, n, order, at = e_.s, e_.d, e_.n, e_.order, e_.at
    parent_edge = np.full(n, -2, dtype=np.int64)
    parent_edge[sources] = -1
    frontier = sources
    use = np.ones(len(s), bool) if allowed is None else allowed[s] & allowed[d]
    hit = frontier[goal[frontier]]
    while len(hit) == 0 and len(frontier):
        e = order[ragged_take(at, frontier)[1]]
        e = e[use[e]]
        e = e[parent_edge[d[e]] == -2]
        nxt, first = np.unique(d[e], return_index=True)
        parent_edge[nxt] = e[first]
        frontier = nxt
        hit = frontier[goal[frontier]]
    if len(hit) == 0:
        raise RuntimeError("no path where the components say there is one")
    path, v = [], int(hit[0])
    while parent_edge[v] >= 0:
        path.append(int(parent_edge[v]))
        v = int(s[parent_edge[v]])
    return path[::-1]


def _lasso(p: _Product, g: Graph, s: np.ndarray, d: np.ndarray, labels: np.ndarray,
           comp: int, members: np.ndarray, aut: Automaton) -> Lasso:
    """The shortest prefix into component ``comp`` and a cycle in it through every
    acceptance set."""
    n = len(p.keys)
    inside = labels == comp
    starts = p.dense(p.start)
    edges = _Edges(s, d, n)
    prefix = _bfs_path(edges, starts, inside)
    entry = int(d[prefix[-1]]) if prefix else int(starts[inside[starts]][0])
    q_of = p.keys % p.k
    cycle: list[int] = []
    here = entry
    for acc in aut.accepting:
        goal = inside & np.isin(q_of, list(acc))
        part = _bfs_path(edges, np.array([here]), goal, inside)
        cycle += part
        here = int(d[part[-1]]) if part else here
    back = np.zeros(n, dtype=bool)
    back[entry] = True
    out = s == here  # close the cycle with at least one edge
    first = np.flatnonzero(out & inside[d])[0]
    rest = _bfs_path(edges, np.array([int(d[first])]), back, inside)
    cycle += [int(first), *rest]

    def tr(e: int) -> int:
        ge = int(p.edge[e])
        return STAY if ge >= len(g.ss.src) else int(g.ss.tr[ge])

    def state(v: int) -> int:
        return int(p.keys[v] // p.k)

    return Lasso([state(int(s[e])) for e in prefix], [tr(e) for e in prefix],
                 [state(int(s[e])) for e in cycle], [tr(e) for e in cycle])
