"""Simplifying CTL and LTL formulas before they are checked: constant atoms from place
bounds, then the laws of the temporal operators.

The contest's formulas compare token counts with small constants and test transitions
that may never be enabled. On a net declared one-safe (the contest's NUPN block, in
about half its models) or whose places the place semiflows bound (each place ``p`` of
a semiflow ``y`` holds at most ``y.m0 / y_p`` tokens), many of those atoms are
the same in every reachable marking: ``3 <= p`` on a one-safe place is false,
``p <= 5`` true, ``is-fireable(t)`` false when ``t`` needs more tokens than a place of
its preset can hold. :func:`constant_atoms` replaces them by constants (every marking
a formula is evaluated at is reachable, so the replacement keeps its answer), and
:func:`simplify` then folds the constants and the repetitions through the operators:

- booleans: ``!true = false``, ``a & false = false``, ``a | true = true``, ``!!a = a``;
- every path operator over a constant, under the contest's maximal paths (a deadlock
  repeats forever in LTL; docs/query.md, "Semantics"): ``F c = G c = c`` (so ``EF``,
  ``AF``, ``EG``, ``AG`` of a constant is it), ``a U true = true``, ``a U false =
  false``, ``false U b = b``, ``true U b = F b``, ``a R b = !(!a U !b)`` likewise; in
  LTL ``X c = c``, in CTL ``EX false = false`` and ``AX true = true`` (``EX true`` is
  "not a deadlock" and stays);
- idempotence: ``F F a = F a``, ``G G a = G a`` (and ``EF EF``, ``AF AF``, ``EG EG``,
  ``AG AG``);
- a path quantifier over a state formula is that formula.

A formula that becomes a state formula is decided at the initial marking; one that
becomes ``EF``/``AG`` of a state formula goes to the reachability techniques (walks,
the state equation), which answer far larger nets than the CTL and LTL searches do.
``tests/analysis/test_simplify.py`` checks on random nets and formulas that the
simplified formula's answer is the original's.
"""

from __future__ import annotations

import re
import time
from typing import Any

import numpy as np

from petrictl.analysis.formula import (
    And,
    Cmp,
    Const,
    Fireable,
    Not,
    Or,
    PathQ,
    Query,
    Temporal,
    classify,
    evaluate,
    is_state,
    nodes,
)
from petrictl.analysis.onthefly import uses_next
from petrictl.net import Net

__all__ = ["cheap_bounds", "constant_atoms", "declared_safe", "lp_atoms", "never_enabled",
           "simplified_query", "simplify"]

TRUE, FALSE = Const(True), Const(False)


_NUPN = re.compile(r'<toolspecific\s[^>]*tool="nupn".*?<structure\s[^>]*safe="true"', re.S)


def declared_safe(net: Net) -> bool:
    """The net's PNML declares it one-safe in the contest's NUPN block
    (``<toolspecific tool="nupn">`` with ``<structure safe="true">``; the contest
    certifies it, and a tool that uses it says ``USE_NUPN``). A net a reduction built
    has no such block."""
    return any(_NUPN.search(t) for t in net.toolspecific)


def cheap_bounds(net: Net, *, deadline: float | None = None) -> np.ndarray:
    """Every place's upper bound: 1 when the net is :func:`declared_safe`, else from the
    place semiflows (to ``deadline``, a :func:`time.perf_counter` value) and token
    conservation, ``-1`` where neither gives one: no linear program per place (each
    costs tens of milliseconds), so it costs little beside the checks it saves."""
    from petrictl.analysis.statespace import _conservative_bounds
    from petrictl.analysis.symbolic import semiflow_bounds, semiflows

    if declared_safe(net):
        return np.ones(net.n_places, dtype=np.int64)
    m0 = np.asarray(net.initial, dtype=np.int64)
    out = semiflow_bounds(semiflows(net, deadline=deadline), m0)
    cons = _conservative_bounds(net, m0, np.ones(net.n_transitions, dtype=bool))
    if cons is not None:
        out = np.where(out >= 0, np.minimum(out, cons), cons)
    return out


def _range(terms: dict[int, int], const: int, hi: np.ndarray) -> tuple[float, float]:
    """The least and most ``const + sum(k * m[p])`` over markings ``0 <= m <= hi``
    (``hi[p] < 0``: no bound, an infinite side)."""
    lo = up = float(const)
    for p, k in terms.items():
        top = float("inf") if hi[p] < 0 else float(hi[p])
        if k > 0:
            up += k * top
        elif k < 0:
            lo += k * top
    return lo, up


