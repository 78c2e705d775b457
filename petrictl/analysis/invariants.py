"""Place and transition invariants (semiflows), computed exactly in integers.

A *place semiflow* is a vector ``y >= 0`` over the places with ``y . C(t) = 0`` for every
transition ``t`` (``C = post - pre``, shape ``|T| x |P|``): the weighted token sum
``y . M`` is the same in every reachable marking. A *transition semiflow* is ``x >= 0``
over the transitions with ``x . C = 0`` over the places: firing every transition ``x[t]``
times brings a marking back to itself.

Both are computed with the Farkas algorithm in the form of Martínez & Silva (1982) and
Colom & Silva (1991): start from ``[A | I]``, eliminate the columns of ``A`` one by one by
positive combinations of row pairs of opposite sign, and after every step keep only rows
of *minimal support* (a row whose support contains another row's support is not an
extremal ray of the cone and is dropped), each divided by the gcd of its entries. The
column to eliminate next is the one that makes the fewest new rows. The result is the
unique set of minimal-support semiflows, each canonical (entries coprime): the extremal
rays of the cone, from which every semiflow is a non-negative rational combination.
Intermediate rows are bounded (``max_rows``); beyond it :class:`BudgetExceeded` says so
rather than letting memory blow up.

For task nets, :func:`object_conservation` checks the law the whole design relies on: for
each object the places that hold one of its states form a place invariant with one token
at the initial marking ("each object holds exactly one token").

References
----------
J. Martínez, M. Silva, "A simple and fast algorithm to obtain all invariants of a
generalised Petri net", Application and Theory of Petri Nets, 1982.
J.M. Colom, M. Silva, "Convex geometry and semiflows in P/T nets", Advances in Petri Nets
1990, LNCS 483, 1991.
T. Murata, "Petri nets: properties, analysis and applications", Proc. IEEE 77(4), 1989.

Example
-------
>>> from petrictl.net import NetBuilder
>>> b = NetBuilder("cycle")
>>> b.add_place("a", tokens=1); b.add_place("b")
>>> b.add_transition("go"); b.add_transition("back")
>>> b.add_arc("a", "go"); b.add_arc("go", "b"); b.add_arc("b", "back"); b.add_arc("back", "a")
>>> net = b.build()
>>> place_invariants(net)
[{'a': 1, 'b': 1}]
>>> transition_invariants(net)
[{'go': 1, 'back': 1}]
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.errors import BudgetExceeded
from petrictl.net import Net

__all__ = [
    "DEFAULT_MAX_ROWS",
    "InvariantReport",
    "ObjectLaw",
    "analyse_invariants",
    "extend_semiflow",
    "farkas",
    "object_conservation",
    "place_invariants",
    "place_semiflows",
    "structurally_bounded",
    "transition_invariants",
    "transition_semiflows",
]

#: Default bound on the rows alive during one elimination step.
DEFAULT_MAX_ROWS = 20_000

# Above this magnitude int64 products could overflow: switch to exact Python integers.
_SAFE = 1 << 30
#: Largest dense ``[A | I]`` (cells) the exact-integer continuation takes on.
DENSE_CELLS = 50_000_000


def _normalise(rows: np.ndarray) -> np.ndarray:
    """Divide each row by the gcd of its entries (rows are never all zero)."""
    if rows.shape[0] == 0:
        return rows
    if rows.dtype == object:
        out = rows.copy()
        for i in range(out.shape[0]):
            g = 0
            for v in out[i]:
                g = math.gcd(g, int(v))
            if g > 1:
                out[i] = [int(v) // g for v in out[i]]
        return out
    g = np.gcd.reduce(np.abs(rows), axis=1)
    g[g == 0] = 1
    return rows // g[:, None]


def _minimal_support_mask(supports: np.ndarray, n_old: int) -> np.ndarray:
    """Which rows to keep: rows ``n_old:`` (new ones) that no other row's support is inside.

    ``supports`` is a boolean matrix (rows x identity columns); the first ``n_old`` rows
    are the survivors of the previous step, minimal already (the new cone is contained in
    the old one, so their supports stay minimal). Among equal supports the first is kept:
    in a pointed cone of the form ``{y >= 0, yB = 0}`` a minimal support carries one ray.
    """
    n = supports.shape[0]
    keep = np.ones(n, dtype=bool)
    if n == n_old:
        return keep
    # float32 products are exact here (counts < 2**24) and use BLAS; chunks bound memory
    s = supports.astype(np.float32)
    sizes = s.sum(axis=1)
    step = max(1, (1 << 23) // max(n, 1))
    for lo in range(n_old, n, step):
        hi = min(n, lo + step)
        # inter[i, j] = |supp(row lo+i) & supp(row j)|; row j lies inside when it equals sizes[j]
        inside = (s[lo:hi] @ s.T) == sizes[None, :]
        rows = np.arange(lo, hi)
        inside[np.arange(hi - lo), rows] = False
        mine = sizes[lo:hi, None]
        strict = inside & (sizes[None, :] < mine)
        equal_earlier = inside & (sizes[None, :] == mine) & (np.arange(n)[None, :] < rows[:, None])
        keep[lo:hi] = ~(strict.any(axis=1) | equal_earlier.any(axis=1))
    return keep


def farkas(a: Any, *, max_rows: int = DEFAULT_MAX_ROWS,
           deadline: float | None = None) -> np.ndarray:
    """All minimal-support non-negative integer solutions ``y`` of ``y @ a = 0``.

    ``a`` (a dense array or a SciPy sparse matrix) has one row per unknown. Returns a
    matrix with one canonical solution per row (entries coprime, sorted lexicographically
    by support). Raises :class:`BudgetExceeded` when a step would hold more than
    ``max_rows`` rows.

    The rows ``[A | I]`` are kept sparse, so memory and each step's work follow the
    non-zero entries (a net with 16,000 places has a few per row), not ``n x (m + n)``.
    Only columns with a non-zero entry are eliminated: an all-zero column changes no row,
    so skipping it changes nothing else. Should the entries outgrow int64 products, the
    elimination goes on in exact Python integers on the dense rows (small nets only).
    Past ``deadline`` (a :func:`time.monotonic` value) :class:`BudgetExceeded`.
    """
    from scipy import sparse

    n, m = a.shape
    if n == 0:
        return np.zeros((0, 0), dtype=np.int64)
    a_sp = sparse.csr_matrix(a, dtype=np.int64)
    work = sparse.hstack([a_sp, sparse.identity(n, dtype=np.int64, format="csr")],
                         format="csr")
    if n > max_rows and m and _first_is_zero_column(a_sp, m):
        # the dense elimination would start on an all-zero column, holding every row
        raise BudgetExceeded(
            f"invariant computation needs more than {max_rows} intermediate rows "
            f"({n} at one step, {m} columns left)", explored=n)
    while True:
        work.sort_indices()
        lead = work.indices < m
        if not lead.any():
            break
        if deadline is not None and time.monotonic() >= deadline:
            raise BudgetExceeded(
                "invariant computation stopped by the time budget with "
                f"{len(np.unique(work.indices[lead]))} columns left to eliminate",
                explored=int(work.shape[0]))
        if int(np.abs(work.data).max()) >= _SAFE:
            return _farkas_exact(work, m, max_rows)
        rows_of = np.repeat(np.arange(work.shape[0]), np.diff(work.indptr))
        j = _next_column(work.indices[lead], work.data[lead], m)
        at = lead & (work.indices == j)
        col = np.zeros(work.shape[0], dtype=np.int64)
        col[rows_of[at]] = work.data[at]
        work = _eliminate(work, col, m, max_rows, sparse)
        if work.shape[0] == 0:
            return np.zeros((0, n), dtype=np.int64)
    return _sorted_by_support(work[:, m:])


def _first_is_zero_column(a: Any, m: int) -> bool:
    """Whether the dense elimination's first choice over all ``m`` columns (all-zero ones
    included, growth 0) is an all-zero column."""
    a = a.tocoo()
    pos = np.bincount(a.col[a.data > 0], minlength=m)
    neg = np.bincount(a.col[a.data < 0], minlength=m)
    j = int(np.argmin(pos * neg - pos - neg))
    return pos[j] + neg[j] == 0


def _next_column(cols: np.ndarray, vals: np.ndarray, m: int) -> int:
    """The column to eliminate: the fewest new rows ``pos * neg - pos - neg`` (the first
    on a tie), among the columns with a non-zero entry."""
    pos = np.bincount(cols[vals > 0], minlength=m)
    neg = np.bincount(cols[vals < 0], minlength=m)
    alive = np.flatnonzero(pos + neg)
    growth = pos[alive] * neg[alive] - pos[alive] - neg[alive]
    return int(alive[int(np.argmin(growth))])


def _eliminate(work: Any, col: np.ndarray, m: int, max_rows: int, sparse: Any) -> Any:
    """One step on sparse rows: keep the rows zero in the column, add a positive
    combination of every pair of opposite signs (canonical), keep minimal supports."""
    ip, ineg = np.flatnonzero(col > 0), np.flatnonzero(col < 0)
    zero = np.flatnonzero(col == 0)
    n_new = len(ip) * len(ineg)
    if len(zero) + n_new > max_rows:
        raise BudgetExceeded(
            f"invariant computation needs more than {max_rows} intermediate rows "
            f"({len(zero) + n_new} at one step, "
            f"{len(np.unique(work.indices[work.indices < m]))} columns left)",
            explored=int(work.shape[0]))
    if not n_new:
        return work[zero]
    p_rep, q_rep = np.repeat(ip, len(ineg)), np.tile(ineg, len(ip))
    # new[p, q] = cn[q] * row p + cp[p] * row q, in int64 (entries below 2**30)
    new = _scaled(work[p_rep], -col[q_rep]) + _scaled(work[q_rep], col[p_rep])
    new = sparse.csr_matrix(new, dtype=np.int64)
    new.eliminate_zeros()
    lens = np.diff(new.indptr)
    g = np.gcd.reduceat(np.abs(new.data), new.indptr[:-1])  # rows are never empty
    new.data //= np.repeat(g, lens)
    stacked = sparse.vstack([work[zero], new], format="csr")
    keep = _minimal_support_sparse(stacked[:, m:], len(zero))
    return stacked[keep]


def _scaled(rows: Any, by: np.ndarray) -> Any:
    """The sparse rows, each times its integer factor."""
    rows = rows.tocsr(copy=True)
    rows.data = rows.data * np.repeat(by, np.diff(rows.indptr))
    return rows


def _minimal_support_sparse(part: Any, n_old: int) -> np.ndarray:
    """:func:`_minimal_support_mask` on sparse rows: a new row is dropped when another
    row's support lies inside its own, strictly or equal and earlier."""
    n = part.shape[0]
    keep = np.ones(n, dtype=bool)
    s = part.copy()
    s.data = np.ones(len(s.data), dtype=np.float64)
    sizes = np.diff(s.indptr)
    st = s.T.tocsr()
    step = max(1, (1 << 22) // max(n, 1))
    for lo in range(n_old, n, step):
        hi = min(n, lo + step)
        inter = (s[lo:hi] @ st).tocoo()
        i, j = inter.row + lo, inter.col
        inside = (inter.data == sizes[j]) & (i != j)
        bad = inside & ((sizes[j] < sizes[i]) | ((sizes[j] == sizes[i]) & (j < i)))
        keep[np.unique(i[bad])] = False
    return keep


def _sorted_by_support(part: Any) -> np.ndarray:
    """Dense rows ordered as the dense elimination orders them: by support indicator,
    lexicographically, earlier places first (a support that extends another first)."""
    part = part.tocsr()
    part.sort_indices()
    n = part.shape[1]
    keys = [(*part.indices[part.indptr[i]:part.indptr[i + 1]].tolist(), n)
            for i in range(part.shape[0])]
    order = sorted(range(part.shape[0]), key=keys.__getitem__)
    return part[order].toarray()


def _farkas_exact(work: Any, m: int, max_rows: int) -> np.ndarray:
    """Go on with the dense elimination in Python integers (entries past int64 products).
    Refused (a budget) when the dense rows would be too large."""
    if work.shape[0] * work.shape[1] > DENSE_CELLS:
        raise BudgetExceeded("invariant computation: coefficients beyond 64-bit products on "
                             f"a net too large for exact dense rows ({work.shape[0]:,} x "
                             f"{work.shape[1]:,})", explored=int(work.shape[0]))
    dense = work.toarray().astype(object)
    remaining = sorted(set(np.flatnonzero(np.any(dense[:, :m] != 0, axis=0)).tolist()))
    return _farkas_dense(dense, remaining, m, max_rows)


def _farkas_dense(work: np.ndarray, remaining: list[int], m: int,
                  max_rows: int) -> np.ndarray:
    """The dense elimination of ``remaining`` columns of ``work = [A | I]``."""
    n = work.shape[1] - m
    while remaining:
        cols = work[:, remaining]
        pos = (cols > 0).sum(axis=0)
        neg = (cols < 0).sum(axis=0)
        growth = pos * neg - pos - neg
        k = int(np.argmin(growth))
        j = remaining.pop(k)
        col = work[:, j]
        ip = np.flatnonzero(col > 0)
        ineg = np.flatnonzero(col < 0)
        zero = work[col == 0]
        n_new = len(ip) * len(ineg)
        if zero.shape[0] + n_new > max_rows:
            raise BudgetExceeded(
                f"invariant computation needs more than {max_rows} intermediate rows "
                f"({zero.shape[0] + n_new} at one step, {len(remaining) + 1} columns left)",
                explored=int(work.shape[0]))
        if n_new:
            cp = col[ip]
            cn = -col[ineg]
            wp = work[ip]
            wn = work[ineg]
            # new[p, q] = cn[q] * wp[p] + cp[p] * wn[q]
            new = (cn[None, :, None] * wp[:, None, :] + cp[:, None, None] * wn[None, :, :])
            new = new.reshape(n_new, work.shape[1])
            new = _normalise(new)
            stacked = np.vstack([zero, new]) if zero.shape[0] else new
            supports = np.asarray(stacked[:, m:] != 0, dtype=bool)
            keep = _minimal_support_mask(supports, zero.shape[0])
            work = stacked[keep]
        else:
            work = zero
        if work.shape[0] == 0:
            return np.zeros((0, n), dtype=np.int64)
    result = work[:, m:]
    if result.dtype == object and all(abs(int(v)) < (1 << 62) for v in result.flat):
        result = result.astype(np.int64)
    order = sorted(range(result.shape[0]),
                   key=lambda i: tuple(-int(v != 0) for v in result[i]))
    return result[order]


def place_semiflows(net: Net, *, max_rows: int = DEFAULT_MAX_ROWS,
                    deadline: float | None = None) -> np.ndarray:
    """Minimal place semiflows of ``net`` as rows over its places."""
    return farkas(net.inc_arcs.scipy().T, max_rows=max_rows, deadline=deadline)


def transition_semiflows(net: Net, *, max_rows: int = DEFAULT_MAX_ROWS,
                         deadline: float | None = None) -> np.ndarray:
    """Minimal transition semiflows of ``net`` as rows over its transitions."""
    return farkas(net.inc_arcs.scipy(), max_rows=max_rows, deadline=deadline)


def _as_dicts(rows: np.ndarray, names: Sequence[str]) -> list[dict[str, int]]:
    """Each row as ``{name: coefficient}`` over its non-zero entries."""
    return [{names[i]: int(row[i]) for i in range(len(names)) if row[i] != 0} for row in rows]


def place_invariants(net: Net, *, max_rows: int = DEFAULT_MAX_ROWS) -> list[dict[str, int]]:
    """Minimal place invariants as ``{place: coefficient}`` (non-zero coefficients only)."""
    return _as_dicts(place_semiflows(net, max_rows=max_rows), net.place_ids)


def transition_invariants(net: Net, *,
                          max_rows: int = DEFAULT_MAX_ROWS) -> list[dict[str, int]]:
    """Minimal transition invariants as ``{transition: coefficient}``."""
    return _as_dicts(transition_semiflows(net, max_rows=max_rows), net.transition_ids)


def structurally_bounded(net: Net, deadline: float | None = None) -> bool:
    """True when some ``y >= 1`` has ``C @ y <= 0`` (Murata 1989, Theorem 29).

    Then the net is bounded from every initial marking. Decided by linear programming
    (SciPy's HiGHS); the LP is feasible exactly when the rational system is.
    """
    if net.n_places == 0:
        return True
    from scipy.optimize import linprog

    c = net.inc_arcs.scipy().astype(float)  # sparse: HiGHS takes it as it is
    options = {} if deadline is None else {
        "time_limit": max(0.05, deadline - time.monotonic())}
    res = linprog(np.ones(net.n_places), A_ub=c if c.shape[0] else None,
                  b_ub=np.zeros(c.shape[0]) if c.shape[0] else None,
                  bounds=[(1, None)] * net.n_places, method="highs", options=options)
    if res.status == 1:  # the time limit: no answer either way
        raise BudgetExceeded("structural boundedness (LP) stopped by the time budget")
    return bool(res.status == 0)


def extend_semiflow(net: Net, known: Mapping[str, int],
                    fixed: Iterable[str] | None = None) -> dict[str, Any] | None:
    """Extend a partial place vector to a place semiflow of ``net``, exactly.

    The places in ``fixed`` (default: the keys of ``known``) keep the coefficients of
    ``known`` (zero when absent); the other places of ``net`` get non-negative rational
    values so that ``y . C(t) = 0`` for every transition. Returns ``{"scale": k,
    "invariant": {place: int}}`` where the invariant is ``k`` times the extension, ``k >= 1``
    the smallest factor that makes it integral, or None when no extension exists (a
    place missing from ``net`` with a non-zero coefficient has none). Exact: a Farkas
    elimination on the free places plus one row for the fixed part, asking for a
    semiflow that uses that row.

    Used by the recovery check: every place invariant of the base net must extend to the
    extended net, with the base places' coefficients unchanged.
    """
    from scipy import sparse

    fixed_set = set(known) if fixed is None else set(fixed) | set(known)
    y = np.zeros(net.n_places, dtype=np.int64)
    for p, coeff in known.items():
        if p not in net.place_index:
            if coeff:
                return None
            continue
        y[net.place_index[p]] += int(coeff)
    part = net.inc_arcs.dot(y)
    free = [i for i, p in enumerate(net.place_ids) if p not in fixed_set]
    inc_t = net.inc_arcs.scipy().T.tocsr()  # places x transitions
    rows = sparse.vstack([sparse.csr_matrix(part[None, :]), inc_t[free]], format="csr")
    best = None
    for f in farkas(rows):
        if f[0] == 0:
            continue
        key = (int(f[0]), int(np.count_nonzero(f)))
        if best is None or key < best[0]:
            best = (key, f)
    if best is None:
        return None
    flow = best[1]
    scale = int(flow[0])
    values = {p: int(c) * scale for p, c in known.items() if p in net.place_index and c}
    for k, i in enumerate(free, start=1):
        if flow[k]:
            values[net.place_ids[i]] = int(flow[k])
    order = {p: i for i, p in enumerate(net.place_ids)}
    return {"scale": scale, "invariant": dict(sorted(values.items(), key=lambda kv: order[kv[0]]))}


@dataclass(frozen=True)
class ObjectLaw:
    """The conservation law of one object: its places, and whether one token is kept."""

    object: str
    places: tuple[str, ...]
    invariant: bool
    initial_tokens: int
    breaking_transitions: tuple[str, ...] = ()

    @property
    def holds(self) -> bool:
        """Each reachable marking holds exactly one token of this object."""
        return self.invariant and self.initial_tokens == 1

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, with the derived ``holds``."""
        return {"places": list(self.places), "invariant": self.invariant,
                "initial_tokens": self.initial_tokens, "holds": self.holds,
                "breaking_transitions": list(self.breaking_transitions)}


def object_conservation(net: Net, m0: np.ndarray | None = None) -> dict[str, ObjectLaw]:
    """For each object of a task net, whether its places form a one-token place invariant.

    The vector is the indicator of the places whose state names the object; it is an
    invariant when every transition takes as many tokens from those places as it puts
    back (``breaking_transitions`` lists the ones that do not). Nets without object
    states give ``{}``.
    """
    m0 = net.initial if m0 is None else np.asarray(m0)
    groups: dict[str, list[int]] = {}
    for i, p in enumerate(net.places):
        if p.state is not None:
            groups.setdefault(p.state.object, []).append(i)
    out: dict[str, ObjectLaw] = {}
    for obj in sorted(groups):
        idx = groups[obj]
        y = np.zeros(net.n_places, dtype=np.int64)
        y[idx] = 1
        change = net.inc_arcs.dot(y)
        breaking = tuple(net.transition_ids[t] for t in np.flatnonzero(change))
        out[obj] = ObjectLaw(object=obj, places=tuple(net.place_ids[i] for i in idx),
                             invariant=not breaking, initial_tokens=int(y @ m0),
                             breaking_transitions=breaking)
    return out


@dataclass(frozen=True)
class InvariantReport:
    """Everything ``petrictl invariants`` prints, as data."""

    place_invariants: list[dict[str, int]]
    transition_invariants: list[dict[str, int]]
    conservative: bool
    uncovered_places: list[str]
    structurally_bounded: bool
    objects: dict[str, ObjectLaw] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form printed by ``invariants --json``."""
        return {
            "place_invariants": self.place_invariants,
            "transition_invariants": self.transition_invariants,
            "conservative": self.conservative,
            "uncovered_places": self.uncovered_places,
            "structurally_bounded": self.structurally_bounded,
            "objects": {k: v.to_dict() for k, v in self.objects.items()},
        }


def analyse_invariants(net: Net, *, max_rows: int = DEFAULT_MAX_ROWS,
                       deadline: float | None = None) -> InvariantReport:
    """Place and transition invariants, coverage by positive invariants, object laws.

    ``conservative`` is True when every place lies in the support of some minimal place
    invariant (their sum is then a positive invariant, so the token count weighted by it
    never changes and the net is bounded from any initial marking). Past ``deadline``
    (a :func:`time.monotonic` value) :class:`BudgetExceeded`.
    """
    ps = place_semiflows(net, max_rows=max_rows, deadline=deadline)
    ts = transition_semiflows(net, max_rows=max_rows, deadline=deadline)
    covered = np.zeros(net.n_places, dtype=bool)
    for row in ps:
        covered |= np.asarray(row != 0, dtype=bool)
    uncovered = [net.place_ids[i] for i in np.flatnonzero(~covered)]
    conservative = not uncovered
    return InvariantReport(
        place_invariants=_as_dicts(ps, net.place_ids),
        transition_invariants=_as_dicts(ts, net.transition_ids),
        conservative=conservative,
        uncovered_places=uncovered,
        structurally_bounded=conservative or structurally_bounded(net, deadline),
        objects=object_conservation(net),
    )
