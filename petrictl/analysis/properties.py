"""Behavioural properties read off a finite reachability graph (Murata 1989, section IV).

* :func:`bounds` — per-place maximum tokens, k-boundedness, safeness;
* :func:`liveness` — each transition's liveness level, deadlocks with a witness,
  reversibility and home markings, from the strongly connected components of the graph.

Liveness levels (Murata 1989, section IV) of a transition ``t``: ``L0`` (dead) it never
fires; ``L1`` it fires in some firing sequence from M0; ``L2`` for every k some sequence
fires it at least k times; ``L3`` it appears infinitely often in some infinite sequence;
``L4`` (live) it is L1 from every reachable marking. These functions work on a *finite*
reachability graph (a bounded net), where they become graph properties:

* L1: some edge is labelled ``t``;
* L2 = L3: ``t`` labels an edge inside a strongly connected component (lies on a cycle).
  A cycle through ``t`` repeated gives both. Conversely, a sequence that fires ``t`` more
  times than there are states passes one state twice with a ``t`` between (pigeonhole),
  so L2 implies a cycle. The two levels therefore coincide here and are reported as
  ``"L3"`` (which implies L2). On an unbounded net L2 can hold without L3, which is why
  :func:`net_liveness` does not decide either there;
* L4: every terminal strongly connected component contains an edge labelled ``t`` (every
  reachable marking leads into a terminal component, and a component with no ``t`` edge
  never fires ``t`` again).

Components come from :func:`tarjan_scc` on small graphs and from
:func:`scipy.sparse.csgraph.connected_components` (``connection="strong"``) on large ones.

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

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.analysis.coverability import coverability, pump_witnesses, pumps
from petrictl.analysis.statespace import Progress, StateSpace, Unbounded, explore
from petrictl.errors import BudgetExceeded
from petrictl.net import Net

__all__ = ["DEFAULT_COVERABILITY_NODES", "LEVELS", "SMALL_GRAPH_EDGES", "Boundedness", "Bounds",
           "Liveness", "NetLiveness", "boundedness", "bounds", "liveness", "net_liveness",
           "robot_levels", "strong_components", "tarjan_scc"]

#: Node budget of the coverability graph when the caller gives none (it is built in Python).
DEFAULT_COVERABILITY_NODES = 200_000
#: Markings the search for a pumping witness of an ω place may visit (see boundedness).
PUMP_SEARCH_STATES = 20_000

#: The levels in increasing strength; ``L2`` is never reported apart from ``L3`` because
#: on a finite graph they coincide (see the module doc).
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


#: Graphs with at most this many edges get their components from :func:`tarjan_scc` in
#: Python, which is faster than importing SciPy's csgraph (~0.3 s of CPU) for them.
SMALL_GRAPH_EDGES = 200_000


def strong_components(ss: StateSpace) -> tuple[int, np.ndarray, np.ndarray]:
    """``(n, labels, terminal)``: the strongly connected components of the graph, each
    state's component label, and a boolean mask over components with no edge leaving.

    Small graphs (:data:`SMALL_GRAPH_EDGES`) use :func:`tarjan_scc`, larger ones
    :func:`scipy.sparse.csgraph.connected_components`; the labels differ, the partition
    does not."""
    s = ss.n_states()
    if ss.n_edges() == 0:
        return s, np.arange(s, dtype=np.int64), np.ones(s, dtype=bool)
    if ss.n_edges() <= SMALL_GRAPH_EDGES:
        n, labels = tarjan_scc(s, ss.src, ss.dst)
    else:
        from scipy.sparse.csgraph import connected_components

        n, labels = connected_components(ss.csr(), directed=True, connection="strong")
    ls, ld = labels[ss.src], labels[ss.dst]
    terminal = np.ones(n, dtype=bool)
    terminal[ls[ls != ld]] = False
    return int(n), labels, terminal


def tarjan_scc(n_nodes: int, src: np.ndarray, dst: np.ndarray) -> tuple[int, np.ndarray]:
    """Strongly connected components of the graph with edges ``src[k] -> dst[k]``: their
    number and each node's component label (Tarjan 1972, iteratively, no recursion).

    >>> tarjan_scc(4, np.array([0, 1, 2]), np.array([1, 0, 3]))[0]
    3
    """
    order = np.argsort(src, kind="stable")
    ptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n_nodes), out=ptr[1:])
    starts = ptr.tolist()
    adj = np.asarray(dst)[order].tolist()
    index = [-1] * n_nodes
    low = [0] * n_nodes
    on_stack = [False] * n_nodes
    labels = [-1] * n_nodes
    stack: list[int] = []
    n_comp = counter = 0
    for root in range(n_nodes):
        if index[root] >= 0:
            continue
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        work = [[root, starts[root]]]  # (node, next edge to look at)
        while work:
            top = work[-1]
            v, i = top
            if i < starts[v + 1]:
                top[1] = i + 1
                w = adj[i]
                if index[w] < 0:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    work.append([w, starts[w]])
                elif on_stack[w] and index[w] < low[v]:
                    low[v] = index[w]
                continue
            work.pop()
            if work and low[v] < low[work[-1][0]]:
                low[work[-1][0]] = low[v]
            if low[v] == index[v]:  # v is the root of a component: pop it
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    labels[w] = n_comp
                    if w == v:
                        break
                n_comp += 1
    return n_comp, np.array(labels, dtype=np.int64)


@dataclass(frozen=True)
class Liveness:
    """Liveness levels and related verdicts of a complete state space.

    ``levels[t]`` is ``"L0"``, ``"L1"``, ``"L3"`` or ``"L4"`` (see the module doc);
    ``live`` is True when every transition is L4 (in a task net: every choosable one, in
    the robot's reading below). ``deadlocks`` are state indices;
    ``deadlock_witness`` a shortest firing sequence to the first one (None if none).
    ``not_live_witness[t]`` leads from M0 to a marking from which ``t`` can never fire.
    ``fire_witness[t]``, for every transition that is not dead, is a shortest firing
    sequence from M0 that ends with ``t`` (the evidence that it is at least L1).
    ``home_markings`` are the states of the unique terminal component (empty when there
    are several); ``reversible`` means M0 is reachable from every reachable marking.

    Task nets have transitions the world takes (kinds ``outcome`` and ``disturbance``,
    listed in ``uncontrollable``). ``levels`` is Murata's level on the whole graph for
    every transition; ``robot_levels`` judges each *choosable* transition as the robot
    sees it (:func:`robot_levels`): an action is L4 only when from every reachable
    marking (the world's included) choosable transitions alone fire it again, else L3;
    below L4 the readings agree; a recovery, fired only after the world's error, keeps
    its level on the whole graph. ``robot_witness[t]`` leads to a marking from which the
    robot alone can never fire action ``t`` again. The world's transitions are not
    required to be live. Without uncontrollable transitions the readings coincide.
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
    fire_witness: dict[str, list[str]] = field(default_factory=dict)
    robot_levels: dict[str, str] = field(default_factory=dict)
    robot_witness: dict[str, list[str]] = field(default_factory=dict)
    uncontrollable: list[str] = field(default_factory=list)

    def level_at_least(self, tid: str, level: str) -> bool:
        """True when ``tid`` has at least ``level`` (L2 counts as held by L3)."""
        return LEVELS.index(self.levels[tid]) >= LEVELS.index(level)


def liveness(ss: StateSpace, *, deadline: float | None = None) -> Liveness:
    """Liveness levels, deadlocks, reversibility and home markings of ``ss``.

    Raises :class:`~petrictl.errors.BudgetExceeded` when ``ss`` is incomplete: liveness
    is a property of the whole graph, and a partial one would give wrong answers; and
    when ``deadline`` (a :func:`time.monotonic` value) passes during the work on the
    graph (thousands of terminal components and transitions take a while).
    """
    _require_complete(ss)
    net = ss.net
    n_t = net.n_transitions
    n, labels, terminal = strong_components(ss)
    _check_deadline(deadline, ss, "the strongly connected components")
    tr = ss.tr.astype(np.int64)
    ls, ld = labels[ss.src], labels[ss.dst]
    inside = ls == ld
    fired = np.zeros(n_t, dtype=bool)
    fired[tr] = True
    on_cycle = np.zeros(n_t, dtype=bool)
    on_cycle[tr[inside]] = True
    n_term = int(terminal.sum())
    in_term = inside & terminal[ls]
    if n_term == 1:  # the common case (e.g. reversible nets): no pairs to sort
        t_in = np.bincount(tr[in_term], minlength=n_t) > 0
        pairs = np.flatnonzero(t_in).astype(np.int64) + int(np.flatnonzero(terminal)[0]) * max(
            n_t, 1)
        live_t = t_in
    else:
        pairs = np.unique(ls[in_term].astype(np.int64) * max(n_t, 1) + tr[in_term])
        per_t = (np.bincount(pairs % max(n_t, 1), minlength=n_t) if len(pairs)
                 else np.zeros(n_t))
        live_t = per_t == n_term
    levels = {tid: ("L4" if live_t[i] else "L3" if on_cycle[i] else "L1" if fired[i]
                    else "L0") for i, tid in enumerate(net.transition_ids)}
    not_live = _not_live_witnesses(ss, labels, terminal, pairs, live_t, deadline)
    dl = ss.deadlocks()
    witness = ss.path_to(int(dl[0])) if len(dl) else None
    reversible = bool(np.all(labels == labels[0])) if ss.n_states() else True
    term_ids = np.flatnonzero(terminal)
    home = (np.flatnonzero(labels == term_ids[0]) if n_term == 1
            else np.zeros(0, dtype=np.int64))
    robot, robot_witness = robot_levels(ss, levels, deadline=deadline)
    choosable = [t for t in net.transition_ids if t in robot]
    live = (all(robot[t] == "L4" for t in choosable) if choosable else bool(live_t.all()))
    return Liveness(levels=levels, live=live, deadlocks=dl,
                    deadlock_witness=witness, reversible=reversible, home_markings=home,
                    n_components=n, n_terminal=n_term, not_live_witness=not_live,
                    fire_witness=_first_firings(ss), robot_levels=robot,
                    robot_witness=robot_witness,
                    uncontrollable=[t.id for t in net.transitions if not t.choosable])


def _check_deadline(deadline: float | None, ss: StateSpace, during: str) -> None:
    """BudgetExceeded (exit 3, with the explored graph) once ``deadline`` has passed."""
    if deadline is not None and time.monotonic() > deadline:
        raise BudgetExceeded(
            f"timeout reached during {during} ({ss.n_states()} markings and {ss.n_edges()} "
            f"edges explored), no verdict", explored=ss.n_states(), partial=ss)


def _not_live_witnesses(ss: StateSpace, labels: np.ndarray, terminal: np.ndarray,
                        pairs: np.ndarray, live_t: np.ndarray,
                        deadline: float | None) -> dict[str, list[str]]:
    """For every transition that is not L4, the path to the first state (BFS order) of a
    terminal component it never fires in: from there it never fires again.

    ``pairs`` encodes (terminal component, transition fired inside it) as ``c * T + t``.
    The terminal components are ranked by their first state once; each transition then
    takes the first one missing from its (sorted) pairs, in slices, so a net with many
    terminal components costs about one slice per transition, not all of them."""
    n_t = max(ss.net.n_transitions, 1)
    by_label = np.argsort(labels, kind="stable")
    first_state = by_label[np.searchsorted(labels[by_label], np.arange(int(labels.max()) + 1
                                                                       if len(labels) else 0))]
    term_ids = np.flatnonzero(terminal)
    ranked = term_ids[np.argsort(first_state[term_ids], kind="stable")]
    pt, pc = pairs % n_t, pairs // n_t
    order = np.lexsort((pc, pt))
    pt, pc = pt[order], pc[order]
    starts = np.searchsorted(pt, np.arange(n_t + 1))
    out: dict[str, list[str]] = {}
    for i, tid in enumerate(ss.net.transition_ids):
        if live_t[i]:
            continue
        if i % 64 == 0:
            _check_deadline(deadline, ss, "the liveness witnesses")
        having = pc[starts[i]:starts[i + 1]]  # sorted components where t fires
        for a in range(0, len(ranked), 256):
            part = ranked[a:a + 256]
            pos = np.minimum(np.searchsorted(having, part), max(len(having) - 1, 0))
            miss = part[(having[pos] != part) if len(having) else np.ones(len(part), bool)]
            if len(miss):
                out[tid] = ss.path_to(int(first_state[miss[0]]))
                break
    return out


def robot_levels(ss: StateSpace, levels: dict[str, str], *, deadline: float | None = None
                 ) -> tuple[dict[str, str], dict[str, list[str]]]:
    """The choosable transitions' levels with the world's transitions uncontrollable.

    ``levels`` are Murata's levels on the whole graph of ``ss``. An ``action`` that is
    L4 there stays L4 only if from every reachable marking it can be fired again along
    choosable edges alone (a backward search from the markings that enable it);
    otherwise it is L3 and the witness leads to the first marking (BFS order) from which
    the robot alone cannot fire it again. A ``recovery`` keeps its level on the whole
    graph: it is meant for the world's error, so live means that whenever the world errs
    again the robot can recover again. Returns ``(levels, witnesses)`` over the choosable
    transitions only. Nets with no uncontrollable transition skip the searches.
    """
    net = ss.net
    mask = net.choosable
    out = {t: levels[t] for i, t in enumerate(net.transition_ids) if mask[i]}
    witness: dict[str, list[str]] = {}
    if bool(mask.all()) or not ss.n_edges():
        return out, witness
    tr = ss.tr.astype(np.int64)
    keep = mask[tr]
    for i, t in enumerate(net.transition_ids):
        if net.transitions[i].kind != "action" or levels[t] != "L4":
            continue
        _check_deadline(deadline, ss, "the robot's liveness levels")
        enables = np.unique(ss.src[tr == i])
        stuck = np.flatnonzero(~ss.can_reach(enables, edges=keep))
        if len(stuck):
            out[t] = "L3"
            witness[t] = ss.path_to(int(stuck[0]))
    return out, witness


def _first_firings(ss: StateSpace) -> dict[str, list[str]]:
    """For every transition with an edge, a shortest sequence from M0 ending with it: the
    BFS-tree path to the earliest state (in BFS order, so nearest) that fires it."""
    out: dict[str, list[str]] = {}
    if not ss.n_edges():
        return out
    s = ss.n_states()
    first = np.full(ss.net.n_transitions, s, dtype=np.int64)
    np.minimum.at(first, ss.tr.astype(np.int64), ss.src.astype(np.int64))
    for t in np.flatnonzero(first < s):
        tid = ss.net.transition_ids[int(t)]
        out[tid] = [*ss.path_to(int(first[t])), tid]
    return out


def _require_complete(ss: StateSpace) -> None:
    """Raise BudgetExceeded (exit 3, with what was explored) when ``ss`` was cut short."""
    if not ss.complete:
        raise BudgetExceeded(
            f"state space incomplete ({ss.cut}): explored {ss.n_states()} markings and "
            f"{ss.n_edges()} edges", explored=ss.n_states(), partial=ss)


# ----- whole-net verdicts (explore, and coverability when the net is unbounded) -------------
def _explore_or_cover(net: Net, m0: Any, max_states: int | None, timeout: float | None,
                      progress: Callable[[Progress], None] | None = None,
                      max_memory: int | None = None
                      ) -> tuple[StateSpace | None, Unbounded | None, Any]:
    """Run the array explorer; when it finds the net unbounded, build the Karp–Miller
    coverability graph in the time left. Returns ``(space, unbounded, coverability)``, of
    which either the first or the last two are None."""
    t0 = time.perf_counter()
    try:
        return (explore(net, m0, max_states=max_states, timeout=timeout, progress=progress,
                        max_memory=max_memory),
                None, None)
    except Unbounded as u:
        left = None if timeout is None else max(0.0, timeout - (time.perf_counter() - t0))
        cg = coverability(net, m0, max_nodes=max_states or DEFAULT_COVERABILITY_NODES,
                          timeout=left, progress=progress)
        if max_states is None and cg.cut and cg.cut.startswith("max-states"):
            cg = dataclasses.replace(cg, cut=f"{cg.cut} (the coverability graph's default "
                                     "node budget)")
        return None, u, cg


@dataclass(frozen=True)
class Boundedness:
    """Whether a net is bounded, and each place's bound.

    ``bounded`` is True, False, or None when a budget cut the answer short. ``places``
    maps each place to its bound, ``"omega"`` when it is unbounded, or ``"unknown"``.
    ``witness`` is a firing sequence from M0; on an unbounded net, firing it reaches a
    marking that strictly covers the one reached after ``witness[:pump_from]``, so
    repeating ``witness[pump_from:]`` grows the places in ``growing``. On an unbounded
    net ``witnesses[p]`` is, for each ω place ``p`` for which one was found, such a
    sequence that grows ``p``, with its pump position in ``pumps[p]``; every one of them is
    replayed in the real net before it is reported. On a bounded net ``witnesses[p]``
    leads to a marking where ``p`` peaks.
    """

    bounded: bool | None
    places: dict[str, int | str]
    bound: int | str | None
    safe: bool | None
    witness: list[str]
    pump_from: int | None
    growing: list[str]
    witnesses: dict[str, list[str]]
    method: str
    complete: bool
    cut: str | None
    states: int
    seconds: float
    max_tokens_per_marking: int | str | None = None
    pumps: dict[str, int] = field(default_factory=dict)


def boundedness(net: Net, m0: Any = None, *, max_states: int | None = None,
                timeout: float | None = None, progress: Callable[[Progress], None] | None = None,
                max_memory: int | None = None) -> Boundedness:
    """Decide boundedness of ``net`` from ``m0`` and compute every place's bound.

    The array explorer runs first (a finite graph, or its conservation/LP bound, proves
    boundedness; a covering marking is a real witness of unboundedness); on an unbounded
    net the Karp–Miller coverability graph then gives the exact set of ω places and the
    finite bounds of the others, and each ω place gets a replayed pumping witness when
    one is found (:func:`~petrictl.analysis.coverability.pump_witnesses`).
    """
    t0 = time.perf_counter()
    ss, u, cg = _explore_or_cover(net, m0, max_states, timeout, progress, max_memory)
    if u is not None:
        found = {p: (list(u.witness), u.pump_from) for p in u.places}
        if cg.complete:
            places: dict[str, int | str] = dict(cg.bounds_by_place())
            for p, seq in cg.witness.items():
                if p not in found and pumps(net, m0, seq, cg.pump_from[p], p):
                    found[p] = (list(seq), cg.pump_from[p])
            method = "Karp-Miller coverability graph"
        else:
            places = {p: ("omega" if p in u.places else "unknown") for p in net.place_ids}
            method = f"covering marking found by exploration; coverability cut ({cg.cut})"
        growing = [p for p in net.place_ids if places[p] == "omega"]
        missing = [p for p in growing if p not in found]
        if missing:
            left = None if timeout is None else max(0.0, timeout - (time.perf_counter() - t0))
            found.update(pump_witnesses(net, missing, m0, max_states=min(
                max_states or PUMP_SEARCH_STATES, PUMP_SEARCH_STATES), timeout=left))
        return Boundedness(
            bounded=False, places=places, bound="omega", safe=False, witness=list(u.witness),
            pump_from=u.pump_from, growing=growing,
            witnesses={p: found[p][0] for p in growing if p in found},
            pumps={p: found[p][1] for p in growing if p in found}, method=method,
            complete=cg.complete, cut=cg.cut, states=cg.n_nodes(),
            seconds=time.perf_counter() - t0, max_tokens_per_marking="omega")
    assert ss is not None
    if not ss.complete:
        return Boundedness(
            bounded=None, places={p: "unknown" for p in net.place_ids}, bound=None, safe=None,
            witness=[], pump_from=None, growing=[], witnesses={}, method=ss.method,
            complete=False, cut=ss.cut, states=ss.n_states(), seconds=time.perf_counter() - t0)
    b = bounds(ss)
    return Boundedness(
        bounded=True, places=dict(b.places), bound=b.bound, safe=b.safe, witness=[],
        pump_from=None, growing=[], witnesses=b.witness, method=ss.method, complete=True,
        cut=None, states=ss.n_states(), seconds=time.perf_counter() - t0,
        max_tokens_per_marking=b.max_tokens_per_marking)


@dataclass(frozen=True)
class NetLiveness:
    """The liveness verdict of a net: ``live`` is True, False, or None (unknown).

    On a bounded net ``detail`` holds the full :class:`Liveness`. On an unbounded one the
    coverability graph decides only which transitions are dead: they are ``"L0"`` in
    ``levels`` and the rest ``"unknown"`` (a transition that some node enables is at
    least L1, listed in ``fireable``, but whether it is L2, L3 or L4 needs more than a
    coverability graph); the net is then not live if any is dead, and unknown otherwise.
    ``unbounded`` holds the explorer's witness, ``growing`` the ω places (all of them when
    the coverability graph is complete). ``states`` is how many markings (or coverability
    nodes) were explored.
    """

    live: bool | None
    levels: dict[str, str]
    detail: Liveness | None
    space: StateSpace | None
    unbounded: Unbounded | None
    method: str
    complete: bool
    cut: str | None
    seconds: float
    states: int = 0
    growing: list[str] = field(default_factory=list)
    fireable: list[str] = field(default_factory=list)


def net_liveness(net: Net, m0: Any = None, *, max_states: int | None = None,
                 timeout: float | None = None, progress: Callable[[Progress], None] | None = None,
                 max_memory: int | None = None) -> NetLiveness:
    """Liveness levels of every transition of ``net`` from ``m0`` (see :class:`NetLiveness`).

    ``progress`` is handed to the explorer (and to the coverability graph on an unbounded
    net), as in :func:`~petrictl.analysis.statespace.explore`."""
    t0 = time.perf_counter()
    ss, u, cg = _explore_or_cover(net, m0, max_states, timeout, progress, max_memory)
    if u is not None:
        fire = cg.fireable()
        if cg.complete:
            levels = {t: ("unknown" if fire[i] else "L0")
                      for i, t in enumerate(net.transition_ids)}
            growing = [p for p, b in cg.bounds_by_place().items() if b == "omega"]
        else:  # a transition seen firing is at least L1, the rest is undecided
            levels = {t: "unknown" for t in net.transition_ids}
            growing = list(u.places)
        # judged on the choosable transitions (all of them in a net with none choosable)
        judged = [t.id for t in net.transitions if t.choosable] or list(levels)
        live = False if any(levels[t] == "L0" for t in judged) else None
        return NetLiveness(live=live, levels=levels, detail=None, space=None, unbounded=u,
                           method="Karp-Miller coverability graph (net is unbounded)",
                           complete=cg.complete, cut=cg.cut,
                           seconds=time.perf_counter() - t0, states=cg.n_nodes(),
                           growing=growing,
                           fireable=[t for i, t in enumerate(net.transition_ids) if fire[i]])
    assert ss is not None
    if not ss.complete:
        return NetLiveness(live=None, levels={t: "unknown" for t in net.transition_ids},
                           detail=None, space=ss, unbounded=None, method=ss.method,
                           complete=False, cut=ss.cut, seconds=time.perf_counter() - t0,
                           states=ss.n_states())
    try:
        lv = liveness(ss, deadline=None if timeout is None
                      else time.monotonic() + max(0.0, timeout - (time.perf_counter() - t0)))
    except BudgetExceeded:
        return NetLiveness(live=None, levels={t: "unknown" for t in net.transition_ids},
                           detail=None, space=ss, unbounded=None, method=ss.method,
                           complete=False, cut=f"timeout {timeout:g}s",
                           seconds=time.perf_counter() - t0, states=ss.n_states())
    return NetLiveness(live=lv.live, levels=dict(lv.levels), detail=lv, space=ss,
                       unbounded=None, method="strongly connected components of the "
                       "reachability graph", complete=True, cut=None,
                       seconds=time.perf_counter() - t0, states=ss.n_states(),
                       fireable=[t for t, lvl in lv.levels.items() if lvl != "L0"])
