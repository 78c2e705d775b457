"""The symbolic state-space engine: the reachable markings of a bounded net as one BDD.

Explicit search stores every marking; decision diagrams store a set of markings by what
its members share, so nets with 10^16 or 10^47 markings (Kanban-PT-00050,
Philosophers-PT-000100) fit in a few thousand nodes. :func:`reach_symbolic` computes the
reachable set; :class:`SymbolicSpace` answers what ``reach``, the contest's StateSpace and
its global examinations ask of it, exactly (counts are Python integers of any size).

Encoding
--------
Each place ``p`` with a proven bound ``b_p`` (:func:`bounds_for`: from the place
semiflows, token conservation, or the state-equation LP of
:func:`~.statespace.place_bounds_lp`) is a binary number of ``max(1, bit_length(b_p))``
BDD variables ``x{p}_{j}`` (``j`` the bit's weight ``2^j``), so a one-safe place is one
variable. Every current-state bit ``x`` has a next-state twin ``y`` declared right below
it (``x_msb, y_msb, ..., x_lsb, y_lsb``), so an ``x + c = y`` relation is a chain of nodes and
renaming ``y`` to ``x`` moves no node across another place.

Transition relation
-------------------
Partitioned per transition, and local: the relation of ``t`` mentions only the places
``t`` touches. A place whose count ``t`` changes by ``d`` gets ``y = x + d`` (a ripple
adder against the constant, ``x >= pre`` and no overflow); a place ``t`` only tests gets
the guard ``x >= pre`` on the current bits. The image of a set ``S`` under ``t`` is
``(exists x_changed. S and R_t)[y_changed := x_changed]``: one relational product
(CUDD's ``AndAbstract``) and one rename; every untouched place keeps its value for free.

Variable order
--------------
Places are ordered by FORCE (Aloul, Markov & Sakallah 2003) over two kinds of hyperedge:
the places each transition touches, and the supports of a disjoint set of minimal place
semiflows (packed greedily, smallest first), which weigh :data:`SEMIFLOW_WEIGHT` times
more. Starting from the net's own place order, each place moves to the mean centre of
gravity of its hyperedges, for a few rounds; the order of least weighted total span is
kept, the file's order included. Short transition spans keep each relation local; an
invariant's places kept together stop the diagram from carrying a partial token sum
across unrelated levels. Within an invariant's run of places the bits are sliced (every
place's top bit, then the next, ...: :func:`bit_layout`); elsewhere a place's bits stay
together, most significant first.

Scheduling
----------
Chaining with local fixpoints, bottom-up (a saturation-like schedule): transitions are
sorted by their topmost variable, deepest first, and each is fired to its own fixpoint
before the next; rounds repeat until one adds nothing. A transition's fixpoint is one
image through its *closure* relation (``k >= 1`` firings in a row, ``y = x + k d``: a
token count moves linearly along such a run, so it is enabled when its first and last
step are), so Kanban's N-token moves cost one image, not N; a transition that could fire
more than :data:`CLOSURE_STEPS` times in a row is fired step by step on the new markings.
Firing the transitions near the terminals first builds the lower part of the diagram
before the upper variables multiply it.

Backend: ``dd.cudd`` (CUDD, compiled into the ``dd`` wheel); when it cannot be imported
the pure-Python ``dd.autoref`` is used instead (:data:`BACKEND` says which), correct but
far slower.

Example
-------
>>> from petrictl.net import NetBuilder
>>> b = NetBuilder("loop")
>>> b.add_place("a", tokens=2); b.add_place("b")
>>> b.add_transition("go"); b.add_arc("a", "go"); b.add_arc("go", "b")
>>> s = reach_symbolic(b.build())
>>> s.n_states(), s.n_edges(), s.max_tokens_in_place(), s.has_deadlock()
(3, 2, 2, True)
>>> s.path_to(s.deadlocks())
['go', 'go']
>>> s.report()["deadlock_marking"]
{'b': 2}
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.analysis.statespace import _conservative_bounds, _initial, place_bounds_lp
from petrictl.errors import BudgetExceeded, InputError
from petrictl.net import Net
from petrictl.search import mb

try:  # CUDD, compiled into the dd wheel
    from dd import cudd as _dd

    BACKEND = "cudd"
except ImportError:  # pragma: no cover - the pure-Python fallback
    from dd import autoref as _dd

    BACKEND = "autoref"

__all__ = ["BACKEND", "NoBound", "SymbolicSpace", "bounds_for", "force_order",
           "reach_symbolic"]

#: Rounds of FORCE tried on the place order.
FORCE_ROUNDS = 24
#: How much more a semiflow's span weighs than a transition's in FORCE.
SEMIFLOW_WEIGHT = 4.0
#: Seconds the bound LPs may take when no timeout is given.
BOUND_SECONDS = 30.0
#: Intermediate rows the Farkas algorithm may keep for the semiflows the order uses.
SEMIFLOW_ROWS = 5_000
#: Seconds the semiflows may take (without them the order uses the transitions only).
SEMIFLOW_SECONDS = 5.0
#: Most firings of one transition in a row that its closure relation spells out; past it
#: the fixpoint fires the transition one step at a time.
CLOSURE_STEPS = 256


class NoBound(InputError):
    """The symbolic engine needs a bound for every place and some place has none (the net
    may be unbounded; the explicit engine decides that)."""


def _and_exists(bdd: Any, u: Any, v: Any, qvars: set[str]) -> Any:
    """``exists qvars. u and v`` in one pass where the backend has it."""
    if BACKEND == "cudd":
        return _dd.and_exists(u, v, qvars)
    return bdd.exist(qvars, u & v)  # pragma: no cover


# ----- bounds and order ------------------------------------------------------------------
def semiflow_bounds(rows: np.ndarray, m0: np.ndarray) -> np.ndarray:
    """Per place, the bound the semiflows ``rows`` prove (``-1``: none covers it): a place
    ``p`` in a semiflow ``y`` holds at most ``floor(y.m0 / y_p)`` tokens."""
    out = np.full(len(m0), -1, dtype=np.int64)
    for r in rows:
        total = int(np.dot(r.astype(object), np.asarray(m0, dtype=object)))
        for p in np.flatnonzero(r):
            v = total // int(r[p])
            out[p] = v if out[p] < 0 else min(out[p], v)
    return out


def bounds_for(net: Net, m0: np.ndarray, rows: np.ndarray | None = None, *,
               deadline: float | None = None) -> np.ndarray:
    """A proven upper bound on every place's tokens (:class:`NoBound` when some place has
    none): from the place semiflows ``rows`` where they cover the place, else M0's token
    sum when no transition adds tokens, and the state-equation LP (to ``deadline``, a
    :func:`time.perf_counter` value) for what either leaves loose or open."""
    out = semiflow_bounds(np.zeros((0, net.n_places)) if rows is None else rows, m0)
    cons = _conservative_bounds(net, m0, np.ones(net.n_transitions, dtype=bool))
    if cons is not None:
        out = np.where(out >= 0, np.minimum(out, cons), cons)
    if np.any(out < 0) or rows is None or not len(rows):
        lp = place_bounds_lp(net, m0, deadline=deadline)
        out = np.where(out < 0, lp, np.where(lp >= 0, np.minimum(out, lp), out))
    if np.any(out < 0):
        names = [net.place_ids[p] for p in np.flatnonzero(out < 0)[:5]]
        raise NoBound("the symbolic engine needs a bound on every place; no bound proven "
                      f"for {', '.join(names)} (try reach without --symbolic)")
    return out.astype(np.int64)


def semiflows(net: Net, *, deadline: float | None = None) -> np.ndarray:
    """The minimal place semiflows as rows (none when Farkas is too costly; ``deadline``
    is a :func:`time.perf_counter` value, :data:`SEMIFLOW_SECONDS` at most)."""
    from petrictl.analysis.invariants import place_semiflows

    left = SEMIFLOW_SECONDS if deadline is None else \
        min(SEMIFLOW_SECONDS, deadline - time.perf_counter())
    try:
        return place_semiflows(net, max_rows=SEMIFLOW_ROWS,
                               deadline=time.monotonic() + max(0.0, left))
    except BudgetExceeded:
        return np.zeros((0, net.n_places), dtype=np.int64)


def _touched(net: Net) -> list[np.ndarray]:
    """The places each transition reads or changes."""
    pre, post = net.pre_arcs, net.post_arcs
    return [np.union1d(pre.row(t)[0], post.row(t)[0]) for t in range(net.n_transitions)]


def disjoint_supports(supports: list[np.ndarray]) -> list[np.ndarray]:
    """A greedy packing of disjoint supports, smallest first (ties: in the order given):
    the invariants that partition the places into components (Kanban's cells), without
    the combinations that straddle them."""
    taken: set[int] = set()
    out = []
    for sup in sorted(supports, key=len):
        if not taken.intersection(sup.tolist()):
            out.append(sup)
            taken.update(sup.tolist())
    return out


def _span(pos: np.ndarray, edges: list[np.ndarray], weight: np.ndarray) -> float:
    return float(sum(w * int(pos[e].max() - pos[e].min())
                     for e, w in zip(edges, weight, strict=True)))


def force_order(net: Net, supports: list[np.ndarray] | None = None,
                rounds: int = FORCE_ROUNDS) -> list[int]:
    """The places top to bottom, by FORCE from the file's order over the hyperedges of
    the transitions (their touched places) and of the semiflow ``supports``, the latter
    weighing :data:`SEMIFLOW_WEIGHT` times more: an invariant's places apart make the
    diagram carry a partial sum across everything between them. The order of least
    weighted total span is kept, the file's order included."""
    n_p = net.n_places
    sups = [e for e in supports or [] if len(e) > 1]
    edges = [e for e in _touched(net) if len(e) > 1] + sups
    weight = np.array([1.0] * (len(edges) - len(sups)) + [SEMIFLOW_WEIGHT] * len(sups))
    best = np.arange(n_p)
    pos = np.arange(n_p, dtype=float)
    best_span = _span(np.arange(n_p), edges, weight)
    for _ in range(rounds):
        total, hits = np.zeros(n_p), np.zeros(n_p)
        for e, w in zip(edges, weight, strict=True):
            total[e] += w * pos[e].mean()
            hits[e] += w
        centre = np.where(hits > 0, total / np.maximum(hits, 1e-9), pos)
        order = np.argsort(centre, kind="stable")
        pos = np.empty(n_p)
        pos[order] = np.arange(n_p)
        span = _span(pos.astype(np.int64), edges, weight)
        if span < best_span:
            best, best_span = order, span
    return [int(p) for p in best]


def bit_layout(order: list[int], bits: list[int], supports: list[np.ndarray]
               ) -> list[tuple[int, int]]:
    """The ``(place, bit)`` of every level, top to bottom: places in ``order``, cut into
    groups of consecutive places inside one semiflow support (the longest such run), and
    within a group the bits sliced, most significant first (all the group's top bits,
    then the next): a weighted token sum the invariant fixes is then checked bit by bit
    with a few carries, not with every partial sum."""
    member: dict[int, list[set[int]]] = {}
    for sup in supports:
        s = set(sup.tolist())
        for p in s:
            member.setdefault(p, []).append(s)
    out: list[tuple[int, int]] = []
    i = 0
    while i < len(order):
        run = 1
        for s in member.get(order[i], []):
            k = i
            while k < len(order) and order[k] in s:
                k += 1
            run = max(run, k - i)
        group = order[i:i + run]
        for j in reversed(range(max(bits[p] for p in group))):
            out += [(p, j) for p in group if j < bits[p]]
        i += run
    return out


# ----- arithmetic on bit vectors ----------------------------------------------------------
def _ge_const(bdd: Any, bits: list[Any], c: int) -> Any:
    """``x >= c`` for the number whose bit ``j`` is ``bits[j]``."""
    if c <= 0:
        return bdd.true
    if c >= 1 << len(bits):
        return bdd.false
    res = bdd.true
    for j, b in enumerate(bits):
        res = (b & res) if (c >> j) & 1 else (b | res)
    return res


def _plus_const(bdd: Any, xs: list[Any], ys: list[Any], c: int) -> Any:
    """``y = x + c`` (``c >= 0``) with no overflow, a ripple adder against ``c``."""
    if c >= 1 << len(xs):
        return bdd.false
    rel, carry = bdd.true, bdd.false
    for j, (x, y) in enumerate(zip(xs, ys, strict=True)):
        s = bdd.apply("xor", x, carry)
        if (c >> j) & 1:
            rel &= y.equiv(~s)
            carry = x | carry
        else:
            rel &= y.equiv(s)
            carry = x & carry
    return rel & ~carry


# ----- the encoding --------------------------------------------------------------------------
class _Coder:
    """The BDD manager, the variables of every place and each transition's local relation."""

    def __init__(self, net: Net, bounds: np.ndarray, order: list[int],
                 layout: list[tuple[int, int]] | None = None):
        self.net = net
        self.bdd = _dd.BDD()
        self.bdd.configure(reordering=False)
        self.bits = [max(1, int(b).bit_length()) for b in bounds]
        self.order = order
        if layout is None:
            layout = [(p, j) for p in order for j in reversed(range(self.bits[p]))]
        for p, j in layout:
            self.bdd.declare(f"x{p}_{j}", f"y{p}_{j}")
        self.xn = [[f"x{p}_{j}" for j in range(self.bits[p])] for p in range(net.n_places)]
        self.yn = [[f"y{p}_{j}" for j in range(self.bits[p])] for p in range(net.n_places)]
        self.xv = [[self.bdd.var(v) for v in names] for names in self.xn]
        self.yv = [[self.bdd.var(v) for v in names] for names in self.yn]
        self.all_x = [v for p in order for v in reversed(self.xn[p])]
        self.rel, self.guard, self.qx, self.qy, self.to_x, self.to_y = [], [], [], [], [], []
        self.star: list[Any] = []
        for t in range(net.n_transitions):
            self._add_transition(t)
            self.star.append(self._closure(t, bounds))

    def _add_transition(self, t: int) -> None:
        """Build transition ``t``'s relation, guard and variable maps."""
        net, bdd = self.net, self.bdd
        pre = dict(zip(*(a.tolist() for a in net.pre_arcs.row(t)), strict=True))
        post = dict(zip(*(a.tolist() for a in net.post_arcs.row(t)), strict=True))
        rel, guard = bdd.true, bdd.true
        qx: set[str] = set()
        qy: set[str] = set()
        to_x: dict[str, str] = {}
        for p in sorted(set(pre) | set(post)):
            w_in, d = pre.get(p, 0), post.get(p, 0) - pre.get(p, 0)
            g = _ge_const(bdd, self.xv[p], w_in)
            guard &= g
            if d == 0:
                rel &= g
                continue
            xs, ys = self.xv[p], self.yv[p]
            rel &= g & (_plus_const(bdd, xs, ys, d) if d > 0 else
                        _plus_const(bdd, ys, xs, -d))
            qx.update(self.xn[p])
            qy.update(self.yn[p])
            to_x.update(zip(self.yn[p], self.xn[p], strict=True))
        self.rel.append(rel)
        self.guard.append(guard)
        self.qx.append(qx)
        self.qy.append(qy)
        self.to_x.append(to_x)
        self.to_y.append({x: y for y, x in to_x.items()})

    def _closure(self, t: int, bounds: np.ndarray) -> Any | None:
        """The relation of ``k >= 1`` firings of ``t`` in a row (None: too many steps, or
        ``t`` changes nothing): ``y = x + k d``, where every step is enabled. Each place's
        count moves linearly along the run, so the steps are enabled when the first and
        the last one are: ``x >= pre`` and ``x + (k-1) d >= pre``."""
        pre = self.net.pre_arcs.row_dict(t)
        post = self.net.post_arcs.row_dict(t)
        delta = {p: post.get(p, 0) - pre.get(p, 0) for p in set(pre) | set(post)}
        steps = [int(bounds[p]) // abs(d) for p, d in delta.items() if d]
        if not steps or min(steps) > CLOSURE_STEPS:
            return None
        bdd, rel = self.bdd, self.bdd.false
        for k in range(1, min(steps) + 1):
            r = bdd.true
            for p, d in delta.items():
                w = pre.get(p, 0)
                r &= _ge_const(bdd, self.xv[p], w + (k - 1) * max(0, -d))
                if d > 0:
                    r &= _plus_const(bdd, self.xv[p], self.yv[p], k * d)
                elif d < 0:
                    r &= _plus_const(bdd, self.yv[p], self.xv[p], -k * d)
            rel |= r
        return rel

    def image(self, s: Any, t: int, rel: Any = None) -> Any:
        """The markings reached from ``s`` by one firing of ``t`` (by ``rel`` instead of
        the one-step relation when given: the closure)."""
        rel = self.rel[t] if rel is None else rel
        if not self.qx[t]:
            return s & rel
        return self.bdd.let(self.to_x[t], _and_exists(self.bdd, s, rel, self.qx[t]))

    def preimage(self, s: Any, t: int) -> Any:
        """The markings from which one firing of ``t`` reaches ``s``."""
        if not self.qx[t]:
            return s & self.rel[t]
        return _and_exists(self.bdd, self.bdd.let(self.to_y[t], s), self.rel[t], self.qy[t])

    def marking(self, v: Iterable[int]) -> Any:
        """The one-marking set ``{v}``."""
        cube: dict[str, bool] = {}
        for p, n in enumerate(v):
            if n >= 1 << self.bits[p]:
                return self.bdd.false
            cube.update({name: bool((int(n) >> j) & 1) for j, name in enumerate(self.xn[p])})
        return self.bdd.cube(cube)

    def top_level(self, t: int) -> int:
        """The level of the topmost variable transition ``t`` mentions (large: none)."""
        names = list(self.qx[t]) + [v for v in self.bdd.support(self.guard[t])]
        return min((self.bdd.level_of_var(v) for v in names), default=1 << 30)


# ----- exact counting and maxima over a BDD -----------------------------------------------
class _Levels:
    """Per level of the manager: the weight of its variable (0 for next-state bits) and
    suffix sums, for counting models and weighted maxima over the current-state bits."""

    def __init__(self, coder: _Coder, weights: dict[str, int]):
        bdd = coder.bdd
        n = len(bdd.vars)
        self.n = n
        self.w = [0] * (n + 1)
        self.is_x = [0] * (n + 1)
        for p in range(coder.net.n_places):
            for name in coder.xn[p]:
                lvl = bdd.level_of_var(name)
                self.is_x[lvl] = 1
                self.w[lvl] = weights.get(name, 0)
        self.nx_from = [0] * (n + 1)
        self.w_from = [0] * (n + 1)
        for lvl in range(n - 1, -1, -1):
            self.nx_from[lvl] = self.nx_from[lvl + 1] + self.is_x[lvl]
            self.w_from[lvl] = self.w_from[lvl + 1] + self.w[lvl]


def _level(bdd: Any, f: Any, n: int) -> int:
    return n if f == bdd.true or f == bdd.false else f.level


def _children(f: Any) -> tuple[Any, Any]:
    """The two cofactors of ``f`` by its top variable (complement edges resolved)."""
    lo, hi = f.low, f.high
    return (~lo, ~hi) if f.negated else (lo, hi)


def _fold(bdd: Any, root: Any, lv: _Levels, leaf_true: Any, leaf_false: Any,
          combine: Callable[[int, Any, int, Any, int], Any]) -> tuple[Any, int]:
    """A bottom-up fold over the nodes of ``root`` (iterative, memoised by node):
    ``combine(level, low_value, low_level, high_value, high_level)`` gives a node's value.
    Returns the root's value and level."""
    memo: dict[int, Any] = {int(bdd.true): leaf_true, int(bdd.false): leaf_false}
    stack = [root]
    while stack:
        f = stack[-1]
        if int(f) in memo:
            stack.pop()
            continue
        lo, hi = _children(f)
        todo = [g for g in (lo, hi) if int(g) not in memo]
        if todo:
            stack.extend(todo)
            continue
        stack.pop()
        memo[int(f)] = combine(f.level, memo[int(lo)], _level(bdd, lo, lv.n),
                               memo[int(hi)], _level(bdd, hi, lv.n))
    return memo[int(root)], _level(bdd, root, lv.n)


def count_models(coder: _Coder, u: Any) -> int:
    """The number of markings in ``u`` (a set over the current-state bits), exactly."""
    lv = _Levels(coder, {})

    def combine(lvl: int, a: int, la: int, b: int, lb: int) -> int:
        return (a << (lv.nx_from[lvl + 1] - lv.nx_from[la])) + \
               (b << (lv.nx_from[lvl + 1] - lv.nx_from[lb]))

    value, lvl = _fold(coder.bdd, u, lv, 1, 0, combine)
    return value << (lv.nx_from[0] - lv.nx_from[lvl])


def max_weight(coder: _Coder, u: Any, weights: dict[str, int]) -> int | None:
    """The largest ``sum(weights[v] for v true)`` over the models of ``u`` (weights >= 0;
    None when ``u`` is empty): a longest path through the diagram, where a variable no
    node tests may be true, so its weight counts."""
    lv = _Levels(coder, weights)

    def combine(lvl: int, a: int | None, la: int, b: int | None, lb: int) -> int | None:
        best = None
        if a is not None:
            best = a + lv.w_from[lvl + 1] - lv.w_from[la]
        if b is not None:
            hi = lv.w[lvl] + b + lv.w_from[lvl + 1] - lv.w_from[lb]
            best = hi if best is None else max(best, hi)
        return best

    value, lvl = _fold(coder.bdd, u, lv, 0, None, combine)
    return None if value is None else value + lv.w_from[0] - lv.w_from[lvl]


# ----- the result ----------------------------------------------------------------------------
@dataclass(eq=False)
class SymbolicSpace:
    """The reachable markings of a net as a BDD (``reach``) over the coder's variables,
    with the figures computed from it. ``rounds``: chaining rounds; ``images``: images
    computed; ``seconds``: the time the fixpoint took (bounds and encoding included)."""

    net: Net
    coder: _Coder
    reach: Any
    init: Any
    rounds: int
    images: int
    seconds: float
    deadline: float | None = None
    order: list[int] = field(default_factory=list)

    def n_states(self) -> int:
        """The number of reachable markings (exact)."""
        return count_models(self.coder, self.reach)

    def enabled(self, t: int) -> Any:
        """The reachable markings that enable transition ``t``."""
        return self.reach & self.coder.guard[t]

    def n_edges(self) -> int:
        """The edges of the reachability graph: every firing from every reachable marking
        (firing is deterministic, so ``sum_t |Reach and enabled_t|``)."""
        total = 0
        for t in range(self.net.n_transitions):
            _check(self.deadline)
            total += count_models(self.coder, self.enabled(t))
        return total

    def fired(self) -> np.ndarray:
        """Which transitions some reachable marking enables (QuasiLiveness: all of them)."""
        false = self.coder.bdd.false
        return np.array([self.enabled(t) != false for t in range(self.net.n_transitions)],
                        dtype=bool)

    def place_max(self, p: int) -> int:
        """The most tokens place ``p`` holds in a reachable marking (greedy, top bit
        first)."""
        return self._extreme(p, high=True)

    def place_min(self, p: int) -> int:
        """The fewest tokens place ``p`` holds in a reachable marking."""
        return self._extreme(p, high=False)

    def _extreme(self, p: int, *, high: bool) -> int:
        cur, value = self.reach, 0
        for j in reversed(range(len(self.coder.xv[p]))):
            b = self.coder.xv[p][j]
            pick = cur & (b if high else ~b)
            if pick != self.coder.bdd.false:
                cur = pick
                value |= int(high) << j
            else:  # cur lies in the other half already
                value |= int(not high) << j
        return value

    def place_maxima(self) -> np.ndarray:
        """Every place's bound in the reachable markings."""
        out = np.zeros(self.net.n_places, dtype=object)
        for p in range(self.net.n_places):
            _check(self.deadline)
            out[p] = self.place_max(p)
        return out

    def max_tokens_in_place(self) -> int:
        """The most tokens one place holds in a reachable marking."""
        return int(max(self.place_maxima(), default=0))

    def max_sum(self, places: Iterable[int], weights: Sequence[int] | None = None) -> int:
        """The most tokens the places hold together in a reachable marking, each place's
        count times its ``weights[p]`` when given (a reduced net's place standing for
        several original ones)."""
        k = [1] * self.net.n_places if weights is None else [int(v) for v in weights]
        w = {name: k[p] << j for p in set(places) for j, name in enumerate(self.coder.xn[p])}
        got = max_weight(self.coder, self.reach, w)
        return 0 if got is None else got

    def max_tokens_per_marking(self) -> int:
        """The most tokens in one reachable marking."""
        return self.max_sum(range(self.net.n_places))

    def stable_places(self, maxima: np.ndarray | None = None) -> list[int]:
        """The places whose count is the same in every reachable marking (``maxima``:
        :meth:`place_maxima`, when the caller has them)."""
        maxima = self.place_maxima() if maxima is None else maxima
        return [p for p in range(self.net.n_places) if maxima[p] == self.place_min(p)]

    def deadlocks(self) -> Any:
        """The reachable markings that enable no transition."""
        live = self.coder.bdd.false
        for g in self.coder.guard:
            live |= g
        return self.reach & ~live

    def has_deadlock(self) -> bool:
        """Whether some reachable marking enables no transition."""
        return self.deadlocks() != self.coder.bdd.false

    def report(self) -> dict[str, Any]:
        """What ``reach --symbolic --json`` prints: the counts (exact integers), the bound
        of every place, and a deadlock with a shortest firing sequence to it."""
        maxima = self.place_maxima()
        dead = self.deadlocks()
        has = dead != self.coder.bdd.false
        return {"states": self.n_states(), "edges": self.n_edges(),
                "max_tokens_in_place": int(max(maxima, default=0)),
                "max_tokens_per_marking": self.max_tokens_per_marking(),
                "place_bounds": {self.net.place_ids[p]: int(v) for p, v in enumerate(maxima)},
                "deadlock": bool(has), "deadlocks": count_models(self.coder, dead),
                "deadlock_witness": self.path_to(dead) if has else None,
                "deadlock_marking": self.decode(dead) if has else None,
                "complete": True, "seconds": round(self.seconds, 4),
                "method": f"decision diagrams ({BACKEND})", "rounds": self.rounds,
                "images": self.images, "nodes": len(self.reach)}

    def decode(self, u: Any) -> dict[str, int]:
        """One marking of the non-empty set ``u``, as ``{place: tokens}`` (marked only)."""
        a = self.coder.bdd.pick(u, care_vars=set(self.coder.all_x))
        out = {}
        for p in range(self.net.n_places):
            n = sum(1 << j for j, name in enumerate(self.coder.xn[p]) if a.get(name))
            if n:
                out[self.net.place_ids[p]] = n
        return out

    def path_to(self, target: Any) -> list[str] | None:
        """A firing sequence from M0 to some marking of ``target`` (None when no reachable
        marking is in it). Forward: chained layers, each the last one closed under one
        firing of every transition in the fixpoint's order (a layer then spans many BFS
        levels, so few are needed); backward: one marking at a time through the layers
        and the chain's intermediate sets, by preimages."""
        c, bdd = self.coder, self.coder.bdd
        if self.reach & target == bdd.false:
            return None
        layers = [self.init]
        while layers[-1] & target == bdd.false:
            layers.append(self._chain(layers[-1])[-1])
        s = self._one(layers[-1] & target)
        path: list[str] = []
        for i in range(len(layers) - 2, -1, -1):
            if s & layers[i] != bdd.false:
                continue  # already there one layer earlier
            sets = self._chain(layers[i])
            for j in range(len(self.order) - 1, -1, -1):
                if s & sets[j] != bdd.false:
                    continue
                t = self.order[j]
                s = self._one(c.preimage(s, t) & sets[j])
                path.append(self.net.transition_ids[t])
        path.reverse()
        return path

    def _chain(self, start: Any) -> list[Any]:
        """``start`` and its growing closure under one firing of each transition in turn."""
        sets = [start]
        for t in self.order:
            _check(self.deadline)
            sets.append(sets[-1] | self.coder.image(sets[-1], t))
        return sets

    def _one(self, u: Any) -> Any:
        """One marking of the non-empty set ``u``, as a set."""
        return self.coder.marking(self.net.vector(self.decode(u)))


# ----- the fixpoint --------------------------------------------------------------------------
def _check(deadline: float | None, bdd: Any = None, max_memory: int | None = None) -> None:
    """BudgetExceeded past ``deadline``, or when the manager ``bdd`` holds more than
    ``max_memory`` bytes (CUDD's own count: its node tables and caches)."""
    if deadline is not None and time.perf_counter() >= deadline:
        raise BudgetExceeded("the symbolic state space was not finished within the timeout")
    if max_memory is not None and bdd is not None and _bytes(bdd) > max_memory:
        raise BudgetExceeded(f"the decision diagrams outgrew max-memory {mb(max_memory)}")


def _bytes(bdd: Any) -> float:
    """The bytes the manager ``bdd`` holds (dd warns that the unit changed in 0.5.7)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(bdd.statistics().get("mem", 0.0))


def firing_order(c: _Coder) -> list[int]:
    """The transitions bottom-up: by their topmost variable, deepest first."""
    return sorted(range(c.net.n_transitions), key=lambda t: -c.top_level(t))


def _fixpoint(c: _Coder, init: Any, order: list[int], deadline: float | None,
              max_memory: int | None = None) -> tuple[Any, int, int]:
    """The reachable set from ``init`` by chaining, bottom-up, each transition fired to its
    own fixpoint (through its closure relation in one image, else step by step on the
    new markings), transitions in ``order`` (:func:`firing_order`); rounds repeat until
    one adds nothing. ``(reach, rounds, images)``."""
    bdd = c.bdd
    reach, rounds, images = init, 0, 0
    grew = True
    while grew:
        grew, rounds = False, rounds + 1
        for t in order:
            front = reach
            while True:
                _check(deadline, bdd, max_memory)
                new = c.image(front, t, c.star[t]) & ~reach
                images += 1
                if new == bdd.false:
                    break
                reach, grew = reach | new, True
                if c.star[t] is not None:
                    break  # the closure reached the transition's fixpoint at once
                front = new
    return reach, rounds, images


def _placement(net: Net, bounds: np.ndarray, rows: np.ndarray, order: list[int] | None
               ) -> tuple[list[int], list[tuple[int, int]]]:
    """The place order and the bit layout: FORCE over the transitions and a disjoint set
    of semiflow supports, bits sliced within each invariant's run of places."""
    supports = disjoint_supports([np.flatnonzero(r) for r in rows])
    if order is None:
        order = force_order(net, supports)
    bits = [max(1, int(b).bit_length()) for b in bounds]
    return list(order), bit_layout(list(order), bits, supports)


def reach_symbolic(net: Net, m0: Any = None, *, timeout: float | None = None,
                   bounds: np.ndarray | None = None,
                   order: list[int] | None = None,
                   max_memory: int | None = None) -> SymbolicSpace:
    """The reachable markings of ``net`` from ``m0`` (default: its initial marking) as a
    BDD. ``bounds`` (per place) replaces :func:`bounds_for`; ``order`` (places top to
    bottom) replaces :func:`force_order`. Past ``timeout`` seconds, or when the diagrams
    hold more than ``max_memory`` bytes, BudgetExceeded (exit 3); a place without a proven
    bound raises :class:`NoBound`."""
    t0 = time.perf_counter()
    deadline = None if timeout is None else t0 + timeout
    vec0 = _initial(net, m0)
    rows = semiflows(net, deadline=deadline)
    if bounds is None:
        lp_until = t0 + BOUND_SECONDS if deadline is None else deadline
        bounds = bounds_for(net, vec0, rows, deadline=lp_until)
    _check(deadline)
    bounds = np.maximum(np.asarray(bounds, dtype=np.int64), vec0)
    c = _Coder(net, bounds, *_placement(net, bounds, rows, order))
    init = c.marking(vec0)
    order = firing_order(c)
    cut = None
    try:
        _check(deadline, c.bdd, max_memory)
        reach, rounds, images = _fixpoint(c, init, order, deadline, max_memory)
    except BudgetExceeded as exc:
        cut = str(exc)  # raised again below, once the fixpoint's frames are freed: a
        # traceback holding BDD nodes could outlive the manager in the garbage collector
    if cut is not None:
        del c, init
        raise BudgetExceeded(cut)
    return SymbolicSpace(net, c, reach, init, rounds, images, time.perf_counter() - t0,
                         deadline, order)
