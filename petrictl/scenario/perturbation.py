"""Perturbation files: what the simulated person (or a clumsy robot) does to a run.

A perturbation file makes the paper's errors happen on purpose and deterministically, so
that a run that recovers from them can be repeated and tested. It is YAML::

    perturbations:
      # before the run: the red block is already at CR (the paper's "starts in mu2")
      - {when: before, move: {object: red, to: CR}}
      # just after the first firing of t1 the person moves blue to CL (outcome mu4)
      - {when: after, action: t1, move: {object: blue, to: CL}}
      # while the robot performs t3 it puts green down 6 cm to the right, turned 15 degrees
      - {when: during, action: t3, misplace: {offset: [0.0, -0.06], yaw: 15}}
      # the grasp of the second action slips during the carry
      - {when: during, action: 2, slip: true}
      # the block falls from the gripper 70 % of the way through the carry of t2
      - {when: during, action: t2, drop: {at: 0.7}}
      # after the second action the person knocks red over (pushes its top at 0.6 m/s
      # towards 135 degrees): it ends tilted against a neighbour or fallen
      - {when: after, action: 2, knock: {object: red, push: 0.6, toward: 135}}
      # after t1 the person's hand stays over blue for the robot's next look
      - {when: after, action: t1, occlude: {object: blue, looks: 1}}
      # the first action's grasp closes on air; the second takes the wrong block
      - {when: during, action: 1, miss: true}
      - {when: during, action: 2, wrong-object: {object: red}}

``when`` is ``before`` (before the first observation), ``during`` (while the robot
performs the action) or ``after`` (after the action, before the robot looks).
``action`` names the action by transition id (``t1``) or by its 1-based position among
the actions the robot performs (``2``). Each entry does exactly one thing: ``move`` (one
move or a list, each ``{object, to, on, offset, yaw}`` as in demonstration scripts, done
by the person), ``misplace`` (``{offset: [dx, dy], yaw: degrees}`` added to the robot's
placement of the action's object), ``slip`` (the grasp slips during the carry),
``drop`` (``{at: fraction}``: the fingers open that far through the carry and the block
falls), ``knock`` (``{object, push: m/s, toward: degrees}``: the person knocks the object
over) or ``occlude`` (``{object, looks: n}``: the person's hand stays over the object,
hiding it from the camera, for the robot's next ``n`` looks), or a failure of the
robot's own action (``during`` only; docs/formats.md maps each to its AHA failure mode):
``miss: true`` (the hand closes beside the block, nothing is lifted), ``wrong-object``
(``true`` or ``{object}``: another object is taken, the named one or the free one nearest
the action's, and put at the action's target), ``skip: true`` (the action is not done but
reported done), ``reorder: true`` (the next planned action is done in this one's place
when it is enabled already; otherwise the actions keep their order and the fault does
nothing) or ``no-rotate: true`` (the block is put down at the yaw it was taken at, not
turned to its target's).
``times`` (default 1) is how many matching actions it applies to, so "after t1" does not
fire again when the robot repeats t1. The format is documented in ``docs/formats.md``,
"Perturbations".
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from petrictl.errors import FormatError
from petrictl.fsutil import read_bytes_capped
from petrictl.io.yamlio import check_keys, line_of, load_yaml_with_lines
from petrictl.scenario.scene import Scene
from petrictl.scenario.script import Move, check_move, parse_move

__all__ = [
    "KINDS",
    "NO_FAULT",
    "WHEN",
    "ActionFault",
    "Perturbation",
    "PerturbationPlan",
    "load_perturbations",
    "parse_perturbations",
    "perturbations_from_data",
]

WHEN = ("before", "during", "after")
KINDS = ("move", "misplace", "slip", "drop", "knock", "occlude", "miss", "wrong-object",
         "skip", "reorder", "no-rotate")
#: The kinds the robot's action suffers (``during`` only); the others are the person's.
DURING_KINDS = ("misplace", "slip", "drop", "miss", "wrong-object", "skip", "reorder",
                "no-rotate")
#: The kinds written ``KIND: true``.
_FLAG_KINDS = ("slip", "miss", "skip", "reorder", "no-rotate")
#: The keys of one entry.
_ENTRY_KEYS = ("when", "action", "times", *KINDS)


@dataclass(frozen=True)
class Perturbation:
    """One perturbation: ``kind`` is one of :data:`KINDS`; see the module docstring.
    ``object`` is the object a knock or an occlusion is of; ``at`` the fraction of the
    carry at which a drop happens; ``push`` (m/s) and ``toward`` (degrees) the knock's;
    ``looks`` how many looks a hand hides the object for."""

    when: str
    kind: str
    action: str | int | None = None
    moves: tuple[Move, ...] = ()
    offset: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    times: int = 1
    number: int = 0
    line: int | None = None
    object: str | None = None
    at: float = 0.5
    push: float = 0.6
    toward: float = 0.0
    looks: int = 1

    def matches(self, when: str, index: int | None, tid: str | None) -> bool:
        """Whether this perturbation is for moment ``when`` of action ``index`` (1-based),
        which fires transition ``tid``."""
        if when != self.when:
            return False
        if when == "before":
            return True
        if isinstance(self.action, int):
            return index == self.action
        return tid == self.action

    def to_dict(self) -> dict[str, Any]:
        """The file form."""
        out: dict[str, Any] = {"when": self.when}
        if self.action is not None:
            out["action"] = self.action
        if self.kind == "move":
            moves = [m.to_dict() for m in self.moves]
            out["move"] = moves[0] if len(moves) == 1 else moves
        elif self.kind == "misplace":
            out["misplace"] = {"offset": list(self.offset), "yaw": self.yaw}
        elif self.kind == "drop":
            out["drop"] = {"at": self.at}
        elif self.kind == "knock":
            out["knock"] = {"object": self.object, "push": self.push, "toward": self.toward}
        elif self.kind == "occlude":
            out["occlude"] = {"object": self.object, "looks": self.looks}
        elif self.kind == "wrong-object":
            out["wrong-object"] = True if self.object is None else {"object": self.object}
        else:
            out[self.kind] = True
        if self.times != 1:
            out["times"] = self.times
        return out

    def describe(self) -> str:
        """A short phrase for the run's account, e.g. ``after t1: the person moves blue to CL``."""
        moment = "before the run" if self.when == "before" else f"{self.when} {self.action}"
        if self.kind == "move":
            parts = []
            for m in self.moves:
                text = f"{m.object} to {m.placement.at}"
                if m.placement.on:
                    text += f" on {' and '.join(m.placement.on)}"
                dx, dy = m.placement.offset
                if dx or dy:
                    text += f" offset by ({dx:+.3f}, {dy:+.3f}) m"
                parts.append(text)
            return f"{moment}: the person moves {', then '.join(parts)}"
        if self.kind == "misplace":
            return (f"{moment}: the robot puts the block down offset by "
                    f"({self.offset[0]:+.3f}, {self.offset[1]:+.3f}) m, turned {self.yaw:g} deg")
        if self.kind == "drop":
            return f"{moment}: the block falls from the gripper {self.at:.0%} into the carry"
        if self.kind == "knock":
            return (f"{moment}: the person knocks {self.object} over (push {self.push:g} m/s "
                    f"towards {self.toward:g} deg)")
        if self.kind == "occlude":
            return (f"{moment}: the person's hand stays over {self.object} for "
                    f"{self.looks} look(s)")
        return f"{moment}: {self._robot_fault()}"

    def _robot_fault(self) -> str:
        """The phrase for a fault of the robot's own action (the newer kinds and slip)."""
        if self.kind == "miss":
            return "the hand closes beside the block: nothing is lifted"
        if self.kind == "wrong-object":
            other = "another object" if self.object is None else self.object
            return f"the robot takes {other} instead and puts it at the action's target"
        if self.kind == "skip":
            return "the action is not done, but reported done"
        if self.kind == "no-rotate":
            return "the block is put down at the yaw it was taken at, not turned to its target"
        if self.kind == "reorder":
            return ("the robot does the next planned action in its place (when that one "
                    "is enabled already)")
        return "the grasp slips during the carry"


