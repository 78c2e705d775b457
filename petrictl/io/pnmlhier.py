"""Hierarchical nets in PNML: one ``<page>`` per sub-net, reference places at the seams.

ISO/IEC 15909-2 structures a net into pages; a ``<referencePlace ref="p">`` on a page
stands for place ``p`` of another page, and the net's meaning is that of all its pages
merged, references resolved. That is exactly the flattened net of a hierarchy, so:

- **written** (:func:`dump_pnml_hier`): the top level's places and transitions on the top
  page; for each refined transition ``T`` a nested page holding the sub-net's own nodes
  (ids ``T.x``, as in the flattened net), one ``referencePlace`` ``T.s`` per interface place
  ``s`` of the sub-net, referring to the parent place it is bound to, and the arcs. The
  page's petrictl ``<toolspecific>`` block says which transition it refines (its name and
  annotations, its bindings, the sub-net's name, node order and markings), which other
  tools ignore.
- **read** by a flat reader (petrictl's :func:`petrictl.io.pnml.read_pnml`, or another
  tool that resolves reference nodes): the flattened net, valid as it is. A reader that
  does not resolve reference nodes should refuse the file (arcs naming an unknown node);
  for such tools write the flattened net (``convert --flat``: one page, no references).
- **read** as a hierarchy (:func:`read_pnml_hier`): the pages with petrictl blocks give
  the levels back, the same hierarchy the YAML described (sub-nets inline).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any
from xml.sax.saxutils import quoteattr

from petrictl.errors import FormatError
from petrictl.fsutil import atomic_write, read_bytes_capped
from petrictl.io.hier import SEP, HierNet, Refinement
from petrictl.io.pnml import (  # the writer's helpers, shared with the flat writer
    _arc_xml,
    _Ids,
    _name,
    _place_xml,
    _tool,
    _transition_xml,
    dump_pnml,
    parse_pnml,
)
from petrictl.net import Net, NetBuilder

__all__ = ["dump_pnml_hier", "read_pnml_hier", "write_pnml_hier"]


# ----- writing --------------------------------------------------------------------------------
def dump_pnml_hier(h: HierNet) -> str:
    """The hierarchy as PNML with pages (see the module's docstring)."""
    flat = h.flat()

    def body(ids: _Ids, node_xml: dict[str, str], ind: str) -> list[str]:
        return _level_xml(h, flat, "", {p.id: p.id for p in h.net.places}, ids, node_xml,
                          {}, ind)
    return dump_pnml(flat, pages=body)


def _level_xml(h: HierNet, flat: Net, prefix: str, flat_of: dict[str, str], ids: _Ids,
               node_xml: dict[str, str], local: dict[str, str], ind: str) -> list[str]:
    """One level's nodes, arcs and nested pages. ``flat_of`` maps this level's place ids
    to the flattened net's; ``local`` maps flattened place ids to the XML id that stands
    for them on this page (reference places), the others are ``node_xml``'s."""
    out: list[str] = []
    index = flat.place_index
    for p in h.net.places:
        if flat_of[p.id] == prefix + p.id:
            out += _place_xml(flat, index[prefix + p.id], node_xml[prefix + p.id], ind)
    own = [t.id for t in h.net.transitions if t.id not in h.refinements]
    for tid in own:
        out += _transition_xml(flat.transition(prefix + tid), node_xml[prefix + tid], ind)
    k = 0
    for tid in own:
        ft = prefix + tid
        for direction, arcs in (("in", flat.preset(ft)), ("out", flat.postset(ft))):
            for fp, w in arcs.items():
                k += 1
                pxml = local.get(fp, node_xml[fp])
                src, dst = (pxml, node_xml[ft]) if direction == "in" else (node_xml[ft], pxml)
                out.append(_arc_xml(ids.make(f"{prefix}a{k}", "a_"), src, dst, w, ind))
    for r in h.refinements.values():
        out += _page_xml(h, r, flat, prefix, flat_of, ids, node_xml, local, ind)
    return out


def _page_xml(h: HierNet, r: Refinement, flat: Net, prefix: str, flat_of: dict[str, str],
              ids: _Ids, node_xml: dict[str, str], local: dict[str, str],
              ind: str) -> list[str]:
    """The nested page of refinement ``r``: reference places, then the sub-net's level."""
    sub = r.sub.net
    sub_prefix = prefix + r.transition + SEP
    sub_flat_of = {p.id: sub_prefix + p.id for p in sub.places}
    sub_local: dict[str, str] = {}
    lines = [f"{ind}<page id={quoteattr(ids.make(sub_prefix + 'page', 'page_'))}>"]
    lines += _name(sub.name, ind + "  ", {})
    lines += _tool(_page_data(h, r), ind + "  ")
    for sp, pp in (*r.entry.items(), *r.exit.items()):
        target = flat_of[pp]
        sub_flat_of[sp] = target
        ref_id = ids.make(sub_prefix + sp, "r_")
        sub_local[target] = ref_id
        lines.append(f"{ind}  <referencePlace id={quoteattr(ref_id)} "
                     f"ref={quoteattr(local.get(target, node_xml[target]))}/>")
    lines += _level_xml(r.sub, flat, sub_prefix, sub_flat_of, ids, node_xml, sub_local,
                        ind + "  ")
    lines.append(f"{ind}</page>")
    return lines


def _page_data(h: HierNet, r: Refinement) -> dict[str, Any]:
    """What a page says of itself: the refined transition, bindings and the sub-net's
    name, node order, interface places' own data and markings."""
    sub, t = r.sub.net, h.net.transition(r.transition)
    ports = {sp: {k: v for k, v in (("name", sub.place(sp).name),
                                    ("state", sub.place(sp).state and
                                     sub.place(sp).state.to_dict())) if v is not None}
             for sp in (*r.entry, *r.exit)}
    data: dict[str, Any] = {
        "refines": r.transition, "index": h.net.transition_ids.index(r.transition),
        "transition": {"name": t.name, **t.annotations()},
        "net": sub.name, "entry": dict(r.entry), "exit": dict(r.exit),
        "places": list(sub.place_ids), "transitions": list(sub.transition_ids),
        "ports": ports,
        "markings": {n: sub.marking_dict(v) for n, v in sub.markings.items()}}
    if sub.description is not None:
        data["description"] = sub.description
    if sub.properties:
        data["properties"] = dict(sub.properties)
    if r.ref is not None:
        data["ref"] = r.ref
    if sub.scene is not None:  # the scene a learned sub-task was learned in
        data["scene"] = list(sub.scene)
    return data


def write_pnml_hier(h: HierNet, path: str | os.PathLike[str]) -> None:
    """Write the hierarchy as PNML with pages, atomically."""
    atomic_write(path, dump_pnml_hier(h))


# ----- reading --------------------------------------------------------------------------------
def read_pnml_hier(path: str | os.PathLike[str], *,
                   deadline: float | None = None) -> HierNet:
    """Read PNML as a hierarchy: pages with petrictl blocks are refinements (a file
    without them is a hierarchy of one level). ``deadline`` as for
    :func:`petrictl.io.pnml.parse_pnml`."""
    info: dict[str, Any] = {}
    flat = parse_pnml(read_bytes_capped(path), str(path), deadline=deadline, pages=info)
    pages = info.get("pages") or []
    if not pages:
        return HierNet(flat, {}, str(path))
    children: dict[str | None, list[tuple[str, dict[str, Any]]]] = {}
    for page, parent, data in pages:
        children.setdefault(_refining_parent(parent, info["parents"], pages), []).append(
            (page, data))
    top_nodes = {n for n, page in info["nodes"].items()
                 if _refining_parent(page, info["parents"], pages) is None}
    try:
        return _top(flat, top_nodes, children, str(path))
    except (KeyError, TypeError, ValueError) as exc:
        raise FormatError(f"the petrictl blocks of the pages do not describe a hierarchy "
                          f"({type(exc).__name__}: {exc})", source=str(path)) from None


def _refining_parent(page: str | None, parents: Mapping[str, str | None],
                     pages: list[tuple[str, str | None, dict[str, Any]]]) -> str | None:
    """The nearest enclosing page that refines a transition (None: the top level)."""
    refining = {p for p, _, _ in pages}
    while page is not None and page not in refining:
        page = parents.get(page)
    return page


def _top(flat: Net, top_nodes: set[str],
         children: Mapping[str | None, list[tuple[str, dict[str, Any]]]],
         source: str) -> HierNet:
    """The top level: the flattened net's nodes outside the refining pages."""
    kids = children.get(None, [])
    places = [p.id for p in flat.places if p.id in top_nodes]
    order = [t.id for t in flat.transitions if t.id in top_nodes]
    for _, d in sorted(kids, key=lambda kd: kd[1]["index"]):
        order.insert(int(d["index"]), d["refines"])
    level = {"net": flat.name, "description": flat.description, "places": places,
             "transitions": order, "ports": {},
             "markings": {n: flat.marking_dict(v) for n, v in flat.markings.items()},
             "properties": dict(flat.properties),
             **({"scene": list(flat.scene)} if flat.scene is not None else {})}
    return _level(flat, level, "", {p: p for p in places}, kids, children, source)


def _level(flat: Net, d: Mapping[str, Any], prefix: str, flat_of: dict[str, str],
           kids: list[tuple[str, dict[str, Any]]],
           children: Mapping[str | None, list[tuple[str, dict[str, Any]]]],
           source: str) -> HierNet:
    """One level rebuilt from its page data ``d`` and the flattened net."""
    back = {f: s for s, f in flat_of.items()}
    refined = {kd["refines"]: (page, kd) for page, kd in kids}
    scene = d.get("scene")
    b = NetBuilder(d["net"], description=d.get("description"),
                   scene=tuple(scene) if isinstance(scene, list) and len(scene) == 2 else None)
    for sp in d["places"]:
        if sp in d["ports"]:
            b.add_place(sp, **d["ports"][sp])
        else:
            p = flat.place(flat_of[sp])
            b.add_place(sp, name=p.name, state=p.state, position=p.position,
                        toolspecific=p.toolspecific)
    refinements: dict[str, Refinement] = {}
    for tid in d["transitions"]:
        if tid in refined:
            refinements[tid] = _refined(b, flat, tid, refined[tid], prefix, flat_of,
                                        children, source)
            continue
        t = flat.transition(prefix + tid)
        outcome = t.outcome_of[len(prefix):] if t.outcome_of else None
        b.add_transition(tid, name=t.name, kind=t.kind, action=t.action, outcome_of=outcome,
                         cost=t.cost, motion=t.motion_model, position=t.position,
                         toolspecific=t.toolspecific)
        for fp, w in flat.preset(t.id).items():
            b.add_arc(back[fp], tid, w)
        for fp, w in flat.postset(t.id).items():
            b.add_arc(tid, back[fp], w)
    for name, tokens in d["markings"].items():
        b.set_marking(name, tokens)
    for name, text in (d.get("properties") or {}).items():
        b.set_property(name, text)
    return HierNet(b.build(source=source), refinements, source)


def _refined(b: NetBuilder, flat: Net, tid: str, page_data: tuple[str, dict[str, Any]],
             prefix: str, flat_of: dict[str, str],
             children: Mapping[str | None, list[tuple[str, dict[str, Any]]]],
             source: str) -> Refinement:
    """A refined transition of a level back from its page, and its sub-net's level."""
    page, kd = page_data
    ann = dict(kd["transition"])
    name = ann.pop("name", None)
    b.add_transition(tid, name=name, kind=ann.get("kind", "action"), action=ann.get("action"),
                     outcome_of=ann.get("outcome_of"), cost=ann.get("cost", 1.0),
                     motion=ann.get("motion"))
    for pp in kd["entry"].values():
        b.add_arc(pp, tid)
    for pp in kd["exit"].values():
        b.add_arc(tid, pp)
    sub_prefix = prefix + tid + SEP
    sub_flat_of = {sp: sub_prefix + sp for sp in kd["places"]}
    for sp, pp in (*kd["entry"].items(), *kd["exit"].items()):
        sub_flat_of[sp] = flat_of[pp]
    sub = _level(flat, kd, sub_prefix, sub_flat_of, children.get(page, []), children, source)
    return Refinement(tid, sub, dict(kd["entry"]), dict(kd["exit"]), kd.get("ref"))
