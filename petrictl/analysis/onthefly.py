"""LTL on the fly: the product of a net's markings and a Büchi automaton, explored
lazily from the firing rule, stopping at the first accepting cycle.

:mod:`~.ltl` needs the complete reachability graph; this search needs none. A product
state is a marking and a state of the GPVW automaton of ``!phi`` (:mod:`~.buchi`) whose
literals the marking satisfies; its successors fire each enabled transition (a deadlock
repeats itself: its only successor is itself, the contest's maximal-path semantics) and
move to every automaton successor the new marking satisfies. The search is Couvreur's
on-the-fly SCC algorithm for generalized Büchi automata ("On-the-fly verification of
linear temporal logic", FM 1999): one depth-first search keeps a stack of the roots of
the strongly connected components not yet closed, each with the acceptance sets its
states meet; a back edge merges the roots above its target, and the moment one root's
sets are all of them the component holds an accepting cycle: ``A phi`` is false, and
the lasso (the search path into the component, then a cycle through every set inside
it, found by breadth-first searches) is the counterexample. A search that ends without
one proves ``A phi``. So a violated formula is answered after the few markings that lead
to the violation, on a net whose state space is far too large to build.

With ``reduce`` and a formula without ``X`` (stutter-invariant), each marking fires only
a stubborn set (:meth:`~.stubborn.NetLists.stubborn`) when it holds no *visible*
transition (one that changes a place some atom reads: Peled's condition C2), and fires
everything when a successor is still on the search's stack (the cycle proviso C3:
every cycle of the reduced product holds a fully expanded state) — the reduction of
Peled, "Combining partial order reductions with on-the-fly model-checking" (CAV 1994),
which keeps every stutter-invariant property's answer.

Every marking's atoms are evaluated once, by closures over the marking's tuple.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from petrictl.analysis.buchi import Automaton, nnf, translate
from petrictl.analysis.formula import (
    And,
    Cmp,
    Const,
    Deadlock,
    Fireable,
    IsMarking,
    Not,
    Or,
    PathQ,
    Sum,
    Temporal,
    nodes,
)
from petrictl.analysis.ltl import STAY  # the firing of a deadlock's self-loop
from petrictl.analysis.stubborn import NetLists, entry_bytes
from petrictl.errors import BudgetExceeded
from petrictl.net import Net

__all__ = ["STAY", "LocalCTL", "OnTheFly", "check_ctl_onthefly", "check_ltl_onthefly", "uses_next"]

#: Enabled invisible transitions a stubborn set is grown from, per marking (the smallest
#: set found is fired).
TRIES = 3

Marking = tuple[int, ...]
State = tuple[Marking, int]


@dataclass(frozen=True)
class OnTheFly:
    """The answer of :func:`check_ltl_onthefly`: ``holds`` (``A phi`` / ``E phi``),
    the lasso that refutes ``A phi`` or proves ``E phi`` (markings ``prefix`` then
    ``cycle``, repeated, with the transitions between them: ``prefix_tr[i]`` leads out of
    ``prefix[i]``, ``cycle_tr[i]`` out of ``cycle[i]``, :data:`STAY` a deadlock staying
    put), and how many product ``states`` the search visited."""

    holds: bool
    prefix: list[Marking]
    prefix_tr: list[int]
    cycle: list[Marking]
    cycle_tr: list[int]
    states: int


def uses_next(f: Any) -> bool:
    """True when the path formula ``f`` has an ``X`` (then not stutter-invariant)."""
    return any(isinstance(g, Temporal) and g.op == "X" for g in nodes(f))


# ----- atoms as closures over a marking's tuple -------------------------------------------
_CMP: dict[str, Callable[[int, int], bool]] = {
    "<=": int.__le__, "<": int.__lt__, ">=": int.__ge__, ">": int.__gt__,
    "=": int.__eq__, "==": int.__eq__, "!=": int.__ne__}


def _sum(s: Sum) -> Callable[[Marking], int]:
    terms, c = s.terms, s.const
    if not terms:
        return lambda m: c
    if all(k == 1 for k, _ in terms):
        ps = [p for _, p in terms]
        return lambda m: c + sum(m[p] for p in ps)
    return lambda m: c + sum(k * m[p] for k, p in terms)


def compile_state(net: Net, lists: NetLists, f: Any) -> Callable[[Marking], bool]:
    """The state formula ``f`` as a function of a marking's tuple."""
    if isinstance(f, Const):
        v = bool(f.value)
        return lambda m: v
    if isinstance(f, Cmp):
        a, b, op = _sum(f.left), _sum(f.right), _CMP[f.op]
        return lambda m: op(a(m), b(m))
    if isinstance(f, Not):
        g = compile_state(net, lists, f.arg)
        return lambda m: not g(m)
    if isinstance(f, And | Or):
        parts = [compile_state(net, lists, a) for a in f.args]
        if isinstance(f, And):
            return lambda m: all(p(m) for p in parts)
        return lambda m: any(p(m) for p in parts)
    if isinstance(f, Fireable):
        ts, en = list(f.transitions), lists.enabled
        return lambda m: any(en(m, t) for t in ts)
    if isinstance(f, Deadlock):
        every, en = range(net.n_transitions), lists.enabled
        return lambda m: not any(en(m, t) for t in every)
    if isinstance(f, IsMarking):
        v = tuple(f.vector)
        return lambda m: m == v
    raise ValueError(f"not a state formula: {f!r}")