@dataclass(frozen=True)
class ActionFault:
    """What goes wrong with one robot action, as one value carried from the perturbations
    to the skill (:meth:`petrictl.sim.robot.Robot.pick_and_place`): ``offset`` (m) and
    ``yaw`` (degrees) added to the placement (``misplace``), a grasp that slips half way
    through the carry (``slip``), or the block dropping at ``drop_at`` (a fraction of the
    carry); a grasp that closes beside the block (``miss``), another object taken
    (``wrong_object``, ``instead``), the action not done but reported done (``skip``), the
    block put down unturned (``no_rotate``). ``reorder`` is no fault of the action itself:
    the run loop does it (it knows the plan). :data:`NO_FAULT` is an action that goes as
    planned."""

    offset: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    slip: bool = False
    drop_at: float | None = None
    #: The hand closes beside the block (``miss``): nothing is lifted.
    miss: bool = False
    #: The action is not done but reported done (``skip``).
    skip: bool = False
    #: Another object is taken and put at the action's target (``wrong-object``):
    #: ``instead`` names it, or None for the world to choose.
    wrong_object: bool = False
    instead: str | None = None
    #: The block is put down at the yaw it was taken at, not turned (``no-rotate``).
    no_rotate: bool = False

    @classmethod
    def of(cls, perturbations: Iterable[Perturbation]) -> ActionFault:
        """The fault of the ``during`` perturbations of one action: misplacements add up,
        and of several drops the earliest happens."""
        ps = list(perturbations)
        misplace = [p for p in ps if p.kind == "misplace"]
        drops = [p.at for p in ps if p.kind == "drop"]
        wrong = [p for p in ps if p.kind == "wrong-object"]
        return cls(offset=(sum(p.offset[0] for p in misplace),
                           sum(p.offset[1] for p in misplace)),
                   yaw=sum(p.yaw for p in misplace),
                   slip=any(p.kind == "slip" for p in ps),
                   drop_at=min(drops) if drops else None,
                   miss=any(p.kind == "miss" for p in ps),
                   skip=any(p.kind == "skip" for p in ps),
                   wrong_object=bool(wrong),
                   instead=next((p.object for p in wrong if p.object is not None), None),
                   no_rotate=any(p.kind == "no-rotate" for p in ps))

    @property
    def carry_free(self) -> ActionFault:
        """This fault without its slip, drop and miss: what a re-grasp after it still has
        (a deliberate misplacement or a turn left out stays part of the target; the hand
        does not slip twice)."""
        return ActionFault(self.offset, self.yaw, no_rotate=self.no_rotate)


