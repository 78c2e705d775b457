"""The reachability tree, drawn the way the paper draws it (Murata 1989; Chang & Kulić,
Figures 4, 5 and 7).

The root is the start marking; each branch is labelled by a transition enabled at its
parent and leads to the marking that firing it gives. Nodes are made breadth-first, in
transition order. A node whose marking already appeared at an earlier node is a
*repeated* node: a leaf, tied by a dotted line to that first occurrence. A node that
enables no transition is *terminal*. The tree is bounded by ``max_nodes``; nodes left
unexpanded by the bound are marked, and :attr:`ReachabilityTree.complete` is False.

Renderings: indented text (``.txt``), Graphviz (``.dot``) and pictures (``.svg``,
``.png``, drawn with matplotlib on a bare Figure, so no GUI backend is touched; imported
only here and only then). In the SVG every node
is a group with id ``node-<k>``, the branch into it ``edge-<k>`` and the dotted line of a
repeated node ``link-<k>``, so the picture can be checked by machine.

>>> from petrictl.io import read_net
>>> net = read_net("nets/blocks3/net.yaml")
>>> tree = reachability_tree(net, net.marking("mu1"))
>>> len(tree.nodes), tree.distinct, [n.id for n in tree.nodes if n.first is not None]
(6, 5, [4])
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.fsutil import atomic_write
from petrictl.net import Net, format_marking

__all__ = ["DEFAULT_MAX_NODES", "TREE_FORMATS", "ReachabilityTree", "TreeNode",
           "reachability_tree", "render_dot", "render_text", "tree_format", "write_tree"]

#: Nodes a tree holds unless told otherwise.
DEFAULT_MAX_NODES = 500

#: The formats a tree is written in, by file extension (``gv`` is another name for dot).
TREE_FORMATS = ("txt", "dot", "gv", "svg", "png")

_MAX_INCHES = 150.0  # the largest side of a tree picture


@dataclass(frozen=True)
class TreeNode:
    """One node of the tree.

    ``parent`` and ``transition`` describe the branch into it (None at the root);
    ``first`` is the id of the earlier node with the same marking when this one is
    repeated; ``terminal`` means no transition is enabled; ``expanded`` is False for a
    leaf the node bound left unexplored. ``name`` is the stored marking's name, if any.
    """

    id: int
    marking: tuple[int, ...]
    depth: int
    parent: int | None = None
    transition: str | None = None
    kind: str = "action"
    first: int | None = None
    terminal: bool = False
    expanded: bool = True
    name: str | None = None
    text: str = ""

    @property
    def repeated(self) -> bool:
        """True when an earlier node has the same marking."""
        return self.first is not None


@dataclass(frozen=True)
class ReachabilityTree:
    """A reachability tree with its highlighted path(s).

    ``highlight_edges`` holds the ids of nodes whose incoming branch lies on a highlighted
    path; ``highlight_links`` the repeated nodes whose dotted line the path follows.
    """

    net_name: str
    nodes: tuple[TreeNode, ...]
    complete: bool
    highlight_edges: frozenset[int] = frozenset()
    highlight_links: frozenset[int] = frozenset()

    @property
    def distinct(self) -> int:
        """Number of distinct markings in the tree."""
        return sum(1 for n in self.nodes if n.first is None)

    def children(self, node: int) -> list[TreeNode]:
        """The children of ``node``, in branch order."""
        return [n for n in self.nodes if n.parent == node]


def _label_text(net: Net, m: tuple[int, ...]) -> str:
    """The marked places, ``p1,p2,p6`` (``p1=2`` for more than one token): readable where
    the paper's vector ``(0,0,0,1,1,1,0,0,0)`` has to be counted out."""
    return format_marking(net, np.array(m))


