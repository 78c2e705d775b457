"""The net model: a frozen place/transition net with robot-task annotations.

A :class:`Net` is made once, by :class:`NetBuilder` (from YAML, PNML or the learner), and
validated there; afterwards it never changes. The engine works on the dense integer
matrices ``pre`` and ``post`` (shape ``|T| x |P|``) and the incidence ``C = post - pre``;
the rest of the program works on ids and names.

Markings are NumPy vectors of token counts over the places, in the net's place order.
On the command line and in files a marking is written ``p1,p2,p3`` (one token each),
``p1=2,p4`` or the name of a marking stored in the net (``initial``, ``goal``, ``mu3``).

Example
-------
>>> b = NetBuilder("tiny")
>>> b.add_place("a", tokens=1); b.add_place("b")
>>> b.add_transition("t"); b.add_arc("a", "t"); b.add_arc("t", "b")
>>> net = b.build()
>>> net.marking_dict(net.fire(net.initial, "t"))
{'b': 1}
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from petrictl.errors import InputError, NetValidationError, NotEnabled

__all__ = [
    "CHOOSABLE_KINDS",
    "TRANSITION_KINDS",
    "UNCONTROLLABLE_KINDS",
    "Action",
    "Net",
    "NetBuilder",
    "ObjectState",
    "Place",
    "Transition",
    "format_marking",
    "parse_marking",
    "parse_marking_spec",
]

TRANSITION_KINDS = ("action", "recovery", "outcome", "disturbance")
CHOOSABLE_KINDS = ("action", "recovery")
#: Kinds the world takes, never the robot: an action's other result, a change of the world.
UNCONTROLLABLE_KINDS = ("outcome", "disturbance")
#: Largest arc weight or token count a net may hold: the matrices are int64.
MAX_COUNT = 2**62

def _names(value: Any) -> tuple[str, ...]:
    """Normalise a support list (``on``/``under``) to a sorted tuple of object names."""
    if value is None:
        return ()
    if isinstance(value, str):
        return (value,)
    return tuple(sorted(str(v) for v in value))


@dataclass(frozen=True)
class ObjectState:
    """The symbolic state of one object: where it is and what it touches.

    ``at`` is the workspace region, ``on`` what it rests on (empty = the table) and
    ``under`` what rests on it. ``attrs`` holds further qualities as sorted pairs, for
    example ``(("pose", "tilted"),)`` for a block that leans on one neighbour. Two places
    with equal states are the same place (the learner relies on it).
    """

    object: str
    at: str | None = None
    on: tuple[str, ...] = ()
    under: tuple[str, ...] = ()
    attrs: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ObjectState:
        """Build from the file form ``{object, at, on, under, ...}``; other keys go to attrs."""
        if "object" not in data:
            raise ValueError("state has no 'object'")
        rest = {k: v for k, v in data.items() if k not in ("object", "at", "on", "under")}
        at = data.get("at")
        return cls(
            object=str(data["object"]),
            at=None if at is None else str(at),
            on=_names(data.get("on")),
            under=_names(data.get("under")),
            attrs=tuple(sorted((str(k), _freeze(v)) for k, v in rest.items())),
        )

    def to_dict(self) -> dict[str, Any]:
        """The file form, with lists for ``on`` and ``under``."""
        out: dict[str, Any] = {"object": self.object, "at": self.at}
        out["on"] = list(self.on)
        out["under"] = list(self.under)
        for k, v in self.attrs:
            out[k] = _thaw(v)
        return out

    def describe(self) -> str:
        """A short human phrase, e.g. ``red at R on green``."""
        words = [self.object]
        if self.at == "table":  # the abstraction's name for "in no named region"
            words.append("outside every region")
        elif self.at:
            words.append(f"at {self.at}")
        words.append(f"on {' and '.join(self.on)}" if self.on else "on the table")
        if self.under:
            words.append(f"under {' and '.join(self.under)}")
        words.extend(f"{k}={_thaw(v)}" for k, v in self.attrs)
        return " ".join(words)


@dataclass(frozen=True)
class Action:
    """What the robot does for a transition: move ``object`` to region ``to`` onto ``on``."""

    object: str
    motion: str = "move"
    to: str | None = None
    on: tuple[str, ...] = ()
    attrs: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Action:
        """Build from the file form ``{object, motion, to, on, ...}``."""
        if "object" not in data:
            raise ValueError("action has no 'object'")
        rest = {k: v for k, v in data.items() if k not in ("object", "motion", "to", "on")}
        to = data.get("to")
        return cls(
            object=str(data["object"]),
            motion=str(data.get("motion", "move")),
            to=None if to is None else str(to),
            on=_names(data.get("on")),
            attrs=tuple(sorted((str(k), _freeze(v)) for k, v in rest.items())),
        )

    def to_dict(self) -> dict[str, Any]:
        """The file form."""
        out: dict[str, Any] = {"object": self.object, "motion": self.motion, "to": self.to}
        out["on"] = list(self.on)
        for k, v in self.attrs:
            out[k] = _thaw(v)
        return out

    def describe(self) -> str:
        """A readable name, e.g. ``move red to CR``."""
        text = f"{self.motion} {self.object}"
        if self.to:
            text += f" to {self.to}"
        if self.on:
            text += f" on {' and '.join(self.on)}"
        return text


def _freeze(value: Any) -> Any:
    """Make nested lists/dicts hashable so annotations can live in frozen values."""
    if isinstance(value, Mapping):
        return tuple(sorted((str(k), _freeze(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return ("__list__", *tuple(_freeze(v) for v in value))
    return value


def _thaw(value: Any) -> Any:
    """Inverse of :func:`_freeze`."""
    if isinstance(value, tuple):
        if value and value[0] == "__list__":
            return [_thaw(v) for v in value[1:]]
        return {k: _thaw(v) for k, v in value}
    return value


@dataclass(frozen=True)
class Place:
    """A place: an object state in a task net, or any condition in a plain net."""

    id: str
    name: str | None = None
    state: ObjectState | None = None
    position: tuple[float, float] | None = None
    toolspecific: tuple[str, ...] = ()

    @property
    def label(self) -> str:
        """The name if it has one, else the id."""
        return self.name or self.id


@dataclass(frozen=True)
class Transition:
    """A transition: a robot action, a learned recovery, an outcome of an action, or a
    disturbance (a change the world makes to objects no action of the robot touched).

    ``motion`` is the learned motion model (JSON-like data, see ``petrictl.learn``);
    ``cost`` weighs the transition for ``plan --by cost``.
    """

    id: str
    name: str | None = None
    kind: str = "action"
    action: Action | None = None
    outcome_of: str | None = None
    cost: float = 1.0
    motion: Any = None
    position: tuple[float, float] | None = None
    toolspecific: tuple[str, ...] = ()

    @property
    def label(self) -> str:
        """The name if it has one, else the id."""
        return self.name or self.id

    @property
    def choosable(self) -> bool:
        """True when a planner may choose it (``action`` and ``recovery``); outcomes and
        disturbances are the world's and never chosen."""
        return self.kind in CHOOSABLE_KINDS

    @property
    def motion_model(self) -> dict[str, Any] | None:
        """The motion model as plain data (lists and dicts), or None."""
        return None if self.motion is None else _thaw(self.motion)

    def annotations(self) -> dict[str, Any]:
        """The robot-task annotations that differ from their defaults, as plain data:
        ``kind``, ``outcome_of``, ``action``, ``cost`` and ``motion``, in that order.

        Every writer stores exactly these (YAML as keys, PNML in petrictl's block).
        """
        out: dict[str, Any] = {}
        if self.kind != "action":
            out["kind"] = self.kind
        if self.outcome_of:
            out["outcome_of"] = self.outcome_of
        if self.action is not None:
            out["action"] = self.action.to_dict()
        if self.cost != 1.0:
            out["cost"] = self.cost
        if self.motion is not None:
            out["motion"] = self.motion_model
        return out