#: An action that goes as planned.
NO_FAULT = ActionFault()


@dataclass
class PerturbationPlan:
    """The perturbations of one run, each used at most ``times`` times, in file order."""

    items: tuple[Perturbation, ...] = ()
    used: dict[int, int] = field(default_factory=dict)

    def take(self, when: str, index: int | None = None, tid: str | None = None
             ) -> list[Perturbation]:
        """The perturbations due at this moment; each use counts against its ``times``."""
        out = []
        for k, p in enumerate(self.items):
            if self.used.get(k, 0) >= p.times or not p.matches(when, index, tid):
                continue
            self.used[k] = self.used.get(k, 0) + 1
            out.append(p)
        return out

    def unused(self) -> list[Perturbation]:
        """The perturbations that never applied (their moment never came), in file order:
        a run that reports them did not meet every error its file was written for."""
        return [p for k, p in enumerate(self.items) if not self.used.get(k)]

    def reset(self) -> None:
        """Forget what was used (to run the same plan again)."""
        self.used.clear()

    def check(self, scene: Scene | None = None, transitions: Iterable[str] | None = None,
              source: str | None = None) -> None:
        """Refuse objects, regions or transitions that the scene or net lacks (FormatError)."""
        tids = set(transitions) if transitions is not None else None
        for p in self.items:
            where = f"perturbation #{p.number}"
            if tids is not None and isinstance(p.action, str) and p.action not in tids:
                raise FormatError(f"{where}: the net has no transition {p.action!r}",
                                  source=source, line=p.line)
            if scene is None:
                continue
            names = scene.object_names
            if p.object is not None and p.object not in names:
                raise FormatError(f"{where}: the scene has no object {p.object!r} (objects: "
                                  f"{', '.join(names)})", source=source, line=p.line)
            for m in p.moves:
                check_move(m, scene, where, source)

    def to_dict(self) -> dict[str, Any]:
        """The file form of the whole plan."""
        return {"perturbations": [p.to_dict() for p in self.items]}


