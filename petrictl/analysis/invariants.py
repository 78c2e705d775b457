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


def farkas(a: np.ndarray, *, max_rows: int = DEFAULT_MAX_ROWS) -> np.ndarray:
    """All minimal-support non-negative integer solutions ``y`` of ``y @ a = 0``.

    ``a`` has one row per unknown. Returns a matrix with one canonical solution per row
    (entries coprime, sorted lexicographically by support). Raises
    :class:`BudgetExceeded` when a step would hold more than ``max_rows`` rows.
    """
    a = np.asarray(a)
    n, m = a.shape
    if n == 0:
        return np.zeros((0, 0), dtype=np.int64)
    work: np.ndarray = np.hstack([a.astype(np.int64), np.eye(n, dtype=np.int64)])
    remaining = list(range(m))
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
            if work.dtype != object and int(np.abs(work).max()) >= _SAFE:
                work = work.astype(object)
                zero = work[col == 0]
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


def place_semiflows(net: Net, *, max_rows: int = DEFAULT_MAX_ROWS) -> np.ndarray:
    """Minimal place semiflows of ``net`` as rows over its places."""
    return farkas(net.incidence.T, max_rows=max_rows)


def transition_semiflows(net: Net, *, max_rows: int = DEFAULT_MAX_ROWS) -> np.ndarray:
    """Minimal transition semiflows of ``net`` as rows over its transitions."""
    return farkas(net.incidence, max_rows=max_rows)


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


def structurally_bounded(net: Net) -> bool:
    """True when some ``y >= 1`` has ``C @ y <= 0`` (Murata 1989, Theorem 29).

    Then the net is bounded from every initial marking. Decided by linear programming
    (SciPy's HiGHS); the LP is feasible exactly when the rational system is.
    """
    if net.n_places == 0:
        return True
    from scipy.optimize import linprog

    c = net.incidence.astype(float)
    res = linprog(np.ones(net.n_places), A_ub=c if c.shape[0] else None,
                  b_ub=np.zeros(c.shape[0]) if c.shape[0] else None,
                  bounds=[(1, None)] * net.n_places, method="highs")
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
    fixed_set = set(known) if fixed is None else set(fixed) | set(known)
    part = np.zeros(net.n_transitions, dtype=np.int64)
    for p, coeff in known.items():
        if p not in net.place_index:
            if coeff:
                return None
            continue
        part += int(coeff) * net.incidence[:, net.place_index[p]]
    free = [i for i, p in enumerate(net.place_ids) if p not in fixed_set]
    rows = np.vstack([part[None, :], net.incidence[:, free].T]) if free else part[None, :]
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


def analyse_invariants(net: Net, *, max_rows: int = DEFAULT_MAX_ROWS) -> InvariantReport:
    """Place and transition invariants, coverage by positive invariants, object laws.

    ``conservative`` is True when every place lies in the support of some minimal place
    invariant (their sum is then a positive invariant, so the token count weighted by it
    never changes and the net is bounded from any initial marking).
    """
    ps = place_semiflows(net, max_rows=max_rows)
    ts = transition_semiflows(net, max_rows=max_rows)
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
        structurally_bounded=conservative or structurally_bounded(net),
        objects=object_conservation(net),
    )
