"""Run logs: every observation, marking, plan, action, error and learned extension of a run.

A run log is a JSON-lines file, one event per line, so a run can be replayed and audited
(``docs/formats.md``, "Run logs"); a ``.mcap`` path writes the same events as MCAP
(:mod:`petrictl.run.mcaplog`). Each kind of event is a typed record (:class:`Event` and its
subclasses, :data:`EVENT_TYPES`): the loop builds them, the log writes their dict form, and
:func:`as_event` reads a line back into one. Every line is an object with these keys:

``v``
    the log format version, :data:`RUNLOG_VERSION`;
``seq``
    the event's number, 0, 1, 2, ... in order;
``t``
    seconds of wall time since the run started;
``event``
    one of :data:`EVENTS`; the other keys depend on it (see :data:`EVENT_KEYS`).

The first event is ``start`` (net, goal, options, seed and library versions) and the last
is ``verdict`` (``reached_goal``, ``verdict``, ``reason``; the reason ``interrupted`` after
a Ctrl-C). The file is rewritten atomically (:func:`petrictl.fsutil.atomic_write`) at the
start, after every action and lesson and at the end, so a reader never sees half a line,
and an interrupted run keeps what happened up to its last action.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import UnionType
from typing import Any, ClassVar, Union, get_args, get_origin, get_type_hints

from petrictl.errors import FormatError
from petrictl.fsutil import atomic_write
from petrictl.jsonable import json_default, json_lines
from petrictl.scenario.recording import library_versions  # the one definition, re-exported

__all__ = [
    "EVENTS",
    "EVENT_KEYS",
    "EVENT_TYPES",
    "OPTIONAL_BASE_KEYS",
    "OPTIONAL_KEYS",
    "RUNLOG_VERSION",
    "ActionEvent",
    "AskEvent",
    "ErrorEvent",
    "Event",
    "LearnedEvent",
    "ObservationEvent",
    "PerturbationEvent",
    "PlanEvent",
    "RunLog",
    "StartEvent",
    "TeachEvent",
    "VerdictEvent",
    "as_event",
    "event_schemas",
    "library_versions",
    "read_events",
    "read_runlog",
    "runlog_schema",
    "validate_event",
    "video_stamped",
    "video_time",
]

RUNLOG_VERSION = 1


#: A field's metadata for a key some events of a kind carry: absent from a log is fine,
#: and left out of the event when None (``_WRITTEN``: written as null then).
_OPTIONAL = {"optional": True, "omit": True}
_WRITTEN = {"optional": True, "omit": False}


@dataclass(frozen=True)
class Event:
    """One event of a run log, typed: the loop builds these, the log writes their
    :meth:`to_dict`, the MCAP writer gives each kind its JSON schema (:meth:`json_schema`),
    and the viewer and :mod:`petrictl.run.words` read them back (:func:`as_event`)."""

    KIND: ClassVar[str] = ""

    def to_dict(self) -> dict[str, Any]:
        """The event as a log line's keys (without v, seq, t): ``event`` first."""
        out: dict[str, Any] = {"event": self.KIND}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.metadata.get("omit"):
                continue
            out[f.metadata.get("key", f.name)] = value
        return out

    @classmethod
    def required_keys(cls) -> tuple[str, ...]:
        """The keys every event of this kind carries."""
        return tuple(f.metadata.get("key", f.name) for f in fields(cls)
                     if not f.metadata.get("optional"))

    @classmethod
    def optional_keys(cls) -> tuple[str, ...]:
        """The keys only some events of this kind carry."""
        return tuple(f.metadata.get("key", f.name) for f in fields(cls)
                     if f.metadata.get("optional"))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Event:
        """The event of a log line (its base keys and unknown keys are ignored);
        KeyError for a missing required key."""
        kwargs = {}
        for f in fields(cls):
            key = f.metadata.get("key", f.name)
            if key in data:
                kwargs[f.name] = data[key]
            elif not f.metadata.get("optional"):
                raise KeyError(key)
        return cls(**kwargs)

    @classmethod
    def json_schema(cls) -> dict[str, Any]:
        """The JSON schema (draft 2020-12) of this kind's log lines."""
        hints = get_type_hints(cls)
        props: dict[str, Any] = {k: dict(v) for k, v in _BASE_SCHEMA.items()}
        props["event"] = {"const": cls.KIND}
        for f in fields(cls):
            props[f.metadata.get("key", f.name)] = _schema_of(hints[f.name])
        return {"$schema": "https://json-schema.org/draft/2020-12/schema",
                "$id": f"petrictl/runlog/{cls.KIND}", "title": f"petrictl run event {cls.KIND}",
                "type": "object", "properties": props,
                "required": ["v", "seq", "t", "event", *cls.required_keys()]}