def support(net: Net, lists: NetLists, f: Any) -> set[int]:
    """The places whose tokens the state formula ``f`` reads."""
    out: set[int] = set()
    for g in nodes(f):
        if isinstance(g, Cmp):
            out |= {p for _, p in g.left.terms} | {p for _, p in g.right.terms}
        elif isinstance(g, Fireable):
            out |= {p for t in g.transitions for p, _ in lists.pre[t]}
        elif isinstance(g, Deadlock):
            out |= {p for t in range(net.n_transitions) for p, _ in lists.pre[t]}
        elif isinstance(g, IsMarking):
            out |= set(range(net.n_places))
    return out


# ----- the product ------------------------------------------------------------------------
class _Product:
    """The product's successor function: atoms per marking (cached as a bit set), the
    automaton's labels as (must hold, must not) bit sets, the stubborn-set reduction."""

    def __init__(self, net: Net, aut: Automaton, atoms: list[Any], reduce: bool,
                 m0: Marking):
        self.net, self.aut, self.m0 = net, aut, m0
        self.lists = lists = NetLists(net)
        self.atoms = [compile_state(net, lists, a) for a in atoms]
        self.need = [(sum(1 << i for k, i in lab if k == "ap"),
                      sum(1 << i for k, i in lab if k == "nap")) for lab in aut.labels]
        self.acc = [sum(1 << j for j, a in enumerate(aut.accepting) if q in a)
                    for q in range(aut.size)]
        self.full = (1 << len(aut.accepting)) - 1
        self.bits: dict[Marking, int] = {}
        self.reduce = reduce
        seen = set().union(*(support(net, lists, a) for a in atoms)) if atoms else set()
        self.visible = [any(p in seen for p, c in lists.delta[t] if c)
                        for t in range(net.n_transitions)]
        self.all_t = range(net.n_transitions)

    def label_bits(self, m: Marking) -> int:
        b = self.bits.get(m)
        if b is None:
            b = sum(1 << i for i, a in enumerate(self.atoms) if a(m))
            self.bits[m] = b
        return b

    def fits(self, m: Marking, q: int) -> bool:
        b, (pos, neg) = self.label_bits(m), self.need[q]
        return b & pos == pos and not b & neg

    def initial(self) -> list[State]:
        return [(self.m0, q) for q in self.aut.initial if self.fits(self.m0, q)]

    def fire(self, m: Marking, ts: list[int]) -> list[tuple[int, Marking]]:
        out = []
        for t in ts:
            n = list(m)
            for p, c in self.lists.delta[t]:
                n[p] += c
            out.append((t, tuple(n)))
        return out

    def pairs(self, q: int, moves: list[tuple[int, Marking]]) -> list[tuple[int, State]]:
        return [(t, (n, q2)) for t, n in moves for q2 in self.aut.succ[q] if self.fits(n, q2)]

    def _stubborn(self, m: Marking, en: list[int]) -> list[int] | None:
        """A stubborn set of ``m`` smaller than ``en`` with no visible transition, grown
        from one of the first few invisible enabled transitions; None if there is none."""
        best = None
        for t in [t for t in en if not self.visible[t]][:TRIES]:
            stub = self.lists.stubborn(m, t)
            if len(stub) < len(en) and not any(self.visible[u] for u in stub) \
                    and (best is None or len(stub) < len(best)):
                best = stub
                if len(stub) == 1:
                    break
        return best

    def successors(self, s: State, active: Callable[[State], bool]) -> list[tuple[int, State]]:
        """``(transition, state)`` successors of ``s``; reduced when allowed and no
        reduced successor is ``active`` (on the search's stack)."""
        m, q = s
        en = self.lists.enabled_all(m)
        if not en:
            return self.pairs(q, [(STAY, m)])
        if self.reduce and len(en) > 1:
            stub = self._stubborn(m, en)
            if stub is not None:
                out = self.pairs(q, self.fire(m, stub))
                if not any(active(x) for _, x in out):
                    return out
        return self.pairs(q, self.fire(m, en))


