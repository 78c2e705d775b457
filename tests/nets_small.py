"""One compact constructor for the small nets tests build by hand.

    small_net("a=1 b", {"go": "a -> b", "back": "b -> a"})

builds places ``a`` (one token in the initial marking) and ``b``, in that order, and two
transitions in the order given; an arc side lists places, ``N*p`` for weight ``N``, and may
be empty (``"-> a"`` makes a source transition). Everything goes through ``NetBuilder``, so
the net is validated exactly like one read from a file. Nets with object states, actions or
names (the paper's task nets) are still built with ``NetBuilder`` directly.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from petrictl.net import Net, NetBuilder

_PLACE = re.compile(r"^(?P<id>[^=\s]+)(?:=(?P<tokens>\d+))?$")


def _side(text: str) -> list[tuple[str, int]]:
    """``"a 2*b"`` → ``[("a", 1), ("b", 2)]``."""
    arcs = []
    for word in text.split():
        weight, star, place = word.partition("*")
        arcs.append((place, int(weight)) if star else (word, 1))
    return arcs


def small_net(places: str, transitions: Mapping[str, str], *, name: str = "n",
              kinds: Mapping[str, str] | None = None,
              costs: Mapping[str, float] | None = None) -> Net:
    """A net from ``"p=tokens q ..."`` and ``{transition: "pre -> post"}``.

    ``kinds`` gives a transition a kind other than ``action``: ``{"storm": "disturbance"}``,
    or ``{"slip": "outcome of go"}`` for an outcome of action ``go``; ``costs`` gives action
    costs. A place used in an arc but missing from ``places`` is an error here, so the place
    order (the order of marking vectors) is always the one written.

    >>> net = small_net("a=1 b", {"go": "a -> 2*b"})
    >>> net.marking_dict(net.fire(net.initial, "go"))
    {'b': 2}
    """
    b = NetBuilder(name)
    declared = []
    for word in places.split():
        m = _PLACE.match(word)
        if m is None:
            raise ValueError(f"bad place {word!r} (write id or id=tokens)")
        b.add_place(m["id"], tokens=int(m["tokens"] or 0))
        declared.append(m["id"])
    kinds, costs = dict(kinds or {}), dict(costs or {})
    for tid, spec in transitions.items():
        pre, arrow, post = spec.partition("->")
        if not arrow:
            raise ValueError(f"transition {tid}: {spec!r} has no '->'")
        kind, _, of = kinds.pop(tid, "action").partition(" of ")
        extra: dict[str, object] = {"outcome_of": of} if of else {}
        if tid in costs:
            extra["cost"] = costs.pop(tid)
        b.add_transition(tid, kind=kind, **extra)
        for pid, w in _side(pre):
            if pid not in declared:
                raise ValueError(f"transition {tid}: place {pid!r} is not declared")
            b.add_arc(pid, tid, w)
        for pid, w in _side(post):
            if pid not in declared:
                raise ValueError(f"transition {tid}: place {pid!r} is not declared")
            b.add_arc(tid, pid, w)
    if kinds or costs:
        raise ValueError(f"kinds or costs for unknown transitions: {sorted({*kinds, *costs})}")
    return b.build()


def independent_lines(n: int, length: int) -> Net:
    """``n`` objects, each moving along its own line of ``length`` places (the partial-order
    reduction's best case; the stubborn-set tests and ``benchmarks/por.py`` use it)."""
    places = " ".join(f"o{k}_{i}" + ("=1" if i == 0 else "") for k in range(n)
                      for i in range(length))
    moves = {f"m{k}_{i}": f"o{k}_{i} -> o{k}_{i + 1}" for k in range(n)
             for i in range(length - 1)}
    return small_net(places, moves, name=f"lines{n}")
