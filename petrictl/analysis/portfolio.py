"""A portfolio of techniques for the contest's examinations of one net, sharing work.

Contest tools do not answer an examination with one method: they run several, each sound
in one direction, on all the open questions of an instance at once, and stop when every
question is settled or the time is up. :class:`Board` holds the open questions of one net
(whole-net examinations, formulas, bounds) and what settled each, when, and by which
technique (the contest's ``TECHNIQUES`` words); :func:`solve` runs the phases in turn,
each with a share of the time:

1. ``EXPLICIT`` (to 55% of the time): one exploration of the state space
   (:func:`~.statespace.explore`). When it completes, every answer is exact. When a budget
   cuts it, every marking it found is still reachable: witnesses for ``EF``
   (counterexamples for ``AG``), lower bounds for UpperBounds, a place above 1 (not
   OneSafe), transitions that fired (QuasiLiveness), places whose count changed (not
   StableMarking), a reachable deadlock (ReachabilityDeadlock true, Liveness false).
   Before it (to 15% of the time left), and after a cut one (to 75%, or 92% when only
   formulas are open), the open CTL and LTL formulas are searched on the fly
   (:mod:`~.onthefly`; ``EXPLICIT``, ``PARTIAL_ORDER`` when stubborn sets cut the
   interleavings). Before all, the CTL and LTL formulas are simplified
   (:mod:`~.simplify`; ``TOPOLOGICAL``, ``USE_NUPN``, ``STATE_EQUATION``).
2. ``RANDOM_WALK`` (to 65%, and what is left at the end): many random walks
   (:class:`~.walk.Walks`) give the same one-way evidence from deeper in the state space,
   every open formula evaluated on all walkers at once.
3. ``STATE_EQUATION`` (to 88%): the other direction, from linear programs over
   ``m = m0 + C^T x`` (:mod:`~.structural`), then with integer firing counts: EF false /
   AG true, an upper bound for UpperBounds (settled when it meets the lower bound found),
   OneSafe true (every place's bound <= 1), a transition never enabled (QuasiLiveness and
   Liveness false), a place held constant (StableMarking true; ``TOPOLOGICAL`` when its
   incidence column is zero), no deadlock (ReachabilityDeadlock false).
   Then, when the exploration was cut and StateSpace or a global examination is open,
   ``DECISION_DIAGRAMS`` (to 85%): the reachable set as a BDD (:mod:`~.symbolic`) gives
   them exactly, and UpperBounds.
4. ``PARTIAL_ORDER``: the stubborn-set deadlock search (:mod:`~.stubborn`) with the time
   left, for a ReachabilityDeadlock still open.

Nothing is guessed: a question no technique settles stays open (CANNOT_COMPUTE).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.analysis.ctl import Graph
from petrictl.analysis.formula import (
    And,
    Bound,
    Const,
    Deadlock,
    Fireable,
    Not,
    Or,
    PathQ,
    Query,
    Temporal,
    evaluate,
)
from petrictl.analysis.ltl import check_ltl
from petrictl.analysis.onthefly import check_ctl_onthefly, check_ltl_onthefly, uses_next
from petrictl.analysis.properties import strong_components
from petrictl.analysis.simplify import cheap_bounds, declared_safe, lp_atoms, simplified_query
from petrictl.analysis.statespace import StateSpace, Unbounded, explore, place_bounds_lp
from petrictl.analysis.structural import lp_max, never_deadlocks, never_satisfied
from petrictl.analysis.stubborn import entry_bytes, find_deadlock
from petrictl.analysis.walk import Walks
from petrictl.errors import BudgetExceeded
from petrictl.net import Net

__all__ = ["GLOBAL_EXAMS", "SHARES", "SS_KEYS", "Board", "Disagreement", "Settled", "solve"]

GLOBAL_EXAMS = ("ReachabilityDeadlock", "Liveness", "QuasiLiveness", "OneSafe",
                "StableMarking")
SS_KEYS = ("STATES", "TRANSITIONS", "MAX_TOKEN_IN_PLACE", "MAX_TOKEN_PER_MARKING")
#: When each phase ends, as a fraction of the time: exploration, walks, state equation,
#: walks again; the deadlock search (and walks) take the rest.
SHARES = (0.55, 0.65, 0.88, 0.93)
#: The share of the time left that finding the place bounds for the formulas'
#: simplification (:mod:`~.simplify`) may take.
SIMPLIFY_SHARE = 0.05
#: When the decision-diagram phase (after a cut exploration) must end, as a fraction.
SYMBOLIC_SHARE = 0.85
#: Whether the decision-diagram phase runs at all (``benchmarks/mcc.py --no-symbolic``
#: turns it off to measure what it adds).
USE_SYMBOLIC = True
#: The examinations the decision diagrams answer.
SYMBOLIC_EXAMS = ("StateSpace", "ReachabilityDeadlock", "QuasiLiveness", "OneSafe",
                  "StableMarking", "UpperBounds")
#: When the on-the-fly searches (:mod:`~.onthefly`) must end: before the exploration, a
#: fraction of the time still left (quick counterexamples and witnesses: most violated
#: LTL formulas and most CTL ones with a shallow witness are settled in milliseconds,
#: and a complete graph's fixpoints can take longer than the exploration), and after a
#: cut one, a fraction of the whole time (the third when only formulas are open).
ONTHEFLY_SHARES = (0.15, 0.75, 0.92)
#: Most product states of one on-the-fly search when no memory budget is given.
ONTHEFLY_STATES = 5_000_000
#: Walkers of the random walks (rows of one marking matrix).
WALKERS = 128
#: The formulas are evaluated on the walkers' markings of this many rows at once.
WALK_ROWS = 4096


class Disagreement(RuntimeError):
    """Two techniques settled one question differently: an internal error (one of them is
    unsound), never resolved by choosing one. Raised in :attr:`Board.cross_check` mode."""

    def __init__(self, key: tuple[str, str], first: tuple[Any, tuple[str, ...]],
                 then: tuple[Any, tuple[str, ...]]):
        self.key, self.first, self.then = key, first, then
        super().__init__(
            f"internal error: {key[0]} {key[1]}: {' '.join(first[1])} answered {first[0]}, "
            f"{' '.join(then[1])} answered {then[0]}")


@dataclass
class Settled:
    """One settled answer: its value, the techniques that settled it, and when (seconds
    after the start)."""

    value: bool | int
    techniques: tuple[str, ...]
    at: float


@dataclass
class Board:
    """The open questions of one net and the answers found so far.

    Keys are ``(exam, key)``: ``(exam, exam)`` for a whole-net examination, ``("StateSpace",
    "STATES")`` etc., and ``(exam, formula id)`` for formulas. ``queries`` maps a formula's
    key to its query; ``lower``/``upper`` hold what is known of each open bound.

    With ``cross_check`` every question stays open to every technique: each later answer
    is compared with the first and a different one raises :class:`Disagreement` (tests
    run the portfolio so; it does all the work of every technique). ``weights``,
    ``const_max`` and ``const_sum`` map StateSpace's token figures back from a reduced net
    (:mod:`~.reduce`): how many original places each place stands for, and the removed
    places that never change. ``final`` holds keys no technique may reopen, cross-checking
    too: the answers a reduction gave about the original net, which the reduced net
    alone no longer shows (a removed constant place, a removed dead transition)."""

    net: Net
    keys: list[tuple[str, str]]
    queries: dict[tuple[str, str], Query]
    t0: float
    timeout: float | None
    done: dict[tuple[str, str], Settled] = field(default_factory=dict)
    lower: dict[tuple[str, str], int] = field(default_factory=dict)
    upper: dict[tuple[str, str], tuple[int, str]] = field(default_factory=dict)
    unbounded: bool = False
    fire: Any = None
    bounds: np.ndarray | None = None
    fired: np.ndarray | None = None
    changed: np.ndarray | None = None
    _lower_tech: dict[tuple[str, str], str] = field(default_factory=dict)
    cross_check: bool = False
    weights: np.ndarray | None = None
    const_max: int = 0
    const_sum: int = 0
    final: set[tuple[str, str]] = field(default_factory=set)

    def time_at(self, share: float) -> float | None:
        """The perf_counter value at ``share`` of the time (None: no timeout)."""
        return None if self.timeout is None else self.t0 + share * self.timeout

    def past(self, when: float | None) -> bool:
        return when is not None and time.perf_counter() >= when

    def is_open(self, key: tuple[str, str]) -> bool:
        """Whether a technique should still work on ``key`` (always, cross-checking)."""
        return key in self.keys and key not in self.final \
            and (self.cross_check or key not in self.done)

    def settle(self, key: tuple[str, str], value: bool | int, *techniques: str) -> None:
        """Record an answer (the first one found stands: every technique is sound);
        cross-checking, a later different answer raises :class:`Disagreement`."""
        if not self.is_open(key):
            return
        first = self.done.get(key)
        if first is None:
            self.done[key] = Settled(value, techniques, time.perf_counter() - self.t0)
        elif first.value != value:
            raise Disagreement(key, (first.value, first.techniques), (value, techniques))

    def open_formulas(self, quantifiers: tuple[str, ...] = ("EF", "AG")
                      ) -> list[tuple[tuple[str, str], Query]]:
        return [(k, q) for k, q in self.queries.items()
                if self.is_open(k) and q.quantifier in quantifiers]

    def all_done(self) -> bool:
        """Every question settled (never, cross-checking: every technique runs)."""
        return not self.cross_check and all(k in self.done for k in self.keys)

    def raise_lower(self, key: tuple[str, str], value: int, technique: str) -> None:
        """A reachable marking holds ``value`` tokens in the bound's places."""
        if value > self.lower.get(key, -1):
            self.lower[key] = value
            self._lower_tech[key] = technique
        self._bound_check(key, technique)
        self._meet(key)

    def lower_upper(self, key: tuple[str, str], value: int, technique: str) -> None:
        """No reachable marking holds more than ``value`` tokens in the bound's places."""
        if key not in self.upper or value < self.upper[key][0]:
            self.upper[key] = (value, technique)
        self._bound_check(key, technique)
        self._meet(key)

    def _bound_check(self, key: tuple[str, str], technique: str) -> None:
        """Cross-checking: a lower bound above an upper one (or above/below the settled
        value) is a :class:`Disagreement`."""
        if not self.cross_check:
            return
        lo, (hi, hi_tech) = self.lower.get(key), self.upper.get(key, (None, ""))
        done = self.done.get(key)
        if lo is not None and hi is not None and lo > hi:
            raise Disagreement(key, (f">= {lo}", (self._lower_tech[key],)),
                               (f"<= {hi}", (hi_tech,)))
        if done is not None and ((lo is not None and lo > done.value)
                                 or (hi is not None and hi < done.value)):
            raise Disagreement(key, (done.value, done.techniques),
                               (f"between {lo} and {hi}", (technique,)))

    def _meet(self, key: tuple[str, str]) -> None:
        if key in self.lower and key in self.upper and self.lower[key] >= self.upper[key][0]:
            techs = (self._lower_tech[key], self.upper[key][1])
            self.settle(key, self.lower[key], *dict.fromkeys(techs))


