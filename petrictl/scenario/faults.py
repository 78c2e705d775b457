"""Fault models: what can go wrong in a cell, how often, and when (``FAULTS.yaml``).

A fault model lists weighted kinds of fault with parameter distributions; a campaign
(:mod:`petrictl.campaign`) draws each episode's faults from it with the episode's own
random generator and writes them as an ordinary perturbation file
(:mod:`petrictl.scenario.perturbation`), so ``petrictl run --perturb`` replays the episode.
The format (docs/formats.md, "Fault models")::

    petrictl_faults: 1
    name: blocks3 faults
    faults_per_episode: [0, 2]      # how many faults an episode gets: an integer or [lo, hi]
    actions: [1, 3]                 # the k of "the k-th action": an integer or [lo, hi]
    kinds:
      - {kind: misplace, weight: 3, offset: [-0.08, 0.08], yaw: [-25, 25]}
      - {kind: slip, weight: 1}
      - {kind: move-known, weight: 2, when: [before, after]}
      - {kind: move-off, weight: 2, distance: [0.08, 0.14], when: [after]}
      - {kind: move-region, weight: 1, when: [after]}
      - {kind: drop, weight: 1, at: [0.2, 0.8]}
      - {kind: knock-over, weight: 1, push: [0.4, 0.9], when: [after]}
      - {kind: occlude, weight: 1, looks: 1, when: [after]}

A number is fixed; ``[lo, hi]`` is drawn uniformly (integers for counts and actions).
Kinds: ``misplace`` (the robot puts the block down offset by ``offset`` on each axis and
turned by ``yaw`` degrees, during the k-th action), ``slip`` (the grasp slips during the
k-th action), ``move-known`` (the person moves an object to one of its table states in the
net: a known marking, or an unknown combination), ``move-off`` (the person moves an object
``distance`` metres off one of its regions: an unknown state), ``move-region`` (the person
moves an object to a region of the scene where the net never has it), ``drop`` (the block
falls from the gripper ``at`` that fraction of the carry of the k-th action),
``knock-over`` (the person knocks an object over, its top pushed at ``push`` m/s in a
random direction: it ends tilted or fallen) and ``occlude`` (the person's hand stays over
an object for the robot's next ``looks`` looks: the camera cannot see it). ``when`` is the
list of moments a person's fault may happen (``before`` the run, ``after`` the k-th
action); ``objects`` restricts the objects a kind picks from.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from petrictl.errors import FormatError
from petrictl.fsutil import read_bytes_capped
from petrictl.io.yamlio import check_keys, check_value, line_of, load_yaml_with_lines
from petrictl.net import Net

__all__ = ["FAILURE_MODES", "FAULT_KINDS", "FaultKind", "FaultModel", "draw_faults",
           "failure_mode", "faults_from_data", "load_faults", "parse_faults"]

FAULT_KINDS = ("misplace", "slip", "move-known", "move-off", "move-region", "drop",
               "knock-over", "occlude")
#: The seven failure modes of manipulation named by AHA (ICLR 2025), by which a campaign
#: reports its outcomes (docs/campaigns.md, "Per failure mode").
FAILURE_MODES = ("no-grasp", "slip", "translation", "rotation", "no-rotation",
                 "wrong-sequence", "wrong-object")
#: The failure mode of each fault kind the robot suffers; a person's doing (moving,
#: knocking over or hiding an object) is no failure of the robot: mode ``disturbance``.
_MODE_OF = {"misplace": "translation", "slip": "slip", "drop": "slip"}


def failure_mode(kind: str) -> str:
    """The failure mode (:data:`FAILURE_MODES`) a fault of ``kind`` is an instance of, or
    ``disturbance`` for what a person does to the cell."""
    return _MODE_OF.get(kind, "disturbance")


#: The kinds the person does (before the run or after an action); the others happen
#: during the robot's action.
_MOVES = ("move-known", "move-off", "move-region", "knock-over", "occlude")
_KEYS = ("kind", "weight", "when", "objects", "offset", "yaw", "distance", "at", "push",
         "looks")
_MODEL_KEYS = ("petrictl_faults", "name", "description", "faults_per_episode", "actions",
               "kinds")


@dataclass(frozen=True)
class FaultKind:
    """One weighted kind of fault with its parameter ranges (each ``(lo, hi)``)."""

    kind: str
    weight: float
    when: tuple[str, ...]
    objects: tuple[str, ...] = ()
    offset: tuple[float, float] = (-0.06, 0.06)
    yaw: tuple[float, float] = (0.0, 0.0)
    distance: tuple[float, float] = (0.08, 0.14)
    at: tuple[float, float] = (0.2, 0.8)
    push: tuple[float, float] = (0.4, 0.9)
    looks: tuple[int, int] = (1, 1)


@dataclass(frozen=True)
class FaultModel:
    """A parsed fault model: how many faults, at which actions, of which kinds."""

    name: str
    per_episode: tuple[int, int]
    actions: tuple[int, int]
    kinds: tuple[FaultKind, ...]


def _range(value: Any, key: str, where: str, source: str | None, line: int | None,
           integer: bool = False) -> tuple[Any, Any]:
    """``[lo, hi]`` or a number (``(v, v)``); FormatError otherwise."""
    number = (int,) if integer else (int, float)

    def ok(v: Any) -> bool:
        return isinstance(v, number) and not isinstance(v, bool)

    pair = [value, value] if ok(value) else value
    if not isinstance(pair, list) or len(pair) != 2 or not all(ok(v) for v in pair):
        kind = "an integer" if integer else "a number"
        raise FormatError(f"{where}: '{key}' must be {kind} or [lo, hi]", source=source,
                          line=line)
    lo, hi = pair if integer else (float(pair[0]), float(pair[1]))
    if hi < lo:
        raise FormatError(f"{where}: '{key}' has lo > hi", source=source, line=line)
    return lo, hi


def _kind(item: Any, k: int, source: str | None, default_line: int | None) -> FaultKind:
    """One entry of ``kinds``, checked key by key."""
    line = getattr(item, "line", default_line)
    where = f"fault kind #{k}"
    if not isinstance(item, Mapping) or "kind" not in item:
        raise FormatError(f"{where}: 'kind' must be one of {', '.join(FAULT_KINDS)}",
                          source=source, line=line)
    check_value(item["kind"], FAULT_KINDS, where, "kind", source, line_of(item, "kind") or line)
    check_keys(item, _KEYS, where, source, line)
    weight = item.get("weight", 1)
    if isinstance(weight, bool) or not isinstance(weight, int | float) or weight < 0:
        raise FormatError(f"{where}: 'weight' must be a number >= 0", source=source, line=line)
    kind = item["kind"]
    allowed = ("before", "after") if kind in _MOVES else ("during",)
    when = item.get("when", list(allowed[-1:]))
    when = [when] if isinstance(when, str) else when
    if not isinstance(when, list) or not when or any(w not in allowed for w in when):
        raise FormatError(f"{where}: 'when' of {kind} is one or more of {', '.join(allowed)}",
                          source=source, line=line)
    objects = item.get("objects", [])
    if not isinstance(objects, list) or not all(isinstance(o, str) for o in objects):
        raise FormatError(f"{where}: 'objects' must be a list of names", source=source,
                          line=line)
    return FaultKind(
        kind, float(weight), tuple(when), tuple(objects),
        offset=_range(item.get("offset", [-0.06, 0.06]), "offset", where, source, line),
        yaw=_range(item.get("yaw", 0.0), "yaw", where, source, line),
        distance=_range(item.get("distance", [0.08, 0.14]), "distance", where, source, line),
        **_person_ranges(item, where, source, line))


def _person_ranges(item: Mapping[str, Any], where: str, source: str | None,
                   line: int | None) -> dict[str, tuple[Any, Any]]:
    """``at`` (a fraction of the carry, inside 0..1), ``push`` (m/s, > 0) and ``looks``
    (>= 1) of a kind, checked."""
    at = _range(item.get("at", [0.2, 0.8]), "at", where, source, line)
    push = _range(item.get("push", [0.4, 0.9]), "push", where, source, line)
    looks = _range(item.get("looks", 1), "looks", where, source, line, integer=True)
    if not (at[0] > 0.0 and at[1] < 1.0):
        raise FormatError(f"{where}: 'at' is a fraction of the carry, inside 0..1",
                          source=source, line=line)
    if push[0] <= 0.0:
        raise FormatError(f"{where}: 'push' must be > 0 (m/s)", source=source, line=line)
    if looks[0] < 1:
        raise FormatError(f"{where}: 'looks' must be >= 1", source=source, line=line)
    return {"at": at, "push": push, "looks": looks}


def faults_from_data(data: Any, source: str | None = None) -> FaultModel:
    """Build a fault model from loaded YAML (FormatError naming the file and line)."""
    if not isinstance(data, Mapping) or data.get("petrictl_faults") != 1:
        raise FormatError("a fault model starts with 'petrictl_faults: 1'", source=source,
                          line=line_of(data, "petrictl_faults"))
    check_keys(data, _MODEL_KEYS, "", source)
    lines = getattr(data, "key_lines", {})
    kinds = data.get("kinds")
    if not isinstance(kinds, list) or not kinds:
        raise FormatError("'kinds' must be a non-empty list", source=source,
                          line=lines.get("kinds"))
    parsed = tuple(_kind(item, k, source, lines.get("kinds"))
                   for k, item in enumerate(kinds, start=1))
    if sum(k.weight for k in parsed) <= 0:
        raise FormatError("the kinds' weights add up to 0", source=source,
                          line=lines.get("kinds"))
    per = _range(data.get("faults_per_episode", 1), "faults_per_episode", "the model", source,
                 lines.get("faults_per_episode"), integer=True)
    acts = _range(data.get("actions", [1, 3]), "actions", "the model", source,
                  lines.get("actions"), integer=True)
    if per[0] < 0 or acts[0] < 1:
        raise FormatError("'faults_per_episode' starts at 0 and 'actions' at 1", source=source,
                          line=lines.get("faults_per_episode" if per[0] < 0 else "actions"))
    return FaultModel(str(data.get("name", "faults")), per, acts, parsed)


def parse_faults(text: str | bytes, source: str | None = None) -> FaultModel:
    """Parse a fault model's text."""
    return faults_from_data(load_yaml_with_lines(text, source), source)


