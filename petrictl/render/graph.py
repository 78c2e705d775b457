"""Pictures of directed graphs (SVG or PNG): reachability graphs, trees, plans; nothing
in it is specific to Petri nets. In the SVG the k-th node has the id ``node-<k>`` and the
k-th edge ``edge-<k>``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.render.figure import MAX_DRAW_NODES, arrow, chain_arrow, new_figure, save_figure
from petrictl.render.formats import picture_format
from petrictl.render.layout import coordinates, sugiyama

__all__ = ["draw_graph"]


def _edge_pairs(nodes: Sequence[Hashable],
                edges: Sequence[tuple[Any, ...]]) -> list[tuple[int, int]]:
    """The edges as (index, index) pairs; InputError for a repeated node or a bad edge."""
    index: dict[Hashable, int] = {}
    for k, v in enumerate(nodes):
        if v in index:
            raise InputError(f"node {v!r} is listed twice")
        index[v] = k
    pairs: list[tuple[int, int]] = []
    for e in edges:
        if len(e) not in (2, 3):
            raise InputError(f"edge {e!r} is not (u, v) or (u, v, key)")
        for end in e[:2]:
            if end not in index:
                raise InputError(f"edge {e!r} names unknown node {end!r}")
        pairs.append((index[e[0]], index[e[1]]))
    return pairs


def _graph_positions(pairs: list[tuple[int, int]], widths: list[float], heights: list[float],
                     layout: str, rankdir: str) -> tuple[np.ndarray, list[Any] | None]:
    """Node centres (n, 2) and, for a layered layout, each edge's chain of layout nodes."""
    n = len(widths)
    if layout == "circular":
        radius = max(1.5, sum(max(w, h) for w, h in zip(widths, heights, strict=True)) /
                     (2 * math.pi) * 1.3)
        xy = np.array([(radius * math.sin(2 * math.pi * k / max(n, 1)),
                        radius * math.cos(2 * math.pi * k / max(n, 1))) for k in range(n)])
        return xy.reshape(n, 2), None
    lay = sugiyama(n, pairs, [0] if n else [])
    extra = lay.size - n
    if rankdir == "TB":
        along = [h + 0.9 for h in heights] + [0.0] * extra
        across = [w + 0.4 for w in widths] + [0.5] * extra
    else:
        along = [w + 1.0 for w in widths] + [0.0] * extra
        across = [h + 0.5 for h in heights] + [0.4] * extra
    return coordinates(lay.layers, lay.size, along, across, rankdir), lay.chains


@dataclass(frozen=True)
class _EdgeStyles:
    """How each edge of a graph is drawn: highlighted, dotted, and its label."""

    highlight: set[tuple[Any, ...]]
    dotted: set[tuple[Any, ...]]
    labels: Mapping[tuple[Any, ...], str]

    @staticmethod
    def _matches(e: tuple[Any, ...], chosen: set[tuple[Any, ...]]) -> bool:
        """``(u, v)`` in a set matches every keyed edge between u and v too."""
        return tuple(e) in chosen or tuple(e[:2]) in chosen

    def of(self, e: tuple[Any, ...]) -> tuple[str, float, str, Any]:
        """(colour, line width, line style, label or None) of edge ``e``."""
        hot = self._matches(e, self.highlight)
        label = self.labels.get(tuple(e))
        if label is None and len(e) == 3:
            label = self.labels.get(e)
        return ("#d0021b" if hot else "#555555", 2.0 if hot else 0.9,
                ":" if self._matches(e, self.dotted) else "-", label)


def _draw_edges(ax: Any, edges: Sequence[tuple[Any, ...]], pairs: list[tuple[int, int]],
                xy: np.ndarray, chains: list[Any] | None,
                shapes: list[tuple[str, float, float]], styles: _EdgeStyles) -> None:
    """Every edge: self-loops as small loops, parallel and opposite edges bent apart,
    edges across several layers as curves through their virtual nodes."""
    from matplotlib.patches import FancyArrowPatch

    seen: dict[tuple[int, int], int] = {}
    pair_set = set(pairs)
    for k, (e, (u, v)) in enumerate(zip(edges, pairs, strict=True)):
        color, lw, style, label = styles.of(e)
        if u == v:
            cx, cy = xy[u]
            hw, hh = shapes[u][1], shapes[u][2]
            patch = FancyArrowPatch((cx + hw, cy + hh * 0.5), (cx + hw, cy - hh * 0.5),
                                    arrowstyle="-|>", mutation_scale=9,
                                    connectionstyle="arc3,rad=-2.5", color=color, lw=lw,
                                    linestyle=style, shrinkA=0, shrinkB=0, zorder=1)
            patch.set_gid(f"edge-{k}")
            ax.add_patch(patch)
            if label:
                ax.text(cx + hw + 0.4, cy, str(label), ha="left",
                        va="center", fontsize=7, color=color, zorder=4)
            continue
        nth = seen.get((u, v), 0)
        seen[(u, v)] = nth + 1
        text = None if label is None else str(label)
        chain = chains[k] if chains is not None else None
        if chain is not None and len(chain) > 2:
            offset = 0.2 * nth * (1 if nth % 2 else -1) + (
                0.15 if (v, u) in pair_set else 0.0)
            chain_arrow(ax, xy[chain], shapes[u], shapes[v], offset=offset, color=color,
                         lw=lw, style=style, gid=f"edge-{k}", label=text,
                         label_color=color)
            continue
        rad = 0.0
        if nth or (v, u) in pair_set:
            rad = 0.2 * (nth + 1) * (1 if nth % 2 == 0 else -1) if nth else 0.2
        arrow(ax, xy[u], xy[v], shapes[u], shapes[v], rad=rad, color=color, lw=lw,
               style=style, gid=f"edge-{k}", label=text, label_color=color)


