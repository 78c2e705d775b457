"""PNML (ISO/IEC 15909-2) place/transition nets: a tolerant reader and a strict writer.

Verbs as in every format module: :func:`parse_pnml` (bytes), :func:`read_pnml` (path),
:func:`dump_pnml` (text) and :func:`write_pnml` (path, atomically).

Reading is tolerant, because PNML files come from many tools: one or many pages (nested
pages are flattened), ``referencePlace``/``referenceTransition`` nodes (resolved to the node
they finally refer to, through chains), names or only ids, a missing ``initialMarking``
(0 tokens), a missing arc ``inscription`` (weight 1), and ``<toolspecific>`` blocks of other
tools, which are kept verbatim as XML text in ``Net.toolspecific``, ``Place.toolspecific``
and ``Transition.toolspecific`` and written back unchanged. Graphics positions of places and
transitions are kept.

What petrictl cannot represent is refused by name (:class:`~petrictl.errors.FormatError`,
exit 2), never silently dropped: inhibitor, reset and read arcs; coloured / high-level nets
(a net type other than P/T, ``<declaration>``, ``<structure>``, ``<hlinitialMarking>``,
``<hlinscription>``); timed and stochastic nets (``<delay>``, time intervals, rates).

The XML is parsed with :mod:`defusedxml`: entity declarations (the "billion laughs" bomb)
and external entities are refused before anything is expanded or fetched, and a file over
:data:`petrictl.fsutil.MAX_INPUT_BYTES` is refused before it is parsed.

Writing is strict PNML 2009 (one page, the P/T net type). petrictl's own annotations
(object states, transition kinds, actions, ``outcome_of``, costs, motion models, the named
markings other than ``initial``, the description, the named queries ``check`` answers)
travel as JSON inside
``<toolspecific tool="petrictl" version="1">`` blocks, which other tools ignore.

Example
-------
>>> from petrictl.net import NetBuilder
>>> b = NetBuilder("tiny")
>>> b.add_place("a", tokens=2); b.add_place("b")
>>> b.add_transition("t"); b.add_arc("a", "t", 2); b.add_arc("t", "b")
>>> net = b.build()
>>> back = parse_pnml(dump_pnml(net).encode())
>>> back.same_as(net), back.n_arcs
(True, 2)
"""

from __future__ import annotations

import copy
import functools
import json
import os
import re
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from typing import Any
from xml.parsers import expat
from xml.sax.saxutils import escape, quoteattr

import defusedxml
import defusedxml.ElementTree as SafeET

from petrictl.deadline import check as check_deadline
from petrictl.errors import FormatError
from petrictl.fsutil import atomic_write, read_bytes_capped
from petrictl.net import Net, NetBuilder

__all__ = ["PETRICTL_TOOL", "PETRICTL_TOOL_VERSION", "PNML_NS", "PTNET_TYPE", "dump_pnml",
           "parse_pnml", "read_pnml", "write_pnml"]

PNML_NS = "http://www.pnml.org/version-2009/grammar/pnml"
PTNET_TYPE = "http://www.pnml.org/version-2009/grammar/ptnet"
PETRICTL_TOOL = "petrictl"
PETRICTL_TOOL_VERSION = "1"

#: Net types read as P/T nets: the 2009 standard type and the older 2004 URIs of tools.
_PT_TYPES = {PTNET_TYPE, "http://www.pnml.org/version-2009/grammar/ptnet.pntd",
             "http://www.informatik.hu-berlin.de/top/pntd/ptnetb",
             "http://www.informatik.hu-berlin.de/top/pnml/ptnetb"}

#: Elements of coloured / high-level nets: refused wherever they appear (outside toolspecific).
_COLOURED = {"declaration": "a declaration (coloured / high-level net)",
             "declarations": "declarations (coloured / high-level net)",
             "structure": "a structured (coloured) term",
             "hlinitialMarking": "a high-level initial marking (coloured net)",
             "hlinscription": "a high-level arc inscription (coloured net)",
             "condition": "a transition guard (coloured net)"}

#: Elements of timed and stochastic nets.
_TIMED = {"delay": "a transition delay (timed net)",
          "timeInterval": "a time interval (timed net)",
          "interval": "a time interval (timed net)",
          "firingInterval": "a firing interval (timed net)",
          "earliestFiringTime": "an earliest firing time (timed net)",
          "latestFiringTime": "a latest firing time (timed net)",
          "rate": "a firing rate (stochastic net)",
          "duration": "a duration (timed net)"}

_ARC_TYPES_REFUSED = {"inhibitor": "an inhibitor arc", "reset": "a reset arc",
                      "read": "a read (test) arc", "test": "a read (test) arc",
                      "transfer": "a transfer arc"}