def check_ltl_onthefly(net: Net, f: PathQ, m0: Any = None, *, reduce: bool = True,
                       deadline: float | None = None, max_states: int | None = None,
                       max_memory: int | None = None) -> OnTheFly:
    """``A phi`` / ``E phi`` at ``m0`` (default: the initial marking) by the on-the-fly product
    search (stubborn sets with ``reduce`` when ``phi`` has no ``X``); BudgetExceeded
    past ``deadline`` (a :func:`time.perf_counter` value), ``max_states`` product states
    or about ``max_memory`` bytes."""
    atoms: list[Any] = []
    try:
        aut = translate(nnf(f.arg, atoms, negate=f.q == "A"))
    except ValueError as exc:  # the tableau passed its size guard
        raise BudgetExceeded(f"no answer: {exc}") from None
    start = tuple(int(x) for x in (net.initial if m0 is None else m0))
    prod = _Product(net, aut, atoms, reduce and not uses_next(f.arg), start)
    if max_memory is not None:  # a state: its key, its number, a stack slot, its bits
        cap = max_memory // (entry_bytes(net.n_places) + 120)
        max_states = cap if max_states is None else min(max_states, cap)
    found = _Search(prod, deadline, max_states).run()
    if found is None:
        return OnTheFly(f.q == "A", [], [], [], [], found_states(prod))
    return OnTheFly(f.q == "E", *found, found_states(prod))


def found_states(prod: _Product) -> int:
    return len(prod.bits)


DEAD = -1