# ----- the phases ------------------------------------------------------------------------
def solve(board: Board, *, max_memory: int | None = None,
          shares: tuple[float, float, float, float] = SHARES) -> Board:
    """Run the phases on ``board`` until every question is settled or time is up."""
    net = board.net
    # SciPy's import (the LPs need it) costs up to seconds of CPU; done first, it does not
    # fall inside the exploration's first level, whose time predicts the next ones
    import scipy.optimize
    import scipy.sparse.csgraph  # noqa: F401

    _simplify(board, _from_now(board, SIMPLIFY_SHARE))
    if board.timeout is not None:
        _onthefly(board, _from_now(board, ONTHEFLY_SHARES[0]), max_memory, ("LTL", "CTL"))
    ss = _explicit(board, board.time_at(shares[0]), max_memory) if shares[0] > 0 else None
    if board.all_done():
        return board
    if ss is not None or board.unbounded:  # the exploration was cut short
        # the walks and the state equation settle no CTL or LTL formula: when only
        # formulas are open, some of them CTL or LTL, the state equation's quick LPs for
        # the EF and AG ones first, then the searches on the fly get most of the time
        # (the walks the rest); the nine other examinations keep the phases as they were
        last = ONTHEFLY_SHARES[1]
        if _only_formulas(board) and any(q.quantifier in ("CTL", "LTL") and board.is_open(k)
                                         for k, q in board.queries.items()):
            last = ONTHEFLY_SHARES[2]
            _state_equation(board, _from_now(board, 0.1))
        _onthefly(board, board.time_at(last), max_memory, ("LTL", "CTL"))
    if ss is not None:
        _evidence(board, ss, "EXPLICIT")
        _symbolic(board, board.time_at(SYMBOLIC_SHARE), max_memory)
        if board.all_done():
            return board
    _topology(board)
    walks = Walks(net, walkers=WALKERS, seed=len(board.keys))
    _walk(board, walks, board.time_at(shares[1]))
    _state_equation(board, board.time_at(shares[2]))
    if board.is_open(("ReachabilityDeadlock", "ReachabilityDeadlock")):
        _walk(board, walks, board.time_at(shares[3]))
        _deadlock_search(board, board.time_at(1.0))
    _walk(board, walks, board.time_at(1.0))
    return board