def reachability_tree(net: Net, source: Any, *, max_nodes: int = DEFAULT_MAX_NODES,
                      choosable_only: bool = False,
                      highlight: Iterable[Sequence[str]] = (),
                      plans: Iterable[tuple[Any, Sequence[str]]] = ()) -> ReachabilityTree:
    """Build the reachability tree of ``net`` from ``source``, breadth-first.

    Parameters
    ----------
    source : the root marking (a vector over the places, or ``{place: tokens}``).
    max_nodes : stop adding nodes at this many; unexpanded leaves are marked.
    choosable_only : branch only on ``action``/``recovery`` transitions (the planner's
        view); by default outcome transitions branch too (what the world can do).
    highlight : transition sequences from the root to highlight (for example the plan);
        a sequence that passes a repeated node continues from its first occurrence.
    plans : ``(source marking, sequence)`` pairs highlighted from the first node of their
        source (a run's plans, each made from the marking it saw: the whole run in one
        tree); a source the tree does not hold is left out.
    """
    if max_nodes < 1:
        raise InputError("max_nodes must be at least 1")
    src = net.vector(source) if isinstance(source, dict) else np.asarray(source, dtype=np.int64)
    if src.shape != (net.n_places,) or np.any(src < 0):
        raise InputError(f"tree root is not a marking of net {net.name!r}")
    pre = net.pre.astype(np.int64)
    inc = net.incidence.astype(np.int64)
    use = [i for i, t in enumerate(net.transitions) if t.choosable or not choosable_only]
    root = tuple(int(x) for x in src)
    data: list[dict[str, Any]] = [dict(marking=root, depth=0, parent=None, transition=None,
                                       kind="action", first=None)]
    seen: dict[tuple[int, ...], int] = {root: 0}
    complete = True
    k = 0
    while k < len(data):
        node = data[k]
        m = np.array(node["marking"], dtype=np.int64)
        if node["first"] is not None:
            node["terminal"] = False
            k += 1
            continue
        enabled = [i for i in use if np.all(pre[i] <= m)]
        node["terminal"] = not enabled
        for i in enabled:
            if len(data) >= max_nodes:
                node["expanded"] = False
                complete = False
                break
            child = tuple(int(x) for x in m + inc[i])
            first = seen.get(child)
            if first is None:
                seen[child] = len(data)
            t = net.transitions[i]
            data.append(dict(marking=child, depth=node["depth"] + 1, parent=k,
                             transition=t.id, kind=t.kind, first=first))
        k += 1
    nodes = tuple(
        TreeNode(id=j, marking=d["marking"], depth=d["depth"], parent=d["parent"],
                 transition=d["transition"], kind=d["kind"], first=d["first"],
                 terminal=d.get("terminal", False), expanded=d.get("expanded", True),
                 name=net.marking_name(d["marking"]), text=_label_text(net, d["marking"]))
        for j, d in enumerate(data))
    starts = [(0, list(p)) for p in highlight]
    for marking, path in plans:
        vec = net.vector(marking) if isinstance(marking, dict) else np.asarray(marking)
        at = seen.get(tuple(int(x) for x in vec))
        if at is not None:
            starts.append((at, list(path)))
    edges, links = _trace(nodes, starts)
    return ReachabilityTree(net_name=net.name, nodes=nodes, complete=complete,
                            highlight_edges=frozenset(edges), highlight_links=frozenset(links))


def _trace(nodes: Sequence[TreeNode],
           paths: Iterable[tuple[int, Sequence[str]]]) -> tuple[set[int], set[int]]:
    """The branches (by child id) and dotted links that the given paths follow, each
    ``(start node, transitions)``."""
    kids: dict[int, dict[str, int]] = {}
    for n in nodes:
        if n.parent is not None:
            kids.setdefault(n.parent, {}).setdefault(n.transition or "", n.id)
    edges: set[int] = set()
    links: set[int] = set()
    for start, path in paths:
        at = start
        for tid in path:
            nxt = kids.get(at, {}).get(tid)
            if nxt is None:
                break  # beyond the drawn part of the tree
            edges.add(nxt)
            at = nxt
            first = nodes[at].first
            if first is not None:
                links.add(at)
                at = first
    return edges, links


# ----- text ----------------------------------------------------------------------------
def _node_line(n: TreeNode) -> str:
    """``[k] name (1,0,...)  <notes>``: one node of the text rendering."""
    name = f"{n.name} " if n.name else ""
    notes = []
    if n.first is not None:
        notes.append(f"repeated: see [{n.first}]")
    if n.terminal:
        notes.append("terminal")
    if not n.expanded:
        notes.append("not expanded (node bound)")
    tail = f"  <{'; '.join(notes)}>" if notes else ""
    return f"[{n.id}] {name}{n.text}{tail}"


