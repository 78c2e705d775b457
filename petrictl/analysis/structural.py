"""A structural pre-check for reachability queries: the state equation.

Every reachable marking ``m`` satisfies ``m = m0 + C^T x`` for some firing-count vector
``x >= 0`` (Murata 1989, section VII). If no ``m >= 0`` of that form satisfies ``phi``,
no reachable marking does: ``EF phi`` is false and ``AG !phi`` true, settled by linear
programs without exploring. ``phi`` is turned into a disjunction of conjunctions of
linear constraints ``a·m <= b`` (integer markings, so ``<`` is ``<= b - 1``); one LP
(feasibility) per conjunction. The check is one-sided: a feasible LP proves nothing.
Formulas with ``deadlock`` or negated fireability are not linear here and are skipped.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from petrictl.analysis.formula import And, Cmp, Const, Fireable, Not, Or, Sum
from petrictl.net import Net

__all__ = ["MAX_CONJUNCTS", "never_satisfied"]

#: Largest disjunctive normal form tried (it can grow exponentially with negations).
MAX_CONJUNCTS = 64

Row = tuple[dict[int, int], int]  # sum(coeff * m[p]) <= bound


class _TooBig(Exception):
    pass


def _diff(left: Sum, right: Sum) -> tuple[dict[int, int], int]:
    """``left - right`` as ``(coefficients, constant)``."""
    coef: dict[int, int] = {}
    for c, p in left.terms:
        coef[p] = coef.get(p, 0) + c
    for c, p in right.terms:
        coef[p] = coef.get(p, 0) - c
    return coef, left.const - right.const


def _neg(coef: dict[int, int]) -> dict[int, int]:
    return {p: -c for p, c in coef.items()}


def _cmp(f: Cmp, negate: bool) -> list[list[Row]]:
    """``l op r`` (or its negation) as DNF rows ``a·m <= b``, with ``d = l - r``."""
    coef, k = _diff(f.left, f.right)
    op = f.op
    if negate:
        op = {"<=": ">", "<": ">=", ">=": "<", ">": "<=", "=": "!=", "==": "!=",
              "!=": "=="}[op]
    le = (coef, -k)            # d <= 0
    lt = (coef, -k - 1)        # d < 0
    ge = (_neg(coef), k)       # d >= 0
    gt = (_neg(coef), k - 1)   # d > 0
    return {"<=": [[le]], "<": [[lt]], ">=": [[ge]], ">": [[gt]], "=": [[le, ge]],
            "==": [[le, ge]], "!=": [[lt], [gt]]}[op]


def _product(parts: list[list[list[Row]]]) -> list[list[Row]]:
    out: list[list[Row]] = [[]]
    for p in parts:
        out = [a + b for a in out for b in p]
        if len(out) > MAX_CONJUNCTS:
            raise _TooBig
    return out


def _dnf(net: Net, f: Any, negate: bool = False) -> list[list[Row]]:
    if isinstance(f, Const):
        return [[]] if f.value != negate else []
    if isinstance(f, Cmp):
        return _cmp(f, negate)
    if isinstance(f, Not):
        return _dnf(net, f.arg, not negate)
    if isinstance(f, And | Or):
        parts = [_dnf(net, a, negate) for a in f.args]
        if isinstance(f, And) != negate:
            return _product(parts)
        out = [c for p in parts for c in p]
        if len(out) > MAX_CONJUNCTS:
            raise _TooBig
        return out
    if isinstance(f, Fireable) and not negate:
        out = []
        for t in f.transitions:
            cols, wts = net.pre_arcs.row(t)
            out.append([({int(p): -1}, -int(w)) for p, w in zip(cols, wts, strict=True)])
        return out
    raise _TooBig  # deadlock, negated fireability: not linear here


def never_satisfied(net: Net, phi: Any, m0: np.ndarray, *,
                    deadline: float | None = None) -> bool:
    """True when the state equation proves that no reachable marking satisfies ``phi``;
    False when it cannot (feasible, not linear, too large, or past ``deadline``)."""
    try:
        conj = _dnf(net, phi)
    except _TooBig:
        return False
    if not conj:
        return True
    from scipy.optimize import linprog

    ct = net.inc_arcs.scipy().T.tocsr().astype(float)  # (P, T)
    m0f = np.asarray(m0, dtype=float)
    for rows in conj:
        left = None if deadline is None else deadline - time.perf_counter()
        if left is not None and left <= 0:
            return False
        a = np.zeros((len(rows), net.n_places))
        b = np.zeros(len(rows))
        for i, (coef, bound) in enumerate(rows):
            for p, c in coef.items():
                a[i, p] = c
            b[i] = bound
        from scipy.sparse import csr_matrix, vstack

        # a·(m0 + C^T x) <= b  and  -(m0 + C^T x) <= 0
        a_ub = vstack([csr_matrix(a) @ ct, -ct]).tocsr()
        b_ub = np.concatenate([b - a @ m0f, m0f])
        opts = {} if left is None else {"time_limit": max(0.05, left)}
        res = linprog(np.zeros(net.n_transitions), A_ub=a_ub, b_ub=b_ub, bounds=(0, None),
                      method="highs", options=opts)
        if res.status != 2:  # 2: infeasible; anything else (feasible, limit): no proof
            return False
    return True