#: Deeper documents are refused: real PNML nests about ten levels, and very deep trees
#: would exhaust the stack of the XML library's copying and serialising code.
MAX_XML_DEPTH = 200

#: The XML is fed to the parser in chunks this large, the deadline checked between them.
_CHUNK = 1 << 20

#: Element names :meth:`_Reader.refuse_unsupported` must look at closely.
_SUSPECT = set(_COLOURED) | set(_TIMED) | {"type"}

_NCNAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


# ----- reading -----------------------------------------------------------------------------
def _local(tag: Any) -> str:
    """The local name of an element tag, without its namespace."""
    if not isinstance(tag, str):
        return ""
    return _local_name(tag)


@functools.lru_cache(maxsize=1024)
def _local_name(tag: str) -> str:
    """:func:`_local` for text tags, cached: a large net repeats a dozen tags 800,000 times."""
    return tag.rsplit("}", 1)[-1] if tag.startswith("{") else tag


def _children(elem: ET.Element, name: str) -> Iterator[ET.Element]:
    """The children of ``elem`` with local name ``name``, namespace ignored."""
    for child in elem:
        if _local(child.tag) == name:
            yield child


def _child(elem: ET.Element, name: str) -> ET.Element | None:
    """The first child of ``elem`` with local name ``name``, or None."""
    return next(_children(elem, name), None)


def _text_of(elem: ET.Element | None) -> str | None:
    """The text of ``<x><text>...</text></x>`` (PNML's annotation form), or None."""
    if elem is None:
        return None
    t = _child(elem, "text")
    if t is None:
        return None
    return (t.text or "").strip()


def _strip_ns(elem: ET.Element, ns: str) -> ET.Element:
    """A copy of ``elem`` with the document's PNML namespace removed from its tags."""
    out = copy.deepcopy(elem)
    prefix = "{" + ns + "}" if ns else None
    for e in out.iter():
        if prefix and isinstance(e.tag, str) and e.tag.startswith(prefix):
            e.tag = e.tag[len(prefix):]
    out.tail = None
    return out


def _guard_entities(parser: Any) -> None:
    """Make an expat parser raise defusedxml's errors, as ``defusedxml``'s parser does, on
    entity declarations (the "billion laughs") and external entity references."""

    def entity(name: str, _param: bool, value: str | None, base: str | None,
               sysid: str | None, pubid: str | None, notation: str | None) -> None:
        raise defusedxml.EntitiesForbidden(name, value, base, sysid, pubid, notation)

    def unparsed(name: str, base: str | None, sysid: str | None, pubid: str | None,
                 notation: str | None) -> None:
        raise defusedxml.EntitiesForbidden(name, None, base, sysid, pubid, notation)

    def external(context: str, base: str | None, sysid: str | None,
                 pubid: str | None) -> None:
        raise defusedxml.ExternalReferenceForbidden(context, base, sysid, pubid)

    parser.EntityDeclHandler = entity
    parser.UnparsedEntityDeclHandler = unparsed
    parser.ExternalEntityRefHandler = external


def _track_toolspecific(parser: Any, data: bytes, spans: list[list[int]],
                        encoding: list[str]) -> None:
    """Record on ``parser`` the byte span of every ``<toolspecific>`` element."""
    stack: list[int | None] = []

    def decl(version: str, enc: str | None, standalone: int) -> None:
        if enc:
            encoding[0] = enc

    def start(name: str, attrs: Any) -> None:
        if name.rsplit(":", 1)[-1] == "toolspecific":
            stack.append(len(spans))
            spans.append([parser.CurrentByteIndex, -1])
        else:
            stack.append(None)

    def end(name: str) -> None:
        k = stack.pop()
        if k is None:
            return
        at = parser.CurrentByteIndex
        if data.startswith(b"</", at):
            close = data.find(b">", at)
            spans[k][1] = close + 1 if close >= 0 else -1
        else:  # an empty element: expat reports the position just after it
            spans[k][1] = at

    parser.XmlDeclHandler = decl
    parser.StartElementHandler = start
    parser.EndElementHandler = end


def _prescan(data: bytes, source: str | None, deadline: float | None) -> list[str | None]:
    """A plain expat pass that refuses entities (:func:`_guard_entities`) before the C
    parser of :func:`_parse_xml` sees the bytes, and returns the source text of every
    ``<toolspecific>`` element in document order (None where it cannot be recovered).

    ``defusedxml``'s own parser makes the same refusals, but its pure-Python element
    callbacks cost a third of a large net's load; element callbacks are set here only when
    the bytes hold a toolspecific block. A syntax error ends the pass (and returns no
    texts): the C parser then stops at the same place, having expanded nothing.
    """
    parser = expat.ParserCreate()
    _guard_entities(parser)
    spans: list[list[int]] = []
    encoding = ["utf-8"]
    if b"toolspecific" in data:
        _track_toolspecific(parser, data, spans, encoding)
    try:
        for at in range(0, len(data), _CHUNK):
            check_deadline(deadline, source)
            parser.Parse(data[at:at + _CHUNK], False)
        parser.Parse(b"", True)
    except expat.ExpatError:
        return []
    out: list[str | None] = []
    for s, e in spans:
        try:
            out.append(data[s:e].decode(encoding[0]) if 0 <= s < e else None)
        except (LookupError, UnicodeDecodeError):
            out.append(None)
    return out