_BASE_SCHEMA: dict[str, Any] = {"v": {"type": "integer"}, "seq": {"type": "integer"},
                                "t": {"type": "number"}, "video_t": {"type": "number"}}
_JSON_TYPES = {str: "string", int: "integer", float: "number", bool: "boolean"}


def _schema_of(hint: Any) -> dict[str, Any]:
    """The JSON schema of a type hint of an event field."""
    if hint in _JSON_TYPES:
        return {"type": _JSON_TYPES[hint]}
    args = [a for a in get_args(hint) if a is not type(None)]
    origin = get_origin(hint)
    if origin in (UnionType, Union):
        inner = [_schema_of(a) for a in args]
        if type(None) in get_args(hint):
            inner.append({"type": "null"})
        return inner[0] if len(inner) == 1 else {"anyOf": inner}
    if origin in (list, tuple, Sequence):
        return {"type": "array", "items": _schema_of(args[0]) if args else {}}
    if origin in (dict, Mapping):
        return {"type": "object",
                "additionalProperties": _schema_of(args[1]) if len(args) == 2 else {}}
    return {}


#: A pose in a log: ``{"position": [x, y, z], "rotation": [x, y, z, w]}`` (metres, a
#: unit quaternion), in the world frame.
Pose = dict[str, list[float]]


@dataclass(frozen=True)
class StartEvent(Event):
    """The run begins: what is run, against what, with which seed and versions."""

    KIND: ClassVar[str] = "start"
    net: str
    goal: dict[str, int]
    seed: int | None
    versions: dict[str, Any] | None
    options: dict[str, Any]
    net_data: dict[str, Any] | None = field(default=None, metadata=_OPTIONAL)


@dataclass(frozen=True)
class PerturbationEvent(Event):
    """The person (or the robot's clumsiness) acts: a perturbation from ``--perturb``."""

    KIND: ClassVar[str] = "perturbation"
    when: str
    action: str | int | None
    perturbation: dict[str, Any]
    description: str


@dataclass(frozen=True)
class ObservationEvent(Event):
    """The robot looks: each object's state, the marking (or null), the unknown objects;
    a world that reports them adds where it saw each object (``poses``) and where the
    robot's links were (``links``), for the transforms of an MCAP log."""

    KIND: ClassVar[str] = "observation"
    step: int
    states: dict[str, dict[str, Any] | None]
    marking: dict[str, int] | None
    marking_name: str | None
    unknown: dict[str, dict[str, Any] | None]
    poses: dict[str, Pose | None] | None = field(default=None, metadata=_OPTIONAL)
    links: dict[str, Pose] | None = field(default=None, metadata=_OPTIONAL)
    #: With ``--confidence`` above 0: the look's belief, combined over looks (the top
    #: markings with probabilities, and per object its likeliest place, other, unseen;
    #: :meth:`petrictl.learn.beliefstate.MarkingBelief.to_data`).
    belief: dict[str, Any] | None = field(default=None, metadata=_OPTIONAL)
    #: A look taken again: the objects the last look was not sure enough of (or did not see).
    again: list[str] | None = field(default=None, metadata=_OPTIONAL)
    #: A look taken from a better viewpoint than the scene camera's: the camera (``wrist``,
    #: the one on the arm's hand, turned to the objects the look again is for).
    camera: str | None = field(default=None, metadata=_OPTIONAL)


@dataclass(frozen=True)
class PlanEvent(Event):
    """A plan was made from a marking to the goal."""

    KIND: ClassVar[str] = "plan"
    step: int
    from_: dict[str, int] = field(metadata={"key": "from"})
    path: list[str]
    explored: int
    reason: str
    #: A hierarchical net's run: the level the plan starts at (a sub-task's path,
    #: ``tower``; ``""`` the top level), its ``segments`` (``[{level, path}]``: the
    #: sub-task finished first, then the levels above) and the levels that had no plan of
    #: their own (``tried``: the error was recovered above them). docs/hierarchy.md.
    level: str | None = field(default=None, metadata=_OPTIONAL)
    segments: list[dict[str, Any]] | None = field(default=None, metadata=_OPTIONAL)
    tried: list[str] | None = field(default=None, metadata=_OPTIONAL)


@dataclass(frozen=True)
class ErrorEvent(Event):
    """An error: the observed marking is not the expected one (known) or not a marking
    (unknown; these say why and in words)."""

    KIND: ClassVar[str] = "error"
    step: int
    after: str | None
    kind: str
    observed: str
    expected: str | None
    unknown: list[str]
    reason: str | None = field(default=None, metadata=_OPTIONAL)
    description: str | None = field(default=None, metadata=_OPTIONAL)
    #: A hierarchical net's run: the level of the action the error came after.
    level: str | None = field(default=None, metadata=_OPTIONAL)