def _simplify(board: Board, until: float | None) -> None:
    """The open CTL and LTL formulas simplified (:mod:`~.simplify`, with the place bounds
    the semiflows prove, found until ``until``, then the atoms the state equation
    decides, as many as fit in as long again): one that becomes a constant is settled
    (``TOPOLOGICAL``); the others are replaced by their simplified queries (an EF / AG
    one then goes to the walks and the state equation too), except when cross-checking,
    where every technique keeps the original formula, so a wrong simplification is
    caught as a :class:`Disagreement`."""
    todo = [(k, q) for k, q in board.queries.items()
            if board.is_open(k) and q.quantifier in ("CTL", "LTL")]
    if not todo:
        return
    start = time.perf_counter()
    hi = cheap_bounds(board.net, deadline=until)
    # the atoms' LPs get the simplification's time again (at most): they decide more
    lp_until = None if until is None else until + (until - start)
    known = lp_atoms(board.net, [q.state for _, q in todo], hi, deadline=lp_until)
    techs = ("TOPOLOGICAL", *(("USE_NUPN",) if declared_safe(board.net) else ()),
             *(("STATE_EQUATION",) if known else ()))
    for key, q in todo:
        new = simplified_query(board.net, q, hi, known)
        if isinstance(new, Const):
            board.settle(key, new.value, *techs)
        elif not board.cross_check:
            board.queries[key] = new


def _from_now(board: Board, share: float) -> float | None:
    """The perf_counter value at ``share`` of the time still left (None: no timeout)."""
    if board.timeout is None:
        return None
    now = time.perf_counter()
    return now + share * max(0.0, board.t0 + board.timeout - now)