class _Reader:
    """One pass over a parsed PNML tree, feeding a :class:`NetBuilder`."""

    def __init__(self, root: ET.Element, source: str | None,
                 raw_texts: list[str | None] | None = None, deadline: float | None = None):
        self.root = root
        self.source = source
        self.raw_texts = raw_texts or []
        self.deadline = deadline
        self.ns = root.tag[1:].split("}", 1)[0] if root.tag.startswith("{") else ""
        self._raw: dict[int, str | None] | None = None

    @property
    def raw(self) -> dict[int, str | None]:
        """Source text of each ``<toolspecific>`` by element id (matched on first use)."""
        if self._raw is None:
            blocks = [e for e in self.root.iter() if _local(e.tag) == "toolspecific"]
            self._raw = {}
            if len(self.raw_texts) == len(blocks):
                self._raw = {id(e): r for e, r in zip(blocks, self.raw_texts, strict=True)}
        return self._raw

    def tick(self, k: int) -> None:
        """Check the deadline every 2,048 items of a loop."""
        if not k & 2047:
            check_deadline(self.deadline, self.source)

    def block_text(self, elem: ET.Element) -> str:
        """Another tool's block as XML text: its source text when that stands on its own
        (same content once parsed), else a serialisation of the element."""
        made = ET.tostring(_strip_ns(elem, self.ns), encoding="unicode")
        raw = self.raw.get(id(elem))
        if raw:
            wrapped = f'<w xmlns="{escape(self.ns)}">{raw}</w>' if self.ns else f"<w>{raw}</w>"
            try:
                back = SafeET.fromstring(wrapped.encode("utf-8"))
            except (ET.ParseError, defusedxml.DefusedXmlException, ValueError):
                back = None
            if back is not None and len(back) == 1 and ET.tostring(
                    _strip_ns(back[0], self.ns), encoding="unicode") == made:
                return raw
        return made

    def fail(self, message: str) -> FormatError:
        """A FormatError naming the file (the caller raises it)."""
        return FormatError(message, source=self.source)

    def where(self, elem: ET.Element) -> str:
        """``place p1``: how messages name an element."""
        eid = elem.get("id")
        return f"{_local(elem.tag)} {eid}" if eid else _local(elem.tag)

    # -- refusals ---------------------------------------------------------------------------
    @staticmethod
    def suspects(elem: ET.Element) -> bool:
        """False when no element below ``elem`` that :meth:`refuse_unsupported` might
        refuse stands outside a ``<toolspecific>`` (counted by name: fast, and any doubt,
        such as nested blocks, answers True)."""
        total: Counter[str] = Counter()
        tags = Counter(e.tag for e in elem.iter())
        for tag, n in tags.items():
            name = _local(tag)
            if name in _SUSPECT:
                total[name] += n
        if not total:
            return False
        inside: Counter[str] = Counter()
        blocks = [b for tag in tags if _local(tag) == "toolspecific" for b in elem.iter(tag)]
        for block in blocks:
            for e in block.iter():
                name = _local(e.tag)
                if name in total:
                    inside[name] += 1
        return inside != total

    def refuse_unsupported(self, elem: ET.Element, context: str) -> None:
        """Refuse coloured and timed constructs anywhere below ``elem`` (toolspecific aside)."""
        if not self.suspects(elem):  # the fast path: none outside toolspecific blocks
            return
        todo = [elem]  # iterative: a deeply nested file must not exhaust the stack
        while todo:
            parent = todo.pop()
            for child in parent:
                name = _local(child.tag)
                if name == "toolspecific":
                    continue
                what = _COLOURED.get(name) or _TIMED.get(name)
                if what:
                    raise self.fail(f"{context} has {what} (<{name}>): petrictl reads "
                                    f"place/transition nets only")
                if name == "type" and _local(parent.tag) == "place":
                    raise self.fail(f"{context} has a <type> (a sort: coloured net): petrictl "
                                    f"reads place/transition nets only")
                todo.append(child)

    # -- the net ----------------------------------------------------------------------------
    def read(self) -> Net:
        """The one P/T net of the document, built and validated (FormatError if refused)."""
        if _local(self.root.tag) != "pnml":
            raise self.fail(f"not a PNML file: the root element is <{_local(self.root.tag)}>, "
                            f"not <pnml>")
        nets = list(_children(self.root, "net"))
        if not nets:
            raise self.fail("the PNML file holds no <net>")
        if len(nets) > 1:
            ids = ", ".join(n.get("id") or "?" for n in nets)
            raise self.fail(f"the PNML file holds {len(nets)} nets ({ids}); petrictl reads one "
                            f"net per file")
        net = nets[0]
        ntype = net.get("type")
        if not ntype:
            raise self.fail(f"net {net.get('id') or '?'} has no type: petrictl reads "
                            f"place/transition nets (type {PTNET_TYPE})")
        if ntype.strip().lower() not in {t.lower() for t in _PT_TYPES}:
            raise self.fail(f"net {net.get('id') or '?'} has type {ntype}: petrictl reads "
                            f"place/transition nets only (type {PTNET_TYPE})")
        self.refuse_unsupported(net, f"net {net.get('id') or '?'}")
        check_deadline(self.deadline, self.source)

        self.net_tools: list[str] = []
        self.net_data: dict[str, Any] = {}
        self.places: list[ET.Element] = []
        self.transitions: list[ET.Element] = []
        self.arcs: list[ET.Element] = []
        self.refs: dict[str, tuple[str, str, ET.Element]] = {}
        self.pages: list[tuple[str, str | None, dict[str, Any]]] = []
        self.page_parent: dict[str, str | None] = {}
        self.elem_page: dict[ET.Element, str | None] = {}
        self.node_page: dict[str, str | None] = {}
        self.collect(net)
        name = self.net_data.get("name") or _text_of(_child(net, "name")) or net.get("id")

        scene = self.net_data.get("scene")
        b = NetBuilder(str(name or "net"), description=self.net_data.get("description"),
                       toolspecific=self.net_tools,
                       scene=(scene["file"], scene["sha256"]) if _is_scene(scene) else None)
        id_map: dict[str, str] = {}
        self.initial: dict[str, Any] = {}
        for k, elem in enumerate(self.places):
            self.tick(k)
            self.add_place(b, elem, id_map)
        for k, elem in enumerate(self.transitions):
            self.tick(k)
            self.add_transition(b, elem, id_map)
        nodes = {e.get("id"): "place" for e in self.places}
        nodes.update({e.get("id"): "transition" for e in self.transitions})
        for k, elem in enumerate(self.arcs):
            self.tick(k)
            self.add_arc(b, elem, k, nodes, id_map)
        markings = self.net_data.get("markings") or {}
        if not isinstance(markings, Mapping):
            raise self.fail("the petrictl block of the net: 'markings' must be a mapping")
        if self.initial:
            if "initial" in markings:
                raise self.fail("the initial marking is given both by <initialMarking> and "
                                "in the petrictl block of the net")
            # the initial marking first, as petrictl writes it in YAML
            b.set_marking("initial", self.initial, origin="initialMarking")
        for mname, tokens in markings.items():
            if not isinstance(tokens, Mapping):
                raise self.fail(f"the petrictl block of the net: marking {mname} must map "
                                f"places to tokens")
            b.set_marking(str(mname), tokens, origin="petrictl block of the net")
        self.add_properties(b)
        check_deadline(self.deadline, self.source)
        return b.build(source=self.source, deadline=self.deadline)

    def add_properties(self, b: NetBuilder) -> None:
        """The named queries of petrictl's net block (``"properties": {name: query}``),
        which ``check`` answers like the YAML ``properties:``."""
        props = self.net_data.get("properties") or {}
        if not isinstance(props, Mapping):
            raise self.fail("the petrictl block of the net: 'properties' must map names "
                            "to queries")
        for pname, query in props.items():
            b.set_property(str(pname), query, origin="petrictl block of the net")

    def collect(self, container: ET.Element, page: str | None = None) -> None:
        """Gather nodes and arcs of every page, depth first (pages are flattened). Each
        node's page is noted, and a page's petrictl block that says which transition the
        page refines (``"refines"``) is kept apart, for the hierarchy's reader."""
        for elem in container:
            name = _local(elem.tag)
            if name == "toolspecific":
                data: dict[str, Any] = {}
                self.tool_block(elem, self.net_tools, data, f"the {_local(container.tag)}")
                if page is not None and "refines" in data:
                    self.pages.append((page, self.page_parent.get(page), data))
                else:
                    self.net_data.update(data)
            elif name == "page":
                pid = elem.get("id") or f"page#{len(self.page_parent)}"
                self.page_parent[pid] = page
                self.collect(elem, pid)
            elif name == "place":
                self.places.append(elem)
                self.elem_page[elem] = page
            elif name == "transition":
                self.transitions.append(elem)
                self.elem_page[elem] = page
            elif name == "arc":
                self.arcs.append(elem)
            elif name in ("referencePlace", "referenceTransition"):
                rid, ref = elem.get("id"), elem.get("ref")
                if not rid or not ref:
                    raise self.fail(f"{self.where(elem)} needs both 'id' and 'ref'")
                if rid in self.refs:
                    raise self.fail(f"duplicate id {rid!r} ({name})")
                self.refs[rid] = (ref, "place" if name == "referencePlace" else "transition",
                                  elem)

    def tool_block(self, elem: ET.Element, others: list[str], ours: dict[str, Any],
                   context: str) -> None:
        """Keep another tool's block verbatim; decode petrictl's JSON block into ``ours``."""
        if elem.get("tool") != PETRICTL_TOOL:
            others.append(self.block_text(elem))
            return
        version = elem.get("version")
        if version != PETRICTL_TOOL_VERSION:
            raise self.fail(f"the petrictl block of {context} has version {version!r}; this "
                            f"petrictl reads version {PETRICTL_TOOL_VERSION}")
        text = "".join(elem.itertext()).strip()
        try:
            data = json.loads(text) if text else {}
        except json.JSONDecodeError as exc:
            raise self.fail(f"the petrictl block of {context} is not valid JSON: "
                            f"{exc.msg} (line {exc.lineno} of the block)") from None
        if not isinstance(data, dict):
            raise self.fail(f"the petrictl block of {context} must hold a JSON object")
        ours.update(data)

    def node_common(self, elem: ET.Element) -> tuple[str | None, tuple[float, float] | None,
                                                     list[str], dict[str, Any]]:
        """Name, position, other tools' blocks and petrictl data of a place/transition."""
        name = _text_of(_child(elem, "name"))
        position = None
        graphics = _child(elem, "graphics")
        pos = _child(graphics, "position") if graphics is not None else None
        if pos is not None:
            try:
                position = (float(pos.get("x", "0")), float(pos.get("y", "0")))
            except ValueError:
                raise self.fail(f"{self.where(elem)}: graphics position is not a number "
                                f"(x={pos.get('x')!r}, y={pos.get('y')!r})") from None
        others: list[str] = []
        ours: dict[str, Any] = {}
        for block in _children(elem, "toolspecific"):
            self.tool_block(block, others, ours, self.where(elem))
        if isinstance(ours.get("name"), str):
            name = ours["name"]
        return name, position, others, ours

    def node_id(self, elem: ET.Element, data: Mapping[str, Any],
                id_map: dict[str, str]) -> str:
        """The petrictl id of a node (its own, or the one its petrictl block restores)."""
        xml_id = elem.get("id")
        if not xml_id:
            raise self.fail(f"a <{_local(elem.tag)}> has no id")
        nid = data.get("id", xml_id)
        if not isinstance(nid, str) or not nid:
            raise self.fail(f"{self.where(elem)}: the petrictl block's 'id' must be text")
        id_map[xml_id] = nid
        return nid

    def add_place(self, b: NetBuilder, elem: ET.Element, id_map: dict[str, str]) -> None:
        """Add a ``<place>`` with its initial tokens (collected for the initial marking)."""
        name, position, others, ours = self.node_common(elem)
        pid = self.node_id(elem, ours, id_map)
        tokens: Any = 0
        im = _child(elem, "initialMarking")
        if im is not None:
            text = _text_of(im)
            if text:
                tokens = text
        state = ours.get("state")
        if state is not None and not isinstance(state, Mapping):
            raise self.fail(f"{self.where(elem)}: the petrictl 'state' must be an object")
        if tokens not in (0, None):
            self.initial[pid] = tokens
        self.node_page[pid] = self.elem_page.get(elem)
        b.add_place(pid, name=name, state=state, position=position,
                    toolspecific=others, origin=f"element {elem.get('id')}")

    def add_transition(self, b: NetBuilder, elem: ET.Element, id_map: dict[str, str]) -> None:
        """Add a ``<transition>`` with petrictl's annotations (kind, action, cost, ...)."""
        name, position, others, ours = self.node_common(elem)
        tid = self.node_id(elem, ours, id_map)
        self.node_page[tid] = self.elem_page.get(elem)
        action = ours.get("action")
        if action is not None and not isinstance(action, Mapping):
            raise self.fail(f"{self.where(elem)}: the petrictl 'action' must be an object")
        b.add_transition(tid, name=name, kind=ours.get("kind", "action"), action=action,
                         outcome_of=ours.get("outcome_of"), cost=ours.get("cost", 1.0),
                         motion=ours.get("motion"), position=position, toolspecific=others,
                         origin=f"element {elem.get('id')}")

    def resolve(self, ref: str, elem: ET.Element, nodes: Mapping[str, str]) -> str:
        """Follow reference nodes to the place or transition they finally name."""
        seen: list[str] = []
        kind_wanted: str | None = None
        current = ref
        while current in self.refs and current not in nodes:
            if current in seen:
                chain = " -> ".join([*seen, current])
                raise self.fail(f"{self.where(elem)}: reference nodes form a cycle ({chain})")
            seen.append(current)
            target, kind, _ = self.refs[current]
            kind_wanted = kind_wanted or kind
            current = target
        if seen:
            if current not in nodes:
                raise self.fail(f"reference node {seen[-1]} refers to unknown node {current!r}")
            if nodes[current] != kind_wanted:
                raise self.fail(f"reference{kind_wanted.title()} {seen[0]} refers to "
                                f"{nodes[current]} {current}")
        return current

    def add_arc(self, b: NetBuilder, elem: ET.Element, k: int, nodes: Mapping[str, str],
                id_map: Mapping[str, str]) -> None:
        """Add an ``<arc>`` (through reference nodes); refuse arcs that are not normal."""
        aid = elem.get("id") or f"#{k + 1}"
        src, dst = elem.get("source"), elem.get("target")
        if not src or not dst:
            raise self.fail(f"arc {aid} needs both 'source' and 'target'")
        arc_type = elem.get("type")
        type_elem = _child(elem, "type")
        if type_elem is not None:
            arc_type = type_elem.get("value") or _text_of(type_elem) or (
                type_elem.text or "").strip() or arc_type
        if arc_type and arc_type.strip().lower() != "normal":
            what = _ARC_TYPES_REFUSED.get(arc_type.strip().lower(),
                                          f"an arc of type {arc_type.strip()!r}")
            raise self.fail(f"arc {aid} is {what}: petrictl reads place/transition nets "
                            f"with normal arcs only")
        weight: Any = 1
        ins = _child(elem, "inscription")
        if ins is not None:
            text = _text_of(ins)
            if text:  # an empty inscription is the default weight, as a missing one
                weight = text
        src = self.resolve(src, elem, nodes)
        dst = self.resolve(dst, elem, nodes)
        b.add_arc(id_map.get(src, src), id_map.get(dst, dst), weight, origin=f"element {aid}")


