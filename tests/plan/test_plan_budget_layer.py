"""``--timeout`` holds inside one wide BFS layer of the planner: its markings are unpacked a
slice at a time with the clock checked between slices."""

from __future__ import annotations

import numpy as np
import pytest

from petrictl import plan
from petrictl.errors import BudgetExceeded
from petrictl.search import Budget, Packing


def _keys(n: int, places: int, seed: int = 0) -> tuple[Packing, np.ndarray, np.ndarray]:
    rows = np.random.default_rng(seed).integers(0, 4, size=(n, places))
    packer = Packing.for_max(np.full(places, 3))
    return packer, packer.pack(rows.T), rows


def test_sliced_unpacking_gives_the_same_rows(monkeypatch: pytest.MonkeyPatch) -> None:
    packer, keys, rows = _keys(1000, 37)
    monkeypatch.setattr(plan, "UNPACK_CELLS", 37 * 64)  # slices of 64 markings
    got = plan._unpack_checked(packer, keys, Budget(), explored=0)
    assert np.array_equal(got, rows)


def test_a_deadline_passed_inside_a_layer_stops_it(monkeypatch: pytest.MonkeyPatch) -> None:
    packer, keys, _rows = _keys(1000, 37)
    monkeypatch.setattr(plan, "UNPACK_CELLS", 37 * 64)
    past = Budget(timeout=1.0, start=0.0)  # started at time 0: long past
    with pytest.raises(BudgetExceeded, match="time budget hit"):
        plan._unpack_checked(packer, keys, past, explored=5)