def _cmp_value(f: Cmp, hi: np.ndarray) -> bool | None:
    """The atom's value in every marking within the bounds ``hi``, None when it varies."""
    terms: dict[int, int] = {}
    for k, p in f.left.terms:
        terms[p] = terms.get(p, 0) + k
    for k, p in f.right.terms:
        terms[p] = terms.get(p, 0) - k
    lo, up = _range({p: k for p, k in terms.items() if k}, f.left.const - f.right.const, hi)
    # the difference left - right lies in [lo, up]
    if f.op == "<=":
        return True if up <= 0 else False if lo > 0 else None
    if f.op == "<":
        return True if up < 0 else False if lo >= 0 else None
    if f.op == ">=":
        return True if lo >= 0 else False if up < 0 else None
    if f.op == ">":
        return True if lo > 0 else False if up <= 0 else None
    if f.op in ("=", "=="):
        return True if lo == up == 0 else False if lo > 0 or up < 0 else None
    if f.op == "!=":
        return False if lo == up == 0 else True if lo > 0 or up < 0 else None
    return None


def never_enabled(net: Net, hi: np.ndarray) -> np.ndarray:
    """Per transition: it needs more tokens in some place of its preset than the bounds
    ``hi`` let the place hold (from the sparse arcs: the contest's nets are large)."""
    arcs = net.pre_arcs
    rows = arcs.rows()
    over = (hi[arcs.index] >= 0) & (arcs.weight > hi[arcs.index])
    out = np.zeros(net.n_transitions, dtype=bool)
    out[rows[over]] = True
    return out


def constant_atoms(net: Net, f: Any, hi: np.ndarray, dead: np.ndarray | None = None,
                   known: dict[Any, bool] | None = None) -> Any:
    """``f`` with every atom that the place bounds ``hi`` or ``known`` (atoms whose
    value :func:`lp_atoms` proved) decide replaced by a constant (and the transitions
    ``dead`` (:func:`never_enabled`) dropped from ``is-fireable``)."""
    if dead is None:
        dead = never_enabled(net, hi)
    if known and f in known:
        return Const(known[f])
    if isinstance(f, Cmp):
        v = _cmp_value(f, hi)
        return f if v is None else Const(v)
    if isinstance(f, Fireable):
        ts = tuple(t for t in f.transitions if not dead[t])
        return FALSE if not ts else f if len(ts) == len(f.transitions) else Fireable(ts)
    if isinstance(f, Not):
        return Not(constant_atoms(net, f.arg, hi, dead, known))
    if isinstance(f, And | Or):
        return type(f)(tuple(constant_atoms(net, a, hi, dead, known) for a in f.args))
    if isinstance(f, PathQ):
        return PathQ(f.q, constant_atoms(net, f.arg, hi, dead, known))
    if isinstance(f, Temporal):
        return Temporal(f.op, tuple(constant_atoms(net, a, hi, dead, known)
                                    for a in f.args))
    return f


def lp_atoms(net: Net, formulas: list[Any], hi: np.ndarray, *,
             deadline: float | None = None) -> dict[Any, bool]:
    """The cardinality atoms of ``formulas`` that the bounds ``hi`` leave open and the
    state equation decides (:func:`~.structural.never_satisfied`: the atom, or its
    negation, holds in no reachable marking), the ones with a constant side first (the
    contest's ``3 <= p``), as many as fit before ``deadline``."""
    from petrictl.analysis.structural import never_satisfied

    atoms = list(dict.fromkeys(g for f in formulas for g in nodes(f)
                               if isinstance(g, Cmp) and _cmp_value(g, hi) is None))
    atoms.sort(key=lambda g: bool(g.left.terms) and bool(g.right.terms))
    out: dict[Any, bool] = {}
    ct = net.inc_arcs.scipy().T.tocsr().astype(float) if atoms else None
    m0 = np.asarray(net.initial)
    for g in atoms:
        for value, target in ((False, g), (True, Not(g))):
            if deadline is not None and time.perf_counter() >= deadline:
                return out
            if never_satisfied(net, target, m0, deadline=deadline, ct=ct):
                out[g] = value
                break
    return out


def simplify(f: Any, ltl: bool = False) -> Any:
    """``f`` with constants folded and repetitions removed (the laws in the module's
    docstring); ``ltl``: ``f`` is checked as LTL (its paths are infinite, a deadlock
    repeating, so ``X`` of a constant is it), else as CTL (``X`` keeps the deadlock's
    convention)."""
    if isinstance(f, Not):
        a = simplify(f.arg, ltl)
        if isinstance(a, Const):
            return Const(not a.value)
        return a.arg if isinstance(a, Not) else Not(a)
    if isinstance(f, And | Or):
        return _junction(f, ltl)
    if isinstance(f, PathQ):
        inner = simplify(f.arg, ltl)
        if is_state(inner):
            return inner
        return _quantified(f.q, inner) if isinstance(inner, Temporal) and not ltl \
            else PathQ(f.q, inner)
    if isinstance(f, Temporal):
        return _temporal(f.op, tuple(simplify(a, ltl) for a in f.args), ltl)
    return f