def _too_deep(root: ET.Element, limit: int) -> bool:
    """True when elements nest deeper than ``limit`` (checked without recursion)."""
    level, depth = [root], 1
    while level:  # level by level: one list per depth, no per-element tuples
        if depth > limit:
            return True
        level = [child for elem in level for child in elem]
        depth += 1
    return False


def _parse_xml(data: bytes, source: str | None,
               deadline: float | None) -> tuple[ET.Element, list[str | None]]:
    """The document's root, parsed safely (entities refused as by ``defusedxml``) and in
    chunks, so a deadline is honoured while a large file is parsed; with the source texts
    of its toolspecific blocks (:func:`_prescan`)."""
    raw = _prescan(data, source, deadline)
    parser = ET.XMLParser(target=ET.TreeBuilder())
    for at in range(0, len(data), _CHUNK):
        check_deadline(deadline, source)
        parser.feed(data[at:at + _CHUNK])
    return parser.close(), raw


def parse_pnml(data: bytes | str, source: str | None = None, *,
               deadline: float | None = None, pages: dict[str, Any] | None = None) -> Net:
    """Parse a net from PNML bytes; ``source`` names the file in messages.

    The net is the flattened one (all pages, reference nodes resolved). ``pages``, when
    given, is filled with the page structure for :mod:`petrictl.io.pnmlhier`:
    ``"pages"`` (each refining page's id, parent page and petrictl data), ``"parents"``
    (page -> parent page) and ``"nodes"`` (node id -> its page).

    Raises FormatError for XML that is malformed, that declares entities or refers to
    external ones, or that uses constructs petrictl does not support; NetValidationError
    for a structurally invalid net; BudgetExceeded when ``deadline`` (a
    :func:`time.monotonic` value, see :mod:`petrictl.deadline`) passes first.
    """
    if isinstance(data, str):
        data = data.encode("utf-8")
    try:
        root, raw = _parse_xml(data, source, deadline)
    except defusedxml.EntitiesForbidden as exc:
        what = "an external entity" if exc.sysid or exc.pubid else "an entity"
        raise FormatError(f"refused: the XML declares {what} ({exc.name!r}); petrictl parses "
                          f"PNML with entity expansion and external entities off",
                          source=source) from None
    except defusedxml.ExternalReferenceForbidden as exc:
        raise FormatError(f"refused: the XML refers to an external resource "
                          f"({exc.sysid or exc.pubid}); petrictl fetches nothing",
                          source=source) from None
    except defusedxml.DefusedXmlException as exc:
        raise FormatError(f"refused: unsafe XML ({type(exc).__name__})", source=source) from None
    except LookupError as exc:  # an <?xml encoding="..."?> Python does not know
        raise FormatError(f"XML declares an unknown text encoding ({exc})",
                          source=source) from None
    except ET.ParseError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else None
        reason = str(exc).split(":")[0]
        raise FormatError(f"XML syntax error: {reason}", source=source, line=line) from None
    check_deadline(deadline, source)
    if _too_deep(root, MAX_XML_DEPTH):
        raise FormatError(f"refused: the XML is nested more than {MAX_XML_DEPTH} levels deep",
                          source=source)
    try:
        reader = _Reader(root, source, raw, deadline)
        net = reader.read()
    except RecursionError:
        raise FormatError("refused: the XML is nested too deeply", source=source) from None
    if pages is not None:
        pages.update({"pages": reader.pages, "parents": reader.page_parent,
                      "nodes": reader.node_page})
    return net


