"""The net model: a frozen place/transition net with robot-task annotations.

A :class:`Net` is made once, by :class:`NetBuilder` (from YAML, PNML or the learner), and
validated there; afterwards it never changes. The engine works on sparse rows of arc
weights, :attr:`Net.pre_arcs`, :attr:`Net.post_arcs` and the incidence :attr:`Net.inc_arcs`
(``C = post - pre``), so memory grows with the arcs, not with ``|T| x |P|``; small nets
also offer the dense matrices ``pre``, ``post`` and ``incidence``. The rest of the program
works on ids and names.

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

from petrictl.deadline import check as check_deadline
from petrictl.errors import InputError, NetValidationError, NotEnabled

__all__ = [
    "CHOOSABLE_KINDS",
    "DENSE_LIMIT",
    "TRANSITION_KINDS",
    "UNCONTROLLABLE_KINDS",
    "Action",
    "Arcs",
    "Net",
    "NetBuilder",
    "ObjectState",
    "Place",
    "Transition",
    "format_marking",
    "marking_text",
    "parse_marking",
    "parse_marking_spec",
    "ragged_take",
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
        """A short human phrase, e.g. ``red at R on green`` (``cup at R in tray``)."""
        words = [self.object]
        if self.at == "table":  # the abstraction's name for "in no named region"
            words.append("outside every region")
        elif self.at:
            words.append(f"at {self.at}")
        inside = dict(self.attrs).get("in")
        if inside is not None:  # in a container: on its floor, or on what is in it
            words.append(f"in {inside}")
            if self.on:
                words.append(f"on {' and '.join(self.on)}")
        else:
            words.append(f"on {' and '.join(self.on)}" if self.on else "on the table")
        if self.under:
            words.append(f"under {' and '.join(self.under)}")
        words.extend(f"{k}={_thaw(v)}" for k, v in self.attrs if k != "in")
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
        """A readable name, e.g. ``move red to CR`` (``move cup to R in tray``)."""
        text = f"{self.motion} {self.object}"
        if self.to:
            text += f" to {self.to}"
        inside = dict(self.attrs).get("in")
        if inside is not None:
            text += f" in {inside}"
        if self.on:
            text += f" on {' and '.join(self.on)}"
        if dict(self.attrs).get("pose") == "lying":
            text += " lying"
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


# ----- sparse arc storage ------------------------------------------------------------------
#: Nets with more matrix cells than this never get a dense |T| x |P| view (an InputError
#: says so): 4 million int64 cells is 32 MB per matrix.
DENSE_LIMIT = 4_000_000


def ragged_take(indptr: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The given rows' entries of a ragged array (row ``r`` is ``indptr[r]:indptr[r + 1]``
    of its flat data, as in :class:`Arcs`), one row after another: each row's length, and
    the flat positions of its entries, without a Python loop.

    >>> ragged_take(np.array([0, 2, 2, 5]), np.array([2, 0]))
    (array([3, 2]), array([2, 3, 4, 0, 1]))
    """
    rows = np.asarray(rows, dtype=np.int64)
    start = indptr[rows]
    lens = indptr[rows + 1] - start
    take = np.repeat(start - (np.cumsum(lens) - lens), lens) + np.arange(int(lens.sum()))
    return lens, take