def _draw_nodes(ax: Any, nodes: Sequence[Hashable], xy: np.ndarray, widths: list[float],
                heights: list[float], labels: list[str], colors: Mapping[Hashable, str],
                red_nodes: set[Hashable]) -> None:
    """Every node as a rounded box with its label; ``red_nodes`` with a thick red border."""
    from matplotlib.patches import FancyBboxPatch

    for k, v in enumerate(nodes):
        cx, cy = xy[k]
        w, h = widths[k], heights[k]
        fill = colors.get(v, "#e8f0fe")
        box = FancyBboxPatch((cx - w / 2, cy - h / 2), w, h,
                             boxstyle="round,pad=0,rounding_size=0.12", fc=fill,
                             ec="#d0021b" if v in red_nodes else "black",
                             lw=2.0 if v in red_nodes else 1.0, zorder=2)
        box.set_gid(f"node-{k}")
        ax.add_patch(box)
        ax.text(cx, cy, labels[k], ha="center", va="center", fontsize=7, zorder=3)


def draw_graph(nodes: Sequence[Hashable], edges: Sequence[tuple[Any, ...]],
               path: str | os.PathLike[str], *,
               node_labels: Mapping[Hashable, str] | None = None,
               edge_labels: Mapping[tuple[Any, ...], str] | None = None,
               highlight_edges: Sequence[tuple[Any, ...]] = (),
               dotted_edges: Sequence[tuple[Any, ...]] = (),
               layout: str = "layered", node_colors: Mapping[Hashable, str] | None = None,
               highlight_nodes: Sequence[Hashable] = (), title: str | None = None,
               rankdir: str = "TB") -> dict[Hashable, tuple[float, float]]:
    """Draw a directed graph to ``path`` (``.svg`` or ``.png``), written atomically.

    Meant for reachability graphs (nodes = markings, edges = firings), reachability trees
    and plans; nothing in it is specific to Petri nets.

    Parameters
    ----------
    nodes : hashable node ids, in order; the first one is the root of the layout (for a
        reachability graph, the initial marking). Each is drawn as a rounded box.
    edges : ``(u, v)`` or ``(u, v, key)`` tuples over ``nodes``; give a key to draw parallel
        edges between the same pair (for example two transitions leading from one marking
        to another). Self-loops are drawn as small loops.
    node_labels : text in each node's box (default ``str(node)``; newlines allowed).
    edge_labels : text on an edge, keyed by the edge tuple exactly as it appears in
        ``edges`` (for example the transition id).
    highlight_edges : edges drawn thick and red (a witness path, a plan). An entry
        ``(u, v)`` also matches every keyed edge between ``u`` and ``v``.
    dotted_edges : edges drawn dotted (for example links to repeated nodes in a tree).
        Same matching as ``highlight_edges``.
    layout : ``"layered"`` (default; layers by longest path from the root, cycles broken
        deterministically), ``"tree"`` (the same, for trees) or ``"circular"``.
    node_colors : fill colour per node (matplotlib colour strings), default light blue.
    highlight_nodes : nodes drawn with a thick red border (for example deadlocks).
    title : an optional heading.
    rankdir : ``"TB"`` (layers top to bottom, default) or ``"LR"`` (left to right).

    Returns
    -------
    The layout: ``{node: (x, y)}`` in data units.

    In the SVG the k-th node has the id ``node-<k>`` and the k-th edge ``edge-<k>``.
    Raises InputError for a bad extension, an edge naming an unknown node, an unknown
    layout, or more than MAX_DRAW_NODES nodes.

    Example
    -------
    >>> import os, tempfile
    >>> out = os.path.join(tempfile.mkdtemp(), "g.svg")
    >>> pos = draw_graph(["a", "b"], [("a", "b")], out, edge_labels={("a", "b"): "t1"})
    >>> pos["a"][1] > pos["b"][1]
    True
    """
    fmt = picture_format(path)
    if layout not in ("layered", "tree", "circular"):
        raise InputError(f"unknown layout {layout!r} (use layered, tree or circular)")
    if rankdir not in ("TB", "LR"):
        raise InputError(f"unknown rankdir {rankdir!r} (use TB or LR)")
    n = len(nodes)
    if n > MAX_DRAW_NODES:
        raise InputError(f"the graph has {n} nodes, too many to draw (the limit is "
                         f"{MAX_DRAW_NODES})", source=str(path))
    pairs = _edge_pairs(nodes, edges)
    labels = [str((node_labels or {}).get(v, v)) for v in nodes]
    widths = [max(0.9, 0.11 * max(len(s) for s in lab.split("\n")) + 0.3) for lab in labels]
    heights = [0.22 * (lab.count("\n") + 1) + 0.25 for lab in labels]
    xy, chains = _graph_positions(pairs, widths, heights, layout, rankdir)
    styles = _EdgeStyles({tuple(e) for e in highlight_edges}, {tuple(e) for e in dotted_edges},
                         edge_labels or {})

    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "petrictl", "svg.fonttype": "none"}):
        fig, ax = new_figure(xy, (max(widths, default=1.0) / 2 + 0.6,
                               max(heights, default=0.5) / 2 + 0.6), title)
        shapes = [("box", w / 2, h / 2) for w, h in zip(widths, heights, strict=True)]
        _draw_edges(ax, edges, pairs, xy, chains, shapes, styles)
        _draw_nodes(ax, nodes, xy, widths, heights, labels, node_colors or {},
                    set(highlight_nodes))
        save_figure(fig, path, fmt)
    return {v: (float(xy[k][0]), float(xy[k][1])) for k, v in enumerate(nodes)}