def read_pnml(path: str | os.PathLike[str], *, deadline: float | None = None) -> Net:
    """Read a net from a PNML file (size-capped, see :func:`parse_pnml`)."""
    return parse_pnml(read_bytes_capped(path), str(path), deadline=deadline)


# ----- writing -----------------------------------------------------------------------------
def _num(x: float) -> str:
    """A decimal for graphics: integers without a fraction."""
    f = float(x)
    return str(int(f)) if f.is_integer() else repr(f)


def _json(data: Mapping[str, Any]) -> str:
    """Compact, key-sorted JSON: the same annotations give the same bytes."""
    return json.dumps(data, sort_keys=True, ensure_ascii=False, separators=(",", ":"))


class _Ids:
    """Valid, unique XML ids for the nodes, arcs, page and net of the written file."""

    def __init__(self) -> None:
        self.used: set[str] = set()

    def make(self, wanted: str, prefix: str) -> str:
        """``wanted`` if it is a valid NCName, else ``prefix`` + a cleaned form; made
        unique with a ``_k`` suffix."""
        base = wanted if _NCNAME_RE.match(wanted) else prefix + re.sub(
            r"[^A-Za-z0-9_.\-]", "_", wanted)
        nid, k = base, 1
        while nid in self.used:
            k += 1
            nid = f"{base}_{k}"
        self.used.add(nid)
        return nid


