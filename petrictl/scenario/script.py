"""Demonstration scripts: what the simulated person does, read from YAML.

A script has optional ``setup`` moves, done before recording starts (to put the world in
an error state first), and the recorded ``moves``. Each move takes one object ``to`` a
region, resting ``on`` other objects (empty = the table), optionally put down with a
deliberate ``offset`` [dx, dy] (metres) or ``yaw`` (degrees), ``in`` a container, or
``pose: lying`` (toppled onto its side)::

    setup:
      - {object: green, to: CR, on: [red], yaw: 15}
    moves:
      - {object: green, to: C, on: [blue, red]}
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from petrictl.errors import FormatError
from petrictl.fsutil import read_bytes_capped
from petrictl.io.yamlio import check_keys, line_of, load_yaml_with_lines
from petrictl.scenario.scene import Placement, Scene

__all__ = ["DemoScript", "Move", "check_move", "load_script", "parse_move", "parse_script",
           "script_from_data"]

#: The keys of a script file's top level.
_SCRIPT_KEYS = ("setup", "moves", "description")


@dataclass(frozen=True)
class Move:
    """One move of one object to a placement; ``line`` is where its file wrote it."""

    object: str
    placement: Placement
    line: int | None = field(default=None, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """The file form."""
        d = self.placement.to_dict()
        return {"object": self.object, "to": d.pop("at"), **d}


@dataclass(frozen=True)
class DemoScript:
    """A demonstration: ``setup`` (not recorded) then ``moves`` (recorded)."""

    setup: tuple[Move, ...]
    moves: tuple[Move, ...]
    source: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"setup": [m.to_dict() for m in self.setup],
                "moves": [m.to_dict() for m in self.moves]}

    def check(self, scene: Scene) -> None:
        """Refuse moves that name objects or regions the scene lacks (FormatError)."""
        for kind, moves in (("setup", self.setup), ("moves", self.moves)):
            for k, m in enumerate(moves, start=1):
                check_move(m, scene, f"{kind} #{k}", self.source)


def _names(words: Any) -> str:
    return ", ".join(map(str, words)) or "none"


def check_move(m: Move, scene: Scene, where: str, source: str | None) -> None:
    """FormatError ``FILE:LINE: WHERE: the scene has no region 'D' (regions: ...)`` when
    the move names an object, region or support the scene lacks (scripts and perturbations
    alike)."""
    names = scene.object_names
    if m.object not in names:
        raise FormatError(f"{where}: the scene has no object {m.object!r} (objects: "
                          f"{_names(names)})", source=source, line=m.line)
    if m.placement.at not in scene.regions:
        raise FormatError(f"{where}: the scene has no region {m.placement.at!r} (regions: "
                          f"{_names(scene.regions)})", source=source, line=m.line)
    for s in m.placement.on:
        if s not in names or s == m.object:
            raise FormatError(f"{where}: bad support {s!r} for {m.object} (it rests on "
                              f"another of {_names(n for n in names if n != m.object)})",
                              source=source, line=m.line)
    inside = m.placement.inside
    containers = [o.name for o in scene.objects if o.container and o.name != m.object]
    if inside is not None and inside not in containers:
        raise FormatError(f"{where}: {m.object} cannot go in {inside!r} (containers: "
                          f"{_names(containers)})", source=source, line=m.line)


def parse_move(item: Any, where: str, source: str | None, line: int | None) -> Move:
    """One move ``{object, to, on, offset, yaw}`` of a script or a perturbation, its keys
    checked (FormatError naming the file and line)."""
    line = getattr(item, "line", None) or line
    if not isinstance(item, Mapping) or not isinstance(item.get("object"), str):
        raise FormatError(f"{where}: a move needs 'object' and 'to'", source=source,
                          line=line)
    return Move(item["object"], Placement.from_data(item, where, source, line,
                                                    extra=("object",)), line)


def _moves(data: Any, key: str, source: str | None) -> tuple[Move, ...]:
    items = data.get(key) or []
    line = line_of(data, key)
    if not isinstance(items, list):
        raise FormatError(f"'{key}' must be a list of moves", source=source, line=line)
    return tuple(parse_move(item, f"{key} #{k}", source, line)
                 for k, item in enumerate(items, start=1))


def parse_script(text: str | bytes, source: str | None = None) -> DemoScript:
    """Parse a demonstration script from YAML text."""
    return script_from_data(load_yaml_with_lines(text, source), source)


def script_from_data(data: Any, source: str | None = None) -> DemoScript:
    """Build a script from loaded YAML (FormatError naming the file and line)."""
    if not isinstance(data, Mapping):
        raise FormatError("a demonstration script must be a mapping with 'moves'", source=source)
    check_keys(data, _SCRIPT_KEYS, "", source)
    script = DemoScript(_moves(data, "setup", source), _moves(data, "moves", source), source)
    if not script.moves:
        raise FormatError("the script has no recorded 'moves'", source=source)
    return script


def load_script(path: str | os.PathLike[str]) -> DemoScript:
    """Read a demonstration script file."""
    return parse_script(read_bytes_capped(path), str(path))