def _line(item: Any, default: int | None = None) -> int | None:
    """The source line the YAML loader attached to ``item`` (for messages), or ``default``."""
    return getattr(item, "line", default)


def _parse_moves(value: Any, where: str, source: str | None, line: int | None
                 ) -> tuple[Move, ...]:
    """The ``move`` of an entry: one move or a list, each ``{object, to, on, offset, yaw}``."""
    items = value if isinstance(value, list) else [value]
    if not items:
        raise FormatError(f"{where}: 'move' is empty", source=source, line=line)
    return tuple(parse_move(item, f"{where} move #{k}", source, line)
                 for k, item in enumerate(items, start=1))


def _parse_one(item: Any, number: int, source: str | None, default_line: int | None
               ) -> Perturbation:
    """One entry of the file, checked key by key (FormatError naming entry and line)."""
    line = _line(item, default_line)
    where = f"perturbation #{number}"
    if not isinstance(item, Mapping):
        raise FormatError(f"{where}: expected a mapping with 'when' and one of "
                          f"{', '.join(KINDS)}", source=source, line=line)
    check_keys(item, _ENTRY_KEYS, where, source, line, values=dict.fromkeys(WHEN, "when"))
    when = item.get("when")
    if when not in WHEN:
        raise FormatError(f"{where}: 'when' must be one of {', '.join(WHEN)} (got {when!r})",
                          source=source, line=line)
    kinds = [k for k in KINDS if k in item]
    if len(kinds) != 1:
        raise FormatError(f"{where}: give exactly one of {', '.join(KINDS)}", source=source,
                          line=line)
    kind = kinds[0]
    action = item.get("action")
    if when == "before":
        if action is not None:
            raise FormatError(f"{where}: 'before' perturbations take no 'action'",
                              source=source, line=line)
        if kind in DURING_KINDS:
            raise FormatError(f"{where}: only 'move', 'knock' and 'occlude' can happen "
                              f"before the run", source=source, line=line)
    else:
        if isinstance(action, bool) or not isinstance(action, str | int) or action in ("", 0):
            raise FormatError(f"{where}: '{when}' needs 'action': a transition id or a "
                              f"1-based action number", source=source, line=line)
        if isinstance(action, int) and action < 1:
            raise FormatError(f"{where}: action numbers start at 1", source=source, line=line)
        if kind in DURING_KINDS and when != "during":
            raise FormatError(f"{where}: '{kind}' happens 'during' an action", source=source,
                              line=line)
        if kind in ("knock", "occlude") and when == "during":
            raise FormatError(f"{where}: '{kind}' happens 'before' the run or 'after' an "
                              f"action", source=source, line=line)
    times = item.get("times", 1)
    if isinstance(times, bool) or not isinstance(times, int) or times < 1:
        raise FormatError(f"{where}: 'times' must be a positive integer", source=source,
                          line=line)
    moves: tuple[Move, ...] = ()
    offset, yaw = (0.0, 0.0), 0.0
    if kind == "move":
        moves = _parse_moves(item["move"], where, source, line)
    elif kind == "misplace":
        spec = item["misplace"]
        if not isinstance(spec, Mapping):
            raise FormatError(f"{where}: 'misplace' takes {{offset: [dx, dy], yaw: degrees}}",
                              source=source, line=line)
        check_keys(spec, ("offset", "yaw"), f"{where}: misplace", source, line)
        try:
            raw = spec.get("offset", (0.0, 0.0))
            if len(raw) != 2:
                raise ValueError
            offset = (float(raw[0]), float(raw[1]))
            yaw = float(spec.get("yaw", 0.0))
        except (TypeError, ValueError):
            raise FormatError(f"{where}: 'offset' must be [dx, dy] (metres) and 'yaw' a number",
                              source=source, line=line) from None
        if offset == (0.0, 0.0) and yaw == 0.0:
            raise FormatError(f"{where}: a misplacement needs an offset or a yaw", source=source,
                              line=line)
    elif kind in _FLAG_KINDS and item[kind] is not True:
        raise FormatError(f"{where}: write '{kind}: true'", source=source, line=line)
    extra = _parse_person(kind, item.get(kind), where, source, line) \
        if kind in _SPECS else {}
    return Perturbation(when=when, kind=kind, action=action, moves=moves, offset=offset,
                        yaw=yaw, times=times, number=number, line=line, **extra)


