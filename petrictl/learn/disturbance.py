"""Which error is it: an outcome of the failed action, a disturbance, or both (mixed)?

When the robot sees a state its net does not know, the objects fall in three groups:

* the objects of the failed action ``T`` (its preset's objects): when any of them is not
  where ``T`` was meant to put it, the error is (in part) an **outcome** of ``T``;
* the other objects whose observed state differs from their state in the marking the
  robot expected: something else moved them — a person, a knock — and the error is (in
  part) a **disturbance**;
* every other object is where the robot expected it.

The expected marking is the marking the net predicts: after ``T``, the marking before it
with ``T`` fired; before the first action, the initial marking (or the last marking the
robot observed). :func:`classify` works on plain data (place ids and object states), so it
is unit-tested on hand-made observations; :mod:`petrictl.learn.recovery` builds the
transitions from it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from petrictl.errors import InputError
from petrictl.net import Net, ObjectState

__all__ = ["Classification", "classify", "expected_places"]

OUTCOME = "outcome"
DISTURBANCE = "disturbance"
MIXED = "mixed"
NO_ERROR = "none"


@dataclass(frozen=True)
class Classification:
    """The verdict of :func:`classify`.

    ``kind`` is ``outcome``, ``disturbance``, ``mixed`` or ``none`` (every object is where
    the robot expected it). ``outcome_objects`` are the failed action's objects (all of
    them, when the outcome part exists: an outcome has the action's whole preset);
    ``disturbed`` the other objects that changed, with ``expected`` mapping each object
    to the place it was expected in.
    """

    kind: str
    failed: str | None
    outcome_objects: tuple[str, ...]
    disturbed: tuple[str, ...]
    expected: Mapping[str, str]

    def describe(self) -> str:
        """``a disturbance of yellow``, ``an outcome of t2 (red) and a disturbance of blue``."""
        parts = []
        if self.outcome_objects:
            parts.append(f"an outcome of {self.failed} ({', '.join(self.outcome_objects)})")
        if self.disturbed:
            parts.append(f"a disturbance of {', '.join(self.disturbed)}")
        return " and ".join(parts) or "no error"


def _object_of(net: Net, pid: str) -> str:
    state = net.place(pid).state
    if state is None:
        raise InputError(f"place {pid} carries no object state, so an observation cannot "
                         f"be matched to it")
    return state.object


def expected_places(net: Net, expected: Mapping[str, int]) -> dict[str, str]:
    """Each object's place in the expected marking ``{place: tokens}`` (InputError when an
    object holds no token or several: a task net holds one per object)."""
    out: dict[str, str] = {}
    for pid, n in expected.items():
        if not n:
            continue
        obj = _object_of(net, pid)
        if n != 1 or obj in out:
            raise InputError(f"the expected marking holds {obj} more than once "
                             f"({out.get(obj, pid)}, {pid})")
        out[obj] = pid
    return out


def action_objects(net: Net, failed: str | None) -> tuple[str, ...]:
    """The objects of ``failed``'s preset, in place order (none before the first action)."""
    if failed is None:
        return ()
    return tuple(dict.fromkeys(_object_of(net, p) for p in net.preset(failed)))


def classify(net: Net, observed: Mapping[str, ObjectState | None],
             expected: Mapping[str, int], failed: str | None,
             objects: Sequence[str] | None = None) -> Classification:
    """Decide which objects changed against the expected marking, and so the error's kind.

    ``observed`` maps each object to its observed state; ``expected`` is the marking the
    robot expected (``{place: tokens}``; after ``failed``, its output places are in it);
    ``failed`` is the action just performed, or None before the first action. An object
    changed when its observed state is not the state of its expected place.
    """
    where = expected_places(net, expected)
    objects = list(objects) if objects is not None else list(where)
    missing = [o for o in objects if o not in where]
    if missing:
        raise InputError(f"the expected marking has no place for {', '.join(missing)}")
    t_objs = action_objects(net, failed)
    changed = [o for o in objects if observed.get(o) != net.place(where[o]).state]
    t_changed = any(o in t_objs for o in changed)
    disturbed = tuple(o for o in changed if o not in t_objs)
    kind = (MIXED if t_changed and disturbed else OUTCOME if t_changed
            else DISTURBANCE if disturbed else NO_ERROR)
    return Classification(kind=kind, failed=failed,
                          outcome_objects=t_objs if t_changed else (),
                          disturbed=disturbed, expected={o: where[o] for o in objects})
