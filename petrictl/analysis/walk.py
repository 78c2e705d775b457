"""Random walks through the reachability graph: witnesses found fast where enumeration
cannot finish.

Many walkers fire enabled transitions chosen at random, all at once as rows of one
marking matrix, and restart from the initial marking at a deadlock or after a random
depth. Every marking a walker stands on is reachable, so what the walks find is sound
evidence in one direction only: a witness for ``EF phi`` (or a counterexample to ``AG
phi``), a transition that can fire, a place that can hold ``n`` tokens, a place whose
count can change, a reachable deadlock. That nothing was found proves nothing; the
other direction needs the state space or the state equation. This is how contest tools
settle most reachability formulas on state spaces of 10^20 markings: a short random run
is often all a witness takes.

Example
-------
>>> from petrictl.net import NetBuilder
>>> b = NetBuilder("count")
>>> b.add_place("a", tokens=3); b.add_place("b")
>>> b.add_transition("t"); b.add_arc("a", "t"); b.add_arc("t", "b")
>>> w = Walks(b.build(), walkers=4, seed=1)
>>> def three_in_b(marks):
...     hits = (marks[:, 1] == 3).nonzero()[0]
...     if len(hits):
...         w.found(hits[0])
...     return len(hits) > 0
>>> w.run(three_in_b, deadline=None, max_steps=100)
True
>>> w.path(w.hit)
['t', 't', 't']
>>> w.run(lambda marks: False, deadline=None, max_steps=5)
False
>>> int(w.max_tokens[1]), w.deadlock, bool(w.fired[0])
(3, ['t', 't', 't'], True)
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from petrictl.net import Net

__all__ = ["Walks"]

#: Longest walk before a restart (the depth of each walk is drawn up to it).
MAX_DEPTH = 4096
#: A walker holding more tokens than this in a place restarts (unbounded nets).
TOKEN_CAP = 1 << 40


class Walks:
    """``walkers`` random walks from ``m0`` (default: the initial marking).

    :meth:`run` steps them all until ``visit(marks)`` returns True (then :attr:`hit` is
    the walker that satisfied it, and :meth:`path` its firing sequence), the deadline
    passes or ``max_steps`` steps are taken. What every marking visited showed is kept:
    :attr:`fired` (transitions that fired), :attr:`max_tokens` / :attr:`min_tokens` per
    place, :attr:`max_total` (most tokens in one marking) and :attr:`deadlock` (a firing
    sequence to a reachable deadlock, if one was met).
    """

    def __init__(self, net: Net, m0: np.ndarray | None = None, *, walkers: int = 64,
                 max_depth: int = MAX_DEPTH, seed: int = 0):
        self.net = net
        self.m0 = np.asarray(net.initial if m0 is None else m0, dtype=np.int64)
        self.k = max(1, walkers)
        self.max_depth = max(1, max_depth)
        self.rng = np.random.default_rng(seed)
        self.marks = np.repeat(self.m0[None, :], self.k, axis=0)
        self.depth = np.zeros(self.k, dtype=np.int64)
        self.limit = self.rng.integers(1, self.max_depth + 1, size=self.k)
        self.trail: list[list[int]] = [[] for _ in range(self.k)]
        self.fired = np.zeros(net.n_transitions, dtype=bool)
        self.max_tokens = self.m0.copy()
        self.min_tokens = self.m0.copy()
        self.max_total = int(self.m0.sum())
        self.deadlock: list[str] | None = None
        self.hit: int | None = None
        self.steps = 0

    def path(self, k: int | None) -> list[str]:
        """The firing sequence (transition ids) that took walker ``k`` where it stands."""
        ids = self.net.transition_ids
        return [] if k is None else [ids[t] for t in self.trail[k]]

    def _note(self, marks: np.ndarray) -> None:
        np.maximum(self.max_tokens, marks.max(axis=0), out=self.max_tokens)
        np.minimum(self.min_tokens, marks.min(axis=0), out=self.min_tokens)
        self.max_total = max(self.max_total, int(marks.sum(axis=1).max()))

    def _restart(self, rows: np.ndarray) -> None:
        self.marks[rows] = self.m0
        self.depth[rows] = 0
        self.limit[rows] = self.rng.integers(1, self.max_depth + 1, size=len(rows))
        for k in rows:
            self.trail[int(k)] = []

    def _step(self) -> None:
        """Every walker fires one enabled transition chosen at random (a stuck one, at a
        deadlock, restarts instead)."""
        enabled = self.net.pre_arcs.all_le_rows(self.marks)
        score = self.rng.random(enabled.shape)
        score[~enabled] = -1.0
        choice = score.argmax(axis=1)
        stuck = ~enabled[np.arange(self.k), choice]
        if stuck.any() and self.deadlock is None:
            self.deadlock = self.path(int(np.flatnonzero(stuck)[0]))
        go = np.flatnonzero(~stuck)
        if len(go):
            at, col, wt = self.net.inc_arcs.spread(choice[go])
            np.add.at(self.marks, (go[at], col), wt)
            self.fired[choice[go]] = True
            for k, t in zip(go.tolist(), choice[go].tolist(), strict=True):
                self.trail[k].append(t)
            self.depth[go] += 1
        over = (self.depth >= self.limit) | stuck | (self.marks.max(axis=1) > TOKEN_CAP)
        if over.any():
            self._restart(np.flatnonzero(over))
        self.steps += 1

    def run(self, visit: Callable[[np.ndarray], bool], *, deadline: float | None,
            max_steps: int | None = None) -> bool:
        """Step until ``visit`` (called on the markings of all walkers, initial ones
        first) returns True; False at ``deadline`` (a :func:`time.perf_counter` value) or
        after ``max_steps`` steps. On True, :attr:`hit` names a walker for which the
        visitor's condition held: the visitor sets it with :meth:`found` (by default, the
        first walker)."""
        self.hit = None
        taken = 0
        while True:
            self._note(self.marks)
            if visit(self.marks):
                if self.hit is None:
                    self.hit = 0
                return True
            if max_steps is not None and taken >= max_steps:
                return False
            if deadline is not None and time.perf_counter() >= deadline:
                return False
            self._step()
            taken += 1

    def found(self, k: int) -> None:
        """Called by a visitor: walker ``k`` satisfied the condition."""
        self.hit = int(k)
