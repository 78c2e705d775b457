"""Structural reductions: a smaller net with the same answer, applied before any analysis.

Contest tools shrink a net before exploring it (Berthelot's rules; Thierry-Mieg,
"Structural reductions revisited", 2020, for which rule preserves what). :func:`reduce`
is a pure function from a net, the places and transitions a property mentions
(``protected``: never removed, never merged away) and the examinations' classes to a
:class:`Reduction`: the reduced net and what maps its answers back to the original net.
The rules, applied in turn until none applies:

``DEAD``
    A transition that can never be enabled: some input place can never be marked (the
    least fixpoint of "initially marked, or output of a transition whose inputs can all
    be marked"). Removed; :attr:`Reduction.dead` names it (QuasiLiveness and Liveness
    are then false).
``CONST``
    A place no transition changes (its incidence column is zero): its count is its
    initial count forever. A transition that needs more than that is dead (removed);
    the place is removed and its count kept in :attr:`Reduction.constants`.
``DUP_PLACE``
    Two places with the same arcs and the same initial count hold the same count in
    every reachable marking; one is removed (:attr:`Reduction.copies` counts them).
``DUP_TRANS``
    Two transitions with the same presets and postsets: one is removed (its firings are
    the other's).
``SINK``
    A place no transition consumes or reads: removing it changes no enabling, so the
    reachable markings are the original ones without it.
``NEUTRAL``
    A transition whose firing changes nothing (preset = postset): removing it keeps every
    reachable marking.
``AGGLOMERATE``
    Berthelot's post-agglomeration in its simplest form: a place ``p``, initially empty,
    filled (weight 1) by one transition ``t`` only and emptied by one ``h`` whose only
    input is ``p`` (weight 1): once ``t`` fires, ``h`` can fire and nothing else can take
    ``p``'s token, so ``h`` is fused into ``t`` (``t`` then ``h``), and ``p`` and ``h``
    are removed. Sound for deadlocks and for properties over places ``h`` does not touch.

Which rule runs for which examination, and why it is sound there, is the table of
docs/query.md (:data:`RULES`); a rule never removes a protected place or transition.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.analysis.formula import (
    And,
    Bound,
    Cmp,
    Deadlock,
    Fireable,
    IsMarking,
    Not,
    Or,
    PathQ,
    Query,
    Sum,
    Temporal,
    nodes,
)
from petrictl.net import Arcs, Net, Place, Transition

__all__ = ["CLASSES", "RULES", "Reduction", "exam_class", "protected_by", "reduce",
           "remap_query"]

#: The rules each examination class allows (docs/query.md has the table and the reasons).
RULES: dict[str, frozenset[str]] = {
    "statespace": frozenset({"DEAD", "CONST", "DUP_PLACE"}),
    "deadlock": frozenset({"DEAD", "CONST", "DUP_PLACE", "DUP_TRANS", "SINK",
                           "AGGLOMERATE"}),
    "liveness": frozenset({"DEAD", "CONST", "DUP_PLACE", "DUP_TRANS", "SINK"}),
    "markings": frozenset({"DEAD", "CONST", "DUP_PLACE", "DUP_TRANS", "NEUTRAL"}),
    "reachability": frozenset({"DEAD", "CONST", "DUP_PLACE", "DUP_TRANS", "SINK", "NEUTRAL",
                               "AGGLOMERATE"}),
    # CTL and LTL, X included: only rules that keep the reachability graph up to a
    # bisimulation over the formulas' atoms (a dead or duplicate transition, a constant,
    # duplicate or sink place); NEUTRAL (a self-loop is a successor for EX/AX) and
    # AGGLOMERATE (it removes intermediate states) are not
    "temporal": frozenset({"DEAD", "CONST", "DUP_PLACE", "DUP_TRANS", "SINK"}),
}
CLASSES = tuple(RULES)
_EXAM_CLASS = {"StateSpace": "statespace", "ReachabilityDeadlock": "deadlock",
               "Liveness": "liveness", "QuasiLiveness": "liveness", "OneSafe": "markings",
               "StableMarking": "markings", "UpperBounds": "reachability",
               "ReachabilityCardinality": "reachability",
               "ReachabilityFireability": "reachability", "CTLCardinality": "temporal",
               "CTLFireability": "temporal", "LTLCardinality": "temporal",
               "LTLFireability": "temporal"}


def exam_class(exam: str) -> str:
    """The reduction class of a contest examination."""
    return _EXAM_CLASS[exam]


@dataclass
class Reduction:
    """A reduced net and the way back to the original.

    ``places[i]``/``transitions[j]``: the original index of reduced place ``i`` /
    transition ``j``; ``expands[j]``: the original transitions one firing of ``j`` stands
    for, in order (a fused ``t`` then ``h``); ``copies[i]``: how many original places
    reduced place ``i`` stands for (itself and its duplicates, which hold the same count);
    ``constants``: removed places that never change, with their count; ``dead``: original
    transitions that can never be enabled; ``applied``: how often each rule applied."""

    net: Net
    original: Net
    places: np.ndarray
    transitions: np.ndarray
    expands: list[tuple[int, ...]]
    copies: np.ndarray
    constants: dict[int, int] = field(default_factory=dict)
    dead: tuple[int, ...] = ()
    applied: Counter[str] = field(default_factory=Counter)

    @property
    def place_of(self) -> dict[int, int]:
        """Original place index -> reduced index, for the places kept."""
        return {int(p): i for i, p in enumerate(self.places)}

    @property
    def transition_of(self) -> dict[int, int]:
        """Original transition index -> reduced index, for the transitions kept."""
        return {int(t): j for j, t in enumerate(self.transitions)}

    def size(self) -> tuple[int, int]:
        """(places + transitions) of the original and of the reduced net."""
        return (self.original.n_places + self.original.n_transitions,
                self.net.n_places + self.net.n_transitions)

    def trace_back(self, trace: Iterable[int]) -> list[int]:
        """A firing sequence of the reduced net as one of the original (transition
        indices): every fused transition expanded, in order."""
        return [t for j in trace for t in self.expands[j]]

    def marking_back(self, m: np.ndarray) -> np.ndarray:
        """A reduced marking as the original's (duplicates copied, constants filled in);
        a place removed as SINK or by agglomeration reads 0 (its count is not kept)."""
        out = np.zeros(self.original.n_places, dtype=np.int64)
        out[self.places] = m
        for p, v in self.constants.items():
            out[p] = v
        for p, q in self._dup_of.items():
            out[p] = out[q]
        return out

    _dup_of: dict[int, int] = field(default_factory=dict)


class _Work:
    """The net being reduced, as mutable presets and postsets (dicts place -> weight)."""

    def __init__(self, net: Net, places: set[int], transitions: set[int]):
        self.pre = [net.pre_arcs.row_dict(t) for t in range(net.n_transitions)]
        self.post = [net.post_arcs.row_dict(t) for t in range(net.n_transitions)]
        self.m0 = net.initial.astype(np.int64)
        self.alive_p = set(range(net.n_places))
        self.alive_t = set(range(net.n_transitions))
        self.keep_p, self.keep_t = places, transitions
        self.expands = {t: (t,) for t in range(net.n_transitions)}
        self.consumers: list[set[int]] = [set() for _ in range(net.n_places)]
        self.producers: list[set[int]] = [set() for _ in range(net.n_places)]
        for t in range(net.n_transitions):
            for p in self.pre[t]:
                self.consumers[p].add(t)
            for p in self.post[t]:
                self.producers[p].add(t)
        self.copies = Counter({p: 1 for p in range(net.n_places)})
        self.dup_of: dict[int, int] = {}
        self.constants: dict[int, int] = {}
        self.dead: set[int] = set()
        self.applied: Counter[str] = Counter()

    def drop_t(self, t: int) -> None:
        self.alive_t.discard(t)
        for p in self.pre[t]:
            self.consumers[p].discard(t)
        for p in self.post[t]:
            self.producers[p].discard(t)

    def drop_p(self, p: int) -> None:
        self.alive_p.discard(p)
        for t in self.consumers[p] | self.producers[p]:
            self.pre[t].pop(p, None)
            self.post[t].pop(p, None)
        self.consumers[p].clear()
        self.producers[p].clear()


# ----- the rules: each returns whether it changed the net -----------------------------------
def _dead(w: _Work) -> bool:
    """Transitions no marking can enable: a worklist over the places that can be marked
    (each transition waits for its unmarkable inputs)."""
    markable = {p for p in w.alive_p if w.m0[p] > 0}
    waiting = {t: sum(1 for p in w.pre[t] if p not in markable) for t in w.alive_t}
    todo = [t for t, n in waiting.items() if n == 0]
    live: set[int] = set()
    while todo:
        t = todo.pop()
        live.add(t)
        for p in w.post[t]:
            if p not in markable:
                markable.add(p)
                for u in w.consumers[p]:
                    waiting[u] -= 1
                    if waiting[u] == 0:
                        todo.append(u)
    dead = w.alive_t - live
    w.dead |= dead
    gone = [t for t in dead if t not in w.keep_t]
    for t in gone:
        w.drop_t(t)
    w.applied["DEAD"] += len(gone)
    return bool(gone)


def _const(w: _Work) -> bool:
    changed = False
    for p in sorted(w.alive_p - w.keep_p):
        touching = w.consumers[p] | w.producers[p]
        if any(w.pre[t].get(p, 0) != w.post[t].get(p, 0) for t in touching):
            continue
        starved = [t for t in touching if w.pre[t].get(p, 0) > w.m0[p]]
        if any(t in w.keep_t for t in starved):
            continue
        for t in starved:
            w.dead.add(t)
            w.drop_t(t)
        w.constants[p] = int(w.m0[p])
        for r in [r for r, s in w.dup_of.items() if s == p]:
            w.constants[r] = int(w.m0[p])
            del w.dup_of[r]
        w.drop_p(p)
        w.applied["CONST"] += 1
        changed = True
    return changed


def _column(w: _Work, p: int) -> tuple[Any, ...]:
    return (tuple(sorted((t, w.pre[t][p]) for t in w.consumers[p])),
            tuple(sorted((t, w.post[t][p]) for t in w.producers[p])), int(w.m0[p]))


def _dup_places(w: _Work) -> bool:
    groups: dict[tuple[Any, ...], list[int]] = {}
    for p in sorted(w.alive_p):
        groups.setdefault(_column(w, p), []).append(p)
    changed = False
    for ps in groups.values():
        if len(ps) < 2:
            continue
        keep = next((p for p in ps if p in w.keep_p), ps[0])
        for q in ps:
            if q != keep and q not in w.keep_p:
                w.copies[keep] += w.copies.pop(q)
                w.dup_of[q] = keep
                for r, s in list(w.dup_of.items()):
                    if s == q:
                        w.dup_of[r] = keep
                w.drop_p(q)
                w.applied["DUP_PLACE"] += 1
                changed = True
    return changed


def _dup_trans(w: _Work) -> bool:
    groups: dict[tuple[Any, ...], list[int]] = {}
    for t in sorted(w.alive_t):
        groups.setdefault((tuple(sorted(w.pre[t].items())), tuple(sorted(w.post[t].items()))),
                          []).append(t)
    changed = False
    for ts in groups.values():
        keep = next((t for t in ts if t in w.keep_t), ts[0])
        for u in ts:
            if u != keep and u not in w.keep_t:
                w.drop_t(u)
                w.applied["DUP_TRANS"] += 1
                changed = True
    return changed


def _sink(w: _Work) -> bool:
    gone = [p for p in w.alive_p - w.keep_p if not w.consumers[p]]
    for p in gone:
        w.drop_p(p)
    w.applied["SINK"] += len(gone)
    return bool(gone)


def _neutral(w: _Work) -> bool:
    gone = [t for t in w.alive_t - w.keep_t if w.pre[t] == w.post[t]]
    for t in gone:
        w.drop_t(t)
    w.applied["NEUTRAL"] += len(gone)
    return bool(gone)


def _fusable(w: _Work, p: int) -> tuple[int, int] | None:
    """``(t, h)`` when ``p`` can be agglomerated (see the module's ``AGGLOMERATE``)."""
    if p in w.keep_p or w.m0[p] or len(w.producers[p]) != 1 or len(w.consumers[p]) != 1:
        return None
    (t,), (h,) = w.producers[p], w.consumers[p]
    if t == h or h in w.keep_t or w.post[t][p] != 1 or w.pre[h] != {p: 1} \
            or p in w.post[h] or p in w.pre[t]:
        return None
    if any(q in w.keep_p for q in w.post[h]):
        return None
    return t, h


def _agglomerate(w: _Work) -> bool:
    changed = False
    for p in sorted(w.alive_p):
        th = _fusable(w, p) if p in w.alive_p else None
        if th is None:
            continue
        t, h = th
        post_h = dict(w.post[h])
        w.drop_t(h)
        w.drop_p(p)
        for q, k in post_h.items():
            w.post[t][q] = w.post[t].get(q, 0) + k
            w.producers[q].add(t)
        w.expands[t] = w.expands[t] + w.expands[h]
        w.applied["AGGLOMERATE"] += 1
        changed = True
    return changed


_ORDER = (("DEAD", _dead), ("CONST", _const), ("SINK", _sink), ("NEUTRAL", _neutral),
          ("DUP_TRANS", _dup_trans), ("DUP_PLACE", _dup_places),
          ("AGGLOMERATE", _agglomerate))
#: Rounds of all the rules at most (each round that changes nothing ends it).
MAX_ROUNDS = 50


def reduce(net: Net, protected_places: Iterable[int] = (),
           protected_transitions: Iterable[int] = (),
           classes: Iterable[str] = CLASSES, rules: Iterable[str] | None = None,
           deadline: float | None = None) -> Reduction:
    """The net reduced by the rules every class of ``classes`` allows (:data:`RULES`;
    only those of ``rules`` when given), never removing a protected place or transition;
    the original net is not changed. Past ``deadline`` (a :func:`time.perf_counter`
    value) no further rule is tried: what was reduced so far is sound."""
    classes = tuple(classes)
    allowed = frozenset.intersection(*(RULES[c] for c in classes)) if classes else \
        frozenset()
    if rules is not None:
        allowed &= frozenset(rules)
    w = _Work(net, set(protected_places), set(protected_transitions))
    for _ in range(MAX_ROUNDS):
        changed = False
        for name, rule in _ORDER:
            if name in allowed and not (deadline is not None
                                        and time.perf_counter() > deadline):
                changed |= rule(w)
        if not changed:
            break
    return _build(net, w)


def _build(net: Net, w: _Work) -> Reduction:
    ps = np.array(sorted(w.alive_p), dtype=np.int64)
    ts = np.array(sorted(w.alive_t), dtype=np.int64)
    if len(ps) == net.n_places and len(ts) == net.n_transitions:  # nothing removed
        return Reduction(net, net, ps, ts, [(int(t),) for t in ts],
                         np.ones(len(ps), dtype=np.int64), {}, tuple(sorted(w.dead)),
                         w.applied)
    pos = {int(p): i for i, p in enumerate(ps)}

    def arcs(rows: list[dict[int, int]]) -> Arcs:
        return Arcs.from_entries({(j, pos[p]): k for j, t in enumerate(ts)
                                  for p, k in rows[t].items()}, len(ts), len(ps))

    reduced = Net(net.name, tuple(Place(net.places[p].id) for p in ps),
                  tuple(Transition(net.transitions[t].id) for t in ts), arcs(w.pre),
                  arcs(w.post), {"initial": tuple(int(w.m0[p]) for p in ps)})
    return Reduction(reduced, net, ps, ts, [w.expands[int(t)] for t in ts],
                     np.array([w.copies[int(p)] for p in ps], dtype=np.int64),
                     dict(w.constants), tuple(sorted(w.dead)), w.applied,
                     _dup_of=dict(w.dup_of))


# ----- what the formulas need, and the formulas on the reduced net -------------------------
def protected_by(net: Net, queries: Iterable[Query]) -> tuple[set[int], set[int]]:
    """The places and transitions the queries mention, with the presets of the
    transitions they test (an ``is-fireable`` reads those places); a stored marking's name
    or ``deadlock`` protects every place and transition (they read them all)."""
    places: set[int] = set()
    trans: set[int] = set()
    for q in queries:
        if _mentions(q.state, places, trans):
            return set(range(net.n_places)), set(range(net.n_transitions))
    for t in trans:
        places.update(net.pre_arcs.row_dict(t))
    return places, trans


def _mentions(f: Any, places: set[int], trans: set[int]) -> bool:
    """Collect what ``f`` mentions; True when it reads the whole net."""
    for g in nodes(f):
        if isinstance(g, Deadlock | IsMarking):
            return True
        if isinstance(g, Cmp):
            places.update(p for _, p in g.left.terms + g.right.terms)
        elif isinstance(g, Bound):
            places.update(g.places)
        elif isinstance(g, Fireable):
            trans.update(g.transitions)
    return False


def remap_query(q: Query, red: Reduction) -> Query:
    """``q`` over the reduced net's indices (every place and transition it mentions was
    protected, so kept)."""
    return Query(q.quantifier, _remap(q.state, red.place_of, red.transition_of), q.text)


def _remap(f: Any, pm: dict[int, int], tm: dict[int, int]) -> Any:
    if isinstance(f, Cmp):
        return Cmp(_sum(f.left, pm), f.op, _sum(f.right, pm))
    if isinstance(f, Bound):
        return Bound(tuple(pm[p] for p in f.places))
    if isinstance(f, Fireable):
        return Fireable(tuple(tm[t] for t in f.transitions))
    if isinstance(f, Not):
        return Not(_remap(f.arg, pm, tm))
    if isinstance(f, PathQ):
        return PathQ(f.q, _remap(f.arg, pm, tm))
    if isinstance(f, And | Or):
        return type(f)(tuple(_remap(a, pm, tm) for a in f.args))
    if isinstance(f, Temporal):
        return Temporal(f.op, tuple(_remap(a, pm, tm) for a in f.args))
    return f


def _sum(s: Sum, pm: dict[int, int]) -> Sum:
    return Sum(tuple((c, pm[p]) for c, p in s.terms), s.const)