def _junction(f: And | Or, ltl: bool) -> Any:
    conj = isinstance(f, And)
    out: list[Any] = []
    for a in (simplify(a, ltl) for a in f.args):
        if isinstance(a, Const):
            if a.value != conj:  # false in a conjunction, true in a disjunction
                return a
            continue
        for b in (a.args if isinstance(a, type(f)) else (a,)):
            if b not in out:
                out.append(b)
    if not out:
        return Const(conj)
    return out[0] if len(out) == 1 else type(f)(tuple(out))


def _temporal(op: str, args: tuple[Any, ...], ltl: bool) -> Any:
    """A path operator of an LTL path formula (or, with ``ltl`` False, the operator
    right under a CTL quantifier, before :func:`_quantified` looks at it)."""
    if op in ("F", "G"):
        (a,) = args
        if isinstance(a, Const):
            return a
        if isinstance(a, Temporal) and a.op == op:
            return a
        return Temporal(op, args)
    if op == "X":
        return args[0] if ltl and isinstance(args[0], Const) else Temporal(op, args)
    a, b = args
    if op == "R":  # a R b = !(!a U !b)
        u = _temporal("U", (_neg(a), _neg(b)), ltl)
        if isinstance(u, Const):
            return Const(not u.value)
        if isinstance(u, Temporal) and u.op == "F":  # !F !b = G b
            return Temporal("G", (_neg(u.args[0]),))
        if not (isinstance(u, Temporal) and u.op == "U"):  # u was !b: the answer is b
            return _neg(u)
        return Temporal(op, args)
    if isinstance(b, Const):
        return b
    if isinstance(a, Const):
        return b if not a.value else _temporal("F", (b,), ltl)
    return Temporal(op, args)


def _neg(f: Any) -> Any:
    if isinstance(f, Const):
        return Const(not f.value)
    return f.arg if isinstance(f, Not) else Not(f)


def _quantified(q: str, t: Temporal) -> Any:
    """A CTL quantifier over the simplified operator ``t``: ``EX false``, ``AX true``
    are constants; ``EF EF``, ``AF AF``, ``EG EG``, ``AG AG`` one of them."""
    if t.op == "X":
        (a,) = t.args
        if isinstance(a, Const) and a.value == (q == "A"):
            return a
        return PathQ(q, t)
    if t.op in ("F", "G"):
        (a,) = t.args
        if isinstance(a, PathQ) and a.q == q and isinstance(a.arg, Temporal) \
                and a.arg.op == t.op:
            return a
    return PathQ(q, t)


def simplified_query(net: Net, q: Query, hi: np.ndarray,
                     known: dict[Any, bool] | None = None) -> Query | Const:
    """The CTL or LTL query ``q`` simplified with the place bounds ``hi``: a constant
    (its answer) when the formula becomes one (``known``: atoms :func:`lp_atoms`
    decided), else the query the simplified formula asks
    (:func:`~.formula.classify`: EF / AG forms go to the reachability techniques); a
    state formula is evaluated at the initial marking. An EF, AG or AG EF query (its
    ``state`` is the state formula under the quantifiers) has that formula simplified:
    a constant is its answer (``EF c = AG c = AG EF c = c``), anything else is asked
    under the same quantifiers (never evaluated at M0 alone); a bound is returned as it
    is."""
    if q.quantifier in ("EF", "AG", "AGEF"):
        g = simplify(constant_atoms(net, q.state, hi, known=known))
        return g if isinstance(g, Const) else Query(q.quantifier, g, q.text)
    if q.quantifier not in ("CTL", "LTL"):
        return q
    ltl = q.quantifier == "LTL"
    f = simplify(constant_atoms(net, q.state, hi, known=known), ltl=ltl)
    if isinstance(f, Const):
        return f
    if is_state(f):
        return Const(bool(evaluate(net, f, np.asarray(net.initial)[None, :])[0]))
    new = classify(f, q.text)
    if new is None:
        return q
    if new.quantifier == "LTL" and not ltl and uses_next(f.arg):
        # CTL's EX / AX at a deadlock differ from LTL's X (a deadlock repeating): the
        # formula stays a CTL one
        return Query("CTL", f, q.text)
    return new


