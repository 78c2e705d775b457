"""Hierarchical nets: a transition refined by a sub-net, and the flattening that removes it.

A hierarchical YAML net is an ordinary net file in which a transition may carry a
``refine:`` entry (documented in ``docs/formats.md``, "Hierarchical nets")::

    transitions:
      swap:
        in: [a_start]
        out: [a_end]
        refine:
          net: sub/swap.yaml      # a file, relative to this one; or an inline net mapping
          entry: {s0: a_start}    # sub-net place -> parent place, the sub-net's initial marking
          exit: {s9: a_end}       # sub-net place -> parent place, the sub-net's goal

The *interface* of a sub-net is its initial marking (its entry places) and its goal
(its exit places); ``entry`` binds each entry place to one input place of the refined
transition, ``exit`` each exit place to one output place, one to one. In a task net the
interface is the objects' states at the seams, so a binding that is left out is found by
equal object states (places without states: by equal ids), and a bound pair of places with
different states is refused.

Flattening (:meth:`HierNet.flat`) *fuses* each bound sub-net place with its parent place,
adds the other nodes of the sub-net under the prefix ``T.`` (``T`` the refined
transition) and drops the refined transition: the sub-net's run stands for its firing.

Errors name the file and line: a missing sub-net file, a cycle of references, an
unbound or mismatched interface place, a sub-net without a goal (exit 2).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from petrictl.errors import FormatError
from petrictl.fsutil import atomic_write, read_bytes_capped
from petrictl.io.yamlio import (
    REFINE_KEY,
    check_keys,
    data_to_net,
    dump_yaml_data,
    load_yaml_with_lines,
    net_to_data,
)
from petrictl.net import Net, NetBuilder

__all__ = ["SEP", "HierNet", "Refinement", "content_hash", "dump_hier", "hier_from_net",
           "hier_from_yaml", "parse_hier", "read_hier", "write_hier"]

#: Between a refined transition's id and a sub-net node's id in the flattened net.
SEP = "."
_REFINE_KEYS = ("net", "entry", "exit")
#: Deepest nesting of refinements followed (a guard, far above any real task).
MAX_DEPTH = 32


@dataclass(frozen=True)
class Refinement:
    """Transition ``transition`` of the parent is refined by ``sub``.

    ``entry``/``exit`` map the sub-net's entry places (its initial marking) and exit places
    (its goal) to the parent's input and output places of the transition. ``ref`` is the
    file reference as written (None: the sub-net is inline).
    """

    transition: str
    sub: HierNet
    entry: dict[str, str]
    exit: dict[str, str]
    ref: str | None = None


@dataclass(frozen=True)
class HierNet:
    """One level of a hierarchy: ``net`` (refined transitions are plain transitions in it)
    and the refinements of its transitions, each holding a :class:`HierNet` again."""

    net: Net
    refinements: dict[str, Refinement] = field(default_factory=dict)
    source: str | None = None

    @property
    def hierarchical(self) -> bool:
        """True when some transition is refined."""
        return bool(self.refinements)

    def parts(self) -> list[tuple[str, HierNet]]:
        """Every sub-net below this level, depth first, with its path (``t`` or ``t.u``)."""
        out: list[tuple[str, HierNet]] = []
        for tid, r in self.refinements.items():
            out.append((tid, r.sub))
            out += [(f"{tid}{SEP}{path}", h) for path, h in r.sub.parts()]
        return out

    def flat(self) -> Net:
        """The flattened net: every refined transition replaced by its (flattened) sub-net,
        the interface places fused with the parent's places they are bound to."""
        if not self.refinements:
            return self.net
        net = self.net
        b = net.places_builder()
        for t in net.transitions:
            if t.id in self.refinements:
                _add_sub(b, self.refinements[t.id])
                continue
            _copy_transition(b, net, t.id, t.id, {p.id: p.id for p in net.places})
        for name, vec in net.markings.items():
            b.set_marking(name, net.marking_dict(vec))
        for name, text in net.properties.items():
            b.set_property(name, text)
        b.scene = net.scene  # a learned task keeps the scene it was learned in
        return b.build(source=self.source)


def _copy_transition(b: NetBuilder, net: Net, tid: str, new_id: str,
                     place_map: Mapping[str, str], prefix: str = "") -> None:
    """Add transition ``tid`` of ``net`` to ``b`` as ``new_id``, its places renamed."""
    t = net.transition(tid)
    b.add_transition(new_id, name=t.name, kind=t.kind, action=t.action,
                     outcome_of=None if t.outcome_of is None else prefix + t.outcome_of,
                     cost=t.cost, motion=t.motion_model, position=t.position,
                     toolspecific=t.toolspecific)
    for p, w in net.preset(tid).items():
        b.add_arc(place_map[p], new_id, w)
    for p, w in net.postset(tid).items():
        b.add_arc(new_id, place_map[p], w)