def _only_formulas(board: Board) -> bool:
    """Every open question is a formula (no whole-net examination, no bound)."""
    return all(k in board.queries and board.queries[k].quantifier != "BOUND"
               for k in board.keys if board.is_open(k))


def _onthefly(board: Board, until: float | None, max_memory: int | None,
              kinds: tuple[str, ...]) -> None:
    """The open formulas of ``kinds`` (LTL, CTL) by searches from the firing rule
    (:mod:`~.onthefly`), each with an even share of the time to ``until`` (what one
    leaves goes to the next):
    LTL by the product search (a counterexample settles ``A phi`` false, a search that
    ends settles it true), CTL by local model checking. ``EXPLICIT``, and
    ``PARTIAL_ORDER`` when an LTL formula let stubborn sets cut the interleavings."""
    todo = [(k, q) for k, q in board.queries.items()
            if board.is_open(k) and q.quantifier in kinds]
    cap = None if max_memory else ONTHEFLY_STATES
    for i, (key, q) in enumerate(todo):
        if board.past(until):
            return
        deadline = None if until is None else \
            time.perf_counter() + (until - time.perf_counter()) / (len(todo) - i)
        techs: tuple[str, ...] = ("EXPLICIT",)
        try:
            if q.quantifier == "LTL":
                value = check_ltl_onthefly(board.net, q.state, deadline=deadline,
                                           max_memory=max_memory, max_states=cap).holds
                if not uses_next(q.state.arg):
                    techs = ("EXPLICIT", "PARTIAL_ORDER")
            else:
                value = check_ctl_onthefly(board.net, q.state, deadline=deadline,
                                           max_states=cap or _ctl_cap(board, max_memory))
        except (BudgetExceeded, MemoryError, RecursionError):
            continue
        if not board.past(until):
            board.settle(key, value, *techs)


def _ctl_cap(board: Board, max_memory: int | None) -> int | None:
    """Most markings the local CTL search may keep within ``max_memory``: each one's
    tuple, its successor list and a few memo entries."""
    return None if max_memory is None else max_memory // (3 * entry_bytes(board.net.n_places))


def _explicit(board: Board, until: float | None, max_memory: int | None
              ) -> StateSpace | None:
    """Explore until ``until``; settle everything when complete, else return the part.

    The explorer stops a level early when the last level's time predicts it would end
    past its timeout; a cold first level (lazy set-up, a busy machine) can predict that
    wrongly, so a cut that left more than half the time unused is explored again."""
    start = time.perf_counter()
    while True:
        timeout = None if until is None else max(0.0, until - time.perf_counter())
        try:
            ss = explore(board.net, timeout=timeout, max_memory=max_memory)
        except Unbounded:
            board.unbounded = True
            board.settle(("OneSafe", "OneSafe"), False, "EXPLICIT")
            return None
        if ss.complete:
            _exact(board, ss)
            return ss
        now = time.perf_counter()
        if until is None or not (ss.cut or "").startswith("timeout") \
                or until - now < (until - start) / 2:
            return ss


def _symbolic(board: Board, until: float | None, max_memory: int | None = None) -> None:
    """When the exploration did not finish, the reachable set as a decision diagram
    (:mod:`~.symbolic`) until ``until``: exact StateSpace figures and global answers,
    and UpperBounds, technique ``DECISION_DIAGRAMS``. Skipped when nothing it answers is
    open, or the net is unbounded; it keeps to ``max_memory`` as the exploration does."""
    if not USE_SYMBOLIC or board.unbounded or not any(board.is_open(k) for k in board.keys
                                  if k[0] in SYMBOLIC_EXAMS):
        return
    from petrictl.analysis.symbolic import NoBound, reach_symbolic

    timeout = None if until is None else until - time.perf_counter()
    if timeout is not None and timeout <= 1.0:
        return
    try:
        space = reach_symbolic(board.net, timeout=timeout, max_memory=max_memory)
        _symbolic_answers(board, space)
    except (NoBound, BudgetExceeded, MemoryError):
        return


def _symbolic_answers(board: Board, space: Any) -> None:
    """Settle what the decision diagram ``space`` of the reachable set answers."""
    dd = "DECISION_DIAGRAMS"
    maxima = space.place_maxima()  # each figure below checks the timeout as it goes
    board.settle(("StateSpace", "STATES"), space.n_states(), dd)
    board.settle(("StateSpace", "TRANSITIONS"), space.n_edges(), dd)
    # a reduced net's figures mapped back to the original's, as the explicit ones are
    board.settle(("StateSpace", "MAX_TOKEN_IN_PLACE"),
                 max(int(max(maxima, default=0)), board.const_max), dd)
    board.settle(("StateSpace", "MAX_TOKEN_PER_MARKING"),
                 space.max_sum(range(board.net.n_places), board.weights) + board.const_sum, dd)
    board.settle(("OneSafe",) * 2, bool(all(int(v) <= 1 for v in maxima)), dd)
    board.settle(("ReachabilityDeadlock",) * 2, space.has_deadlock(), dd)
    board.settle(("QuasiLiveness",) * 2, bool(space.fired().all()), dd)
    if board.is_open(("StableMarking",) * 2):
        board.settle(("StableMarking",) * 2, bool(space.stable_places(maxima)), dd)
    for key, q in board.open_formulas(("BOUND",)):
        assert isinstance(q.state, Bound)
        board.settle(key, space.max_sum(q.state.places), dd)