_XML_BAD_RE = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")


def _xml_text(text: str) -> str:
    """Escape character data so that a parser gives back exactly ``text`` (``\\r`` too)."""
    return escape(text).replace("\r", "&#13;")


def _safe_name(text: str) -> bool:
    """True when ``<name><text>`` carries ``text`` unchanged through a tolerant reader."""
    return not _XML_BAD_RE.search(text) and text == text.strip()


def _tool(data: Mapping[str, Any], indent: str) -> list[str]:
    """petrictl's ``<toolspecific>`` block holding ``data`` as JSON (nothing when empty)."""
    if not data:
        return []
    return [f'{indent}<toolspecific tool="{PETRICTL_TOOL}" version="{PETRICTL_TOOL_VERSION}">'
            f"{_xml_text(_json(data))}</toolspecific>"]


def _name(text: str | None, indent: str, data: dict[str, Any]) -> list[str]:
    """The ``<name>`` element; a name XML cannot hold exactly also goes into ``data``."""
    if text is None:
        return []
    if not _safe_name(text):
        data["name"] = text
        text = _XML_BAD_RE.sub("", text).strip()
    return [f"{indent}<name><text>{_xml_text(text)}</text></name>"]


def _graphics(position: tuple[float, float] | None, indent: str) -> list[str]:
    """The ``<graphics><position>`` of a node (nothing when it has no position)."""
    if position is None:
        return []
    return [f'{indent}<graphics><position x="{_num(position[0])}" '
            f'y="{_num(position[1])}"/></graphics>']