#: The keys of the newer kinds' mappings, with their types and whether they are needed.
_SPECS: dict[str, dict[str, tuple[type, bool]]] = {
    "drop": {"at": (float, False)},
    "knock": {"object": (str, True), "push": (float, False), "toward": (float, False)},
    "occlude": {"object": (str, True), "looks": (int, False)},
    "wrong-object": {"object": (str, False)},
}


def _parse_person(kind: str, spec: Any, where: str, source: str | None, line: int | None
                  ) -> dict[str, Any]:
    """The fields of a ``drop``, ``knock``, ``occlude`` or ``wrong-object`` mapping,
    checked key by key (``true`` for a kind whose keys are all optional)."""
    keys = _SPECS[kind]
    form = ", ".join(keys)
    if spec is True and not any(need for _t, need in keys.values()):
        spec = {}
    if not isinstance(spec, Mapping):
        raise FormatError(f"{where}: '{kind}' takes {{{form}}}", source=source, line=line)
    check_keys(spec, keys, f"{where}: {kind}", source, line)
    out: dict[str, Any] = {}
    for key, (typ, needed) in keys.items():
        if key not in spec:
            if needed:
                raise FormatError(f"{where}: '{kind}' needs '{key}'", source=source, line=line)
            continue
        v = spec[key]
        ok = isinstance(v, str) if typ is str else (
            isinstance(v, int | float) and not isinstance(v, bool)
            and (typ is float or isinstance(v, int)))
        if not ok:
            name = {str: "a name", int: "an integer", float: "a number"}[typ]
            raise FormatError(f"{where}: '{kind}.{key}' must be {name}", source=source,
                              line=line)
        out[key] = typ(v)
    if kind == "drop" and not 0.0 < out.get("at", 0.5) < 1.0:
        raise FormatError(f"{where}: 'drop.at' is a fraction of the carry, between 0 and 1",
                          source=source, line=line)
    if kind == "knock" and out.get("push", 0.6) <= 0:
        raise FormatError(f"{where}: 'knock.push' must be > 0 (m/s)", source=source, line=line)
    if kind == "occlude" and out.get("looks", 1) < 1:
        raise FormatError(f"{where}: 'occlude.looks' must be >= 1", source=source, line=line)
    return out


def perturbations_from_data(data: Any, source: str | None = None) -> PerturbationPlan:
    """Build a plan from loaded data: ``{perturbations: [...]}`` or a bare list."""
    items: Any = data
    line = None
    if isinstance(data, Mapping):
        check_keys(data, ("perturbations", "description"), "", source)
        items = data.get("perturbations") or []
        line = line_of(data, "perturbations")
    if data is None:
        items = []
    if not isinstance(items, Sequence) or isinstance(items, str):
        raise FormatError("'perturbations' must be a list", source=source, line=line)
    return PerturbationPlan(tuple(_parse_one(item, k, source, line)
                                  for k, item in enumerate(items, start=1)))


def parse_perturbations(text: str | bytes, source: str | None = None) -> PerturbationPlan:
    """Parse a perturbation file's text."""
    return perturbations_from_data(load_yaml_with_lines(text, source), source)


def load_perturbations(path: str | os.PathLike[str]) -> PerturbationPlan:
    """Read a perturbation file (FormatError, exit 2, naming the file and line)."""
    return parse_perturbations(read_bytes_capped(path), str(path))