def _exact(board: Board, ss: StateSpace) -> None:
    """Every answer from the complete state space ``ss``."""
    m = ss.markings
    n_t = ss.net.n_transitions
    fired = np.zeros(n_t, dtype=bool)
    fired[ss.tr.astype(np.int64)] = True
    ex = "EXPLICIT"
    board.settle(("StateSpace", "STATES"), ss.n_states(), ex)
    board.settle(("StateSpace", "TRANSITIONS"), ss.n_edges(), ex)
    board.settle(("StateSpace", "MAX_TOKEN_IN_PLACE"),
                 max(int(m.max()) if m.size else 0, board.const_max), ex)
    per = m.sum(axis=1, dtype=np.int64) if board.weights is None else \
        m.astype(np.int64) @ board.weights
    board.settle(("StateSpace", "MAX_TOKEN_PER_MARKING"),
                 (int(per.max()) if len(per) else 0) + board.const_sum, ex)
    board.settle(("ReachabilityDeadlock",) * 2, len(ss.deadlocks()) > 0, ex)
    board.settle(("QuasiLiveness",) * 2, bool(fired.all()), ex)
    board.settle(("OneSafe",) * 2, not (m.size and int(m.max()) > 1), ex)
    board.settle(("StableMarking",) * 2,
                 bool(np.any(m.min(axis=0) == m.max(axis=0))) if m.size else True, ex)
    _exact_formulas(board, m, board.time_at(1.0))
    _exact_temporal(board, ss, board.time_at(1.0))
    if board.is_open(("Liveness", "Liveness")) and not board.past(board.time_at(1.0)):
        board.settle(("Liveness",) * 2, _live(ss, fired), ex)


def _exact_formulas(board: Board, m: np.ndarray, until: float | None) -> None:
    """Every formula over all reachable markings ``m`` (in chunks, until ``until``)."""
    pending = {k: q for k, q in board.queries.items()
               if board.is_open(k) and q.quantifier in ("EF", "AG", "BOUND")}
    best: dict[tuple[str, str], int] = {}
    for rows in _chunks(board, m):
        for key, q in list(pending.items()):
            if board.past(until):
                return
            if q.quantifier == "BOUND":
                cols = list(q.state.places)
                here = int(rows.marks[:, cols].sum(axis=1, dtype=np.int64).max()) \
                    if cols and len(rows.marks) else 0
                best[key] = max(best.get(key, 0), here)
                continue
            sat = rows.sat(q.state)
            if q.quantifier == "EF" and sat.any():
                board.settle(key, True, "EXPLICIT")
                del pending[key]
            elif q.quantifier == "AG" and not sat.all():
                board.settle(key, False, "EXPLICIT")
                del pending[key]
    for key, q in pending.items():
        value = best.get(key, 0) if q.quantifier == "BOUND" else q.quantifier == "AG"
        board.settle(key, value, "EXPLICIT")


def _exact_temporal(board: Board, ss: StateSpace, until: float | None) -> None:
    """AG EF, CTL and LTL formulas on the complete ``ss`` (:mod:`~.ctl` fixpoints and
    :mod:`~.ltl` products on one shared graph) until ``until``: first each with a fair
    share of the time (one formula whose fixpoints are slow on a large graph took all
    of it), then the open CTL and LTL ones on the fly (:func:`_onthefly`, to 90% of what
    is left), then the fixpoints again with the rest (the sets computed stay cached)."""
    graphs: dict[bool, Graph] = {}
    _exact_pass(board, ss, graphs, until, fair=True)
    if board.all_done() or board.past(until) or until is None:
        return
    _onthefly(board, time.perf_counter() + 0.9 * (until - time.perf_counter()), None,
              ("LTL", "CTL"))
    _exact_pass(board, ss, graphs, until, fair=False)


def _exact_pass(board: Board, ss: StateSpace, graphs: dict[bool, Graph],
                until: float | None, *, fair: bool) -> None:
    """One pass of :func:`_exact_temporal`'s fixpoints over the open formulas (``graphs``:
    the shared graphs, without and with the deadlocks' loops, built once)."""
    todo = [(k, q) for k, q in board.queries.items()
            if board.is_open(k) and q.quantifier in ("AGEF", "CTL", "LTL")]
    for i, (key, q) in enumerate(todo):
        if board.past(until):
            return
        deadline = _fair(board, until, len(todo) - i) if fair else until
        loops = q.quantifier == "LTL"
        graph = graphs.get(loops) or graphs.setdefault(loops, Graph(ss, loops=loops))
        try:
            if loops:
                value, _ = check_ltl(ss, q.state, deadline=deadline, graph=graph)
            else:
                f = q.state if q.quantifier == "CTL" else PathQ("A", Temporal("G", (
                    PathQ("E", Temporal("F", (q.state,))),)))
                graph.deadline = deadline
                value = bool(graph.sat(f)[0])
        except (BudgetExceeded, MemoryError):
            continue  # left open: CANNOT_COMPUTE
        if not board.past(until):
            board.settle(key, value, "EXPLICIT")


