"""Graphviz DOT output of a net, for users who lay nets out with ``dot``.

Verbs: :func:`dump_dot` (text) and :func:`write_dot` (path, atomically). DOT is written
only; read nets from YAML or PNML.

Places are circles labelled with their id and token count, transitions are boxes (an
``outcome`` transition has a dashed border, a ``disturbance`` a dotted red border on pink,
a ``recovery`` transition is filled orange),
arcs with a weight above 1 carry it as a label. The output is deterministic: nodes and
arcs appear in the net's order, so the same net always gives the same bytes.

Example
-------
>>> from petrictl.net import NetBuilder
>>> b = NetBuilder("tiny")
>>> b.add_place("a", tokens=1); b.add_transition("t"); b.add_arc("a", "t", 2)
>>> print(dump_dot(b.build()).splitlines()[0])
digraph "tiny" {
"""

from __future__ import annotations

import os

from petrictl.fsutil import atomic_write
from petrictl.net import Net
from petrictl.render.dot import quote
from petrictl.render.figure import KIND_FILL, KIND_STYLE

__all__ = ["dump_dot", "write_dot"]

def _tokens(n: int) -> str:
    if n == 0:
        return ""
    if n <= 3:
        return "\u25cf" * n
    return str(n)


def dump_dot(net: Net) -> str:
    """The net as DOT text (``digraph``, left to right)."""
    lines = [f"digraph {quote(net.name)} {{", "  rankdir=LR;",
             '  node [fontname="Helvetica", fontsize=10];',
             '  edge [fontname="Helvetica", fontsize=9, arrowsize=0.7];']
    initial = net.initial
    for i, p in enumerate(net.places):
        label = p.id
        tok = _tokens(int(initial[i]))
        if tok:
            label += "\n" + tok
        tooltip = p.state.describe() if p.state else (p.name or p.id)
        xlabel = f", xlabel={quote(p.name)}" if p.name and p.name != p.id else ""
        lines.append(f"  {quote('p:' + p.id)} [shape=circle, width=0.6, fixedsize=true, "
                     f"label={quote(label)}, tooltip={quote(tooltip)}{xlabel}];")
    for t in net.transitions:
        style = KIND_STYLE.get(t.kind, "filled")
        label = t.id if not t.name or t.name == t.id else f"{t.id}\n{t.name}"
        pen = ', color="#c0392b", penwidth=2' if t.kind == "disturbance" else ""
        lines.append(f"  {quote('t:' + t.id)} [shape=box, style={quote(style)}, "
                     f"fillcolor={quote(KIND_FILL.get(t.kind, '#d9d9d9'))}{pen}, "
                     f"label={quote(label)}];")
    for ti, t in enumerate(net.transitions):
        for pi, w in net.pre_arcs.row_dict(ti).items():
            attr = f" [label={quote(str(w))}]" if w > 1 else ""
            lines.append(f"  {quote('p:' + net.places[pi].id)} -> {quote('t:' + t.id)}{attr};")
        for pi, w in net.post_arcs.row_dict(ti).items():
            attr = f" [label={quote(str(w))}]" if w > 1 else ""
            lines.append(f"  {quote('t:' + t.id)} -> {quote('p:' + net.places[pi].id)}{attr};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_dot(net: Net, path: str | os.PathLike[str]) -> None:
    """Write the net to ``path`` as DOT, atomically."""
    atomic_write(path, dump_dot(net))