class _Search:
    """Couvreur's algorithm, iterative: ``num`` the depth-first numbers (:data:`DEAD`
    once a component is closed), ``roots`` the open components' (number, acceptance
    bits), ``live`` the states of the open components in visiting order, ``call`` the
    depth-first path (state, transition into it, successors, next index)."""

    def __init__(self, prod: _Product, deadline: float | None, max_states: int | None):
        self.prod, self.deadline, self.max_states = prod, deadline, max_states
        self.num: dict[State, int] = {}
        self.roots: list[list[int]] = []
        self.live: list[State] = []
        self.call: list[list[Any]] = []

    def active(self, s: State) -> bool:
        return self.num.get(s, DEAD) != DEAD

    def check(self, n: int) -> None:
        """BudgetExceeded past the deadline or the state cap (``n`` states so far)."""
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise BudgetExceeded("no answer: the timeout ran out in the LTL search")
        if self.max_states is not None and n > self.max_states:
            raise BudgetExceeded(f"no answer: the LTL search passed {self.max_states:,} "
                                 f"product states")

    def push(self, s: State, via: int) -> None:
        n = len(self.num)
        self.check(n)
        self.num[s] = n
        self.live.append(s)
        self.roots.append([n, self.prod.acc[s[1]]])
        self.call.append([s, via, self.prod.successors(s, self.active), 0])

    def run(self) -> tuple[list[Marking], list[int], list[Marking], list[int]] | None:
        """The lasso of the first accepting component found, or None."""
        for s0 in self.prod.initial():
            if s0 in self.num:
                continue
            self.push(s0, STAY)
            while self.call:
                top = self.call[-1]
                s, _, succ, i = top
                if i == len(succ):
                    self._close(s)
                    continue
                top[3] = i + 1
                t, x = succ[i]
                k = self.num.get(x)
                if k is None:
                    self.push(x, t)
                elif k != DEAD and self._merge(k):
                    return self._lasso(t, x)
        return None

    def _close(self, s: State) -> None:
        """``s``'s successors are done: pop it, closing its component when it is a root."""
        self.call.pop()
        n = self.num[s]
        if self.roots[-1][0] == n:
            self.roots.pop()
            while True:
                x = self.live.pop()
                self.num[x] = DEAD
                if x == s:
                    break

    def _merge(self, k: int) -> bool:
        """A back edge to the open state numbered ``k``: merge the roots above it; True
        when the merged component meets every acceptance set."""
        acc = 0
        while self.roots[-1][0] > k:
            acc |= self.roots.pop()[1]
        self.roots[-1][1] |= acc
        return self.roots[-1][1] == self.prod.full

    def _lasso(self, t: int, x: State) -> tuple[list[Marking], list[int],
                                                list[Marking], list[int]]:
        """The path into the accepting component, and a cycle in it through every
        acceptance set (breadth-first inside its states)."""
        root = self.roots[-1][0]
        path = [(e[0], e[1]) for e in self.call]
        at = next(i for i, (s, _) in enumerate(path) if self.num[s] == root)
        prefix = [s[0] for s, _ in path[:at]]
        prefix_tr = [via for _, via in path[1:at + 1]]
        members = {s for s in self.live if self.num[s] >= root}
        start = path[at][0]
        steps: list[tuple[int, State]] = []
        here = start
        for j in range(len(self.prod.aut.accepting)):
            part = self._bfs(here, members, lambda s, j=j: bool(self.prod.acc[s[1]] >> j & 1))
            steps += part
            here = part[-1][1] if part else here
        steps += self._bfs(here, members, lambda s: s == start, at_least_one=True)
        cycle, cycle_tr, cur = [], [], start
        for tr, nxt in steps:
            cycle.append(cur[0])
            cycle_tr.append(tr)
            cur = nxt
        return prefix, prefix_tr, cycle, cycle_tr

    def _bfs(self, src: State, members: set[State], goal: Callable[[State], bool],
             at_least_one: bool = False) -> list[tuple[int, State]]:
        """A shortest path of (transition, state) steps from ``src`` to a ``goal`` state
        inside ``members`` (of no step when ``src`` is one, unless ``at_least_one``)."""
        if goal(src) and not at_least_one:
            return []
        parent: dict[State, tuple[State, int] | None] = {src: None}
        queue = deque([src])
        while queue:
            s = queue.popleft()
            self.check(0)
            for t, x in self.prod.successors(s, lambda _: True):
                if x not in members:
                    continue
                if goal(x):
                    out = [(t, x)]
                    while parent[s] is not None:
                        prev, tr = parent[s]  # type: ignore[misc]
                        out.append((tr, s))
                        s = prev
                    return out[::-1]
                if x not in parent:
                    parent[x] = (s, t)
                    queue.append(x)
        raise RuntimeError("no cycle inside a component the search closed as accepting")


