"""Place and transition invariants: exact Farkas results against plain references.

The references written here are deliberately naive: an exact rational null-space test on
every subset of places (a support S is minimal exactly when the semiflows with support in
S form a one-dimensional space spanned by a vector of one sign on all of S), and a
brute-force enumeration of all 0/1 vectors for Kanban.
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nets_small import small_net
from pnml_plain import fms2, kanban

from petrictl.analysis.invariants import (
    analyse_invariants,
    extend_semiflow,
    farkas,
    object_conservation,
    place_invariants,
    place_semiflows,
    structurally_bounded,
    transition_invariants,
    transition_semiflows,
)
from petrictl.errors import BudgetExceeded
from petrictl.io import read_net
from petrictl.net import Net, NetBuilder

ROOT = Path(__file__).resolve().parents[2]
BLOCKS3 = ROOT / "nets" / "blocks3" / "net.yaml"
DATA = ROOT / "tests" / "data" / "nets"


# ----- plain references -------------------------------------------------------------------
def _nullspace(rows: list[list[int]]) -> list[list[Fraction]]:
    """A basis of ``{x : rows @ x = 0}`` by exact Gaussian elimination."""
    n = len(rows[0]) if rows else 0
    mat = [[Fraction(v) for v in r] for r in rows]
    pivots: list[int] = []
    r = 0
    for c in range(n):
        piv = next((i for i in range(r, len(mat)) if mat[i][c] != 0), None)
        if piv is None:
            continue
        mat[r], mat[piv] = mat[piv], mat[r]
        mat[r] = [v / mat[r][c] for v in mat[r]]
        for i in range(len(mat)):
            if i != r and mat[i][c] != 0:
                f = mat[i][c]
                mat[i] = [a - f * b for a, b in zip(mat[i], mat[r], strict=True)]
        pivots.append(c)
        r += 1
    basis = []
    for free in (c for c in range(n) if c not in pivots):
        x = [Fraction(0)] * n
        x[free] = Fraction(1)
        for i, pc in enumerate(pivots):
            x[pc] = -mat[i][free]
        basis.append(x)
    return basis


def _canonical(x: list[Fraction]) -> tuple[int, ...]:
    den = math.lcm(*(v.denominator for v in x))
    ints = [int(v * den) for v in x]
    g = math.gcd(*ints)
    sign = 1 if max(ints) > 0 else -1
    return tuple(sign * v // g for v in ints)


def reference_semiflows(a: np.ndarray) -> set[tuple[int, ...]]:
    """Minimal-support semiflows of ``y @ a = 0`` by trying every support."""
    n = a.shape[0]
    found = set()
    for size in range(1, n + 1):
        for support in itertools.combinations(range(n), size):
            sub = [[int(a[i, j]) for i in support] for j in range(a.shape[1])]
            basis = _nullspace(sub) if sub else [
                [Fraction(int(i == k)) for i in range(size)] for k in range(size)]
            if len(basis) != 1:
                continue
            vec = _canonical(basis[0])
            if all(v > 0 for v in vec):
                full = [0] * n
                for i, v in zip(support, vec, strict=True):
                    full[i] = v
                found.add(tuple(full))
    return found


def as_set(rows: np.ndarray) -> set[tuple[int, ...]]:
    return {tuple(int(v) for v in r) for r in rows}


@st.composite
def small_nets(draw: st.DrawFn) -> Net:
    """Random P/T nets with up to 6 places, 5 transitions and arc weights up to 2."""
    n_p = draw(st.integers(1, 6))
    n_t = draw(st.integers(1, 5))
    b = NetBuilder("random")
    for i in range(n_p):
        b.add_place(f"p{i}", tokens=draw(st.integers(0, 2)))
    for j in range(n_t):
        b.add_transition(f"t{j}")
        for i in range(n_p):
            w_in = draw(st.integers(0, 2))
            w_out = draw(st.integers(0, 2))
            if w_in:
                b.add_arc(f"p{i}", f"t{j}", w_in)
            if w_out:
                b.add_arc(f"t{j}", f"p{i}", w_out)
    return b.build()


# ----- against the references ---------------------------------------------------------------
@settings(max_examples=150, deadline=None)
@given(small_nets())
def test_place_semiflows_match_subset_reference(net: Net) -> None:
    got = place_semiflows(net)
    assert as_set(got) == reference_semiflows(net.incidence.T)
    assert len(as_set(got)) == len(got)  # no duplicates
    for y in got:
        assert np.all(net.incidence @ y == 0)
        assert np.all(y >= 0) and math.gcd(*(int(v) for v in y)) == 1


@settings(max_examples=150, deadline=None)
@given(small_nets())
def test_transition_semiflows_match_subset_reference(net: Net) -> None:
    got = transition_semiflows(net)
    assert as_set(got) == reference_semiflows(net.incidence)
    for x in got:
        assert np.all(x @ net.incidence == 0)


def test_kanban_place_semiflows_match_brute_force_over_01_vectors() -> None:
    net = kanban(2)
    c = net.incidence
    n = net.n_places
    vectors = ((np.arange(1 << n)[:, None] >> np.arange(n)[None, :]) & 1).astype(np.int64)
    sols = vectors[np.all(vectors @ c.T == 0, axis=1)][1:]
    masks = [int("".join(map(str, v[::-1])), 2) for v in sols]
    minimal = {tuple(v) for v, m in zip(sols, masks, strict=True)
               if not any(o != m and (o & m) == o for o in masks)}
    got = as_set(place_semiflows(net))
    assert got == minimal
    # Kanban has one invariant per cell, and cells 2 and 3 are forked and joined together,
    # so they also give two mixed invariants: 6 in all, every place covered.
    assert len(got) == 6


def test_kanban_cells_are_invariants() -> None:
    invs = place_invariants(kanban(1))
    for k in (1, 2, 3, 4):
        cell = {f"P{k}": 1, f"Pm{k}": 1, f"Pback{k}": 1, f"Pout{k}": 1}
        assert cell in invs
    report = analyse_invariants(kanban(3))
    assert report.conservative and report.structurally_bounded
    assert report.uncovered_places == []


def test_fms_invariants_are_semiflows_of_minimal_support() -> None:
    net = fms2()
    ys = place_semiflows(net)
    xs = transition_semiflows(net)
    assert len(ys) == 6 and len(xs) == 4
    for y in ys:
        assert np.all(net.incidence @ y == 0)
        support = np.flatnonzero(y)
        # rank test: a minimal support has a one-dimensional space of semiflows
        assert np.linalg.matrix_rank(net.incidence[:, support].astype(float)) == len(support) - 1
    for x in xs:
        assert np.all(x @ net.incidence == 0)
    assert analyse_invariants(net).conservative


# ----- the paper's net ---------------------------------------------------------------------
def test_blocks3_object_invariants_and_no_transition_invariant() -> None:
    net = read_net(BLOCKS3)
    invs = place_invariants(net)
    for places in (("p1", "p4", "p7"), ("p2", "p5", "p9"), ("p3", "p6", "p8")):
        assert dict.fromkeys(places, 1) in invs
    # t1 moves red and green together and t3 joins all three objects, so mixed
    # invariants such as p1 + p4 + p8 hold too: 15 minimal ones, checked by the reference.
    assert as_set(place_semiflows(net)) == reference_semiflows(net.incidence.T)
    assert len(invs) == 15
    assert transition_invariants(net) == []
    laws = object_conservation(net)
    assert set(laws) == {"red", "green", "blue"}
    assert laws["red"].places == ("p1", "p4", "p7")
    assert all(law.holds for law in laws.values())


def test_object_law_broken_by_a_transition_that_duplicates_an_object() -> None:
    b = read_net(BLOCKS3).to_builder()
    b.add_transition("dup", kind="action")
    b.add_arc("p3", "dup")
    b.add_arc("dup", "p6", 2)
    net = b.build()
    laws = object_conservation(net)
    assert not laws["blue"].holds and laws["blue"].breaking_transitions == ("dup",)
    assert laws["red"].holds
    # blue's places can no longer be weighted to a conserved sum, but weights 2 on p3 and
    # 1 on p6 make every transition non-increasing: still structurally bounded
    report = analyse_invariants(net)
    assert report.uncovered_places == ["p3", "p6"] and not report.conservative
    assert structurally_bounded(net) and report.structurally_bounded


def test_unbounded_net_not_conservative() -> None:
    net = small_net("a=1 b", {"t": "a -> a b"}, name="gen")
    report = analyse_invariants(net)
    assert report.place_invariants == [{"a": 1}]
    assert report.uncovered_places == ["b"]
    assert not report.conservative and not report.structurally_bounded
    assert report.transition_invariants == []


def test_structurally_bounded_without_being_conservative() -> None:
    # t consumes a and b and produces nothing: y . C <= 0 for y = 1, but no y > 0 has y.C = 0.
    report = analyse_invariants(small_net("a=1 b=1", {"t": "a b ->"}, name="sink"))
    assert not report.conservative
    assert report.structurally_bounded


def test_extend_semiflow() -> None:
    net = read_net(DATA / "blocks3-vib.yaml")
    base = read_net(BLOCKS3).place_ids
    ext = extend_semiflow(net, {"p2": 1, "p5": 1, "p9": 1}, base)
    assert ext == {"scale": 1, "invariant": {"p2": 1, "p5": 1, "p9": 1, "p10": 1}}
    assert extend_semiflow(net, {"p3": 1, "p6": 1, "p8": 1}, base)["invariant"] == {
        "p3": 1, "p6": 1, "p8": 1}
    # a place vector that no value on p10 makes invariant
    assert extend_semiflow(net, {"p2": 1, "p5": 1}, base) is None
    # the mixed invariant p3 + p6 + p7 does not survive: t4 marks p7 and leaves p6 marked
    assert extend_semiflow(net, {"p3": 1, "p6": 1, "p7": 1}, base) is None
    assert extend_semiflow(net, {"p1": 1, "p4": 1, "p8": 1}, base)["invariant"] == {
        "p1": 1, "p4": 1, "p8": 1, "p10": 1}
    # without fixing the other places, anything can be made up on them
    assert extend_semiflow(net, {"p2": 1, "p5": 1}) is not None
    # a place the net does not have with a non-zero coefficient cannot extend
    assert extend_semiflow(net, {"zz": 1}) is None


def test_farkas_budget_is_a_clear_budget_error() -> None:
    # n places, each transition moves one token from place 0 to one other place and back:
    # many combinations at the first step.
    a = np.array([[1, -1] * 10, [-1, 1] * 10] * 30).T
    with pytest.raises(BudgetExceeded, match="intermediate rows"):
        farkas(a, max_rows=50)


def test_farkas_large_coefficients_stay_exact() -> None:
    # y0 * big = y1 * (big + 1): the only semiflow is (big + 1, big), beyond int32
    big = 3_000_000_019
    a = np.array([[big], [-(big + 1)]], dtype=np.int64)
    got = farkas(a)
    assert [tuple(int(v) for v in r) for r in got] == [(big + 1, big)]


def _chain(m: int) -> Net:
    """m joins in a row: t_i takes a_i and b_i and gives a_{i+1} and b_{i+1}."""
    b = NetBuilder("chain")
    for i in range(m + 1):
        b.add_place(f"a{i}")
        b.add_place(f"b{i}")
    for i in range(m):
        b.add_transition(f"t{i}")
        for x in "ab":
            b.add_arc(f"{x}{i}", f"t{i}")
            b.add_arc(f"t{i}", f"{x}{i + 1}")
    return b.build()


def test_exponentially_many_invariants_and_the_default_budget() -> None:
    # every choice of a_i or b_i at each of the m+1 stages is a minimal invariant
    ys = place_semiflows(_chain(8))
    assert len(ys) == 2 ** 9
    assert np.all(ys.sum(axis=1) == 9) and np.all(ys.max(axis=1) == 1)
    with pytest.raises(BudgetExceeded, match="more than 20000 intermediate rows"):
        place_semiflows(_chain(14))
