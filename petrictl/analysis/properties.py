"""Behavioural properties read off a finite reachability graph (Murata 1989, section IV).

* :func:`bounds` — per-place maximum tokens, k-boundedness, safeness;
* :func:`liveness` — each transition's liveness level, deadlocks with a witness,
  reversibility and home markings, from the strongly connected components of the graph.

Liveness levels on a finite graph (DESIGN.md): ``L0`` the transition never fires;
``L1`` it fires at least once; ``L3`` (which implies L2) it lies on a cycle, i.e. labels an
edge inside a strongly connected component, so some firing sequence repeats it forever;
``L4`` (live) every terminal component contains an edge it labels, so from every reachable
marking it can fire again. Components come from
:func:`scipy.sparse.csgraph.connected_components` with ``connection="strong"``.

Example
-------
>>> from petrictl.net import NetBuilder
>>> from petrictl.analysis.statespace import explore
>>> b = NetBuilder("once")
>>> b.add_place("a", tokens=1); b.add_place("b")
>>> b.add_transition("t"); b.add_arc("a", "t"); b.add_arc("t", "b")
>>> lv = liveness(explore(b.build()))
>>> lv.levels, lv.live, lv.deadlock_witness, lv.reversible
({'t': 'L1'}, False, ['t'], False)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from petrictl.analysis.statespace import StateSpace
from petrictl.errors import BudgetExceeded

__all__ = ["LEVELS", "Bounds", "Liveness", "bounds", "liveness", "strong_components"]

#: The levels in increasing strength; ``L2`` is never reported apart from ``L3`` because
#: on a finite graph they coincide.
LEVELS = ("L0", "L1", "L2", "L3", "L4")


@dataclass(frozen=True)
class Bounds:
    """Per-place bounds of a finite state space.

    ``places`` maps each place to its maximum token count over the reachable markings;
    ``bound`` is the largest of them (the net is ``bound``-bounded), ``safe`` means every
    place holds at most one token, ``max_tokens_per_marking`` is the largest token sum.
    ``witness[p]`` is a shortest firing sequence from M0 to a marking where ``p`` peaks.
    """

    places: dict[str, int]
    bound: int
    max_tokens_per_marking: int
    safe: bool
    witness: dict[str, list[str]] = field(default_factory=dict)


def bounds(ss: StateSpace) -> Bounds:
    """Per-place bounds of a complete state space (BudgetExceeded when it is not)."""
    _require_complete(ss)
    net = ss.net
    m = ss.markings
    if m.shape[1] == 0:
        return Bounds({}, 0, 0, True)
    top = m.max(axis=0).astype(np.int64)
    at = np.argmax(m, axis=0)
    totals = m.sum(axis=1, dtype=np.int64)
    places = {pid: int(top[i]) for i, pid in enumerate(net.place_ids)}
    witness = {pid: ss.path_to(int(at[i])) for i, pid in enumerate(net.place_ids)}
    b = int(top.max())
    return Bounds(places=places, bound=b, max_tokens_per_marking=int(totals.max()),
                  safe=b <= 1, witness=witness)


def strong_components(ss: StateSpace) -> tuple[int, np.ndarray, np.ndarray]:
    """``(n, labels, terminal)``: the strongly connected components of the graph, each
    state's component label, and a boolean mask over components with no edge leaving."""
    from scipy.sparse.csgraph import connected_components

    s = ss.n_states()
    if ss.n_edges() == 0:
        return s, np.arange(s, dtype=np.int64), np.ones(s, dtype=bool)
    n, labels = connected_components(ss.csr(), directed=True, connection="strong")
    ls, ld = labels[ss.src], labels[ss.dst]
    terminal = np.ones(n, dtype=bool)
    terminal[ls[ls != ld]] = False
    return int(n), labels, terminal


