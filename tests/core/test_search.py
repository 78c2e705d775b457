"""The search kernel (petrictl/search.py) against plain references: packing round trips,
firing as key addition, flat keys, first positions, and the budget's limits."""

from __future__ import annotations

import time

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.net import Arcs
from petrictl.search import Budget, Packing, flat, unflat, unique_first

maxima = st.lists(st.integers(0, 2**40), min_size=1, max_size=12)


@settings(max_examples=60, deadline=None)
@given(maxima, st.integers(1, 6), st.randoms(use_true_random=False))
def test_pack_unpack_round_trip_and_delta_addition(top: list[int], n: int, rnd) -> None:
    pk = Packing.for_max(np.array(top))
    cols = np.array([[rnd.randint(0, t) for _ in range(n)] for t in top], dtype=np.int64)
    keys = pk.pack(cols)
    assert keys.shape == (pk.k, n)
    assert np.array_equal(pk.unpack(keys, np.int64), cols)
    # firing = adding the packed delta, as long as the result fits the fields
    target = np.array([[rnd.randint(0, t) for _ in range(n)] for t in top], dtype=np.int64)
    for j in range(n):
        delta = target[:, j] - cols[:, j]
        nz = np.flatnonzero(delta)
        inc = Arcs.from_arrays(np.zeros(len(nz), np.int64), nz, delta[nz], 1, len(top))
        moved = keys[:, j:j + 1] + pk.deltas(inc)
        assert np.array_equal(pk.unpack(moved, np.int64)[:, 0], target[:, j])


@settings(max_examples=40, deadline=None)
@given(maxima, maxima)
def test_widened_is_never_narrower_and_holds_the_new_maxima(a: list[int], b: list[int]) -> None:
    b = (b * len(a))[: len(a)]
    old = Packing.for_max(np.array(a))
    new = old.widened(np.array(b))
    assert np.all(new.bits >= old.bits)
    assert np.all(new.maxval_i >= np.array(b))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.integers(0, 2**63), min_size=3, max_size=3), min_size=1,
                max_size=30), st.integers(1, 3))
def test_flat_keys_sort_and_unflat_back(rows: list[list[int]], k: int) -> None:
    keys = np.array([r[:k] for r in rows], dtype=np.uint64).T.copy()
    values = flat(keys, hashed=False)
    assert np.array_equal(unflat(values, k), keys)
    # equal keys, equal values; distinct keys, distinct values
    as_tuples = [tuple(c) for c in keys.T.tolist()]
    for i in range(len(as_tuples)):
        for j in range(len(as_tuples)):
            assert (values[i] == values[j]) == (as_tuples[i] == as_tuples[j])


@given(st.lists(st.integers(0, 20), max_size=60))
def test_unique_first_matches_numpy_unique(xs: list[int]) -> None:
    values = np.array(xs, dtype=np.int64)
    uniq, first, _order, _starts, inv = unique_first(values, inverse=True)
    ref, ref_first, ref_inv = np.unique(values, return_index=True, return_inverse=True)
    assert np.array_equal(uniq, ref)
    assert np.array_equal(first, ref_first)
    assert np.array_equal(inv, ref_inv.ravel())


def test_budget_limits_and_their_names() -> None:
    b = Budget(max_states=10, timeout=0.0, max_memory=2**20)
    assert b.over_states(11) and not b.over_states(10)
    assert b.over_memory(2**20 + 1) and not b.over_memory(2**20)
    started = time.perf_counter() - 5.0  # a budget made five seconds ago
    assert Budget(timeout=1.0, start=started).out_of_time()
    assert not Budget(timeout=1.0, start=started).out_of_time(slack=10.0)
    assert Budget(timeout=10.0, start=started).would_overrun(6.0, slack=0.5)
    assert Budget().out_of_time() is False and Budget().over_memory(10**15) is False
    assert [b.cut_text(w) for w in ("timeout", "memory", "states")] == [
        "timeout 0s", "max-memory 1MB", "max-states 10"]