def render_text(tree: ReachabilityTree) -> str:
    """The tree as indented text; ``*`` marks the branches of the highlighted path."""
    lines = [f"reachability tree of {tree.net_name}: {len(tree.nodes)} nodes, "
             f"{tree.distinct} distinct markings"
             + ("" if tree.complete else " (cut short by the node bound)")]
    kids: dict[int, list[TreeNode]] = {}
    for n in tree.nodes:
        if n.parent is not None:
            kids.setdefault(n.parent, []).append(n)
    lines.append(_node_line(tree.nodes[0]))
    # iterative depth-first walk over (node, prefix, is_last); first child on top
    def entries(parent: int, prefix: str) -> list[tuple[TreeNode, str, bool]]:
        """The children of ``parent`` as stack entries, last child first."""
        sub = kids.get(parent, [])
        return [(c, prefix, i == len(sub) - 1) for i, c in enumerate(sub)][::-1]

    stack = entries(0, "")
    while stack:
        n, prefix, last = stack.pop()
        mark = "*" if n.id in tree.highlight_edges else "-"
        kind = "" if n.kind == "action" else f" ({n.kind})"
        lines.append(f"{prefix}{'`' if last else '|'}-{mark} {n.transition}{kind} -> "
                     f"{_node_line(n)}")
        stack.extend(entries(n.id, prefix + ("   " if last else "|  ")))
    return "\n".join(lines) + "\n"


# ----- dot -----------------------------------------------------------------------------
def _q(text: str) -> str:
    """A DOT double-quoted string."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def render_dot(tree: ReachabilityTree) -> str:
    """The tree in Graphviz DOT: dotted links to first occurrences, terminal nodes with a
    double border, the highlighted path in red."""
    out = [f"digraph {_q('tree ' + tree.net_name)} {{",
           "  rankdir=TB;",
           '  node [shape=box, style=rounded, fontname="Helvetica", fontsize=10];',
           '  edge [fontname="Helvetica", fontsize=9];']
    for n in tree.nodes:
        label = f"{n.name}\n{n.text}" if n.name else n.text
        attrs = [f"label={_q(label)}"]
        if n.terminal:
            attrs.append("peripheries=2")
        if n.first is not None:
            attrs.append('style="rounded,dashed"')
        if not n.expanded:
            attrs.append('color="gray50"')
        out.append(f"  n{n.id} [{', '.join(attrs)}];")
    for n in tree.nodes:
        if n.parent is None:
            continue
        attrs = [f"label={_q(n.transition or '')}"]
        if n.kind == "outcome":
            attrs.append("style=dashed")
        if n.id in tree.highlight_edges:
            attrs += ['color="red"', "penwidth=2"]
        out.append(f"  n{n.parent} -> n{n.id} [{', '.join(attrs)}];")
    for n in tree.nodes:
        if n.first is not None:
            attrs = ["style=dotted", "constraint=false", "arrowhead=none"]
            if n.id in tree.highlight_links:
                attrs += ['color="red"', "penwidth=2"]
            out.append(f"  n{n.id} -> n{n.first} [{', '.join(attrs)}];")
    out.append("}")
    return "\n".join(out) + "\n"


# ----- pictures ------------------------------------------------------------------------
def _layout(tree: ReachabilityTree) -> dict[int, tuple[float, float]]:
    """Leaves at consecutive slots in depth-first order; a parent centred over its
    children; one row per depth. Deterministic."""
    kids: dict[int, list[int]] = {}
    for n in tree.nodes:
        if n.parent is not None:
            kids.setdefault(n.parent, []).append(n.id)
    x: dict[int, float] = {}
    slot = 0
    # post-order without recursion
    stack: list[tuple[int, bool]] = [(0, False)]
    while stack:
        node, done = stack.pop()
        sub = kids.get(node, [])
        if done or not sub:
            if sub:
                x[node] = (x[sub[0]] + x[sub[-1]]) / 2
            else:
                x[node] = float(slot)
                slot += 1
            continue
        stack.append((node, True))
        stack.extend((c, False) for c in reversed(sub))
    return {n.id: (x[n.id], -float(n.depth)) for n in tree.nodes}


def _border(c: tuple[float, float], toward: tuple[float, float], w: float,
            h: float) -> tuple[float, float]:
    """Where the line from box centre ``c`` toward ``toward`` leaves a ``w`` x ``h`` box."""
    dx, dy = toward[0] - c[0], toward[1] - c[1]
    if abs(dx) < 1e-12 and abs(dy) < 1e-12:
        return c
    t = min(w / 2 / abs(dx) if abs(dx) > 1e-12 else np.inf,
            h / 2 / abs(dy) if abs(dy) > 1e-12 else np.inf)
    return (c[0] + dx * t, c[1] + dy * t)


@dataclass(frozen=True)
class _Canvas:
    """Where the nodes of a tree picture go: centres, box size, and the figure's extent."""

    xy: dict[int, tuple[float, float]]
    box_w: float
    box_h: float
    lo: tuple[float, float]
    hi: tuple[float, float]
    inches: tuple[float, float]
    title: str


