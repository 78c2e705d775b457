"""A structural pre-check for reachability queries: the state equation.

Every reachable marking ``m`` satisfies ``m = m0 + C^T x`` for some firing-count vector
``x >= 0`` (Murata 1989, section VII). If no ``m >= 0`` of that form satisfies ``phi``,
no reachable marking does: ``EF phi`` is false and ``AG !phi`` true, settled by linear
programs without exploring. ``phi`` is turned into a disjunction of conjunctions of
linear constraints ``a·m <= b`` (integer markings, so ``<`` is ``<= b - 1``); one LP
(feasibility) per conjunction. The check is one-sided: a feasible LP proves nothing.
Negated fireability is a disjunction over the preset (some input place short of tokens);
``deadlock`` is too large a disjunction and is skipped.

With ``integral``, a conjunction the LP cannot rule out is tried once more with integer
firing counts (a mixed-integer program, HiGHS branch and bound, within the deadline): the
integer state equation is still a relaxation of reachability, only a tighter one.
:func:`lp_max` bounds a weighted token sum over the same relaxation (UpperBounds, OneSafe,
StableMarking); its bound is floored with a small tolerance and given only when the solver
proved it (optimal LP, or the MILP's dual bound).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from petrictl.analysis.formula import And, Cmp, Const, Fireable, Not, Or, Sum
from petrictl.net import Net

__all__ = ["MAX_CONJUNCTS", "lp_max", "never_deadlocks", "never_satisfied"]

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
    if isinstance(f, Fireable):  # negated: every transition has a short input place
        parts = []
        for t in f.transitions:
            cols, wts = net.pre_arcs.row(t)
            parts.append([[({int(p): 1}, int(w) - 1)] for p, w in zip(cols, wts, strict=True)])
        return _product(parts)
    raise _TooBig  # deadlock: not linear here


def _left(deadline: float | None) -> float | None:
    return None if deadline is None else deadline - time.perf_counter()


def _incidence(net: Net) -> Any:
    """``C^T`` as a float SciPy CSR matrix (P x T)."""
    return net.inc_arcs.scipy().T.tocsr().astype(float)


def never_satisfied(net: Net, phi: Any, m0: np.ndarray, *,
                    deadline: float | None = None, integral: bool = False,
                    ct: Any = None) -> bool:
    """True when the state equation proves that no reachable marking satisfies ``phi``;
    False when it cannot (feasible, not linear, too large, or past ``deadline``).
    ``integral`` retries a feasible conjunction with integer firing counts; ``ct`` is
    :func:`_incidence` of the net, when the caller has it already."""
    try:
        conj = _dnf(net, phi)
    except _TooBig:
        return False
    if not conj:
        return True
    if net.n_transitions == 0:
        return not any(_holds_at(rows, m0) for rows in conj)
    ct = _incidence(net) if ct is None else ct
    m0f = np.asarray(m0, dtype=float)
    return all(_conjunct_infeasible(net, rows, ct, m0f, deadline, integral) for rows in conj)


def _holds_at(rows: list[Row], m: np.ndarray) -> bool:
    return all(sum(c * int(m[p]) for p, c in coef.items()) <= b for coef, b in rows)


def _conjunct_infeasible(net: Net, rows: list[Row], ct: Any, m0f: np.ndarray,
                         deadline: float | None, integral: bool) -> bool:
    """True when the solver proves ``rows`` (and ``m >= 0``) infeasible over the state
    equation; anything else (feasible, a limit, solver trouble) is no proof."""
    from scipy.optimize import LinearConstraint, linprog, milp
    from scipy.sparse import csr_matrix, vstack

    left = _left(deadline)
    if left is not None and left <= 0:
        return False
    a = np.zeros((len(rows), net.n_places))
    b = np.zeros(len(rows))
    for i, (coef, bound) in enumerate(rows):
        for p, c in coef.items():
            a[i, p] += c
        b[i] = bound
    # a·(m0 + C^T x) <= b  and  -(m0 + C^T x) <= 0
    a_ub = vstack([csr_matrix(a) @ ct, -ct]).tocsr()
    b_ub = np.concatenate([b - a @ m0f, m0f])
    opts = {} if left is None else {"time_limit": max(0.05, left)}
    try:
        res = linprog(np.zeros(net.n_transitions), A_ub=a_ub, b_ub=b_ub, bounds=(0, None),
                      method="highs", options=opts)
        if res.status == 2:  # 2: infeasible
            return True
        left = _left(deadline)
        if not integral or res.status != 0 or (left is not None and left <= 0.05):
            return False
        res = milp(np.zeros(net.n_transitions),
                   constraints=LinearConstraint(a_ub, -np.inf, b_ub),
                   integrality=np.ones(net.n_transitions),
                   options={} if left is None else {"time_limit": left})
        return res.status == 2
    except (ValueError, RuntimeError, MemoryError):
        return False


#: Tolerance when flooring an LP optimum to an integer bound.
FLOOR_EPS = 1e-6


def lp_max(net: Net, coef: dict[int, int], m0: np.ndarray, *,
           deadline: float | None = None, integral: bool = False,
           ct: Any = None) -> int | None:
    """An upper bound on ``sum(coef[p] * m[p])`` over every reachable marking ``m``, from
    the state equation (with integer firing counts when ``integral``): the floor of the
    proven optimum. None when there is no proof (unbounded, a limit, solver trouble)."""
    from scipy.optimize import LinearConstraint, linprog, milp

    m0f = np.asarray(m0, dtype=float)
    c = np.zeros(net.n_places)
    for p, w in coef.items():
        c[p] += w
    base = float(c @ m0f)
    if net.n_transitions == 0:
        return round(base)
    ct = _incidence(net) if ct is None else ct
    obj = -(ct.T @ c)  # minimise -(c·C^T x)
    if not np.any(obj < 0):
        return round(base)  # no firing raises the sum
    left = _left(deadline)
    if left is not None and left <= 0:
        return None
    opts = {} if left is None else {"time_limit": max(0.05, left)}
    try:
        if integral:
            res = milp(obj, constraints=LinearConstraint(-ct, -np.inf, m0f),
                       integrality=np.ones(net.n_transitions), options=opts)
            best = getattr(res, "mip_dual_bound", None)
            if res.status not in (0, 1) or best is None or not np.isfinite(best):
                return None
            return int(np.floor(base - best + FLOOR_EPS))
        res = linprog(obj, A_ub=-ct, b_ub=m0f, bounds=(0, None), method="highs",
                      options=opts)
    except (ValueError, RuntimeError, MemoryError):
        return None
    if res.status != 0:
        return None
    return int(np.floor(base - res.fun + FLOOR_EPS))


def never_deadlocks(net: Net, m0: np.ndarray, bounds: np.ndarray, *,
                    deadline: float | None = None, ct: Any = None) -> bool:
    """True when no reachable marking is a deadlock, by the integer state equation.

    A deadlock leaves, for every transition ``t``, some input place ``p`` short of
    ``W(p, t)`` tokens. With ``U_p`` a proven upper bound of ``p`` (``bounds``, e.g. the
    LP bounds; ``-1`` for none), binary ``y[t, p]`` picks the short place:
    ``sum_p y[t, p] >= 1`` and ``m[p] + (U_p - W + 1) y[t, p] <= U_p``, so ``y = 1``
    forces ``m[p] <= W - 1`` and ``y = 0`` only restates ``m[p] <= U_p``, which every
    reachable marking satisfies. Infeasible (HiGHS, within the deadline): no deadlock.
    A transition with an empty preset is always enabled; a preset place without a bound
    makes the encoding unsound, so then there is no proof."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix, csr_matrix, hstack, vstack

    n_t, n_p = net.n_transitions, net.n_places
    pre = net.pre_arcs
    sizes = np.diff(pre.indptr)
    if n_t and np.any(sizes == 0):
        return True
    if n_t == 0 or np.any(bounds[pre.index] < 0):
        return False
    left = _left(deadline)
    if left is not None and left <= 0.05:
        return False
    ct = _incidence(net) if ct is None else ct
    m0f = np.asarray(m0, dtype=float)
    u = np.asarray(bounds, dtype=float)
    k = pre.nnz  # one y per preset arc, in the order of pre.index
    rows, cols, w = pre.rows(), pre.index, pre.weight.astype(float)
    # m[p] + (U_p - W + 1) y <= U_p, i.e. C^T[p] x + (U_p - W + 1) y <= U_p - m0[p]
    pick = csr_matrix((np.ones(k), (np.arange(k), cols)), shape=(k, n_p))
    a1 = hstack([pick @ ct, coo_matrix((u[cols] - w + 1, (np.arange(k), np.arange(k))),
                                       shape=(k, k))])
    b1 = u[cols] - m0f[cols]
    # -sum_p y[t, p] <= -1 per transition
    a2 = hstack([csr_matrix((n_t, n_t)), coo_matrix((-np.ones(k), (rows, np.arange(k))),
                                                    shape=(n_t, k))])
    b2 = -np.ones(n_t)
    # m >= 0: -C^T x <= m0
    a3 = hstack([-ct, csr_matrix((n_p, k))])
    a = vstack([a1, a2, a3]).tocsr()
    b = np.concatenate([b1, b2, m0f])
    lo = np.zeros(n_t + k)
    hi = np.concatenate([np.full(n_t, np.inf), np.ones(k)])
    try:
        res = milp(np.zeros(n_t + k), constraints=LinearConstraint(a, -np.inf, b),
                   integrality=np.ones(n_t + k), bounds=Bounds(lo, hi),
                   options={} if left is None else {"time_limit": left})
    except (ValueError, RuntimeError, MemoryError):
        return False
    return res.status == 2