def load_faults(path: str | os.PathLike[str]) -> FaultModel:
    """Read a fault model file (FormatError, exit 2, naming the file and line)."""
    return parse_faults(read_bytes_capped(path), str(path))


# ----- drawing an episode's faults ---------------------------------------------------
def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return round(float(rng.uniform(lo, hi)), 4) if hi > lo else float(lo)


def _table_states(net: Net, obj: str, regions: Sequence[str]) -> list[str]:
    """The scene regions where the net has ``obj`` on the table, in place order (a learned
    place may name no region, e.g. "outside every region": a person cannot move a block
    there); all regions when the net has none."""
    out = []
    for p in net.places:
        st = p.state
        if st is not None and st.object == obj and not st.on and st.at in regions and \
                st.at not in out:
            out.append(st.at)
    return out or list(regions)


def _one(kind: FaultKind, rng: np.random.Generator, model: FaultModel, net: Net,
         regions: Sequence[str]) -> dict[str, Any]:
    """One perturbation entry (file form) of ``kind``."""
    objects = [o for o in _net_objects(net) if not kind.objects or o in kind.objects]
    k = int(rng.integers(model.actions[0], model.actions[1] + 1))
    if kind.kind == "slip":
        return {"when": "during", "action": k, "slip": True}
    if kind.kind == "drop":
        return {"when": "during", "action": k, "drop": {"at": _uniform(rng, *kind.at)}}
    if kind.kind == "misplace":
        dx, dy = (_uniform(rng, *kind.offset) for _ in range(2))
        yaw = _uniform(rng, *kind.yaw)
        if dx == dy == yaw == 0.0:
            dy = kind.offset[1] or 0.05
        return {"when": "during", "action": k, "misplace": {"offset": [dx, dy], "yaw": yaw}}
    when = str(rng.choice(list(kind.when)))
    obj = str(rng.choice(objects))
    if kind.kind in ("knock-over", "occlude"):
        if kind.kind == "knock-over":
            spec: dict[str, Any] = {"knock": {
                "object": obj, "push": _uniform(rng, *kind.push),
                # a direction in [0, 360): rounding 359.96 gives 360.0, the same as 0.0
                "toward": round(float(rng.uniform(0.0, 360.0)), 1) % 360.0}}
        else:
            spec = {"occlude": {"object": obj, "looks": int(rng.integers(
                kind.looks[0], kind.looks[1] + 1))}}
        return {"when": when, **({} if when == "before" else {"action": k}), **spec}
    if kind.kind == "move-known":
        move: dict[str, Any] = {"object": obj,
                                "to": str(rng.choice(_table_states(net, obj, regions)))}
    elif kind.kind == "move-off":
        d, angle = _uniform(rng, *kind.distance), float(rng.uniform(0.0, 2 * math.pi))
        move = {"object": obj, "to": str(rng.choice(_table_states(net, obj, regions))),
                "offset": [round(d * math.cos(angle), 4), round(d * math.sin(angle), 4)]}
    else:
        known = _table_states(net, obj, regions)
        others = [r for r in regions if r not in known] or list(regions)
        move = {"object": obj, "to": str(rng.choice(others))}
    entry: dict[str, Any] = {"when": when, "move": move}
    if when != "before":
        entry["action"] = k
    return entry


def _net_objects(net: Net) -> list[str]:
    out: list[str] = []
    for p in net.places:
        if p.state is not None and p.state.object not in out:
            out.append(p.state.object)
    return out


def draw_faults(model: FaultModel, rng: np.random.Generator, net: Net,
                regions: Sequence[str]) -> tuple[list[dict[str, Any]], list[str]]:
    """An episode's faults: ``(perturbation entries, their kinds)``, drawn from ``rng``
    (the episode's own generator, so the draw depends on nothing else)."""
    weights = np.array([k.weight for k in model.kinds], dtype=float)
    n = int(rng.integers(model.per_episode[0], model.per_episode[1] + 1))
    entries, kinds = [], []
    for _ in range(n):
        kind = model.kinds[int(rng.choice(len(model.kinds), p=weights / weights.sum()))]
        entries.append(_one(kind, rng, model, net, regions))
        kinds.append(kind.kind)
    return entries, kinds
