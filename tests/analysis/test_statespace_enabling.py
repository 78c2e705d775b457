"""The engine's enabling test (statespace._Enabling): the same (marking, transition) pairs
as the dense test of every transition, in the same order, on either of its two paths."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from nets_strategies import nets

from petrictl.analysis.statespace import _Enabling, _nonzero2
from petrictl.net import Net


@settings(max_examples=150, deadline=None)
@given(net=nets(annotations=False, max_places=6, max_transitions=6),
       data=st.data())
def test_pairs_equal_the_dense_test(net: Net, data: st.DataObject) -> None:
    n = data.draw(st.integers(0, 6))
    cells = st.integers(0, 3) if data.draw(st.booleans()) else st.sampled_from([0, 0, 0, 1])
    marks = np.array(data.draw(st.lists(st.lists(cells, min_size=net.n_places,
                                                 max_size=net.n_places),
                                        min_size=n, max_size=n)),
                     dtype=np.uint8).reshape(n, net.n_places)
    dense = np.nonzero(net.pre_arcs.all_le_rows(marks))
    en = _Enabling(net.pre_arcs)
    for sparse_first in (False, True):
        if sparse_first:  # the key-place path whatever the markings
            en.key_cost = np.zeros_like(en.key_cost)
        src, t = en.pairs(marks)
        assert np.array_equal(src, dense[0]) and np.array_equal(t, dense[1])


def test_nonzero2_is_nonzero() -> None:
    rng = np.random.default_rng(0)
    mask = rng.random((7, 13)) < 0.3
    got = _nonzero2(mask)
    want = np.nonzero(mask)
    assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