@dataclass(frozen=True, eq=False)
class Net:
    """A validated, immutable place/transition net. Build it with :class:`NetBuilder`."""

    name: str
    places: tuple[Place, ...]
    transitions: tuple[Transition, ...]
    pre: np.ndarray
    post: np.ndarray
    markings: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    description: str | None = None
    toolspecific: tuple[str, ...] = ()
    #: The scene the net was learned in, ``(file, sha256 of its bytes)``: ``petrictl run``
    #: uses it when no ``--scene`` is given and says so when the file has changed since.
    scene: tuple[str, str] | None = None

    # ----- sizes and indexes -------------------------------------------------------------
    @property
    def n_places(self) -> int:
        return len(self.places)

    @property
    def n_transitions(self) -> int:
        return len(self.transitions)

    @cached_property
    def place_ids(self) -> tuple[str, ...]:
        return tuple(p.id for p in self.places)

    @cached_property
    def transition_ids(self) -> tuple[str, ...]:
        return tuple(t.id for t in self.transitions)

    @cached_property
    def place_index(self) -> dict[str, int]:
        return {p.id: i for i, p in enumerate(self.places)}

    @cached_property
    def transition_index(self) -> dict[str, int]:
        return {t.id: i for i, t in enumerate(self.transitions)}

    @cached_property
    def incidence(self) -> np.ndarray:
        """``C = post - pre``, shape ``|T| x |P|``, read-only."""
        c = self.post - self.pre
        c.setflags(write=False)
        return c

    @cached_property
    def choosable(self) -> np.ndarray:
        """Boolean mask over transitions: which ones a planner may choose."""
        mask = np.array([t.choosable for t in self.transitions], dtype=bool)
        mask.setflags(write=False)
        return mask

    @property
    def n_arcs(self) -> int:
        """Number of arcs: non-zero entries of ``pre`` plus those of ``post``."""
        return int(np.count_nonzero(self.pre) + np.count_nonzero(self.post))

    def place(self, pid: str) -> Place:
        """The place with id ``pid`` (InputError when there is none)."""
        try:
            return self.places[self.place_index[pid]]
        except KeyError:
            raise InputError(f"no place {pid!r} in net {self.name!r}") from None

    def transition(self, tid: str) -> Transition:
        """The transition with id ``tid`` (InputError when there is none)."""
        try:
            return self.transitions[self.transition_index[tid]]
        except KeyError:
            raise InputError(f"no transition {tid!r} in net {self.name!r}") from None

    def preset(self, tid: str) -> dict[str, int]:
        """Input places of ``tid`` with their arc weights."""
        row = self.pre[self.transition_index[self.transition(tid).id]]
        return {self.places[i].id: int(row[i]) for i in np.flatnonzero(row)}

    def postset(self, tid: str) -> dict[str, int]:
        """Output places of ``tid`` with their arc weights."""
        row = self.post[self.transition_index[self.transition(tid).id]]
        return {self.places[i].id: int(row[i]) for i in np.flatnonzero(row)}

    def outcomes_of(self, tid: str) -> tuple[Transition, ...]:
        """The outcome transitions that are alternative results of ``tid``."""
        return tuple(t for t in self.transitions if t.outcome_of == tid)

    # ----- markings ----------------------------------------------------------------------
    def vector(self, tokens: Mapping[str, int]) -> np.ndarray:
        """A marking vector from ``{place: tokens}``; InputError names unknown places."""
        m = np.zeros(self.n_places, dtype=np.int64)
        unknown = [p for p in tokens if p not in self.place_index]
        if unknown:
            names = ", ".join(map(str, unknown))
            raise InputError(f"unknown place(s) {names} in net {self.name!r}")
        for p, n in tokens.items():
            m[self.place_index[p]] = int(n)
        return m

    def marking_dict(self, m: Sequence[int] | np.ndarray) -> dict[str, int]:
        """``{place: tokens}`` for the marked places of ``m``, in place order."""
        arr = np.asarray(m)
        return {self.places[i].id: int(arr[i]) for i in np.flatnonzero(arr)}

    def marking(self, name: str) -> np.ndarray:
        """The stored marking ``name`` as a vector (InputError when there is none)."""
        if name not in self.markings:
            known = ", ".join(self.markings) or "none"
            raise InputError(f"net {self.name!r} has no marking {name!r} (it has: {known})")
        return np.array(self.markings[name], dtype=np.int64)

    @property
    def initial(self) -> np.ndarray:
        """The ``initial`` marking, or all zeros when the net stores none."""
        if "initial" in self.markings:
            return self.marking("initial")
        return np.zeros(self.n_places, dtype=np.int64)

    @property
    def goal(self) -> np.ndarray | None:
        """The ``goal`` marking, or None."""
        return self.marking("goal") if "goal" in self.markings else None

    def marking_name(self, m: Sequence[int] | np.ndarray) -> str | None:
        """The name of a stored marking equal to ``m`` (``initial``/``goal`` last), or None."""
        key = tuple(int(x) for x in np.asarray(m))
        names = [n for n, v in self.markings.items() if tuple(v) == key]
        names.sort(key=lambda n: (n in ("initial", "goal"), n))
        return names[0] if names else None

    # ----- the token game ----------------------------------------------------------------
    def enabled(self, m: np.ndarray) -> list[str]:
        """Ids of the transitions enabled at ``m``."""
        ok = np.all(self.pre <= np.asarray(m)[None, :], axis=1)
        return [self.transitions[i].id for i in np.flatnonzero(ok)]

    def fire(self, m: np.ndarray, tid: str, *, step: int = 1) -> np.ndarray:
        """Fire ``tid`` at ``m`` and return the new marking; NotEnabled names missing tokens."""
        ti = self.transition_index.get(tid)
        if ti is None:
            raise InputError(f"no transition {tid!r} in net {self.name!r}")
        m = np.asarray(m, dtype=np.int64)
        need = self.pre[ti] - m
        if np.any(need > 0):
            missing = {self.places[i].id: int(need[i]) for i in np.flatnonzero(need > 0)}
            raise NotEnabled(tid, missing, step)
        return m + self.incidence[ti]

    def fire_sequence(self, m: np.ndarray, sequence: Iterable[str]) -> list[np.ndarray]:
        """Fire a sequence; returns every marking from ``m`` on (``len(sequence) + 1`` items)."""
        out = [np.asarray(m, dtype=np.int64)]
        for k, tid in enumerate(sequence, start=1):
            out.append(self.fire(out[-1], tid, step=k))
        return out

    # ----- derived nets ------------------------------------------------------------------
    def to_builder(self) -> NetBuilder:
        """A builder holding a copy of this net, for making an extended net."""
        b = NetBuilder(self.name, description=self.description, toolspecific=self.toolspecific,
                       scene=self.scene)
        for p in self.places:
            b.add_place(p.id, name=p.name, state=p.state, position=p.position,
                        toolspecific=p.toolspecific)
        for t in self.transitions:
            b.add_transition(t.id, name=t.name, kind=t.kind, action=t.action,
                             outcome_of=t.outcome_of, cost=t.cost, motion=t.motion_model,
                             position=t.position, toolspecific=t.toolspecific)
        for ti, t in enumerate(self.transitions):
            for pi in np.flatnonzero(self.pre[ti]):
                b.add_arc(self.places[pi].id, t.id, int(self.pre[ti, pi]))
            for pi in np.flatnonzero(self.post[ti]):
                b.add_arc(t.id, self.places[pi].id, int(self.post[ti, pi]))
        for name, vec in self.markings.items():
            b.set_marking(name, {self.places[i].id: int(n) for i, n in enumerate(vec) if n})
        return b

    def with_marking(self, name: str, m: np.ndarray | Mapping[str, int]) -> Net:
        """A copy of this net with marking ``name`` set to ``m``."""
        b = self.to_builder()
        b.set_marking(name, m if isinstance(m, Mapping) else self.marking_dict(m))
        return b.build()

    def same_as(self, other: Net) -> bool:
        """Structural equality: same places, transitions, arcs and markings (ids and data)."""
        return (
            self.name == other.name
            and self.places == other.places
            and self.transitions == other.transitions
            and np.array_equal(self.pre, other.pre)
            and np.array_equal(self.post, other.post)
            and dict(self.markings) == dict(other.markings)
        )