def _canvas(tree: ReachabilityTree) -> _Canvas:
    """Scale the layout so labels fit their boxes; a huge tree is shrunk to a sane size."""
    pos = _layout(tree)
    chars = max(len(n.text) for n in tree.nodes)
    box_w = 0.085 * chars + 0.5
    box_h = 0.62
    sx, sy = box_w + 0.5, 1.7
    xy = {k: (v[0] * sx, v[1] * sy) for k, v in pos.items()}
    xs = [p[0] for p in xy.values()]
    ys = [p[1] for p in xy.values()]
    lo_x, hi_x = min(xs) - box_w, max(xs) + box_w
    lo_y, hi_y = min(ys) - 1.1, max(ys) + 0.9
    # inches per data unit: large enough that labels fit their boxes, but a huge tree
    # is shrunk to stay within a sane canvas (its labels may then crowd)
    size = max(hi_x - lo_x, hi_y - lo_y)
    scale = min(0.9, max(0.5, 40.0 / size), _MAX_INCHES / size)
    title = (f"reachability tree of {tree.net_name}: {len(tree.nodes)} nodes, "
             f"{tree.distinct} distinct markings")
    w_in, h_in = (hi_x - lo_x) * scale, (hi_y - lo_y) * scale
    least = max(3.0, 0.085 * len(title) + 0.4)  # room for the title
    if w_in < least:  # widen the data range too, so the aspect stays 1:1
        lo_x, hi_x = lo_x - (least - w_in) / scale / 2, hi_x + (least - w_in) / scale / 2
        w_in = least
    return _Canvas(xy, box_w, box_h, (lo_x, lo_y), (hi_x, hi_y), (w_in, h_in), title)


_RED, _INK = "#c0392b", "#333333"


