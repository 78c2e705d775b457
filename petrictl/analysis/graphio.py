"""Writing reachability graphs: JSON, GraphML, DOT and SVG/PNG pictures.

Files are written atomically and streamed, so a large graph never becomes one big
string. Pictures go through :func:`petrictl.render.graph.draw_graph` and are refused above
:data:`MAX_DRAWN_STATES` states, where a drawing is no longer readable.
"""

from __future__ import annotations

import json
import os
from xml.sax.saxutils import escape, quoteattr

from petrictl.analysis.statespace import StateSpace
from petrictl.errors import InputError
from petrictl.fsutil import atomic_writer
from petrictl.net import format_marking
from petrictl.render.dot import quote
from petrictl.render.formats import by_extension
from petrictl.render.graph import draw_graph

__all__ = ["GRAPH_FORMATS", "MAX_DRAWN_STATES", "graph_format", "write_graph"]

GRAPH_FORMATS = (".json", ".graphml", ".dot", ".gv", ".svg", ".png")
_BY_EXT = {ext: ext for ext in GRAPH_FORMATS}
MAX_DRAWN_STATES = 500


def graph_format(path: str | os.PathLike[str]) -> str:
    """The extension of ``path`` when it names a graph format; InputError (exit 2) if not.

    Commands call it before they explore, so a long exploration never ends in a refusal
    to write the file."""
    return by_extension(path, _BY_EXT, what="write a reachability graph")


def write_graph(ss: StateSpace, path: str | os.PathLike[str]) -> None:
    """Write the reachability graph ``ss`` to ``path`` in the format of its extension."""
    ext = graph_format(path)
    if ext == ".json":
        _write_json(ss, path)
    elif ext == ".graphml":
        _write_graphml(ss, path)
    elif ext in (".dot", ".gv"):
        _write_dot(ss, path)
    else:
        _draw(ss, path)


def _label(ss: StateSpace, i: int) -> str:
    """State ``i``'s marking as ``p1,p2=2``, with the net's name for it when it has one."""
    return format_marking(ss.net, ss.marking(i), named=True)


def _write_json(ss: StateSpace, path: str | os.PathLike[str]) -> None:
    """JSON: the net, places, transitions, completeness, then states and edges, streamed."""
    net = ss.net
    tids = net.transition_ids
    with atomic_writer(path) as fh:
        head = {"net": net.name, "places": list(net.place_ids), "transitions": list(tids),
                "complete": ss.complete, "cut": ss.cut, "initial": 0}
        fh.write(json.dumps(head)[:-1] + ', "states": [\n')
        for i in range(ss.n_states()):
            fh.write(("" if i == 0 else ",\n") + json.dumps(
                {"id": i, "marking": net.marking_dict(ss.markings[i])}))
        fh.write('\n], "edges": [\n')
        src, dst, tr = ss.src.tolist(), ss.dst.tolist(), ss.tr.tolist()
        for k in range(ss.n_edges()):
            fh.write(("" if k == 0 else ",\n")
                     + f'{{"from": {src[k]}, "to": {dst[k]}, "transition": '
                     + json.dumps(tids[tr[k]]) + "}")
        fh.write("\n]}\n")


def _write_graphml(ss: StateSpace, path: str | os.PathLike[str]) -> None:
    """GraphML: nodes ``s<i>`` with a marking label, edges with the transition id."""
    tids = ss.net.transition_ids
    with atomic_writer(path) as fh:
        fh.write('<?xml version="1.0" encoding="UTF-8"?>\n'
                 '<graphml xmlns="http://graphml.graphdrawing.org/xmlns">\n'
                 '  <key id="marking" for="node" attr.name="marking" attr.type="string"/>\n'
                 '  <key id="transition" for="edge" attr.name="transition" '
                 'attr.type="string"/>\n'
                 f'  <graph id={quoteattr(ss.net.name)} edgedefault="directed">\n')
        for i in range(ss.n_states()):
            fh.write(f'    <node id="s{i}"><data key="marking">{escape(_label(ss, i))}'
                     '</data></node>\n')
        src, dst, tr = ss.src.tolist(), ss.dst.tolist(), ss.tr.tolist()
        for k in range(ss.n_edges()):
            fh.write(f'    <edge source="s{src[k]}" target="s{dst[k]}"><data key="transition">'
                     f'{escape(tids[tr[k]])}</data></edge>\n')
        fh.write("  </graph>\n</graphml>\n")


def _write_dot(ss: StateSpace, path: str | os.PathLike[str]) -> None:
    """DOT for Graphviz: one box per marking, edges labelled by transition."""
    tids = ss.net.transition_ids
    with atomic_writer(path) as fh:
        fh.write(f"digraph {quote(ss.net.name + ' reachability')} {{\n"
                 "  node [shape=box, style=rounded];\n")
        for i in range(ss.n_states()):
            fh.write(f"  s{i} [label={quote(f'M{i}: ' + _label(ss, i))}];\n")
        src, dst, tr = ss.src.tolist(), ss.dst.tolist(), ss.tr.tolist()
        for k in range(ss.n_edges()):
            fh.write(f"  s{src[k]} -> s{dst[k]} [label={quote(tids[tr[k]])}];\n")
        fh.write("}\n")


def _draw(ss: StateSpace, path: str | os.PathLike[str]) -> None:
    """An SVG/PNG picture through :func:`petrictl.render.graph.draw_graph` (small graphs only)."""
    if ss.n_states() > MAX_DRAWN_STATES:
        raise InputError(f"the graph has {ss.n_states()} states, too many to draw "
                         f"(limit {MAX_DRAWN_STATES}); write .json, .graphml or .dot instead",
                         source=str(path))
    tids = ss.net.transition_ids
    nodes = list(range(ss.n_states()))
    edges = [(int(s), int(d), tids[int(t)]) for s, d, t in zip(ss.src, ss.dst, ss.tr,
                                                                 strict=True)]
    labels = {i: f"M{i}\n" + _label(ss, i).replace(",", ", ") for i in nodes}
    draw_graph(nodes, edges, path, node_labels=labels, edge_labels={e: e[2] for e in edges},
               title=f"{ss.net.name}: reachability graph")