@dataclass
class _PendingArc:
    source: str
    target: str
    weight: Any
    origin: str | None


class NetBuilder:
    """Collects places, transitions, arcs and markings, then validates them into a Net.

    Each ``add_*`` call may carry an ``origin`` (for example ``"line 12"`` or
    ``"element a7"``) that validation messages quote, so a problem can be found in its
    file. :meth:`build` raises :class:`NetValidationError` listing every problem at once.
    """

    def __init__(self, name: str = "net", *, description: str | None = None,
                 toolspecific: Sequence[str] = (), scene: tuple[str, str] | None = None):
        self.name = name
        self.description = description
        self.toolspecific = tuple(toolspecific)
        self.scene = None if scene is None else (str(scene[0]), str(scene[1]))
        self._places: dict[str, dict[str, Any]] = {}
        self._transitions: dict[str, dict[str, Any]] = {}
        self._arcs: list[_PendingArc] = []
        self._markings: dict[str, tuple[Mapping[str, Any], str | None]] = {}
        self._tokens: dict[str, Any] = {}
        self._problems: list[str] = []

    # ----- collecting --------------------------------------------------------------------
    def _where(self, origin: str | None) -> str:
        return f" ({origin})" if origin else ""

    def _check_id(self, nid: Any, kind: str, origin: str | None) -> bool:
        if not isinstance(nid, str) or not nid:
            self._problems.append(f"{kind} with an empty or non-text id{self._where(origin)}")
            return False
        if nid in self._places or nid in self._transitions:
            self._problems.append(f"duplicate id {nid!r}{self._where(origin)}")
            return False
        return True

    def add_place(self, pid: str, *, name: str | None = None,
                  state: ObjectState | Mapping[str, Any] | None = None, tokens: Any = 0,
                  position: tuple[float, float] | None = None,
                  toolspecific: Sequence[str] = (), origin: str | None = None) -> None:
        """Add a place; ``tokens`` (if non-zero) go into the ``initial`` marking."""
        if not self._check_id(pid, "place", origin):
            return
        if state is not None and not isinstance(state, ObjectState):
            try:
                state = ObjectState.from_dict(state)
            except (ValueError, AttributeError, TypeError) as exc:
                self._problems.append(f"place {pid}: bad state: {exc}{self._where(origin)}")
                state = None
        self._places[pid] = dict(id=pid, name=name, state=state, position=position,
                                 toolspecific=tuple(toolspecific), origin=origin)
        if tokens not in (0, None):
            self._tokens[pid] = tokens

    def add_transition(self, tid: str, *, name: str | None = None, kind: str = "action",
                       action: Action | Mapping[str, Any] | None = None,
                       outcome_of: str | None = None, cost: Any = 1.0, motion: Any = None,
                       position: tuple[float, float] | None = None,
                       toolspecific: Sequence[str] = (), origin: str | None = None) -> None:
        """Add a transition of ``kind`` action, recovery, outcome or disturbance."""
        if not self._check_id(tid, "transition", origin):
            return
        if action is not None and not isinstance(action, Action):
            try:
                action = Action.from_dict(action)
            except (ValueError, AttributeError, TypeError) as exc:
                self._problems.append(f"transition {tid}: bad action: {exc}{self._where(origin)}")
                action = None
        self._transitions[tid] = dict(id=tid, name=name, kind=kind, action=action,
                                      outcome_of=outcome_of, cost=cost, motion=motion,
                                      position=position, toolspecific=tuple(toolspecific),
                                      origin=origin)

    def add_arc(self, source: str, target: str, weight: Any = 1, *,
                origin: str | None = None) -> None:
        """Add an arc; parallel arcs between the same pair add their weights."""
        self._arcs.append(_PendingArc(source, target, weight, origin))

    def set_marking(self, name: str, tokens: Mapping[str, Any], *,
                    origin: str | None = None) -> None:
        """Store a named marking ``{place: tokens}`` (replacing one of the same name)."""
        self._markings[name] = (dict(tokens), origin)

    def has_node(self, nid: str) -> bool:
        """True when a place or transition with this id was added."""
        return nid in self._places or nid in self._transitions

    # ----- validating --------------------------------------------------------------------
    @staticmethod
    def _as_count(value: Any) -> int | None:
        """An integer count, or None when ``value`` is not a whole number."""
        if isinstance(value, bool):
            return None
        if isinstance(value, int | np.integer):
            return int(value)
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            return int(value)
        if isinstance(value, str) and re.fullmatch(r"\s*-?\d+\s*", value):
            return int(value)
        return None

    def build(self, *, source: str | None = None) -> Net:
        """Validate everything and return the frozen Net (NetValidationError otherwise)."""
        problems = list(self._problems)
        pids = list(self._places)
        tids = list(self._transitions)
        pidx = {p: i for i, p in enumerate(pids)}
        tidx = {t: i for i, t in enumerate(tids)}
        pre = np.zeros((len(tids), len(pids)), dtype=np.int64)
        post = np.zeros((len(tids), len(pids)), dtype=np.int64)

        for arc in self._arcs:
            w = self._where(arc.origin)
            weight = self._as_count(arc.weight)
            if weight is None:
                problems.append(f"arc {arc.source}->{arc.target}: weight {arc.weight!r} "
                                f"is not an integer{w}")
                continue
            if weight <= 0:
                problems.append(f"arc {arc.source}->{arc.target}: weight {weight} "
                                f"is not positive{w}")
                continue
            if weight > MAX_COUNT:
                problems.append(f"arc {arc.source}->{arc.target}: weight {weight} is over "
                                f"the limit of 2**62{w}")
                continue
            s_p, s_t = arc.source in pidx, arc.source in tidx
            d_p, d_t = arc.target in pidx, arc.target in tidx
            if not (s_p or s_t):
                problems.append(f"arc {arc.source}->{arc.target}: unknown source "
                                f"{arc.source!r}{w}")
            elif not (d_p or d_t):
                problems.append(f"arc {arc.source}->{arc.target}: unknown target "
                                f"{arc.target!r}{w}")
            elif s_p and d_p:
                problems.append(f"arc {arc.source}->{arc.target}: joins two places{w}")
            elif s_t and d_t:
                problems.append(f"arc {arc.source}->{arc.target}: joins two transitions{w}")
            elif s_p:
                pre[tidx[arc.target], pidx[arc.source]] += weight
            else:
                post[tidx[arc.source], pidx[arc.target]] += weight

        markings: dict[str, tuple[int, ...]] = {}
        raw_markings = dict(self._markings)
        if self._tokens:
            if "initial" in raw_markings:
                problems.append("initial marking given both as place tokens and as a marking")
            else:
                raw_markings["initial"] = (self._tokens, None)
        for mname, (tokens, origin) in raw_markings.items():
            w = self._where(origin)
            vec = [0] * len(pids)
            bad = False
            for p, n in tokens.items():
                count = self._as_count(n)
                if p not in pidx:
                    problems.append(f"marking {mname}: unknown place {p!r}{w}")
                    bad = True
                elif count is None:
                    problems.append(f"marking {mname}: tokens {n!r} on {p} is not an integer{w}")
                    bad = True
                elif count < 0:
                    problems.append(f"marking {mname}: negative tokens ({count}) on {p}{w}")
                    bad = True
                elif count > MAX_COUNT:
                    problems.append(f"marking {mname}: {count} tokens on {p} is over the "
                                    f"limit of 2**62{w}")
                    bad = True
                else:
                    vec[pidx[p]] = count
            if not bad:
                markings[mname] = tuple(vec)

        transitions: list[Transition] = []
        for tid, d in self._transitions.items():
            w = self._where(d["origin"])
            kind = d["kind"]
            if kind not in TRANSITION_KINDS:
                problems.append(f"transition {tid}: kind {kind!r} is not one of "
                                f"{', '.join(TRANSITION_KINDS)}{w}")
            cost = d["cost"]
            if cost is None:
                cost = 1.0
            if isinstance(cost, bool) or not isinstance(cost, int | float) or not (
                    math.isfinite(cost) and cost >= 0):
                problems.append(f"transition {tid}: cost {cost!r} is not a non-negative number{w}")
                cost = 1.0
            of = d["outcome_of"]
            if kind == "outcome":
                if not of:
                    problems.append(f"transition {tid}: an outcome needs 'outcome_of'{w}")
                elif of not in tidx:
                    problems.append(f"transition {tid}: outcome_of names unknown "
                                    f"transition {of!r}{w}")
                elif self._transitions[of]["kind"] == "outcome":
                    problems.append(f"transition {tid}: outcome_of {of} is itself an outcome{w}")
                elif not np.array_equal(pre[tidx[tid]], pre[tidx[of]]):
                    problems.append(f"transition {tid}: its preset differs from that of {of}, "
                                    f"the action it is an outcome of{w}")
            elif of:
                problems.append(f"transition {tid}: outcome_of is only for outcome "
                                f"transitions (kind is {kind}){w}")
            transitions.append(Transition(
                id=tid, name=d["name"], kind=kind, action=d["action"], outcome_of=of,
                cost=float(cost), motion=None if d["motion"] is None else _freeze(d["motion"]),
                position=d["position"], toolspecific=d["toolspecific"]))

        if problems:
            raise NetValidationError(problems, source=source)
        places = tuple(
            Place(id=d["id"], name=d["name"], state=d["state"], position=d["position"],
                  toolspecific=d["toolspecific"])
            for d in self._places.values())
        pre.setflags(write=False)
        post.setflags(write=False)
        return Net(name=self.name, places=places, transitions=tuple(transitions), pre=pre,
                   post=post, markings=markings, description=self.description,
                   toolspecific=self.toolspecific, scene=self.scene)


