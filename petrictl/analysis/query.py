"""Answering queries (:mod:`petrictl.analysis.formula`) on a net's state space.

``EF phi`` and ``AG phi`` are searched on the fly: the exploration stops at the first
marking that satisfies ``phi`` (EF: a witness) or violates it (AG: a counterexample), and
the answer comes with the shortest firing sequence to it (the BFS tree). When no such
marking exists the whole state space must be explored: then EF does not hold and AG does.
``AG EF phi`` needs the whole graph (a backward search from the ``phi`` markings must
reach every marking); a counterexample is a marking from which no ``phi`` marking can be
reached. ``BOUND`` (UpperBounds) is the maximum over the whole graph. ``CTL`` and ``LTL``
queries need the whole graph too (:mod:`~.ctl`, :mod:`~.ltl`); an LTL answer comes with
a lasso: the firing sequence ``witness`` and the ``cycle`` repeated after it (empty when
the path ends in a deadlock, which stays put forever).

Example
-------
>>> from petrictl.net import NetBuilder
>>> from petrictl.analysis.formula import parse_query
>>> b = NetBuilder("once")
>>> b.add_place("a", tokens=1); b.add_place("b")
>>> b.add_transition("t"); b.add_arc("a", "t"); b.add_arc("t", "b")
>>> net = b.build()
>>> r = check(net, parse_query(net, "EF b"))
>>> r.holds, r.witness
(True, ['t'])
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from petrictl.analysis.ctl import Graph
from petrictl.analysis.formula import Bound, Deadlock, Not, Query, evaluate
from petrictl.analysis.ltl import STAY, check_ltl
from petrictl.analysis.onthefly import check_ltl_onthefly
from petrictl.analysis.statespace import StateSpace, Unbounded, explore
from petrictl.analysis.structural import never_satisfied
from petrictl.analysis.stubborn import find_deadlock
from petrictl.errors import BudgetExceeded
from petrictl.net import Net

__all__ = ["Answer", "check", "check_on"]


@dataclass(frozen=True)
class Answer:
    """The answer to one query: ``holds`` (for BOUND, ``value`` is the bound), the
    ``witness`` firing sequence (EF holds: reaches phi; AG / AG EF fails: reaches the
    counterexample marking ``marking``), and how much was explored."""

    query: Query
    holds: bool
    witness: list[str] | None
    marking: dict[str, int] | None
    states: int
    complete: bool
    value: int | None = None
    method: str = "explicit"
    cycle: list[str] | None = None

    def to_dict(self) -> dict[str, Any]:
        out = {"query": self.query.text, "holds": self.holds, "value": self.value,
               "witness": self.witness, "marking": self.marking, "states": self.states,
               "explored_all": self.complete, "method": self.method}
        if self.query.quantifier == "LTL":
            out["cycle"] = self.cycle
        return out


def _answer(ss: StateSpace, q: Query, holds: bool, at: int | None,
            value: int | None = None) -> Answer:
    net = ss.net
    return Answer(q, holds, None if at is None else ss.path_to(at),
                  None if at is None else net.marking_dict(ss.marking(at)), ss.n_states(),
                  ss.complete, value)


def check_on(ss: StateSpace, q: Query) -> Answer:
    """Answer ``q`` on an explored state space (BudgetExceeded when the part explored
    cannot settle it)."""
    net = ss.net
    if q.quantifier == "BOUND":
        assert isinstance(q.state, Bound)
        _need_all(ss)
        cols = list(q.state.places)
        total = ss.markings[:, cols].sum(axis=1, dtype=np.int64) if cols else np.zeros(1)
        return _answer(ss, q, True, None, int(total.max()) if len(total) else 0)
    if q.quantifier == "CTL":
        _need_all(ss)
        return _answer(ss, q, bool(Graph(ss).sat(q.state)[0]), None)
    if q.quantifier == "LTL":
        _need_all(ss)
        return _ltl_answer(ss, q)
    sat = evaluate(net, q.state, ss.markings)
    if q.quantifier == "EF":
        hits = np.flatnonzero(sat)
        if len(hits):
            return _answer(ss, q, True, int(hits[0]))
        _need_all(ss)
        return _answer(ss, q, False, None)
    if q.quantifier == "AG":
        bad = np.flatnonzero(~sat)
        if len(bad):
            return _answer(ss, q, False, int(bad[0]))
        _need_all(ss)
        return _answer(ss, q, True, None)
    if q.quantifier == "AGEF":
        _need_all(ss)
        stuck = np.flatnonzero(~ss.can_reach(sat))
        if len(stuck):
            return _answer(ss, q, False, int(stuck[0]))
        return _answer(ss, q, True, None)
    raise ValueError(f"unknown quantifier {q.quantifier}")


def _ltl_answer(ss: StateSpace, q: Query) -> Answer:
    """An LTL answer with its lasso (a counterexample of ``A``, a witness of ``E``):
    ``witness`` the prefix, ``cycle`` the firings repeated ([] for a deadlock staying),
    ``marking`` where the cycle starts."""
    holds, lasso = check_ltl(ss, q.state)
    if lasso is None:
        return _answer(ss, q, holds, None)
    ids = ss.net.transition_ids
    prefix = [ids[t] for t in lasso.prefix_tr]
    cycle = [ids[t] for t in lasso.cycle_tr if t != STAY]
    at = ss.net.marking_dict(ss.marking(lasso.cycle[0]))
    return Answer(q, holds, prefix, at, ss.n_states(), ss.complete, cycle=cycle)


def _markings(n: int) -> str:
    """``1 marking``, ``1,024 markings``."""
    return f"{n:,} marking{'' if n == 1 else 's'}"


def _need_all(ss: StateSpace) -> None:
    if not ss.complete:
        raise BudgetExceeded(f"no answer: the state space was cut short ({ss.cut}) after "
                             f"{_markings(ss.n_states())}", explored=ss.n_states())


def check(net: Net, q: Query, m0: Any = None, *, max_states: int | None = None,
          timeout: float | None = None, max_memory: int | None = None,
          reduce: bool = False) -> Answer:
    """Answer ``q`` from ``m0`` (default: the initial marking), exploring only as far as
    needed (EF/AG stop at the first witness or counterexample). With ``reduce``, the
    deadlock questions ``EF deadlock`` and ``AG !deadlock`` use the stubborn-set search
    (:mod:`petrictl.analysis.stubborn`), which visits far fewer markings on concurrent nets.

    Raises BudgetExceeded (exit 3) when a budget cut the search before an answer, and
    :class:`~petrictl.analysis.statespace.Unbounded` when the net is unbounded and the
    search found no answer before noticing it.
    """
    if reduce and _is_deadlock_query(q):
        return _reduced(net, q, m0, max_states=max_states, timeout=timeout,
                        max_memory=max_memory)
    t0 = time.perf_counter()
    settled = _by_state_equation(net, q, m0, timeout)
    if settled is not None:
        return settled
    if timeout is not None:  # the pre-check's seconds count against the timeout
        timeout = max(0.0, timeout - (time.perf_counter() - t0))
    stop = None
    if q.quantifier == "EF":
        def stop(marks: np.ndarray) -> bool:
            return bool(evaluate(net, q.state, marks).any())
    elif q.quantifier == "AG":
        def stop(marks: np.ndarray) -> bool:
            return not bool(evaluate(net, q.state, marks).all())
    t1 = time.perf_counter()
    ss = explore(net, m0, max_states=max_states, timeout=timeout, max_memory=max_memory,
                 stop=stop)
    if q.quantifier == "LTL" and not ss.complete \
            and not (ss.cut or "").startswith("timeout"):
        left = None if timeout is None else timeout - (time.perf_counter() - t1)
        return _ltl_on_the_fly(net, q, m0, left, max_memory, ss.cut)
    return check_on(ss, q)


#: Most product states of the on-the-fly LTL search after a cut exploration.
ONTHEFLY_STATES = 2_000_000


def _ltl_on_the_fly(net: Net, q: Query, m0: Any, timeout: float | None,
                    max_memory: int | None, cut: str) -> Answer:
    """An LTL query whose state space was cut short (by size, not time): the on-the-fly
    product search (:mod:`~.onthefly`), which stops at the first counterexample; its
    lasso need not be the shortest."""
    deadline = None if timeout is None else time.perf_counter() + max(0.0, timeout)
    try:
        r = check_ltl_onthefly(net, q.state, m0, deadline=deadline, max_memory=max_memory,
                               max_states=ONTHEFLY_STATES)
    except BudgetExceeded as exc:
        raise BudgetExceeded(f"no answer: the state space was cut short ({cut}), and the "
                             f"on-the-fly search too ({exc})") from None
    if not r.cycle:
        return Answer(q, r.holds, None, None, r.states, True, method="on the fly")
    ids = net.transition_ids
    return Answer(q, r.holds, [ids[t] for t in r.prefix_tr],
                  net.marking_dict(np.array(r.cycle[0])), r.states, False,
                  method="on the fly",
                  cycle=[ids[t] for t in r.cycle_tr if t != STAY])


#: Seconds the state-equation pre-check may take (and at most a quarter of a timeout).
STRUCTURAL_SECONDS = 2.0


def _by_state_equation(net: Net, q: Query, m0: Any, timeout: float | None) -> Answer | None:
    """EF false / AG true when the state equation rules out every ``phi`` (or ``!phi``)
    marking: settled without exploring (see :mod:`petrictl.analysis.structural`)."""
    if q.quantifier not in ("EF", "AG"):
        return None
    start = net.initial if m0 is None else np.asarray(m0, dtype=np.int64)
    limit = STRUCTURAL_SECONDS if timeout is None else min(STRUCTURAL_SECONDS, timeout / 4)
    target = q.state if q.quantifier == "EF" else Not(q.state)
    if never_satisfied(net, target, start, deadline=time.perf_counter() + limit):
        return Answer(q, q.quantifier == "AG", None, None, 0, False,
                      method="state equation")
    return None


def _is_deadlock_query(q: Query) -> bool:
    return ((q.quantifier == "EF" and isinstance(q.state, Deadlock))
            or (q.quantifier == "AG" and isinstance(q.state, Not)
                and isinstance(q.state.arg, Deadlock)))


def _reduced(net: Net, q: Query, m0: Any, **limits: int | float | None) -> Answer:
    """A deadlock query answered by the stubborn-set search, within the budget ``limits``
    (``max_states``, ``timeout``, ``max_memory``)."""
    start = None if m0 is None else np.asarray(m0, dtype=np.int64)
    r = find_deadlock(net, start, **limits)
    if r.deadlock is None and not r.complete:
        raise BudgetExceeded(f"no answer: the reduced search was cut short ({r.cut}) after "
                             f"{_markings(r.states)}", explored=r.states)
    found = r.deadlock is not None
    end = None
    if found:
        end = net.marking_dict(net.fire_sequence(
            net.initial if start is None else start, r.deadlock)[-1])
    holds = found if q.quantifier == "EF" else not found
    return Answer(q, holds, r.deadlock, end, r.states, r.complete)


__all__ += ["Unbounded"]
