"""Plain reference checkers for the temporal logics, written for clarity, not speed.

CTL: the textbook set fixpoints over a successor map (Python sets, one state at a time),
with the contest's deadlock convention written out directly (EX needs a successor, AX is
vacuous at a deadlock, the path operators range over maximal paths). LTL: every lasso
(a path, then a cycle back into it) of bounded length, each judged by the direct
recursive semantics on its ultimately periodic word, a deadlock repeating forever.
LTLf: the direct recursive definition on a finite trace. Random formulas for all three.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from hypothesis import strategies as st

from petrictl.analysis.formula import (
    And,
    Cmp,
    Const,
    Deadlock,
    Fireable,
    Not,
    Or,
    PathQ,
    Sum,
    Temporal,
)


# ----- random formulas ----------------------------------------------------------------------
def atoms(n_places: int, n_transitions: int) -> st.SearchStrategy:
    """Cardinality, fireability and deadlock atoms of a net of that size."""
    return st.one_of(
        st.builds(lambda p, k: Cmp(Sum(((1, p),)), ">=", Sum((), k)),
                  st.integers(0, n_places - 1), st.integers(0, 2)),
        st.builds(lambda p, q: Cmp(Sum(((1, p),)), "<=", Sum(((1, q),))),
                  st.integers(0, n_places - 1), st.integers(0, n_places - 1)),
        st.builds(lambda t: Fireable((t,)), st.integers(0, n_transitions - 1)),
        st.just(Deadlock()), st.just(Const(True)))


def _bool(inner: st.SearchStrategy) -> st.SearchStrategy:
    return st.one_of(st.builds(Not, inner),
                     st.builds(lambda a, b: And((a, b)), inner, inner),
                     st.builds(lambda a, b: Or((a, b)), inner, inner))


def ctl_formulas(base: st.SearchStrategy) -> st.SearchStrategy:
    """Random CTL: every X F G U R right under A or E."""
    def grow(inner: st.SearchStrategy) -> st.SearchStrategy:
        unary = st.builds(lambda q, op, a: PathQ(q, Temporal(op, (a,))),
                          st.sampled_from("AE"), st.sampled_from("XFG"), inner)
        binary = st.builds(lambda q, op, a, b: PathQ(q, Temporal(op, (a, b))),
                           st.sampled_from("AE"), st.sampled_from("UR"), inner, inner)
        return st.one_of(unary, binary, _bool(inner))
    return st.recursive(base, grow, max_leaves=5)


def path_formulas(base: st.SearchStrategy) -> st.SearchStrategy:
    """Random quantifier-free path formulas (LTL)."""
    def grow(inner: st.SearchStrategy) -> st.SearchStrategy:
        return st.one_of(st.builds(lambda op, a: Temporal(op, (a,)), st.sampled_from("XFG"),
                                   inner),
                         st.builds(lambda op, a, b: Temporal(op, (a, b)),
                                   st.sampled_from("UR"), inner, inner),
                         _bool(inner))
    return st.recursive(base, grow, max_leaves=5)


# ----- CTL by set fixpoints -----------------------------------------------------------------
class PlainCTL:
    """CTL over ``succ`` (state -> successor list) with ``atom(f, s)`` for atoms."""

    def __init__(self, succ: list[list[int]], atom: Callable[[Any, int], bool]):
        self.succ, self.atom, self.all = succ, atom, set(range(len(succ)))

    def sat(self, f: Any) -> set[int]:
        if isinstance(f, Not):
            return self.all - self.sat(f.arg)
        if isinstance(f, And):
            out = set(self.all)
            for a in f.args:
                out &= self.sat(a)
            return out
        if isinstance(f, Or):
            out = set()
            for a in f.args:
                out |= self.sat(a)
            return out
        if isinstance(f, PathQ):
            t = f.arg
            args = [self.sat(a) for a in t.args]
            return getattr(self, f.q + t.op)(*args)
        return {s for s in self.all if self.atom(f, s)}

    def _lfp(self, step: Callable[[set[int]], set[int]]) -> set[int]:
        z: set[int] = set()
        while (nxt := step(z)) != z:
            z = nxt
        return z

    def _gfp(self, step: Callable[[set[int]], set[int]]) -> set[int]:
        z = set(self.all)
        while (nxt := step(z)) != z:
            z = nxt
        return z

    def EX(self, a: set[int]) -> set[int]:
        return {s for s in self.all if any(t in a for t in self.succ[s])}

    def AX(self, a: set[int]) -> set[int]:
        return {s for s in self.all if all(t in a for t in self.succ[s])}

    def EU(self, a: set[int], b: set[int]) -> set[int]:
        return self._lfp(lambda z: b | {s for s in a if any(t in z for t in self.succ[s])})

    def AU(self, a: set[int], b: set[int]) -> set[int]:
        return self._lfp(lambda z: b | {s for s in a if self.succ[s]
                                        and all(t in z for t in self.succ[s])})

    def EF(self, a: set[int]) -> set[int]:
        return self.EU(self.all, a)

    def AF(self, a: set[int]) -> set[int]:
        return self.AU(self.all, a)

    def EG(self, a: set[int]) -> set[int]:
        return self._gfp(lambda z: {s for s in a & z if not self.succ[s]
                                    or any(t in z for t in self.succ[s])})

    def AG(self, a: set[int]) -> set[int]:
        return self._gfp(lambda z: {s for s in a & z if all(t in z for t in self.succ[s])})

    def ER(self, a: set[int], b: set[int]) -> set[int]:
        return self._gfp(lambda z: {s for s in b & z if s in a or not self.succ[s]
                                    or any(t in z for t in self.succ[s])})

    def AR(self, a: set[int], b: set[int]) -> set[int]:
        return self._gfp(lambda z: {s for s in b & z if s in a
                                    or all(t in z for t in self.succ[s])})


# ----- LTL on lassos ------------------------------------------------------------------------
def holds_on_lasso(f: Any, word: list[int], loop: int, atom: Callable[[Any, int], bool]
                   ) -> bool:
    """Whether path formula ``f`` holds at position 0 of the infinite word ``word[:loop]
    (word[loop:])^omega`` of states (``atom(g, state)`` for atoms)."""
    n = len(word)

    def nxt(i: int) -> int:
        return i + 1 if i + 1 < n else loop

    def ev(g: Any) -> list[bool]:
        if isinstance(g, Not):
            return [not x for x in ev(g.arg)]
        if isinstance(g, And | Or):
            parts = [ev(a) for a in g.args]
            red = all if isinstance(g, And) else any
            return [red(p[i] for p in parts) for i in range(n)]
        if isinstance(g, Temporal):
            a = [ev(x) for x in g.args]
            if g.op == "X":
                return [a[0][nxt(i)] for i in range(n)]
            if g.op in ("F", "U"):
                left = a[0] if g.op == "U" else [True] * n
                right = a[-1]
                z = [False] * n
                for _ in range(n + 1):
                    z = [right[i] or (left[i] and z[nxt(i)]) for i in range(n)]
                return z
            left = a[0] if g.op == "R" else [False] * n
            right = a[-1]
            z = [True] * n
            for _ in range(n + 1):
                z = [right[i] and (left[i] or z[nxt(i)]) for i in range(n)]
            return z
        return [atom(g, s) for s in word]

    return ev(f)[0]


def lassos(succ: list[list[int]], start: int, max_len: int):
    """Every lasso ``(word, loop)`` from ``start`` with at most ``max_len`` states, where
    a deadlock repeats itself."""
    stack = [[start]]
    while stack:
        path = stack.pop()
        last = path[-1]
        nexts = succ[last] or [last]
        for t in nexts:
            for j, s in enumerate(path):
                if s == t:
                    yield path, j
        if len(path) < max_len:
            stack.extend([*path, t] for t in nexts)


# ----- LTLf on finite traces ----------------------------------------------------------------
def holds_finite(f: Any, trace: list[Any], i: int, atom: Callable[[Any, Any], bool]) -> bool:
    """The finite-trace semantics (LTLf) at position ``i``: ``X`` is a strong next (false
    at the last position), ``F``/``U`` need their goal within the trace, ``G``/``R`` only
    speak of the positions that exist."""
    n = len(trace)
    if isinstance(f, Not):
        return not holds_finite(f.arg, trace, i, atom)
    if isinstance(f, And):
        return all(holds_finite(a, trace, i, atom) for a in f.args)
    if isinstance(f, Or):
        return any(holds_finite(a, trace, i, atom) for a in f.args)
    if isinstance(f, Temporal):
        a = f.args
        if f.op == "X":
            return i + 1 < n and holds_finite(a[0], trace, i + 1, atom)
        if f.op == "F":
            return any(holds_finite(a[0], trace, j, atom) for j in range(i, n))
        if f.op == "G":
            return all(holds_finite(a[0], trace, j, atom) for j in range(i, n))
        if f.op == "U":
            return any(holds_finite(a[1], trace, j, atom)
                       and all(holds_finite(a[0], trace, k, atom) for k in range(i, j))
                       for j in range(i, n))
        return all(holds_finite(a[1], trace, j, atom)
                   or any(holds_finite(a[0], trace, k, atom) for k in range(i, j))
                   for j in range(i, n))
    return atom(f, trace[i])


def atom_value(net: Any, f: Any, marking: np.ndarray) -> bool:
    """An atom at one marking, the slow way."""
    enabled = [t for t in range(net.n_transitions) if np.all(net.pre[t] <= marking)]
    if isinstance(f, Const):
        return f.value
    if isinstance(f, Not):
        return not atom_value(net, f.arg, marking)
    if isinstance(f, And | Or):
        red = all if isinstance(f, And) else any
        return red(atom_value(net, a, marking) for a in f.args)
    if isinstance(f, Deadlock):
        return not enabled
    if isinstance(f, Fireable):
        return any(t in enabled for t in f.transitions)
    assert isinstance(f, Cmp)

    def val(s: Sum) -> int:
        return s.const + sum(c * int(marking[p]) for c, p in s.terms)

    a, b = val(f.left), val(f.right)
    return {">=": a >= b, "<=": a <= b}[f.op]


def complete_space(net: Any) -> Any:
    """The net's complete state space when it is bounded, small and has an edge (else
    None): the graph the random formulas' answers are compared on."""
    from petrictl.analysis.statespace import Unbounded, explore

    try:
        ss = explore(net, max_states=400)
    except Unbounded:
        return None
    return ss if ss.complete and ss.n_edges() else None