@dataclass(frozen=True)
class Liveness:
    """Liveness levels and related verdicts of a complete state space.

    ``levels[t]`` is ``"L0"``, ``"L1"``, ``"L3"`` or ``"L4"`` (see the module doc);
    ``live`` is True when every transition is L4. ``deadlocks`` are state indices;
    ``deadlock_witness`` a shortest firing sequence to the first one (None if none).
    ``not_live_witness[t]`` leads from M0 to a marking from which ``t`` can never fire.
    ``home_markings`` are the states of the unique terminal component (empty when there
    are several); ``reversible`` means M0 is reachable from every reachable marking.
    """

    levels: dict[str, str]
    live: bool
    deadlocks: np.ndarray
    deadlock_witness: list[str] | None
    reversible: bool
    home_markings: np.ndarray
    n_components: int
    n_terminal: int
    not_live_witness: dict[str, list[str]] = field(default_factory=dict)

    def level_at_least(self, tid: str, level: str) -> bool:
        """True when ``tid`` has at least ``level`` (L2 counts as held by L3)."""
        return LEVELS.index(self.levels[tid]) >= LEVELS.index(level)


def liveness(ss: StateSpace) -> Liveness:
    """Liveness levels, deadlocks, reversibility and home markings of ``ss``.

    Raises :class:`~petrictl.errors.BudgetExceeded` when ``ss`` is incomplete: liveness
    is a property of the whole graph, and a partial one would give wrong answers.
    """
    _require_complete(ss)
    net = ss.net
    n_t = net.n_transitions
    n, labels, terminal = strong_components(ss)
    tr = ss.tr.astype(np.int64)
    ls, ld = labels[ss.src], labels[ss.dst]
    inside = ls == ld
    fired = np.zeros(n_t, dtype=bool)
    fired[tr] = True
    on_cycle = np.zeros(n_t, dtype=bool)
    on_cycle[tr[inside]] = True
    n_term = int(terminal.sum())
    in_term = inside & terminal[ls]
    pairs = np.unique(ls[in_term].astype(np.int64) * max(n_t, 1) + tr[in_term])
    per_t = np.bincount(pairs % max(n_t, 1), minlength=n_t) if len(pairs) else np.zeros(n_t)
    live_t = per_t == n_term
    levels: dict[str, str] = {}
    not_live: dict[str, list[str]] = {}
    term_ids = np.flatnonzero(terminal)
    # one representative state (the first in BFS order) of every terminal component
    by_label = np.argsort(labels, kind="stable")
    first_state = by_label[np.searchsorted(labels[by_label], np.arange(n))]
    for i, tid in enumerate(net.transition_ids):
        if live_t[i]:
            levels[tid] = "L4"
        elif on_cycle[i]:
            levels[tid] = "L3"
        elif fired[i]:
            levels[tid] = "L1"
        else:
            levels[tid] = "L0"
        if not live_t[i]:
            having = pairs[pairs % max(n_t, 1) == i] // max(n_t, 1)
            missing = np.setdiff1d(term_ids, having)
            if len(missing):
                reps = first_state[missing]
                not_live[tid] = ss.path_to(int(reps.min()))
    dl = ss.deadlocks()
    witness = ss.path_to(int(dl[0])) if len(dl) else None
    reversible = bool(np.all(labels == labels[0])) if ss.n_states() else True
    home = (np.flatnonzero(labels == term_ids[0]) if n_term == 1
            else np.zeros(0, dtype=np.int64))
    return Liveness(levels=levels, live=bool(live_t.all()), deadlocks=dl,
                    deadlock_witness=witness, reversible=reversible, home_markings=home,
                    n_components=n, n_terminal=n_term, not_live_witness=not_live)


def _require_complete(ss: StateSpace) -> None:
    if not ss.complete:
        raise BudgetExceeded(
            f"state space incomplete ({ss.cut}): explored {ss.n_states()} markings and "
            f"{ss.n_edges()} edges", explored=ss.n_states(), partial=ss)
