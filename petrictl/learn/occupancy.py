"""Occupancy: the constraints a demonstration shows that the object states alone do not.

A learned place is one object's state, so a transition's preset names only the objects it
moves. Two transitions that the demonstration performed one after the other become
concurrent when their presets are disjoint — and concurrency can put two objects in one
place. In a towers of Hanoi, "move large to C" needs only "large at A, nothing on it"; the
net then lets it fire while the small block still stands at C, where the demonstration
had moved it away first. The world forbids what the net allows.

The learner keeps what the demonstration showed, at the depth it was shown:

* a **region on the table** holds the objects the demonstrations had there together and
  no other combination (:func:`crowded`; a region several objects share in a rest, as a
  row of blocks, stays shared);
* a **support** must be free: already kept by the states, since putting a block on
  another consumes the support's state with nothing on it;
* where a firing would crowd a region, the transition gets a **context**: the state the
  crowding object had in the demonstration when the transition was performed, as a
  side condition (an arc from the place and back). The demonstrated order is kept there
  and only there; a transition demonstrated in several contexts becomes one transition
  per context (the same action).

:func:`crowding_firings` finds the firings that crowd a region in a net's reachability
graph; the learner (:func:`petrictl.learn.induction.induce`) adds contexts until none is
left.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from petrictl.analysis.statespace import explore
from petrictl.learn.abstraction import OFF_REGION
from petrictl.net import Net, ObjectState

__all__ = ["Crowding", "crowded", "crowding_firings", "shown_together"]

#: Markings explored when looking for crowding firings (a learned net has far fewer).
MAX_STATES = 200_000


def crowded(states: Iterable[ObjectState]) -> dict[str, frozenset[str]]:
    """Per named region, the objects resting on the table there, where two or more do.

    Outside every region (:data:`OFF_REGION`) is not one place, so it never crowds."""
    out: dict[str, set[str]] = {}
    for s in states:
        if s.at is not None and s.at != OFF_REGION and not s.on:
            out.setdefault(s.at, set()).add(s.object)
    return {r: frozenset(objs) for r, objs in out.items() if len(objs) > 1}


def shown_together(rests: Iterable[Mapping[str, ObjectState]]
                   ) -> dict[str, list[frozenset[str]]]:
    """Per region, the sets of objects the demonstrations had on the table there together."""
    shown: dict[str, list[frozenset[str]]] = {}
    for rest in rests:
        for region, objs in crowded(rest.values()).items():
            shown.setdefault(region, []).append(objs)
    return shown


@dataclass(frozen=True)
class Crowding:
    """A firing of ``transition`` that puts ``intruders`` in ``region`` with what it moves,
    a combination no demonstration showed; ``witness`` is a firing sequence from the
    initial marking that ends with it."""

    transition: str
    region: str
    intruders: frozenset[str]
    witness: tuple[str, ...]


def _states(net: Net, m: np.ndarray) -> list[ObjectState]:
    return [net.places[i].state for i in np.flatnonzero(m)
            if net.places[i].state is not None]


def _crowding(net: Net, tid: str, before: np.ndarray, after: np.ndarray,
              shown: Mapping[str, Sequence[frozenset[str]]]) -> tuple[str, frozenset[str]] | None:
    """The region and intruders of one firing that crowds a region, or None."""
    moved = {s.object for p in net.preset(tid) if (s := net.place(p).state) is not None}
    landed = {s.at for p in net.postset(tid) if (s := net.place(p).state) is not None
              and not s.on}
    was = crowded(_states(net, before))
    for region, objs in crowded(_states(net, after)).items():
        if region not in landed or was.get(region) == objs:
            continue
        if any(objs <= ok for ok in shown.get(region, ())):
            continue
        intruders = frozenset(objs - moved)
        if intruders:
            return region, intruders
    return None


def crowding_firings(net: Net, shown: Mapping[str, Sequence[frozenset[str]]], *,
                     max_states: int = MAX_STATES) -> list[Crowding]:
    """Every transition with a reachable firing that crowds a region (the first such
    firing in breadth-first order, per transition), in transition order.

    ``shown`` is :func:`shown_together` of the demonstrations. The graph is explored up to
    ``max_states`` markings; what lies beyond is not looked at."""
    ss = explore(net, max_states=max_states)
    found: dict[str, Crowding] = {}
    for k in range(ss.n_edges()):
        tid = net.transitions[int(ss.tr[k])].id
        if tid in found:
            continue
        src, dst = int(ss.src[k]), int(ss.dst[k])
        hit = _crowding(net, tid, ss.marking(src), ss.marking(dst), shown)
        if hit is not None:
            found[tid] = Crowding(tid, hit[0], hit[1], (*ss.path_to(src), tid))
    return [found[t.id] for t in net.transitions if t.id in found]