@dataclass(frozen=True)
class AskEvent(Event):
    """The robot asks the person whether it may learn the correction, and the answer."""

    KIND: ClassVar[str] = "ask"
    step: int
    question: str
    answer: str


@dataclass(frozen=True)
class TeachEvent(Event):
    """The person demonstrates a correction, recorded."""

    KIND: ClassVar[str] = "teach"
    step: int
    script: str | dict[str, Any]
    recording: str


@dataclass(frozen=True)
class LearnedEvent(Event):
    """The net was extended with a recovery subnet and checked. ``net_data`` is the net
    with the subnet; a generalised lesson names its pose twins (``generalised``: new error
    place -> twin place; ``twin_transitions``: twin transition -> the lesson's)."""

    KIND: ClassVar[str] = "learned"
    step: int
    failed: str | None
    added_places: list[str]
    added_transitions: list[str]
    sound: bool
    violations: list[str]
    recovery: str | None
    outcome: str | None
    disturbance: str | None
    error_kind: str | None
    recording: str | None
    net_data: dict[str, Any] | None = field(default=None, metadata=_OPTIONAL)
    generalised: dict[str, str] | None = field(default=None, metadata=_OPTIONAL)
    twin_transitions: dict[str, str] | None = field(default=None, metadata=_OPTIONAL)


@dataclass(frozen=True)
class ActionEvent(Event):
    """The robot performed a transition's action; ok/reason say what the skill reported."""

    KIND: ClassVar[str] = "action"
    step: int
    index: int
    transition: str
    action: dict[str, Any] | None
    ok: bool
    reason: str | None
    landed: list[float] | None
    #: A hierarchical net's run: the sub-task the transition is in (``""``: the top).
    level: str | None = field(default=None, metadata=_OPTIONAL)


@dataclass(frozen=True)
class VerdictEvent(Event):
    """The run ends: goal reached, needs help, or gave up, with the reason; ``budget``
    names the bound that ended it (null when none did)."""

    KIND: ClassVar[str] = "verdict"
    reached_goal: bool
    verdict: str
    reason: str
    actions: list[str]
    seconds: float
    errors: int
    learned: int
    unused_perturbations: list[str]
    budget: str | None = field(default=None, metadata=_WRITTEN)


#: Each event kind's record, in the order of docs/formats.md's table.
EVENT_TYPES: dict[str, type[Event]] = {cls.KIND: cls for cls in (
    StartEvent, PerturbationEvent, ObservationEvent, PlanEvent, ErrorEvent, AskEvent,
    TeachEvent, LearnedEvent, ActionEvent, VerdictEvent)}
#: The keys each event must carry (besides v, seq, t, event); docs/formats.md, "Run logs",
#: documents the same table, and a test holds the two together.
EVENT_KEYS: dict[str, tuple[str, ...]] = {k: c.required_keys() for k, c in EVENT_TYPES.items()}
#: Keys that some events of a kind carry (logs written before a key was added lack it).
OPTIONAL_KEYS: dict[str, tuple[str, ...]] = {k: c.optional_keys()
                                             for k, c in EVENT_TYPES.items() if c.optional_keys()}
#: Keys any event may carry: ``video_t``, the time in the run's video (seconds) when the
#: event happened, when the run was filmed.
OPTIONAL_BASE_KEYS: tuple[str, ...] = ("video_t",)
EVENTS = tuple(EVENT_KEYS)


def as_event(event: Event | Mapping[str, Any]) -> Event:
    """The typed record of a log line (or the record itself); KeyError for a line of an
    unknown kind or without a required key."""
    if isinstance(event, Event):
        return event
    return EVENT_TYPES[str(event.get("event"))].from_dict(event)


def event_schemas() -> dict[str, dict[str, Any]]:
    """``{kind: JSON schema}`` of every event kind (the MCAP log's channel schemas)."""
    return {k: c.json_schema() for k, c in EVENT_TYPES.items()}


def runlog_schema() -> dict[str, Any]:
    """The JSON schema of any run-log line: one of the kinds' schemas, chosen by ``event``
    (``petrictl/schema/runlog.schema.json`` is this, written by ``tools/gen_schemas.py``)."""
    defs = event_schemas()
    for schema in defs.values():
        del schema["$schema"]
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": "petrictl/runlog", "title": f"petrictl run log line, version {RUNLOG_VERSION}",
            "$defs": defs, "oneOf": [{"$ref": f"#/$defs/{k}"} for k in defs]}