def _node_ids(net: Net, ids: _Ids) -> dict[str, str]:
    """XML ids for the places and transitions: their own where that is a valid, unused
    NCName (first, so they keep their spelling wherever possible), else a made-up one."""
    node_xml: dict[str, str] = {}
    for node in (*net.places, *net.transitions):
        if _NCNAME_RE.match(node.id) and node.id not in ids.used:
            node_xml[node.id] = ids.make(node.id, "n_")
    for node in (*net.places, *net.transitions):
        if node.id not in node_xml:
            node_xml[node.id] = ids.make(node.id, "n_")
    return node_xml


def _place_xml(net: Net, i: int, xml_id: str, ind: str) -> list[str]:
    """One ``<place>``: name, position, initial tokens, petrictl's and other tools' blocks."""
    p = net.places[i]
    initial = net.markings.get("initial")
    out = [f"{ind}<place id={quoteattr(xml_id)}>"]
    data: dict[str, Any] = {}
    out += _name(p.name, ind + "  ", data)
    out += _graphics(p.position, ind + "  ")
    if initial is not None and initial[i]:
        out.append(f"{ind}  <initialMarking><text>{int(initial[i])}</text></initialMarking>")
    if xml_id != p.id:
        data["id"] = p.id
    if p.state is not None:
        data["state"] = p.state.to_dict()
    out += _tool(data, ind + "  ")
    out += [ind + "  " + block for block in p.toolspecific]
    out.append(f"{ind}</place>")
    return out