# ----- markings on the command line ----------------------------------------------------
_TERM_RE = re.compile(r"^\s*([^=\s,]+)\s*(?:=\s*(-?\d+)\s*)?$")


def parse_marking_spec(text: str) -> dict[str, int] | str:
    """Parse ``p1,p2=2`` into ``{p1: 1, p2: 2}``; a bare word without ``=`` or ``,`` that is
    meant as a stored marking name is returned as the string itself for the caller to look up.

    >>> parse_marking_spec("p1,p4=2")
    {'p1': 1, 'p4': 2}
    """
    text = text.strip()
    if not text:
        return {}
    out: dict[str, int] = {}
    for term in text.split(","):
        if not term.strip():
            continue
        m = _TERM_RE.match(term)
        if not m:
            raise InputError(f"bad marking term {term.strip()!r} (write p1,p2=2 or a marking name)")
        place, count = m.group(1), m.group(2)
        n = 1 if count is None else int(count)
        if n < 0:
            raise InputError(f"negative tokens in marking term {term.strip()!r}")
        if n > MAX_COUNT:
            raise InputError(f"too many tokens in marking term {term.strip()!r} (the limit "
                             f"is 2**62)")
        out[place] = out.get(place, 0) + n
    return out


def parse_marking(net: Net, text: str) -> np.ndarray:
    """A marking vector from command-line text: a stored name, or ``p1,p2=2``.

    A single word that names a stored marking is that marking; otherwise the words are
    places. Unknown places raise InputError naming them.
    """
    stripped = text.strip()
    if stripped in net.markings:
        return net.marking(stripped)
    spec = parse_marking_spec(stripped)
    assert isinstance(spec, dict)
    unknown = [p for p in spec if p not in net.place_index]
    if unknown:
        hint = ""
        if len(spec) == 1 and "=" not in stripped:
            hint = f" and no stored marking is named {stripped!r}"
        raise InputError(f"marking {stripped!r}: unknown place(s) {', '.join(unknown)} "
                         f"in net {net.name!r}{hint}")
    return net.vector(spec)


def format_marking(net: Net, m: Sequence[int] | np.ndarray) -> str:
    """The command-line form of ``m``: ``p1,p2=2`` (``{}`` for the empty marking)."""
    d = net.marking_dict(m)
    if not d:
        return "{}"
    return ",".join(p if n == 1 else f"{p}={n}" for p, n in d.items())