def video_time(world: Any) -> float | None:
    """The time in a filmed world's video now (its simulated frames at the camera's
    rate), or None before the world exists or for a world that counts no frames."""
    frames = getattr(world, "frames", None)
    if frames is None:
        return None
    return frames / float(world.scene.camera.fps)


def video_stamped(listener: Callable[[dict[str, Any]], None],
                  clock: Callable[[], float | None]) -> Callable[[dict[str, Any]], None]:
    """``listener`` with each event stamped ``video_t``: the time in the run's video, so a
    report can seek the video to an event and follow it back (no stamp while ``clock``
    answers None, e.g. a run not filmed)."""

    def stamped(event: dict[str, Any]) -> None:
        at = clock()
        listener(event if at is None else {**event, "video_t": round(float(at), 3)})

    return stamped


def validate_event(event: Mapping[str, Any]) -> list[str]:
    """Problems with one log event (empty when it follows the schema)."""
    problems = []
    for key in ("v", "seq", "t", "event"):
        if key not in event:
            problems.append(f"missing {key!r}")
    kind = event.get("event")
    if kind not in EVENT_KEYS:
        problems.append(f"unknown event {kind!r}")
        return problems
    problems.extend(f"{kind}: missing {key!r}" for key in EVENT_KEYS[kind] if key not in event)
    return problems


class RunLog:
    """Collects a run's events and keeps them in ``path`` (atomically rewritten).

    Use it as the loop's listener: ``execute(..., listener=log)``; ``path`` may be None to
    keep the events in memory only.
    """

    def __init__(self, path: str | os.PathLike[str] | None = None):
        self.path = None if path is None else Path(path)
        self.events: list[dict[str, Any]] = []
        self._lines: list[str] = []
        self._t0 = time.monotonic()

    def __call__(self, event: Event | Mapping[str, Any]) -> None:
        self.write(event)

    def write(self, event: Event | Mapping[str, Any]) -> dict[str, Any]:
        """Add an event (a record, or its log form: ``event`` key required); flushes at
        the start (so an unwritable path fails before the robot moves), after actions,
        lessons and the verdict."""
        if isinstance(event, Event):
            event = event.to_dict()
        record = {"v": RUNLOG_VERSION, "seq": len(self.events),
                  "t": round(time.monotonic() - self._t0, 4), **event}
        # snapshot now: the caller may change its lists and dicts afterwards
        line = json.dumps(record, default=json_default)
        record = json.loads(line)
        self.events.append(record)
        self._lines.append(line + "\n")
        if record.get("event") in ("start", "action", "verdict", "learned"):
            self.flush()
        return record

    def text(self) -> str:
        """The whole log as JSON lines."""
        return "".join(self._lines)

    def flush(self, video: str | os.PathLike[str] | None = None) -> None:
        """Rewrite the file with every event so far (no-op without a path): JSON lines,
        or MCAP for a ``.mcap`` path (:mod:`petrictl.run.mcaplog`; with the frames of
        ``video``, the run's finished video, when given)."""
        if self.path is None:
            return
        if is_mcap(self.path):
            from petrictl.run.mcaplog import write_mcap  # (it imports this module)

            write_mcap(self.path, self.events, video=video)
        else:
            atomic_write(self.path, self.text())


#: The extensions of a run log written as MCAP (:mod:`petrictl.run.mcaplog`).
MCAP_EXTENSIONS = (".mcap",)


def is_mcap(path: str | os.PathLike[str] | None) -> bool:
    """True when ``path`` names an MCAP file (by its extension)."""
    return path is not None and Path(path).suffix.lower() in MCAP_EXTENSIONS


def read_runlog(path: str | os.PathLike[str], *, strict: bool = True) -> list[dict[str, Any]]:
    """Read a run log (JSON lines, or MCAP for a ``.mcap`` file); with ``strict``,
    FormatError naming the line (an MCAP log: the event's number) of a bad event."""
    if is_mcap(path):
        from petrictl.run.mcaplog import read_mcap_events  # (it imports this module)

        lines: Any = enumerate(read_mcap_events(path), start=1)
    else:
        lines = json_lines(path, "an event")
    events = []
    for n, event in lines:
        if strict:
            problems = validate_event(event)
            if problems:
                raise FormatError(problems[0], source=str(path), line=n)
        events.append(event)
    return events


def read_events(path: str | os.PathLike[str]) -> list[Event]:
    """A run log's events as typed records (FormatError naming the line of a bad one)."""
    return [as_event(e) for e in read_runlog(path)]
