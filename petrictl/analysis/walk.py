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

A step costs what the firings touch, not the size of the net, so walks stay fast on nets
with tens of thousands of transitions: each walker's enabled transitions are kept as one
row of a boolean matrix, and after a firing only the transitions consuming from a place
whose count changed are tested again (or the whole row, when that is cheaper). The choice
among the enabled ones is uniform, through per-block counts of enabled transitions (blocks
of about ``sqrt(|T|)``): a walker draws a block by its count, then a transition in it.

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

import math
import time
from collections.abc import Callable

import numpy as np

from petrictl.net import Arcs, Net

__all__ = ["Walks"]

#: Longest walk before a restart (the depth of each walk is drawn up to it).
MAX_DEPTH = 4096
#: A walker holding more tokens than this in a place restarts (unbounded nets).
TOKEN_CAP = 1 << 40
#: Bytes the walkers' markings and enabled rows may take together; fewer walkers than
#: asked on nets so large that the asked number would take more.
MEMORY = 256 * 1024 * 1024
#: Up to this many transitions, one block: a step draws a random score per transition.
SMALL = 64
#: Arc tests below which a step tests every transition again rather than only those a
#: firing may have changed (on small nets the whole test is the cheaper one).
FULL_RETEST = 50_000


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
        n_t, n_p = net.n_transitions, net.n_places
        self.k = max(1, min(walkers, MEMORY // max(1, n_t + 8 * n_p)))
        self.max_depth = max(1, max_depth)
        self.rng = np.random.default_rng(seed)
        self._index(net)
        self.marks = np.repeat(self.m0[None, :], self.k, axis=0)
        self.enabled = np.repeat(self._en0[None, :], self.k, axis=0)
        self.counts = np.repeat(self._bc0[None, :], self.k, axis=0)
        self.totals = np.full(self.k, int(self.m0.sum()), dtype=np.int64)
        self.depth = np.zeros(self.k, dtype=np.int64)
        self.limit = self.rng.integers(1, self.max_depth + 1, size=self.k)
        self.trail: list[list[int]] = [[] for _ in range(self.k)]
        self.fired = np.zeros(n_t, dtype=bool)
        self.max_tokens = self.m0.copy()
        self.min_tokens = self.m0.copy()
        self.max_total = int(self.m0.sum())
        self.deadlock: list[str] | None = None
        self.hit: int | None = None
        self.steps = 0

    def _index(self, net: Net) -> None:
        """What a step needs, computed once: the consumers of each place, the cost of
        testing again what a firing may change, blocks of transitions and the enabling at
        ``m0``."""
        pre, inc = net.pre_arcs, net.inc_arcs
        n_t = net.n_transitions
        prows = pre.rows()
        order = np.lexsort((prows, pre.index))
        #: place -> the transitions taking tokens from it (pre transposed)
        self._consumers = Arcs.from_arrays(pre.index[order], prows[order],
                                           pre.weight[order],
                                           net.n_places, n_t)
        pre_len = np.diff(pre.indptr)
        self._pre_len = pre_len
        self._cons_len = np.diff(self._consumers.indptr)
        self._inc_len = np.diff(inc.indptr)
        per_place = np.bincount(pre.index, weights=pre_len[prows], minlength=net.n_places)
        #: per transition: arcs tested again after it fires (consumers of changed places)
        self._work = np.bincount(inc.rows(), weights=per_place[inc.index], minlength=n_t)
        self._delta = inc.dot(np.ones(net.n_places, dtype=np.int64))
        self._block = max(SMALL, math.isqrt(max(1, n_t)))
        self._n_blocks = max(1, -(-n_t // self._block))
        en0 = np.zeros(self._n_blocks * self._block, dtype=bool)
        en0[:n_t] = pre.all_le_rows(self.m0[None, :])[0]
        self._en0 = en0
        self._bc0 = en0.reshape(self._n_blocks, self._block).sum(axis=1)

    def path(self, k: int | None) -> list[str]:
        """The firing sequence (transition ids) that took walker ``k`` where it stands."""
        ids = self.net.transition_ids
        return [] if k is None else [ids[t] for t in self.trail[k]]

    def _restart(self, rows: np.ndarray) -> None:
        self.marks[rows] = self.m0
        self.enabled[rows] = self._en0
        self.counts[rows] = self._bc0
        self.totals[rows] = int(self.m0.sum())
        self.depth[rows] = 0
        self.limit[rows] = self.rng.integers(1, self.max_depth + 1, size=len(rows))
        for k in rows:
            self.trail[int(k)] = []

    def _choose(self) -> tuple[np.ndarray, np.ndarray]:
        """One enabled transition per walker, uniformly among its enabled ones, and which
        walkers have none (they stand on a deadlock): the ``r``-th enabled one, ``r``
        uniform below the walker's count, found through the running sums of the block
        counts (all walkers' rows end to end) and then within the block."""
        nb, b = self._n_blocks, self._block
        if nb == 1:  # few transitions: the best of random scores among the enabled
            score = self.rng.random(self.enabled.shape)
            score[~self.enabled] = -1.0
            return score.argmax(axis=1), self.counts[:, 0] == 0
        cum = np.cumsum(self.counts.reshape(-1))
        ends = cum[nb - 1::nb]
        base = np.concatenate(([0], ends[:-1]))
        count = ends - base
        stuck = count == 0
        r = np.minimum((self.rng.random(self.k) * count).astype(np.int64),
                       np.maximum(count - 1, 0))
        flat = np.minimum(np.searchsorted(cum, base + r, side="right"),
                          np.arange(1, self.k + 1) * nb - 1)
        r -= cum[flat] - self.counts.reshape(-1)[flat] - base
        sub = self.enabled.reshape(-1, b)[flat]
        on = np.flatnonzero(sub)
        first = np.concatenate(([0], np.cumsum(sub.sum(axis=1))[:-1]))
        pick = on[np.minimum(first + r, len(on) - 1)] % b if len(on) else np.zeros(
            self.k, dtype=np.int64)
        blk = flat - np.arange(self.k) * nb
        return np.minimum(blk * b + pick, self.net.n_transitions - 1), stuck

    def _retest(self, go: np.ndarray, t: np.ndarray, who: np.ndarray, col: np.ndarray,
                wt: np.ndarray) -> None:
        """Bring the enabled rows of walkers ``go`` (which fired ``t``; place ``col`` of
        walker ``who`` changed by ``wt``) up to date, or test the whole rows again when
        that costs less (small nets).

        Only a consumer ``u`` of a changed place can change. A place that lost tokens can
        only disable ``u``, and does exactly when it now holds fewer than ``u`` takes; a
        place that gained can only enable a disabled ``u`` that it now satisfies, and
        those few are tested on their whole preset. Every state so computed is the true
        one after the firing, so a pair met twice gets the same state twice."""
        pre, n_t = self.net.pre_arcs, self.net.n_transitions
        if len(go) * pre.nnz <= 4 * self._work[t].sum() + FULL_RETEST:
            self.enabled[go, :n_t] = pre.all_le_rows(self.marks[go])
            self.counts[go] = self.enabled[go].reshape(
                len(go), self._n_blocks, self._block).sum(axis=2)
            return
        marks, enabled = self.marks.reshape(-1), self.enabled.reshape(-1)
        n_p, width = self.net.n_places, self.enabled.shape[1]
        pos, u, need = _spread(self._consumers, self._cons_len, col)
        wk = who[pos]
        enough = marks[wk * n_p + col[pos]] >= need
        up = wt[pos] > 0
        lose = ~up & ~enough
        gain = np.flatnonzero(up & enough)
        gain = gain[~enabled[wk[gain] * width + u[gain]]]
        gk, gu = wk[gain], u[gain]
        ppos, pcol, pw = _spread(pre, self._pre_len, gu)
        short = np.bincount(ppos[marks[gk[ppos] * n_p + pcol] < pw], minlength=len(gu))
        key = np.concatenate((wk[lose] * width + u[lose], (gk * width + gu)[short == 0]))
        key = key[enabled[key] != np.concatenate((np.zeros(int(lose.sum()), dtype=bool),
                                                   np.ones(int((short == 0).sum()),
                                                           dtype=bool)))]
        if not len(key):
            return
        key.sort()  # a pair may be met twice, with the same state
        key = key[np.concatenate(([True], key[1:] != key[:-1]))]
        now = ~enabled[key]
        enabled[key] = now
        np.add.at(self.counts.reshape(-1), key // width * self._n_blocks
                  + key % width // self._block, np.where(now, 1, -1))

    def _step(self) -> None:
        """Every walker fires one enabled transition chosen at random (a stuck one, at a
        deadlock, restarts instead)."""
        choice, stuck = self._choose()
        if stuck.any() and self.deadlock is None:
            self.deadlock = self.path(int(np.flatnonzero(stuck)[0]))
        go = np.flatnonzero(~stuck)
        capped = np.zeros(self.k, dtype=bool)
        if len(go):
            t = choice[go]
            at, col, wt = _spread(self.net.inc_arcs, self._inc_len, t)
            who = go[at]
            self.marks[who, col] += wt
            now = self.marks[who, col]
            np.maximum.at(self.max_tokens, col, now)
            np.minimum.at(self.min_tokens, col, now)
            self.totals[go] += self._delta[t]
            self.max_total = max(self.max_total, int(self.totals[go].max()))
            capped[who[now > TOKEN_CAP]] = True
            self.fired[t] = True
            for k, tk in zip(go.tolist(), t.tolist(), strict=True):
                self.trail[k].append(tk)
            self.depth[go] += 1
            self._retest(go, t, who, col, wt)
        over = (self.depth >= self.limit) | stuck | capped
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


def _spread(arcs: Arcs, lens: np.ndarray, rows: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`Arcs.spread` with the row lengths ``lens`` given (computed once, not at
    every step): the entries of ``rows``, as (position in ``rows``, column, weight)."""
    n = lens[rows]
    ends = np.cumsum(n)
    total = int(ends[-1]) if len(ends) else 0
    at = np.repeat(np.arange(len(rows)), n)
    take = np.repeat(arcs.indptr[rows] - (ends - n), n) + np.arange(total)
    return at, arcs.index[take], arcs.weight[take]