def _add_sub(b: NetBuilder, r: Refinement) -> None:
    """The flattened sub-net of ``r`` into ``b``: private nodes prefixed, interface fused."""
    sub = r.sub.flat()
    prefix = r.transition + SEP
    place_map = {**{p.id: prefix + p.id for p in sub.places}, **r.entry, **r.exit}
    for p in sub.places:
        if p.id not in r.entry and p.id not in r.exit:
            b.add_place(prefix + p.id, name=p.name, state=p.state, position=p.position,
                        toolspecific=p.toolspecific)
    for t in sub.transitions:
        _copy_transition(b, sub, t.id, prefix + t.id, place_map, prefix)


# ----- reading --------------------------------------------------------------------------------
def _line(container: Any, key: Any) -> int | None:
    lines = getattr(container, "key_lines", None)
    return lines.get(key) if lines else getattr(container, "line", None)


def read_hier(path: str | os.PathLike[str]) -> HierNet:
    """Read a (possibly) hierarchical YAML net and every sub-net it refers to."""
    return _read(Path(path), ())


def hier_from_yaml(data: Any, path: str | os.PathLike[str]) -> HierNet:
    """:func:`read_hier` of the file at ``path`` whose YAML is loaded already (``data``,
    from :func:`~petrictl.io.yamlio.load_yaml_with_lines`): the file is not read again,
    its sub-nets are read relative to it."""
    return _from_data(data, str(path), Path(path).parent, (Path(path).resolve(),))


def _read(path: Path, stack: tuple[Path, ...]) -> HierNet:
    data = load_yaml_with_lines(read_bytes_capped(path), str(path))
    return _from_data(data, str(path), path.parent, (*stack, path.resolve()))


def parse_hier(text: str | bytes, source: str | None = None,
               base: str | os.PathLike[str] | None = None) -> HierNet:
    """Parse hierarchical YAML text; file references are relative to ``base`` (default:
    the directory of ``source``, else the working directory)."""
    here = Path(base) if base is not None else (Path(source).parent if source else Path("."))
    stack = (Path(source).resolve(),) if source else ()
    return _from_data(load_yaml_with_lines(text, source), source, here, stack)


def _from_data(data: Any, source: str | None, here: Path,
               stack: tuple[Path, ...]) -> HierNet:
    """One level from loaded data: its net, then each ``refine:`` entry."""
    net = data_to_net(data, source, refine_ok=True)
    refinements: dict[str, Refinement] = {}
    transitions = data.get("transitions") or {}
    for tid, tdata in transitions.items():
        if not isinstance(tdata, Mapping) or REFINE_KEY not in tdata:
            continue
        line = _line(tdata, REFINE_KEY)
        refinements[str(tid)] = _refinement(net, str(tid), tdata[REFINE_KEY], source, line,
                                            here, stack)
    return HierNet(net, refinements, source)


def _refinement(net: Net, tid: str, value: Any, source: str | None, line: int | None,
                here: Path, stack: tuple[Path, ...]) -> Refinement:
    """Read one ``refine: {net, entry, exit}`` and check its interface."""
    if not isinstance(value, Mapping) or "net" not in value:
        raise FormatError(f"transition {tid}: 'refine' must be {{net: FILE or a net, entry: "
                          f"{{...}}, exit: {{...}}}}", source=source, line=line)
    check_keys(value, _REFINE_KEYS, f"transition {tid}: 'refine'", source, line)
    if len(stack) > MAX_DEPTH:
        raise FormatError(f"transition {tid}: refinements nested deeper than {MAX_DEPTH}",
                          source=source, line=line)
    loops = sorted(set(net.preset(tid)) & set(net.postset(tid)))
    if loops:
        raise FormatError(f"transition {tid}: a refined transition must not take and give "
                          f"back one place ({loops[0]})", source=source, line=line)
    sub, ref = _sub_net(tid, value["net"], source, _line(value, "net") or line, here, stack)
    entry = _binding(net, tid, sub.net, "entry", value.get("entry"), source,
                     _line(value, "entry") or line)
    exit_ = _binding(net, tid, sub.net, "exit", value.get("exit"), source,
                     _line(value, "exit") or line)
    return Refinement(tid, sub, entry, exit_, ref)


def _sub_net(tid: str, value: Any, source: str | None, line: int | None, here: Path,
             stack: tuple[Path, ...]) -> tuple[HierNet, str | None]:
    """The sub-net: an inline mapping, or a file relative to ``here`` (no cycles)."""
    if isinstance(value, Mapping):  # one level deeper (counted), in the same file
        return _from_data(value, source, here, (*stack, Path(f"<inline {tid}>"))), None
    if not isinstance(value, str) or not value:
        raise FormatError(f"transition {tid}: 'refine: net' must be a file name or a net",
                          source=source, line=line)
    path = here / value
    if not path.is_file():
        raise FormatError(f"transition {tid}: sub-net file {value!r} not found "
                          f"(looked for {path})", source=source, line=line)
    if path.resolve() in stack:
        chain = " -> ".join(p.name for p in (*stack, path.resolve()))
        raise FormatError(f"transition {tid}: the sub-net references form a cycle ({chain})",
                          source=source, line=line)
    return _read(path, stack), value