@dataclass(frozen=True, eq=False)
class Arcs:
    """Sparse rows of arc weights (compressed sparse rows): transition ``t``'s entries are
    ``index[indptr[t]:indptr[t + 1]]`` (place indices, ascending) with ``weight``.

    Memory is proportional to the number of arcs, so a net with 50,000 nodes costs a few
    megabytes, where dense ``|T| x |P|`` matrices would cost gigabytes.
    """

    indptr: np.ndarray
    index: np.ndarray
    weight: np.ndarray
    n_cols: int

    @classmethod
    def from_entries(cls, entries: Mapping[tuple[int, int], int], n_rows: int,
                     n_cols: int) -> Arcs:
        """Build from ``{(row, col): weight}`` (zero weights are dropped)."""
        items = sorted((k, w) for k, w in entries.items() if w)
        rows = np.fromiter((k[0] for k, _ in items), dtype=np.int64, count=len(items))
        cols = np.fromiter((k[1] for k, _ in items), dtype=np.int64, count=len(items))
        wts = np.fromiter((w for _, w in items), dtype=np.int64, count=len(items))
        return cls.from_arrays(rows, cols, wts, n_rows, n_cols)

    @classmethod
    def from_arrays(cls, rows: np.ndarray, cols: np.ndarray, weights: np.ndarray,
                    n_rows: int, n_cols: int) -> Arcs:
        """Build from parallel arrays sorted by (row, col) without duplicates or zeros."""
        indptr = np.zeros(n_rows + 1, dtype=np.int64)
        if len(rows):
            np.cumsum(np.bincount(rows, minlength=n_rows), out=indptr[1:])
        index = np.asarray(cols, dtype=np.int64)
        weight = np.asarray(weights, dtype=np.int64)
        for a in (indptr, index, weight):
            a.setflags(write=False)
        return cls(indptr, index, weight, int(n_cols))

    @property
    def n_rows(self) -> int:
        return len(self.indptr) - 1

    @property
    def nnz(self) -> int:
        """Number of stored (non-zero) entries."""
        return len(self.index)

    def row(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """``(columns, weights)`` of row ``r``."""
        a, b = int(self.indptr[r]), int(self.indptr[r + 1])
        return self.index[a:b], self.weight[a:b]

    def row_dict(self, r: int) -> dict[int, int]:
        """Row ``r`` as ``{column: weight}``."""
        cols, wts = self.row(r)
        return {int(c): int(w) for c, w in zip(cols, wts, strict=True)}

    def rows(self) -> np.ndarray:
        """The row of every stored entry (parallel to ``index``)."""
        return np.repeat(np.arange(self.n_rows, dtype=np.int64), np.diff(self.indptr))

    def dense(self) -> np.ndarray:
        """The dense ``n_rows x n_cols`` matrix (read-only)."""
        out = np.zeros((self.n_rows, self.n_cols), dtype=np.int64)
        out[self.rows(), self.index] = self.weight
        out.setflags(write=False)
        return out

    def minus(self, other: Arcs) -> Arcs:
        """``self - other`` entry by entry (zeros dropped), e.g. the incidence post - pre."""
        rows = np.concatenate([self.rows(), other.rows()])
        cols = np.concatenate([self.index, other.index])
        wts = np.concatenate([self.weight, -other.weight])
        key = rows * max(1, self.n_cols) + cols
        uniq, inv = np.unique(key, return_inverse=True)
        sums = np.zeros(len(uniq), dtype=np.int64)
        np.add.at(sums, inv, wts)
        keep = sums != 0
        uniq, sums = uniq[keep], sums[keep]
        n = max(1, self.n_cols)
        return Arcs.from_arrays(uniq // n, uniq % n, sums, self.n_rows, self.n_cols)

    def dot(self, vec: np.ndarray) -> np.ndarray:
        """The matrix times ``vec`` (one entry per row), e.g. how much each transition
        changes the weighted token sum ``vec`` when ``self`` is the incidence."""
        vec = np.asarray(vec)
        out = np.zeros(self.n_rows, dtype=np.result_type(vec.dtype, np.int64))
        if self.nnz:
            np.add.at(out, self.rows(), self.weight * vec[self.index])
        return out

    def select(self, rows: np.ndarray) -> Arcs:
        """The sub-matrix of the given row indices (in that order)."""
        rows = np.asarray(rows, dtype=np.int64)
        lens = np.diff(self.indptr)[rows]
        starts = self.indptr[rows]
        take = (np.repeat(starts - np.concatenate([[0], np.cumsum(lens)[:-1]]), lens)
                + np.arange(int(lens.sum()))) if len(rows) else np.zeros(0, np.int64)
        new_rows = np.repeat(np.arange(len(rows), dtype=np.int64), lens)
        return Arcs.from_arrays(new_rows, self.index[take], self.weight[take], len(rows),
                                self.n_cols)

    def all_le(self, cols: np.ndarray) -> np.ndarray:
        """Per row and column of ``cols`` (shape ``(n_cols, n)``): whether every entry of the
        row is ``<=`` that column, i.e. which transitions ``n`` markings enable.
        Returns bools of shape ``(n_rows, n)``."""
        return self.all_le_rows(np.asarray(cols).T).T

    @cached_property
    def by_length(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The rows grouped by their number of entries ``k >= 1``: ``(rows, columns (r, k),
        weights (r, k))`` per group, so a test over every row is ``k`` gathers a group."""
        sizes = np.diff(self.indptr)
        out = []
        for k in np.unique(sizes[sizes > 0]):
            rows = np.flatnonzero(sizes == k)
            take = self.indptr[rows][:, None] + np.arange(k)[None, :]
            out.append((rows, self.index[take], self.weight[take]))
        return out

    def all_le_rows(self, marks: np.ndarray) -> np.ndarray:
        """:meth:`all_le` for markings given as rows ``(n, n_cols)``: bools ``(n, n_rows)``,
        True where marking ``i`` holds at least row ``r``'s weight on every entry."""
        n = marks.shape[0]
        out = np.ones((n, self.n_rows), dtype=bool)
        if not self.nnz or not n:
            return out
        wide = int(self.weight.max()) > np.iinfo(marks.dtype).max
        for rows, cols, wts in self.by_length:
            w = wts if wide else wts.astype(marks.dtype)
            ok = (marks[:, cols[:, 0]] if not wide
                  else marks[:, cols[:, 0]].astype(np.int64)) >= w[:, 0]
            for j in range(1, cols.shape[1]):
                got = marks[:, cols[:, j]]
                ok &= (got.astype(np.int64) if wide else got) >= w[:, j]
            out[:, rows] = ok
        return out

    def spread(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The entries of the given rows, one after another: ``(position in rows, column,
        weight)``, e.g. to add each state's transition delta to a copy of its parent."""
        lens, take = ragged_take(self.indptr, rows)
        at = np.repeat(np.arange(len(lens), dtype=np.int64), lens)
        return at, self.index[take], self.weight[take]

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """``A @ x`` for a vector over the columns (one value per row)."""
        prod = self.weight * np.asarray(x, dtype=np.int64)[self.index]
        out = np.zeros(self.n_rows, dtype=np.int64)
        np.add.at(out, self.rows(), prod)
        return out

    def rmatvec(self, y: np.ndarray) -> np.ndarray:
        """``y @ A`` for a vector over the rows (one value per column)."""
        prod = self.weight * np.asarray(y, dtype=np.int64)[self.rows()]
        out = np.zeros(self.n_cols, dtype=np.int64)
        np.add.at(out, self.index, prod)
        return out

    def scipy(self) -> Any:
        """The matrix as a SciPy CSR matrix (imports SciPy)."""
        from scipy.sparse import csr_matrix

        return csr_matrix((self.weight, self.index, self.indptr),
                          shape=(self.n_rows, self.n_cols))

    def same_as(self, other: Arcs) -> bool:
        """Equal shapes and entries."""
        return (self.n_cols == other.n_cols and np.array_equal(self.indptr, other.indptr)
                and np.array_equal(self.index, other.index)
                and np.array_equal(self.weight, other.weight))


@dataclass(frozen=True, eq=False)
class Net:
    """A validated, immutable place/transition net. Build it with :class:`NetBuilder`."""

    name: str
    places: tuple[Place, ...]
    transitions: tuple[Transition, ...]
    pre_arcs: Arcs
    post_arcs: Arcs
    markings: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    description: str | None = None
    toolspecific: tuple[str, ...] = ()
    #: The scene the net was learned in, ``(file, sha256 of its bytes)``: ``petrictl run``
    #: uses it when no ``--scene`` is given and says so when the file has changed since.
    scene: tuple[str, str] | None = None
    #: Named queries (``name -> 'AG EF goal'``) that ``check`` answers with its rules.
    properties: Mapping[str, str] = field(default_factory=dict)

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

    def _dense(self, arcs: Arcs, what: str) -> np.ndarray:
        cells = self.n_places * self.n_transitions
        if cells > DENSE_LIMIT:
            raise InputError(f"net {self.name!r} is too large for a dense {what} matrix "
                             f"({self.n_transitions:,} x {self.n_places:,}); this analysis "
                             f"needs one")
        return arcs.dense()

    @cached_property
    def pre(self) -> np.ndarray:
        """Dense ``pre`` (``|T| x |P|``, read-only), for small nets only (see
        :data:`DENSE_LIMIT`); the engine uses :attr:`pre_arcs`."""
        return self._dense(self.pre_arcs, "pre")

    @cached_property
    def post(self) -> np.ndarray:
        """Dense ``post`` (``|T| x |P|``, read-only), for small nets only."""
        return self._dense(self.post_arcs, "post")

    @cached_property
    def incidence(self) -> np.ndarray:
        """Dense ``C = post - pre``, shape ``|T| x |P|``, read-only; small nets only."""
        return self._dense(self.inc_arcs, "incidence")

    @cached_property
    def inc_arcs(self) -> Arcs:
        """The incidence ``C = post - pre`` as sparse rows."""
        return self.post_arcs.minus(self.pre_arcs)

    @property
    def dense_ok(self) -> bool:
        """True when the net is small enough for the dense matrix views."""
        return self.n_places * self.n_transitions <= DENSE_LIMIT

    @cached_property
    def choosable(self) -> np.ndarray:
        """Boolean mask over transitions: which ones a planner may choose."""
        mask = np.array([t.choosable for t in self.transitions], dtype=bool)
        mask.setflags(write=False)
        return mask

    @property
    def n_arcs(self) -> int:
        """Number of arcs: non-zero entries of ``pre`` plus those of ``post``."""
        return self.pre_arcs.nnz + self.post_arcs.nnz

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
        row = self.pre_arcs.row_dict(self.transition_index[self.transition(tid).id])
        return {self.places[i].id: w for i, w in row.items()}

    def postset(self, tid: str) -> dict[str, int]:
        """Output places of ``tid`` with their arc weights."""
        row = self.post_arcs.row_dict(self.transition_index[self.transition(tid).id])
        return {self.places[i].id: w for i, w in row.items()}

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
        ok = self.pre_arcs.all_le(np.asarray(m, dtype=np.int64)[:, None])[:, 0]
        return [self.transitions[i].id for i in np.flatnonzero(ok)]

    def fire(self, m: np.ndarray, tid: str, *, step: int = 1) -> np.ndarray:
        """Fire ``tid`` at ``m`` and return the new marking; NotEnabled names missing tokens."""
        ti = self.transition_index.get(tid)
        if ti is None:
            raise InputError(f"no transition {tid!r} in net {self.name!r}")
        m = np.asarray(m, dtype=np.int64)
        cols, wts = self.pre_arcs.row(ti)
        need = wts - m[cols]
        if np.any(need > 0):
            missing = {self.places[int(c)].id: int(n)
                       for c, n in zip(cols, need, strict=True) if n > 0}
            raise NotEnabled(tid, missing, step)
        out = m.copy()
        cols, wts = self.inc_arcs.row(ti)
        out[cols] += wts
        return out

    def fire_sequence(self, m: np.ndarray, sequence: Iterable[str]) -> list[np.ndarray]:
        """Fire a sequence; returns every marking from ``m`` on (``len(sequence) + 1`` items)."""
        out = [np.asarray(m, dtype=np.int64)]
        for k, tid in enumerate(sequence, start=1):
            out.append(self.fire(out[-1], tid, step=k))
        return out

    # ----- derived nets ------------------------------------------------------------------
    def places_builder(self) -> NetBuilder:
        """A builder holding this net's name, annotations and places, with no transitions
        (a flattened hierarchy adds its own)."""
        b = NetBuilder(self.name, description=self.description, toolspecific=self.toolspecific,
                       scene=self.scene)
        for p in self.places:
            b.add_place(p.id, name=p.name, state=p.state, position=p.position,
                        toolspecific=p.toolspecific)
        return b

    def to_builder(self) -> NetBuilder:
        """A builder holding a copy of this net, for making an extended net."""
        b = self.places_builder()
        for t in self.transitions:
            b.add_transition(t.id, name=t.name, kind=t.kind, action=t.action,
                             outcome_of=t.outcome_of, cost=t.cost, motion=t.motion_model,
                             position=t.position, toolspecific=t.toolspecific)
        for ti, t in enumerate(self.transitions):
            for pi, w in self.pre_arcs.row_dict(ti).items():
                b.add_arc(self.places[pi].id, t.id, w)
            for pi, w in self.post_arcs.row_dict(ti).items():
                b.add_arc(t.id, self.places[pi].id, w)
        for name, vec in self.markings.items():
            b.set_marking(name, {self.places[i].id: int(n) for i, n in enumerate(vec) if n})
        for name, text in self.properties.items():
            b.set_property(name, text)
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
            and self.pre_arcs.same_as(other.pre_arcs)
            and self.post_arcs.same_as(other.post_arcs)
            and dict(self.markings) == dict(other.markings)
            and dict(self.properties) == dict(other.properties)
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
        self._properties: dict[str, str] = {}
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

    def set_property(self, name: str, query: str, *, origin: str | None = None) -> None:
        """Store a named query (``'AG EF goal'``) for ``check`` to answer."""
        if not isinstance(query, str) or not query.strip():
            self._problems.append(f"property {name}: the query is not a text{self._where(origin)}")
            return
        self._properties[str(name)] = query.strip()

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

    def build(self, *, source: str | None = None, deadline: float | None = None) -> Net:
        """Validate everything and return the frozen Net (NetValidationError otherwise;
        BudgetExceeded when ``deadline``, a :func:`time.monotonic` value, passes first)."""
        problems = list(self._problems)
        pidx = {p: i for i, p in enumerate(self._places)}
        tidx = {t: i for i, t in enumerate(self._transitions)}
        pre, post = self._build_arcs(pidx, tidx, problems, source, deadline)
        markings = self._build_markings(pidx, problems)
        transitions = self._build_transitions(tidx, pre, problems, source, deadline)
        if problems:
            raise NetValidationError(problems, source=source)
        places = tuple(
            Place(id=d["id"], name=d["name"], state=d["state"], position=d["position"],
                  toolspecific=d["toolspecific"])
            for d in self._places.values())
        check_deadline(deadline, source)
        pre_arcs = Arcs.from_entries(pre, len(tidx), len(pidx))
        post_arcs = Arcs.from_entries(post, len(tidx), len(pidx))
        return Net(name=self.name, places=places, transitions=tuple(transitions),
                   pre_arcs=pre_arcs, post_arcs=post_arcs, markings=markings,
                   description=self.description, toolspecific=self.toolspecific,
                   properties=dict(self._properties), scene=self.scene)

    def _build_arcs(self, pidx: dict[str, int], tidx: dict[str, int], problems: list[str],
                    source: str | None, deadline: float | None
                    ) -> tuple[dict[tuple[int, int], int], dict[tuple[int, int], int]]:
        """The arcs as ``{(transition, place): weight}`` pre and post maps (parallel arcs
        add up); what is wrong with them goes to ``problems``."""
        pre: dict[tuple[int, int], int] = {}
        post: dict[tuple[int, int], int] = {}
        for k, arc in enumerate(self._arcs):
            if not k & 4095:
                check_deadline(deadline, source)
            w = self._where(arc.origin)
            weight = self._as_count(arc.weight)
            name = f"arc {arc.source}->{arc.target}"
            if weight is None:
                problems.append(f"{name}: weight {arc.weight!r} is not an integer{w}")
                continue
            if weight <= 0:
                problems.append(f"{name}: weight {weight} is not positive{w}")
                continue
            if weight > MAX_COUNT:
                problems.append(f"{name}: weight {weight} is over the limit of 2**62{w}")
                continue
            s_p, s_t = arc.source in pidx, arc.source in tidx
            d_p, d_t = arc.target in pidx, arc.target in tidx
            if not (s_p or s_t):
                problems.append(f"{name}: unknown source {arc.source!r}{w}")
            elif not (d_p or d_t):
                problems.append(f"{name}: unknown target {arc.target!r}{w}")
            elif s_p and d_p:
                problems.append(f"{name}: joins two places{w}")
            elif s_t and d_t:
                problems.append(f"{name}: joins two transitions{w}")
            elif s_p:
                key = (tidx[arc.target], pidx[arc.source])
                pre[key] = pre.get(key, 0) + weight
            else:
                key = (tidx[arc.source], pidx[arc.target])
                post[key] = post.get(key, 0) + weight
        return pre, post

    def _build_markings(self, pidx: dict[str, int],
                        problems: list[str]) -> dict[str, tuple[int, ...]]:
        """The named markings as vectors (``initial`` from the place tokens); what is
        wrong with them goes to ``problems``."""
        markings: dict[str, tuple[int, ...]] = {}
        raw_markings = dict(self._markings)
        if self._tokens:
            if "initial" in raw_markings:
                problems.append("initial marking given both as place tokens and as a marking")
            else:
                raw_markings["initial"] = (self._tokens, None)
        for mname, (tokens, origin) in raw_markings.items():
            w = self._where(origin)
            vec = [0] * len(pidx)
            bad = False
            for p, n in tokens.items():
                count = self._as_count(n)
                if p not in pidx:
                    problems.append(f"marking {mname}: unknown place {p!r}{w}")
                elif count is None:
                    problems.append(f"marking {mname}: tokens {n!r} on {p} is not an integer{w}")
                elif count < 0:
                    problems.append(f"marking {mname}: negative tokens ({count}) on {p}{w}")
                elif count > MAX_COUNT:
                    problems.append(f"marking {mname}: {count} tokens on {p} is over the "
                                    f"limit of 2**62{w}")
                else:
                    vec[pidx[p]] = count
                    continue
                bad = True
            if not bad:
                markings[mname] = tuple(vec)
        return markings

    def _build_transitions(self, tidx: dict[str, int], pre: dict[tuple[int, int], int],
                           problems: list[str], source: str | None,
                           deadline: float | None) -> list[Transition]:
        """The transitions, checked (kind, cost, outcome_of); problems to ``problems``."""
        transitions: list[Transition] = []
        for k, (tid, d) in enumerate(self._transitions.items()):
            if not k & 4095:
                check_deadline(deadline, source)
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
            self._check_outcome(tid, d, tidx, pre, problems, w)
            transitions.append(Transition(
                id=tid, name=d["name"], kind=kind, action=d["action"], outcome_of=d["outcome_of"],
                cost=float(cost), motion=None if d["motion"] is None else _freeze(d["motion"]),
                position=d["position"], toolspecific=d["toolspecific"]))
        return transitions

    def _check_outcome(self, tid: str, d: dict[str, Any], tidx: dict[str, int],
                       pre: dict[tuple[int, int], int], problems: list[str], w: str) -> None:
        """Problems with ``outcome_of``: only outcomes have one, naming a non-outcome
        transition with the same preset."""
        of, kind = d["outcome_of"], d["kind"]
        if kind == "outcome":
            if not of:
                problems.append(f"transition {tid}: an outcome needs 'outcome_of'{w}")
            elif of not in tidx:
                problems.append(f"transition {tid}: outcome_of names unknown "
                                f"transition {of!r}{w}")
            elif self._transitions[of]["kind"] == "outcome":
                problems.append(f"transition {tid}: outcome_of {of} is itself an outcome{w}")
            elif _row(pre, tidx[tid]) != _row(pre, tidx[of]):
                problems.append(f"transition {tid}: its preset differs from that of {of}, "
                                f"the action it is an outcome of{w}")
        elif of:
            problems.append(f"transition {tid}: outcome_of is only for outcome "
                            f"transitions (kind is {kind}){w}")


def _row(entries: Mapping[tuple[int, int], int], r: int) -> dict[int, int]:
    """Row ``r`` of a ``{(row, col): weight}`` matrix (a scan; used for the few outcomes)."""
    return {c: w for (rr, c), w in entries.items() if rr == r and w}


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


def marking_text(tokens: Mapping[str, int] | None) -> str:
    """The one text form of a marking given as ``{place: tokens}`` (the marked places):
    ``p1,p2=2``, ``{}`` for the empty marking. :func:`parse_marking` reads it back.

    >>> marking_text({"p1": 1, "p2": 2}), marking_text({})
    ('p1,p2=2', '{}')
    """
    if not tokens:
        return "{}"
    return ",".join(p if n == 1 else f"{p}={n}" for p, n in tokens.items())


def format_marking(net: Net, m: Sequence[int] | np.ndarray, *, named: bool = False) -> str:
    """The command-line form of ``m``: ``p1,p2=2`` (``{}`` for the empty marking); with
    ``named``, followed by the net's stored name for it in brackets (``p1,p2 [mu1]``)."""
    text = marking_text(net.marking_dict(m))
    if named:
        name = net.marking_name(m)
        if name:
            return f"{text} [{name}]"
    return text