# ----- CTL by local search ------------------------------------------------------------------
class LocalCTL:
    """CTL at single markings by searches from the firing rule (Vergauwen and Lewi's
    local model checking, plainly): ``E [a U b]`` a depth-first search through ``a``
    markings that stops at the first ``b`` one, ``EG a`` one that stops at the first
    cycle or deadlock of ``a`` markings, the universal operators their duals (as in
    :mod:`~.ctl`, with the same deadlock convention). A search that finds its goal
    proves the markings on its path; one that ends without proves every marking it
    visited false; both are remembered per (subformula, marking). So ``EF`` witnesses,
    ``AG`` counterexamples and their nestings are found after the markings that lead
    to them, on nets whose state space is too large to build; a formula that needs the
    whole space gets it explored (BudgetExceeded past ``deadline`` or ``max_states``)."""

    def __init__(self, net: Net, deadline: float | None = None,
                 max_states: int | None = None):
        self.net, self.deadline, self.max_states = net, deadline, max_states
        self.lists = NetLists(net)
        self.succ: dict[Marking, list[Marking]] = {}
        self.memo: dict[tuple[Any, Marking], bool] = {}
        self.atoms: dict[Any, Callable[[Marking], bool]] = {}

    def successors(self, m: Marking) -> list[Marking]:
        """``m``'s successor markings (cached); every call looks at the clock, as the
        searches over cached markings call it too."""
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise BudgetExceeded("no answer: the timeout ran out in the CTL search")
        out = self.succ.get(m)
        if out is None:
            if self.max_states is not None and len(self.succ) > self.max_states:
                raise BudgetExceeded(f"no answer: the CTL search passed "
                                     f"{self.max_states:,} markings")
            lists = self.lists
            moves = set()
            for t in lists.enabled_all(m):
                x = list(m)
                for p, c in lists.delta[t]:
                    x[p] += c
                moves.add(tuple(x))
            out = self.succ[m] = sorted(moves)
        return out

    def holds(self, f: Any, m: Marking) -> bool:
        """Whether the CTL formula ``f`` holds at ``m``."""
        if isinstance(f, Not):
            return not self.holds(f.arg, m)
        if isinstance(f, And):
            return all(self.holds(a, m) for a in f.args)
        if isinstance(f, Or):
            return any(self.holds(a, m) for a in f.args)
        if not isinstance(f, PathQ):
            g = self.atoms.get(f)
            if g is None:
                g = self.atoms[f] = compile_state(self.net, self.lists, f)
            return g(m)
        key = (f, m)
        v = self.memo.get(key)
        if v is None:
            v = self._path(f.q, f.arg, m)
            self.memo[key] = v
        return v

    def _path(self, q: str, t: Temporal, m: Marking) -> bool:
        a = t.args
        if t.op == "X":
            nxt = self.successors(m)
            if q == "E":
                return any(self.holds(a[0], x) for x in nxt)
            return all(self.holds(a[0], x) for x in nxt)
        if q == "E":
            if t.op == "F":
                return self._eu(None, a[0], m)
            if t.op == "G":
                return self._eg(a[0], m, negate=False)
            if t.op == "U":
                return self._eu(a[0], a[1], m)
            return not self._au(Not(a[0]), Not(a[1]), m)  # E [a R b] = !A [!a U !b]
        if t.op == "F":
            return not self._eg(a[0], m, negate=True)
        if t.op == "G":
            return not self._eu(None, Not(a[0]), m)
        if t.op == "U":
            return self._au(a[0], a[1], m)
        return not self._eu(Not(a[0]), Not(a[1]), m)  # A [a R b] = !E [!a U !b]

    def _au(self, a: Any, b: Any, m: Marking) -> bool:
        """``A [a U b] = !(E [!b U (!a & !b)] | EG !b)``."""
        nb = Not(b)
        return not (self._eu(nb, And((Not(a), nb)), m) or self._eg(b, m, negate=True))

    def _eu(self, a: Any | None, b: Any, m: Marking) -> bool:
        """``E [a U b]`` (``a`` None: true) by a depth-first search from ``m``."""
        tag = ("EU", a, b)
        seen = {m}
        stack = [m]
        while stack:
            x = stack.pop()
            known = self.memo.get((tag, x))
            if known is False:
                continue
            if known or self.holds(b, x):
                self.memo[(tag, m)] = True
                return True
            if a is not None and not self.holds(a, x):
                continue
            for y in self.successors(x):
                if y not in seen:
                    seen.add(y)
                    stack.append(y)
        for x in seen:  # the search ended: no b through a from any of them
            self.memo[(tag, x)] = False
        return False

    def _eg(self, a: Any, m: Marking, negate: bool) -> bool:
        """``EG a`` (``EG !a`` when ``negate``): a maximal path of such markings from
        ``m`` (a cycle, or one that ends in a deadlock), by a depth-first search that
        stops at the first back edge."""
        tag = ("EG", a, negate)

        def ok(x: Marking) -> bool:
            return self.holds(a, x) != negate

        if not ok(m):
            return False
        colour = {m: 1}  # 1 on the stack, 2 done
        stack = [(m, iter(self.successors(m)))]
        if not self.successors(m):
            return True
        while stack:
            x, it = stack[-1]
            y = next(it, None)
            if y is None:
                colour[x] = 2
                stack.pop()
                continue
            c = colour.get(y)
            if c == 1 or self.memo.get((tag, y)):
                return True
            if c == 2 or self.memo.get((tag, y)) is False or not ok(y):
                continue
            nxt = self.successors(y)
            if not nxt:
                return True
            colour[y] = 1
            stack.append((y, iter(nxt)))
        for x in colour:
            self.memo[(tag, x)] = False
        return False


def check_ctl_onthefly(net: Net, f: Any, *, deadline: float | None = None,
                       max_states: int | None = None) -> bool:
    """Whether the CTL formula ``f`` holds at the initial marking of ``net``, by
    :class:`LocalCTL` (BudgetExceeded past the budgets)."""
    m0 = tuple(int(x) for x in net.initial)
    return LocalCTL(net, deadline, max_states).holds(f, m0)