def _binding(net: Net, tid: str, sub: Net, side: str, value: Any, source: str | None,
             line: int | None) -> dict[str, str]:
    """``entry`` or ``exit``: a one-to-one map of the sub-net's interface places onto the
    transition's input (output) places, found by object state where it is left out."""
    if side == "entry":
        ports, parent = sub.markings.get("initial"), net.preset(tid)
    else:
        ports, parent = sub.goal, net.postset(tid)
    what = "initial marking" if side == "entry" else "goal marking"
    if ports is None or not any(ports):
        raise FormatError(f"transition {tid}: the sub-net {sub.name!r} has no {what}, so its "
                          f"{side} places are not known", source=source, line=line)
    inner = sub.marking_dict(ports)
    if any(n != 1 for n in inner.values()) or any(w != 1 for w in parent.values()):
        raise FormatError(f"transition {tid}: {side} places must hold one token and arcs "
                          f"weigh 1 (a safe interface)", source=source, line=line)
    if value is None:
        value = _by_state(net, sub, inner, parent)
    if not isinstance(value, Mapping):
        raise FormatError(f"transition {tid}: '{side}' must map sub-net places to places of "
                          f"the parent", source=source, line=line)
    binding = {str(k): str(v) for k, v in value.items()}
    _check_binding(net, tid, sub, side, binding, set(inner), set(parent), source, line)
    return binding


def _by_state(net: Net, sub: Net, inner: Mapping[str, int],
              parent: Mapping[str, int]) -> dict[str, str]:
    """The binding by equal object states (task nets), as far as it is unambiguous; a
    place without a state is bound to the parent place of the same id."""
    out: dict[str, str] = {}
    for sp in inner:
        state = sub.place(sp).state
        if state is None:
            same = [sp] if sp in parent and net.place(sp).state is None else []
        else:
            same = [p for p in parent if net.place(p).state == state]
        if len(same) == 1:
            out[sp] = same[0]
    return out


def _check_binding(net: Net, tid: str, sub: Net, side: str, binding: dict[str, str],
                   inner: set[str], parent: set[str], source: str | None,
                   line: int | None) -> None:
    """Refuse an unbound, unknown, doubly bound or state-mismatched interface place."""
    def fail(msg: str) -> FormatError:
        return FormatError(f"transition {tid}: {side}: {msg}", source=source, line=line)
    for sp, pp in binding.items():
        if sp not in inner:
            raise fail(f"{sp!r} is not an {side} place of the sub-net {sub.name!r} "
                       f"(those are {', '.join(sorted(inner))})")
        if pp not in parent:
            raise fail(f"{pp!r} is not an {'input' if side == 'entry' else 'output'} place "
                       f"of {tid} (those are {', '.join(sorted(parent)) or 'none'})")
        a, b = sub.place(sp).state, net.place(pp).state
        if a is not None and b is not None and a != b:
            raise fail(f"sub-net place {sp} ({a.describe()}) is bound to {pp} "
                       f"({b.describe()}): the object states at the seam differ")
    missing = sorted(inner - set(binding))
    if missing:
        raise fail(f"sub-net place {missing[0]} is unbound")
    unbound = sorted(parent - set(binding.values()))
    if unbound:
        raise fail(f"parent place {unbound[0]} is bound to no sub-net place")
    if len(set(binding.values())) != len(binding):
        raise fail("two sub-net places are bound to one parent place")


def hier_from_net(net: Net) -> HierNet:
    """A net as a hierarchy of one level."""
    return HierNet(net, {}, None)


# ----- writing --------------------------------------------------------------------------------
def hier_to_data(h: HierNet, inline: bool = False) -> dict[str, Any]:
    """The hierarchy as plain data in the YAML layout; sub-nets by their file reference
    (``inline``: every sub-net written inside)."""
    data = net_to_data(h.net)
    for tid, r in h.refinements.items():
        sub: Any = r.ref if r.ref is not None and not inline else hier_to_data(r.sub, inline)
        if isinstance(sub, dict):
            sub.pop("petrictl", None)
        data["transitions"][tid][REFINE_KEY] = {"net": sub, "entry": dict(r.entry),
                                                "exit": dict(r.exit)}
    return data


def dump_hier(h: HierNet, inline: bool = False) -> str:
    """The hierarchy as YAML text (see :func:`hier_to_data`)."""
    return dump_yaml_data(hier_to_data(h, inline))


def write_hier(h: HierNet, path: str | os.PathLike[str], inline: bool = False) -> None:
    """Write the hierarchy's top file atomically (referenced sub-net files are not
    written: they are where ``ref`` says)."""
    atomic_write(path, dump_hier(h, inline))


def content_hash(net: Net) -> str:
    """A canonical hash of a net's content (its name and description left out), the key
    by which a part's verdict is cached: the same sub-net used twice is checked once."""
    data = net_to_data(net)
    data.pop("name", None)
    data.pop("description", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()