def _transition_xml(t: Any, xml_id: str, ind: str) -> list[str]:
    """One ``<transition>``: name, position, and its annotations in petrictl's block."""
    out = [f"{ind}<transition id={quoteattr(xml_id)}>"]
    data: dict[str, Any] = {}
    out += _name(t.name, ind + "  ", data)
    out += _graphics(t.position, ind + "  ")
    if xml_id != t.id:
        data["id"] = t.id
    data.update(t.annotations())
    out += _tool(data, ind + "  ")
    out += [ind + "  " + block for block in t.toolspecific]
    out.append(f"{ind}</transition>")
    return out


def _arcs_xml(net: Net, node_xml: Mapping[str, str], ids: _Ids, ind: str) -> list[str]:
    """The arcs, transition by transition (inputs, then outputs); weight 1 has no
    inscription."""
    out = []
    k = 0
    for ti, t in enumerate(net.transitions):
        for direction, arcs in (("in", net.pre_arcs), ("out", net.post_arcs)):
            for pi, w in arcs.row_dict(ti).items():
                k += 1
                p = net.places[pi]
                src, dst = ((node_xml[p.id], node_xml[t.id]) if direction == "in"
                            else (node_xml[t.id], node_xml[p.id]))
                out.append(_arc_xml(ids.make(f"a{k}", "a_"), src, dst, w, ind))
    return out


def _arc_xml(aid: str, src: str, dst: str, w: int, ind: str) -> str:
    """One ``<arc>`` element (on one line); weight 1 has no inscription."""
    head = f"{ind}<arc id={quoteattr(aid)} source={quoteattr(src)} target={quoteattr(dst)}"
    return f"{head}/>" if w == 1 else \
        f"{head}><inscription><text>{w}</text></inscription></arc>"


def _is_scene(value: Any) -> bool:
    """True for a well-formed net-level scene annotation ``{file, sha256}``."""
    return (isinstance(value, dict) and set(value) == {"file", "sha256"}
            and all(isinstance(v, str) and v for v in value.values()))


PageWriter = Callable[[_Ids, dict[str, str], str], list[str]]


def dump_pnml(net: Net, *, pages: PageWriter | None = None) -> str:
    """The net as strict PNML 2009 text (one page, P/T net type).

    ``pages`` writes the body of the top page instead (the nodes, arcs and nested pages
    of a hierarchy, :mod:`petrictl.io.pnmlhier`), given the id maker, the XML id of each
    node of ``net`` and the indent.
    """
    ids = _Ids()
    node_xml = _node_ids(net, ids)
    net_id = ids.make(net.name, "net_")
    page_id = ids.make("page0", "page_")

    out = ['<?xml version="1.0" encoding="UTF-8"?>', f"<pnml xmlns={quoteattr(PNML_NS)}>",
           f"  <net id={quoteattr(net_id)} type={quoteattr(PTNET_TYPE)}>"]
    net_data: dict[str, Any] = {}
    out += _name(net.name, "    ", net_data)
    if net.description is not None:
        net_data["description"] = net.description
    if net.scene is not None:
        net_data["scene"] = {"file": net.scene[0], "sha256": net.scene[1]}
    # the named markings other than 'initial' (which is the places' initialMarking), and
    # an explicitly empty initial marking, which no initialMarking element could say
    others = {name: net.marking_dict(vec) for name, vec in net.markings.items()
              if name != "initial"}
    initial = net.markings.get("initial")
    if initial is not None and not any(initial):
        others["initial"] = {}
    if others:
        net_data["markings"] = others
    if net.properties:
        net_data["properties"] = dict(net.properties)
    out.append(f"    <page id={quoteattr(page_id)}>")
    ind = "      "
    if pages is not None:
        out += pages(ids, node_xml, ind)
    else:
        for i, p in enumerate(net.places):
            out += _place_xml(net, i, node_xml[p.id], ind)
        for t in net.transitions:
            out += _transition_xml(t, node_xml[t.id], ind)
        out += _arcs_xml(net, node_xml, ids, ind)
    out.append("    </page>")
    out += _tool(net_data, "    ")
    out += ["    " + block for block in net.toolspecific]
    out += ["  </net>", "</pnml>", ""]
    return "\n".join(out)


def write_pnml(net: Net, path: str | os.PathLike[str]) -> None:
    """Write the net to ``path`` as PNML, atomically."""
    atomic_write(path, dump_pnml(net))