def _draw_branches(ax: Any, tree: ReachabilityTree, c: _Canvas) -> None:
    """The labelled branches parent -> child; outcomes dashed, the plan in red."""
    from matplotlib.patches import FancyArrowPatch

    for n in tree.nodes:
        if n.parent is None:
            continue
        (x0, y0), (x1, y1) = c.xy[n.parent], c.xy[n.id]
        hot = n.id in tree.highlight_edges
        ring = 0.08 if n.terminal else 0.0  # terminal nodes have a double border
        arrow = FancyArrowPatch((x0, y0 - c.box_h / 2), (x1, y1 + c.box_h / 2 + ring),
                                arrowstyle="-|>", mutation_scale=10, shrinkA=0, shrinkB=0,
                                color=_RED if hot else _INK, lw=2.2 if hot else 0.9,
                                linestyle="--" if n.kind == "outcome" else "-", zorder=1)
        arrow.set_gid(f"edge-{n.id}")
        ax.add_patch(arrow)
        label = n.transition or ""
        if n.kind != "action":
            label += f" ({n.kind})"
        ax.text((x0 + x1) / 2, (y0 + y1) / 2, label, ha="center", va="center", fontsize=8,
                color=_RED if hot else "#000000", zorder=3,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none"})


def _draw_links(ax: Any, tree: ReachabilityTree, c: _Canvas) -> None:
    """The dotted lines from each repeated node to its first occurrence."""
    from matplotlib.patches import FancyArrowPatch

    for n in tree.nodes:
        if n.first is None:
            continue
        (x0, y0), (x1, y1) = c.xy[n.id], c.xy[n.first]
        hot = n.id in tree.highlight_links
        start = _border((x0, y0), (x1, y1), c.box_w, c.box_h)
        end = _border((x1, y1), (x0, y0), c.box_w, c.box_h)
        link = FancyArrowPatch(start, end, arrowstyle="-", connectionstyle="arc3,rad=-0.25",
                               color=_RED if hot else "#555555", lw=2.0 if hot else 1.2,
                               linestyle=":", shrinkA=0, shrinkB=0, zorder=1)
        link.set_gid(f"link-{n.id}")
        ax.add_patch(link)


def _draw_nodes(ax: Any, tree: ReachabilityTree, c: _Canvas) -> None:
    """The marking boxes: repeated grey, terminal with a double border, unexpanded dashed."""
    from matplotlib.patches import FancyBboxPatch

    box_w, box_h = c.box_w, c.box_h
    for n in tree.nodes:
        x, y = c.xy[n.id]
        face = "#eeeeee" if n.first is not None else "#dbe9f6"
        if n.terminal:
            ax.add_patch(FancyBboxPatch((x - box_w / 2 - 0.08, y - box_h / 2 - 0.08),
                                        box_w + 0.16, box_h + 0.16,
                                        boxstyle="round,pad=0.02,rounding_size=0.15",
                                        fc="white", ec=_INK, lw=0.9, zorder=2))
        box = FancyBboxPatch((x - box_w / 2, y - box_h / 2), box_w, box_h,
                             boxstyle="round,pad=0.02,rounding_size=0.12", fc=face,
                             ec=_INK, lw=0.9, linestyle="--" if not n.expanded else "-",
                             zorder=2)
        ax.add_patch(box)
        box.set_gid(f"node-{n.id}")
        head = n.name or ""
        if n.first is not None:
            head = (head + " " if head else "") + "(repeated)"
        if head:
            ax.text(x, y + 0.13, head, ha="center", va="center", fontsize=8,
                    fontweight="bold", zorder=3)
            ax.text(x, y - 0.15, n.text, ha="center", va="center", fontsize=7, zorder=3)
        else:
            ax.text(x, y, n.text, ha="center", va="center", fontsize=7, zorder=3)
        if n.terminal:
            ax.text(x, y - box_h / 2 - 0.25, "terminal", ha="center", va="top", fontsize=7,
                    style="italic", zorder=3)
        if not n.expanded:
            ax.text(x, y - box_h / 2 - 0.25, "not expanded", ha="center", va="top",
                    fontsize=7, style="italic", color="#777777", zorder=3)


def draw_tree(tree: ReachabilityTree, path: str | os.PathLike[str]) -> None:
    """Draw the tree to ``.svg`` or ``.png`` with matplotlib, atomically and reproducibly."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in ("svg", "png"):
        raise InputError("cannot draw a tree picture in this format (use .svg or .png)",
                         source=str(path))
    from matplotlib.figure import Figure  # a bare Figure: no pyplot, no GUI backend

    from petrictl.draw import save_figure

    c = _canvas(tree)
    fig = Figure(figsize=c.inches)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(c.lo[0], c.hi[0])
    ax.set_ylim(c.lo[1], c.hi[1])
    ax.axis("off")
    ax.text(c.lo[0] + 0.1, c.hi[1] - 0.1, c.title, ha="left", va="top", fontsize=9,
            fontweight="bold")
    _draw_branches(ax, tree, c)
    _draw_links(ax, tree, c)
    _draw_nodes(ax, tree, c)
    save_figure(fig, path, fmt, dpi=110)


def tree_format(path: str | os.PathLike[str]) -> str:
    """The format of a tree file by its extension; InputError naming the file for another
    (checked before any search, so a typo costs nothing)."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in TREE_FORMATS:
        what = Path(path).suffix or "a file without an extension"
        raise InputError(f"cannot write a tree as {what} (use .txt, .dot, .svg or .png)",
                         source=str(path))
    return fmt


def write_tree(tree: ReachabilityTree, path: str | os.PathLike[str]) -> None:
    """Write the tree to ``path`` in the format of its extension (``.txt``, ``.dot``,
    ``.svg``, ``.png``), atomically."""
    fmt = tree_format(path)
    try:
        if fmt == "txt":
            atomic_write(path, render_text(tree))
        elif fmt in ("dot", "gv"):
            atomic_write(path, render_dot(tree))
        else:
            draw_tree(tree, path)
    except OSError as exc:
        raise InputError(f"cannot write the tree: {exc.strerror or exc}",
                         source=str(path)) from None
