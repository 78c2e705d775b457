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
    deadlock) and its reverse adjacency (for backward searches); ``dead`` marks the
    deadlocks; ``sat`` caches every subformula's set. ``deadline`` (a
    :func:`time.perf_counter` value, None: none) may be set between calls: a search past
    it raises BudgetExceeded, and the sets already computed stay cached."""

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
        order = np.argsort(self.dst, kind="stable")
        self.pred = self.src[order]
        self.pred_at = np.searchsorted(self.dst[order], np.arange(self.n + 1))
        self._sat: dict[Any, np.ndarray] = {}

    def preds(self, states: np.ndarray) -> np.ndarray:
        """The predecessors of ``states`` (indices), with repeats."""
        return self.pred[ragged_take(self.pred_at, states)[1]]

    def ex(self, a: np.ndarray) -> np.ndarray:
        """Some successor satisfies ``a``."""
        out = np.zeros(self.n, dtype=bool)
        out[self.src[a[self.dst]]] = True
        return out

    def eu(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``E [a U b]``: a backward search from ``b`` through ``a`` states."""
        mask = b.copy()
        frontier = np.flatnonzero(mask)
        while len(frontier):
            if self.deadline is not None and time.perf_counter() > self.deadline:
                raise BudgetExceeded("no answer: the timeout ran out in a CTL fixpoint")
            p = np.unique(self.preds(frontier))
            p = p[a[p] & ~mask[p]]
            mask[p] = True
            frontier = p
        return mask

    def eg(self, a: np.ndarray) -> np.ndarray:
        """``EG a``: a maximal path of ``a`` states (infinite, or ending in a deadlock)."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import connected_components

        keep = a[self.src] & a[self.dst]
        s, d = self.src[keep], self.dst[keep]
        if len(s) == 0:
            return self.eu(a, self.dead & a)
        g = csr_matrix((np.ones(len(s), dtype=np.int8), (s, d)), shape=(self.n, self.n))
        _, labels = connected_components(g, directed=True, connection="strong")
        size = np.bincount(labels, minlength=self.n)
        seed = np.zeros(self.n, dtype=bool)
        seed[s[(size[labels[s]] > 1) | (s == d)]] = True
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


def check_ctl(ss: StateSpace, f: Any) -> bool:
    """Whether the CTL formula ``f`` holds at the initial state of the complete ``ss``."""
    return bool(Graph(ss).sat(f)[0])