def _live(ss: StateSpace, fired: np.ndarray) -> bool:
    """Every transition fires inside every terminal strongly connected component."""
    n_t = ss.net.n_transitions
    if not fired.all():
        return False
    n, labels, terminal = strong_components(ss)
    ls, ld = labels[ss.src], labels[ss.dst]
    inside = (ls == ld) & terminal[ls]
    pairs = np.unique(ls[inside].astype(np.int64) * max(n_t, 1) + ss.tr[inside])
    per_comp = np.bincount(pairs // max(n_t, 1), minlength=n)
    return bool(np.all(per_comp[terminal] == n_t))


# ----- evaluating many formulas on many markings -----------------------------------------
#: Cells (markings x transitions) of one chunk's enabling matrix.
CHUNK_CELLS = 1 << 23


class _Rows:
    """A block of markings and, computed once when a formula first needs it, which of the
    formulas' transitions each enables: every ``is-fireable`` of every formula is then a
    row lookup instead of its own pass over the preset arcs."""

    def __init__(self, net: Net, marks: np.ndarray, fire: _Fire):
        self.net, self.marks, self.fire = net, marks, fire
        self._en: np.ndarray | None = None
        self._dead: np.ndarray | None = None

    def enabled(self, ts: tuple[int, ...]) -> np.ndarray:
        """Where some transition of ``ts`` is enabled."""
        if self._en is None:  # (transitions, markings): a row per transition
            self._en = np.ascontiguousarray(self.fire.pre.all_le_rows(self.marks).T)
        return self._en[self.fire.pos[np.asarray(ts, dtype=np.int64)]].any(axis=0)

    def sat(self, f: Any) -> np.ndarray:
        """Where state formula ``f`` holds (as :func:`~.formula.evaluate`)."""
        if isinstance(f, Fireable):
            return self.enabled(f.transitions) if f.transitions else \
                np.zeros(len(self.marks), bool)
        if isinstance(f, Deadlock):
            if self._dead is None:
                self._dead = evaluate(self.net, f, self.marks)
            return self._dead
        if isinstance(f, Not):
            return ~self.sat(f.arg)
        if isinstance(f, And | Or):
            conj = isinstance(f, And)
            out = np.full(len(self.marks), conj)
            for a in f.args:
                if conj:
                    out &= self.sat(a)
                    if not out.any():
                        break
                else:
                    out |= self.sat(a)
                    if out.all():
                        break
            return out
        return evaluate(self.net, f, self.marks)


class _Fire:
    """The transitions the formulas test (``is-fireable``), their presets as arcs and
    each one's row in :class:`_Rows`' enabling matrix."""

    def __init__(self, net: Net, queries: list[Query]):
        ts: set[int] = set()
        for q in queries:
            _fireables(q.state, ts)
        cols = np.array(sorted(ts), dtype=np.int64)
        self.pre = net.pre_arcs.select(cols)
        self.pos = np.full(net.n_transitions, -1, dtype=np.int64)
        self.pos[cols] = np.arange(len(cols))


def _fireables(f: Any, out: set[int]) -> None:
    if isinstance(f, Fireable):
        out.update(f.transitions)
    elif isinstance(f, Not):
        _fireables(f.arg, out)
    elif isinstance(f, And | Or):
        for a in f.args:
            _fireables(a, out)


def _chunks(board: Board, marks: np.ndarray) -> list[_Rows]:
    if board.fire is None:
        board.fire = _Fire(board.net, list(board.queries.values()))
    step = max(1, CHUNK_CELLS // max(1, len(board.fire.pos)))
    return [_Rows(board.net, marks[a:a + step], board.fire)
            for a in range(0, max(1, len(marks)), step)]


# ----- one-way evidence: reachable markings ----------------------------------------------
def _evidence(board: Board, ss: StateSpace, tech: str) -> None:
    """What the markings of a cut exploration prove (each one is reachable)."""
    fired = np.zeros(board.net.n_transitions, dtype=bool)
    fired[ss.tr.astype(np.int64)] = True
    m = ss.markings
    _markings_show(board, _sample(m, ss), tech, board.time_at(1.0))
    _fired_show(board, fired, tech)
    _extremes_show(board, m.max(axis=0).astype(np.int64), m.min(axis=0).astype(np.int64),
                   tech)
    if len(ss.deadlocks()):
        _deadlock_found(board, tech)


#: Most markings of a cut exploration the formulas are evaluated on (a sample: any
#: reachable marking is a witness, and the walks look further).
SAMPLE = 200_000


def _sample(m: np.ndarray, ss: StateSpace) -> np.ndarray:
    """Up to :data:`SAMPLE` of the markings ``m``: the deepest level found, then others
    spread evenly."""
    if len(m) <= SAMPLE:
        return m
    last = int(ss.levels[-2]) if ss.levels is not None and len(ss.levels) > 1 else len(m)
    deep = np.arange(max(last, len(m) - SAMPLE // 2), len(m))
    rest = np.linspace(0, len(m) - 1, SAMPLE - len(deep)).astype(np.int64)
    return m[np.unique(np.concatenate([rest, deep]))]


def _markings_show(board: Board, marks: np.ndarray, tech: str,
                   until: float | None = None) -> None:
    """EF witnesses, AG counterexamples and bound values among reachable ``marks`` (in
    chunks, stopping at ``until``)."""
    for rows in _chunks(board, marks):
        for key, q in list(board.queries.items()):
            if board.past(until):
                return
            if board.is_open(key):
                _show_one(board, key, q, rows, tech)


def _show_one(board: Board, key: tuple[str, str], q: Query, rows: _Rows, tech: str) -> None:
    if q.quantifier == "BOUND":
        cols = list(q.state.places)
        m = rows.marks
        board.raise_lower(key, int(m[:, cols].sum(axis=1, dtype=np.int64).max())
                          if cols and len(m) else 0, tech)
        return
    if q.quantifier not in ("EF", "AG"):
        return  # AG EF, CTL and LTL need the complete graph
    sat = rows.sat(q.state)
    if q.quantifier == "EF" and sat.any():
        board.settle(key, True, tech)
    elif q.quantifier == "AG" and not sat.all():
        board.settle(key, False, tech)


def _fired_show(board: Board, fired: np.ndarray, tech: str) -> None:
    board.fired = fired.copy() if board.fired is None else board.fired | fired
    if board.fired.all():
        board.settle(("QuasiLiveness",) * 2, True, tech)


def _extremes_show(board: Board, most: np.ndarray, least: np.ndarray, tech: str) -> None:
    """Per-place token maxima and minima over reachable markings."""
    if most.size and int(most.max()) > 1:
        board.settle(("OneSafe",) * 2, False, tech)
    moved = most > least
    board.changed = moved if board.changed is None else board.changed | moved
    if most.size and np.all(board.changed):
        board.settle(("StableMarking",) * 2, False, tech)


def _deadlock_found(board: Board, tech: str) -> None:
    board.settle(("ReachabilityDeadlock",) * 2, True, tech)
    board.settle(("Liveness",) * 2, False, tech)


def _walk_open(board: Board) -> bool:
    """Something a walk could still settle is open."""
    return bool(board.open_formulas(("EF", "AG", "BOUND"))) or any(
        board.is_open((e, e)) for e in ("ReachabilityDeadlock", "Liveness", "QuasiLiveness",
                                        "OneSafe", "StableMarking"))


def _walk(board: Board, walks: Walks, until: float | None) -> None:
    """Random walks until ``until`` (or nothing a walk can settle is open)."""
    if not _walk_open(board) or board.past(until) or until is None:
        return
    tech = "RANDOM_WALK"

    seen: list[np.ndarray] = []

    def visit(marks: np.ndarray) -> bool:
        seen.append(marks.copy())
        return False

    # the buffer of markings is capped by cells too (a net of 16,000 places)
    chunk = max(1, min(WALK_ROWS // walks.k,
                       CHUNK_CELLS // max(1, walks.k * board.net.n_places)))
    while not board.past(until) and _walk_open(board):
        walks.run(visit, deadline=until, max_steps=chunk)
        _markings_show(board, np.concatenate(seen), tech)
        seen.clear()
        _fired_show(board, walks.fired, tech)
        _extremes_show(board, walks.max_tokens, walks.min_tokens, tech)
        if walks.deadlock is not None:
            _deadlock_found(board, tech)


# ----- the other direction: the state equation ---------------------------------------------
def _topology(board: Board) -> None:
    """StableMarking true when some place's incidence column is zero (no firing changes
    it)."""
    if not board.is_open(("StableMarking",) * 2):
        return
    inc = board.net.inc_arcs
    moved = np.zeros(board.net.n_places, dtype=bool)
    moved[inc.index[inc.weight != 0]] = True
    if not moved.all():
        board.settle(("StableMarking",) * 2, True, "TOPOLOGICAL")


def _state_equation(board: Board, until: float | None) -> None:
    """Proofs over ``m = m0 + C^T x`` for what is still open, each within ``until``:
    the cheap ones first (one LP per bound, the whole-net questions), then the formulas
    (one LP per conjunct of their disjunctive form), then the integer versions."""
    net = board.net
    if net.n_transitions == 0 or board.past(until):
        return
    ct = net.inc_arcs.scipy().T.tocsr().astype(float)
    _bounds_lp(board, ct, until, integral=False)
    _quasi_live_lp(board, ct, until)
    _one_safe_lp(board, until)
    _stable_lp(board, ct, until)
    _formulas_lp(board, ct, until, integral=False)
    _no_deadlock_milp(board, ct, until)
    _bounds_lp(board, ct, until, integral=True)
    _formulas_lp(board, ct, until, integral=True)


def _fair(board: Board, until: float | None, n: int) -> float | None:
    """A deadline for one of ``n`` open problems: a fair share of the time to ``until``
    (three times the even share, at least a second), so one hard LP cannot take it all."""
    if until is None:
        return None
    now = time.perf_counter()
    return min(until, now + max(1.0, 3 * (until - now) / max(1, n)))


def _bounds_lp(board: Board, ct: Any, until: float | None, *, integral: bool) -> None:
    open_ = board.open_formulas(("BOUND",))
    for key, q in open_:
        if board.past(until):
            return
        assert isinstance(q.state, Bound)
        ub = lp_max(board.net, {p: 1 for p in q.state.places}, board.net.initial,
                    deadline=_fair(board, until, len(open_)), integral=integral, ct=ct)
        if ub is not None:
            board.lower_upper(key, ub, "STATE_EQUATION")


def _formulas_lp(board: Board, ct: Any, until: float | None, *, integral: bool) -> None:
    """EF false / AG true when the state equation rules out the target."""
    open_ = board.open_formulas(("EF", "AG"))
    for key, q in open_:
        if board.past(until):
            return
        target = q.state if q.quantifier == "EF" else Not(q.state)
        if never_satisfied(board.net, target, board.net.initial, integral=integral, ct=ct,
                           deadline=_fair(board, until, len(open_))):
            board.settle(key, q.quantifier == "AG", "STATE_EQUATION")


def _quasi_live_lp(board: Board, ct: Any, until: float | None) -> None:
    """A transition the state equation never lets be enabled is dead: QuasiLiveness and
    Liveness false."""
    if not (board.is_open(("QuasiLiveness",) * 2) or board.is_open(("Liveness",) * 2)):
        return
    net = board.net
    unseen = np.ones(net.n_transitions, bool) if board.fired is None else ~board.fired
    for t in np.flatnonzero(unseen).tolist():
        if board.past(until):
            return
        if never_satisfied(net, Fireable((t,)), net.initial, deadline=until, ct=ct):
            board.settle(("QuasiLiveness",) * 2, False, "STATE_EQUATION")
            board.settle(("Liveness",) * 2, False, "STATE_EQUATION")
            return


def _place_bounds(board: Board, until: float | None) -> np.ndarray | None:
    """Every place's LP bound (``-1``: none), computed once; None past ``until``."""
    if board.bounds is None and not board.unbounded:
        b = place_bounds_lp(board.net, board.net.initial, deadline=until)
        if board.past(until):
            return None
        board.bounds = b
    return board.bounds


def _one_safe_lp(board: Board, until: float | None) -> None:
    if not board.is_open(("OneSafe",) * 2):
        return
    b = _place_bounds(board, until)
    if b is not None and np.all((b >= 0) & (b <= 1)):
        board.settle(("OneSafe",) * 2, True, "STATE_EQUATION")


def _no_deadlock_milp(board: Board, ct: Any, until: float | None) -> None:
    """ReachabilityDeadlock false when the integer state equation, with the places' LP
    bounds, has no deadlock (:func:`~.structural.never_deadlocks`)."""
    if not board.is_open(("ReachabilityDeadlock",) * 2):
        return
    b = _place_bounds(board, until)
    if b is not None and never_deadlocks(board.net, board.net.initial, b, deadline=until,
                                         ct=ct):
        board.settle(("ReachabilityDeadlock",) * 2, False, "STATE_EQUATION")


def _stable_lp(board: Board, ct: Any, until: float | None) -> None:
    """StableMarking true when the state equation holds some place at its initial count
    (its maximum and minimum both equal ``m0[p]``)."""
    if not board.is_open(("StableMarking",) * 2):
        return
    net, m0 = board.net, board.net.initial
    still = np.ones(net.n_places, bool) if board.changed is None else ~board.changed
    for p in np.flatnonzero(still).tolist():
        if board.past(until):
            return
        hi = lp_max(net, {p: 1}, m0, deadline=until, ct=ct)
        if hi is None or hi != int(m0[p]):
            continue
        lo = lp_max(net, {p: -1}, m0, deadline=until, ct=ct)
        if lo is not None and -lo == int(m0[p]):
            board.settle(("StableMarking",) * 2, True, "STATE_EQUATION")
            return


def _deadlock_search(board: Board, until: float | None) -> None:
    """The stubborn-set search for a deadlock, with the time left."""
    if not board.is_open(("ReachabilityDeadlock",) * 2) or until is None:
        return
    left = until - time.perf_counter()
    if left <= 0.5:
        return
    r = find_deadlock(board.net, timeout=left)
    if time.perf_counter() > until + 0.5:
        return  # ran past the time: the answer would come too late
    if r.deadlock is not None:
        _deadlock_found(board, "PARTIAL_ORDER")
    elif r.complete:
        board.settle(("ReachabilityDeadlock",) * 2, False, "PARTIAL_ORDER")

