"""CTL on an explored reachability graph, by fixpoints over sets of states.

Every subformula becomes a boolean vector over the states of a complete
:class:`~.statespace.StateSpace`: atoms by :func:`~.formula.evaluate` (one vector
operation over all markings), ``EX`` by a pre-image over the edges, ``E [a U b]`` (and
``EF``) by a backward breadth-first search from the ``b`` states through ``a`` states,
``EG a`` as the greatest fixpoint: the ``a`` states that reach, through ``a`` states, a
non-trivial strongly connected component of the ``a`` subgraph (SciPy's Tarjan). The
universal operators are the duals: ``AX a = !EX !a``, ``AF a = !EG !a``, ``AG a = !EF
!a``, ``A [a U b] = !(E [!b U (!a & !b)] | EG !b)``, and ``R`` the dual of ``U``.

The contest's convention, checked against its official answers: ``EX a`` needs a
successor satisfying ``a`` (false at a deadlock) and ``AX a`` asks it of every successor
(true at a deadlock); the path operators range over *maximal* paths, infinite ones and
finite ones that end in a deadlock, so ``EG a`` holds at a deadlock that satisfies ``a``
and ``A [a U b]`` fails on a path that reaches a deadlock before ``b`` (docs/query.md,
"Semantics"). The LTL product (:mod:`~.ltl`) uses the same graph with ``loops``: a
self-loop at every deadlock, whose marking repeats forever.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from petrictl.analysis.formula import And, Not, Or, PathQ, Temporal, evaluate
from petrictl.analysis.statespace import StateSpace
from petrictl.errors import BudgetExceeded
from petrictl.net import ragged_take

__all__ = ["Graph", "check_ctl"]


class Graph:
    """The edges of a complete state space (with ``loops``, a self-loop at every
    deadlock) in both directions as compressed rows; ``dead`` marks the deadlocks;
    ``sat`` caches every subformula's set. ``deadline`` (a :func:`time.perf_counter`
    value, None: none) may be set between calls: a search past it raises BudgetExceeded,
    and the sets already computed stay cached.

    Every fixpoint is a few passes over the edge arrays in C: ``E [a U b]`` keeps the
    reverse edges out of ``a`` states and runs SciPy's breadth-first search from a
    virtual root joined to every ``b`` state, ``EG a`` SciPy's strongly connected
    components of the ``a`` subgraph. (A level-by-level search in NumPy cost a
    de-duplication per level: 9 to 20 s a formula on Dekker-PT-015's 16.8 million
    edges, against well under a second so.)"""

    deadline: float | None = None

    def __init__(self, ss: StateSpace, loops: bool = False):
        ss._need_edges()  # a space that only counted its edges cannot answer CTL or LTL
        self.ss, self.net, self.n = ss, ss.net, ss.n_states()
        dead = ss.deadlocks().astype(np.int64)
        self.dead = np.zeros(self.n, dtype=bool)
        self.dead[dead] = True
        self.loop_edges = len(dead) if loops else 0
        self.src = np.concatenate([ss.src.astype(np.int64), dead[: self.loop_edges]])
        self.dst = np.concatenate([ss.dst.astype(np.int64), dead[: self.loop_edges]])
        from scipy.sparse import csr_matrix

        # every edge by source (the LTL product's rows): the explorer emits them sorted
        # by source, the loops after them (two runs, which a stable sort merges fast)
        if len(self.src) and bool(np.all(self.src[1:] >= self.src[:-1])):
            self.by_src = np.arange(len(self.src))
        else:
            self.by_src = np.argsort(self.src, kind="stable")
        self.out_at = _indptr(self.src[self.by_src], self.n)
        # the fixpoints' rows: each successor once (two transitions often lead to one
        # marking: Dekker-PT-015 has 16.8 million edges but 4.2 million distinct ones,
        # and SciPy's strongly connected components took minutes over the repeats)
        fwd = csr_matrix((np.ones(len(self.src), dtype=bool), self.dst[self.by_src],
                          self.out_at), shape=(self.n, self.n))
        fwd.sum_duplicates()
        self.fat, self.fdst = fwd.indptr.astype(np.int64), fwd.indices
        self.fsrc = np.repeat(np.arange(self.n, dtype=self.fdst.dtype), np.diff(self.fat))
        rev = fwd.tocsc()  # the reverse rows, by SciPy's linear transpose
        self.pred_at, self.pred = rev.indptr.astype(np.int64), rev.indices
        # float64 weights, which SciPy's graph routines would otherwise copy every time
        self._ones = np.ones(len(self.fdst) + self.n + 1)
        self._sat: dict[Any, np.ndarray] = {}

    def _csr(self, indices: np.ndarray, indptr: np.ndarray, n: int) -> Any:
        """A SciPy ``n x n`` pattern matrix of the given rows."""
        from scipy.sparse import csr_matrix

        return csr_matrix((self._ones[: len(indices)], indices, indptr), shape=(n, n))

    def preds(self, states: np.ndarray) -> np.ndarray:
        """The predecessors of ``states`` (indices), with repeats."""
        return self.pred[ragged_take(self.pred_at, states)[1]]

    def _tick(self) -> None:
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise BudgetExceeded("no answer: the timeout ran out in a CTL fixpoint")

    def ex(self, a: np.ndarray) -> np.ndarray:
        """Some successor satisfies ``a``."""
        self._tick()
        out = np.zeros(self.n, dtype=bool)
        out[self.fsrc[a[self.fdst]]] = True
        return out

    def eu(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``E [a U b]``: the states a breadth-first search reaches backwards from the
        ``b`` states through ``a`` states (one SciPy search from a virtual root whose
        successors are the ``b`` states, over the reverse edges into ``a`` states)."""
        from scipy.sparse.csgraph import breadth_first_order

        self._tick()
        goal = np.flatnonzero(b)
        if len(goal) == 0 or len(goal) == self.n:
            return b.copy()
        if a.all():
            at, into = self.pred_at, self.pred
        else:
            pos, at = _kept(self.pred_at, a[self.pred])
            into = self.pred[pos]
        at = np.append(at, at[-1] + len(goal))
        into = np.concatenate([into, goal.astype(into.dtype)])
        order = breadth_first_order(self._csr(into, at, self.n + 1), self.n, directed=True,
                                    return_predecessors=False)
        mask = np.zeros(self.n + 1, dtype=bool)
        mask[order] = True
        self._tick()
        return mask[: self.n]

    def eg(self, a: np.ndarray) -> np.ndarray:
        """``EG a``: a maximal path of ``a`` states (infinite, or ending in a deadlock):
        the ``a`` states that reach, through ``a`` states, a deadlock or a cycle of the
        ``a`` subgraph (a strongly connected component with an edge inside)."""
        from scipy.sparse.csgraph import connected_components

        self._tick()
        pos, at = _kept(self.fat, a[self.fsrc] & a[self.fdst])
        s, d = self.fsrc[pos], self.fdst[pos]
        if len(s) == 0:
            return self.eu(a, self.dead & a)
        sub = self._csr(d, at, self.n)
        _, labels = connected_components(sub, directed=True, connection="strong")
        size = np.bincount(labels, minlength=self.n)
        seed = np.zeros(self.n, dtype=bool)
        seed[s[(size[labels[s]] > 1) | (s == d)]] = True
        self._tick()
        return self.eu(a, (seed | self.dead) & a)

    def sat(self, f: Any) -> np.ndarray:
        """Where the CTL formula ``f`` holds (a boolean per state)."""
        if f not in self._sat:
            self._sat[f] = self._compute(f)
        return self._sat[f]

    def _compute(self, f: Any) -> np.ndarray:
        if isinstance(f, Not):
            return ~self.sat(f.arg)
        if isinstance(f, And | Or):
            parts = [self.sat(a) for a in f.args]
            red = np.logical_and if isinstance(f, And) else np.logical_or
            return red.reduce(parts) if parts else np.full(self.n, isinstance(f, And))
        if isinstance(f, PathQ):
            return self._quantified(f.q, f.arg)
        if isinstance(f, Temporal):
            raise ValueError(f"a path operator outside a path quantifier: {f!r}")
        return evaluate(self.net, f, self.ss.markings)

    def _quantified(self, q: str, t: Temporal) -> np.ndarray:
        """``E``/``A`` of one temporal operator over CTL operands."""
        args = [self.sat(a) for a in t.args]
        every = np.ones(self.n, dtype=bool)
        if q == "E":
            if t.op == "X":
                return self.ex(args[0])
            if t.op == "F":
                return self.eu(every, args[0])
            if t.op == "G":
                return self.eg(args[0])
            if t.op == "U":
                return self.eu(args[0], args[1])
            # E [a R b] = !A [!a U !b]
            return ~self._quantified("A", Temporal("U", (Not(t.args[0]), Not(t.args[1]))))
        if t.op == "X":
            return ~self.ex(~args[0])
        if t.op == "F":
            return ~self.eg(~args[0])
        if t.op == "G":
            return ~self.eu(every, ~args[0])
        if t.op == "U":
            a, b = args
            return ~(self.eu(~b, ~a & ~b) | self.eg(~b))
        return ~self.eu(~args[0], ~args[1])  # A [a R b] = !E [!a U !b]


def _indptr(rows: np.ndarray, n: int) -> np.ndarray:
    """Row pointers of ``n`` rows from the sorted row index of every entry."""
    out = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=out[1:])
    return out


def _kept(at: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The positions of the entries ``keep`` holds, and the row pointers once the others
    are dropped (a binary search per row: a cumulative sum over a boolean array of
    millions of entries cost NumPy ten times as long)."""
    pos = np.flatnonzero(keep)
    return pos, np.searchsorted(pos, at)


def check_ctl(ss: StateSpace, f: Any) -> bool:
    """Whether the CTL formula ``f`` holds at the initial state of the complete ``ss``."""
    return bool(Graph(ss).sat(f)[0])
