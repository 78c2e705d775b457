"""Demonstration scripts: what the simulated person does, read from YAML.

A script has optional ``setup`` moves, done before recording starts (to put the world in
an error state first), and the recorded ``moves``. Each move takes one object ``to`` a
region, resting ``on`` other objects (empty = the table), optionally put down with a
deliberate ``offset`` [dx, dy] (metres) or ``yaw`` (degrees)::

    setup:
      - {object: green, to: CR, on: [red], yaw: 15}
    moves:
      - {object: green, to: C, on: [blue, red]}
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from petrictl.errors import FormatError
from petrictl.fsutil import read_bytes_capped
from petrictl.io.yamlio import load_yaml_with_lines
from petrictl.scenario.scene import Placement, Scene

__all__ = ["DemoScript", "Move", "load_script", "parse_script"]


@dataclass(frozen=True)
class Move:
    """One move of one object to a placement."""

    object: str
    placement: Placement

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
        names = set(scene.object_names)
        for kind, moves in (("setup", self.setup), ("moves", self.moves)):
            for k, m in enumerate(moves, start=1):
                where = f"{kind} #{k}"
                if m.object not in names:
                    raise FormatError(f"{where}: the scene has no object {m.object!r}",
                                      source=self.source)
                if m.placement.at not in scene.regions:
                    raise FormatError(f"{where}: the scene has no region {m.placement.at!r}",
                                      source=self.source)
                for s in m.placement.on:
                    if s not in names or s == m.object:
                        raise FormatError(f"{where}: bad support {s!r}", source=self.source)


def _moves(data: Any, key: str, source: str | None) -> tuple[Move, ...]:
    items = data.get(key) or []
    line = getattr(data, "key_lines", {}).get(key)
    if not isinstance(items, list):
        raise FormatError(f"'{key}' must be a list of moves", source=source, line=line)
    out = []
    for k, item in enumerate(items, start=1):
        iline = getattr(item, "line", line)
        if not isinstance(item, Mapping) or not isinstance(item.get("object"), str):
            raise FormatError(f"{key} #{k}: a move needs 'object' and 'to'", source=source,
                              line=iline)
        out.append(Move(item["object"],
                        Placement.from_data(item, f"{key} #{k}", source, iline)))
    return tuple(out)


def parse_script(text: str | bytes, source: str | None = None) -> DemoScript:
    """Parse a demonstration script from YAML text."""
    data = load_yaml_with_lines(text, source)
    if not isinstance(data, Mapping):
        raise FormatError("a demonstration script must be a mapping with 'moves'", source=source)
    unknown = set(data) - {"setup", "moves", "description"}
    if unknown:
        raise FormatError(f"unknown key {sorted(unknown)[0]!r} (expected setup, moves)",
                          source=source)
    script = DemoScript(_moves(data, "setup", source), _moves(data, "moves", source), source)
    if not script.moves:
        raise FormatError("the script has no recorded 'moves'", source=source)
    return script


def load_script(path: str | os.PathLike[str]) -> DemoScript:
    """Read a demonstration script file."""
    return parse_script(read_bytes_capped(path), str(path))
