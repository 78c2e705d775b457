"""The dense Farkas elimination petrictl used before its sparse one, kept as a plain
reference for the tests: ``[A | I]`` as one dense matrix, the same column choice, the same
minimal-support rule and canonical rows."""

from __future__ import annotations

import math

import numpy as np

from petrictl.errors import BudgetExceeded

DEFAULT_MAX_ROWS = 20_000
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


def plain_farkas(a: np.ndarray, *, max_rows: int = DEFAULT_MAX_ROWS) -> np.ndarray:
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
