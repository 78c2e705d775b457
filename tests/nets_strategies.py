"""Hypothesis strategies for random P/T nets with weights, markings and annotations.

Shared by the YAML, PNML and net-model tests. The nets are small (at most 6 places and 5
transitions) but use every feature of the model: weights above 1, several named markings,
object states with extra qualities, actions, recovery, outcome and disturbance transitions (an
outcome copies the preset of its action), costs, motion models, positions, ids that are not valid
XML names, and names with characters that need escaping.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st

from petrictl.net import Net, NetBuilder

_WORDS = st.sampled_from(["red", "green", "blue", "R", "L", "C", "CR", "CL", "table"])
_IDS = st.one_of(
    st.from_regex(r"[a-z][a-z0-9_]{0,5}", fullmatch=True),
    st.sampled_from(["1", "a b", "x<y", "p&q", "ü", "t-1", "page0", "a1"]),
)
_NAMES = st.one_of(
    st.none(),
    st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12),
    st.sampled_from(["red at R on green", " padded ", "a\tb", "line\nbreak", "<&>\"'",
                     "cr\rhere", "ctl\x01char"]),
)
_SCALARS = st.one_of(st.integers(-5, 5), st.floats(-10, 10, allow_nan=False), _WORDS,
                     st.booleans())
_DATA = st.recursive(
    _SCALARS,
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.sampled_from(["a", "b", "gain", "via"]), inner,
                                            max_size=3)),
    max_leaves=6,
)


def _state() -> st.SearchStrategy[dict[str, Any]]:
    return st.fixed_dictionaries(
        {"object": _WORDS},
        optional={"at": st.one_of(st.none(), _WORDS),
                  "on": st.lists(_WORDS, max_size=2, unique=True),
                  "under": st.lists(_WORDS, max_size=2, unique=True),
                  "pose": st.sampled_from(["upright", "tilted"])})


def _action() -> st.SearchStrategy[dict[str, Any]]:
    return st.fixed_dictionaries(
        {"object": _WORDS},
        optional={"motion": st.sampled_from(["move", "push"]),
                  "to": st.one_of(st.none(), _WORDS),
                  "on": st.lists(_WORDS, max_size=2, unique=True)})


_POSITIONS = st.one_of(st.none(), st.tuples(st.integers(-500, 500), st.integers(-500, 500)),
                       st.tuples(st.floats(-1e3, 1e3, allow_nan=False),
                                 st.floats(-1e3, 1e3, allow_nan=False)))


@st.composite
def nets(draw: st.DrawFn, *, annotations: bool = True, max_places: int = 6,
         max_transitions: int = 5) -> Net:
    """A random valid Net."""
    n_p = draw(st.integers(1, max_places))
    n_t = draw(st.integers(1, max_transitions))
    ids = draw(st.lists(_IDS, min_size=n_p + n_t, max_size=n_p + n_t, unique=True))
    pids, tids = ids[:n_p], ids[n_p:]
    weights = st.integers(0, 3)
    pre = np.array(draw(st.lists(st.lists(weights, min_size=n_p, max_size=n_p),
                                 min_size=n_t, max_size=n_t)))
    post = np.array(draw(st.lists(st.lists(weights, min_size=n_p, max_size=n_p),
                                  min_size=n_t, max_size=n_t)))
    kinds = ["action"] * n_t
    outcome_of: list[str | None] = [None] * n_t
    if annotations and n_t >= 2:
        for j in range(1, n_t):
            k = draw(st.sampled_from(["action", "recovery", "outcome", "disturbance"]))
            if k == "outcome" and kinds[0] != "outcome":
                kinds[j] = "outcome"
                outcome_of[j] = tids[0]
                pre[j] = pre[0]
            elif k in ("recovery", "disturbance"):
                kinds[j] = k
    name = draw(st.one_of(st.just("net"), st.from_regex(r"[A-Za-z][A-Za-z0-9-]{0,8}",
                                                        fullmatch=True)))
    b = NetBuilder(name, description=draw(st.one_of(st.none(), st.text(max_size=20)))
                   if annotations else None)
    for pid in pids:
        if annotations:
            b.add_place(pid, name=draw(_NAMES), state=draw(st.one_of(st.none(), _state())),
                        position=draw(_POSITIONS))
        else:
            b.add_place(pid)
    for j, tid in enumerate(tids):
        if annotations:
            b.add_transition(tid, name=draw(_NAMES), kind=kinds[j], outcome_of=outcome_of[j],
                             action=draw(st.one_of(st.none(), _action())),
                             cost=draw(st.one_of(st.just(1.0), st.integers(0, 9),
                                                 st.floats(0, 100, allow_nan=False))),
                             motion=draw(st.one_of(st.none(), _DATA)),
                             position=draw(_POSITIONS))
        else:
            b.add_transition(tid)
    for j, tid in enumerate(tids):
        for i, pid in enumerate(pids):
            if pre[j, i]:
                b.add_arc(pid, tid, int(pre[j, i]))
            if post[j, i]:
                b.add_arc(tid, pid, int(post[j, i]))
    tokens = st.dictionaries(st.sampled_from(pids), st.integers(0, 3), max_size=n_p)
    if draw(st.booleans()):
        b.set_marking("initial", draw(tokens))
    for extra in draw(st.lists(st.sampled_from(["goal", "mu2", "error one"]), unique=True,
                               max_size=2)):
        b.set_marking(extra, draw(tokens))
    return b.build()


#: Fragments that often break parsers: markup, YAML indicators, NUL, bad bytes, entities.
MUTATION_FRAGMENTS = [b"<", b">", b"/", b'"', b"{", b"}", b"[", b"]", b":", b",", b"\n", b" ", b"-",
              b"&", b"0", b"-1", b"2.5", b"null", b"true", b"\x00", b"\xff", b"'", b"*a",
              b"&a ", b"? ", b"|", b"%", b"!!python/object:os.system",
              b"<page id='x'>", b"</page>", b"<referencePlace id='r' ref='p1'/>",
              b'encoding="x-nope"', b"<!ENTITY e 'x'>", b"<!DOCTYPE pnml>"]


@st.composite
def mutated(draw: st.DrawFn, base: bytes) -> bytes:
    """``base`` with a few random deletions, insertions of tricky fragments, and copies."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 4))):
        pos = draw(st.integers(0, len(data) - 1))
        op = draw(st.sampled_from(["delete", "insert", "copy"]))
        if op == "delete":
            del data[pos:pos + draw(st.integers(1, 20))]
        elif op == "insert":
            data[pos:pos] = draw(st.sampled_from(MUTATION_FRAGMENTS))
        else:
            src = draw(st.integers(0, len(data) - 1))
            data[pos:pos] = data[src:src + draw(st.integers(1, 30))]
        if not data:
            data = bytearray(b"x")
    return bytes(data)
