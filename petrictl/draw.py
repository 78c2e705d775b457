"""Pictures of nets and of graphs over markings, as SVG or PNG, drawn with matplotlib alone.

:func:`draw_net` draws a Petri net: places as circles with their tokens (dots, or a number
above five), transitions as boxes (an ``outcome`` transition dashed, a ``disturbance``
pink with a dotted red border, a ``recovery`` transition orange), arcs as arrows with
weights above 1 written on them, and labels.
:func:`draw_graph` draws any directed graph given as nodes and edges (reachability graphs,
reachability trees, plans).

The layout is computed here, not by Graphviz, so pictures work on a fresh machine: a
layered ("Sugiyama") layout (:func:`sugiyama`). The roots (the marked places of a net, the
first node of a graph) start the first layer; cycles are broken by turning around the back
edges of a depth-first search from them; each node's layer is its longest path in the
acyclic result; edges across several layers pass through virtual nodes and are drawn as
curves through them; the order within a layer comes from a few barycentre sweeps. Every
step breaks ties by the input order, so the same input gives the same picture, and SVG
files are byte-for-byte reproducible (fixed ``svg.hashsalt``, no date in the metadata).

Elements carry ids in the SVG (matplotlib ``gid``): ``place-<id>`` and ``transition-<id>``
for nets, ``node-<k>`` and ``edge-<k>`` (k = position in the input lists) for graphs, so a
test or a browser script can find them.

matplotlib is imported only when a picture is drawn (with the Agg/SVG canvases of a plain
``Figure``; pyplot and its global state are not used).
"""

from __future__ import annotations

import itertools
import math
import os
import textwrap
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.net import Net

__all__ = ["Layout", "draw_graph", "draw_net", "layered_layout", "save_figure", "sugiyama"]

#: Fill colours by transition kind.
KIND_FILL = {"action": "#d9d9d9", "recovery": "#f5a623", "outcome": "#ffffff",
             "disturbance": "#f4b6c2"}
#: Border style and colour by kind: the world's transitions are dashed (an outcome) or
#: dotted in red (a disturbance), so they stand apart from the robot's at a glance.
KIND_BORDER = {"outcome": ("--", "black"), "disturbance": (":", "#c0392b")}
MAX_DRAW_NODES = 3000


# ----- layout --------------------------------------------------------------------------------
def _break_cycles(n: int, succ: list[list[int]], roots: Sequence[int]) -> set[tuple[int, int]]:
    """Back edges of an iterative DFS from ``roots`` then every other node, in order."""
    state = [0] * n  # 0 new, 1 on the stack, 2 done
    back: set[tuple[int, int]] = set()
    for r in [*roots, *range(n)]:
        if state[r]:
            continue
        state[r] = 1
        stack: list[tuple[int, int]] = [(r, 0)]
        while stack:
            v, k = stack[-1]
            if k < len(succ[v]):
                stack[-1] = (v, k + 1)
                w = succ[v][k]
                if state[w] == 1:
                    back.add((v, w))
                elif state[w] == 0:
                    state[w] = 1
                    stack.append((w, 0))
            else:
                state[v] = 2
                stack.pop()
    return back


@dataclass
class Layout:
    """A layered layout: real nodes ``0..n-1`` plus virtual nodes ``n..`` on long edges.

    ``layer[v]`` is the layer of node ``v`` (virtual ones included), ``layers`` the nodes of
    each layer in drawing order, and ``chains[k]`` the nodes that the k-th input edge passes
    through, from its source to its target (just ``[u, v]`` for an edge between neighbouring
    layers; None for a self-loop).
    """

    n: int
    layer: list[int]
    layers: list[list[int]]
    chains: list[list[int] | None]

    @property
    def size(self) -> int:
        """Number of nodes, virtual ones included."""
        return len(self.layer)


def _acyclic(n: int, edges: Sequence[tuple[int, int]],
             roots: Sequence[int]) -> list[list[int]]:
    """Step 1: successor lists of an acyclic version of the graph (edges into roots and
    the back edges of a depth-first search turned around; self-loops and root-root edges
    left out), in input order."""
    rootset = set(roots)
    directed: list[tuple[int, int]] = []
    seen: set[tuple[int, int]] = set()
    for u, v in edges:
        if u == v or (u in rootset and v in rootset):
            continue
        a, b = (v, u) if v in rootset else (u, v)
        if (a, b) not in seen:
            seen.add((a, b))
            directed.append((a, b))
    succ: list[list[int]] = [[] for _ in range(n)]
    for a, b in directed:
        succ[a].append(b)
    back = _break_cycles(n, succ, roots)
    dag_succ: list[list[int]] = [[] for _ in range(n)]
    for a, b in directed:  # input order, for determinism
        x, y = (b, a) if (a, b) in back else (a, b)
        if y not in dag_succ[x]:
            dag_succ[x].append(y)
    return dag_succ


def _longest_path_layers(n: int, dag_succ: list[list[int]]) -> tuple[list[int], list[list[int]]]:
    """Step 2: each node's layer (its longest path from a source) and the nodes of each
    layer in topological order."""
    indeg = [0] * n
    for v in range(n):
        for w in dag_succ[v]:
            indeg[w] += 1
    layer = [0] * n
    ready = [v for v in range(n) if indeg[v] == 0]
    head = 0
    while head < len(ready):
        v = ready[head]
        head += 1
        for w in dag_succ[v]:
            layer[w] = max(layer[w], layer[v] + 1)
            indeg[w] -= 1
            if indeg[w] == 0:
                ready.append(w)
    layers: list[list[int]] = [[] for _ in range(max(layer, default=-1) + 1)]
    for v in ready:  # topological order: a stable first ordering
        layers[layer[v]].append(v)
    return layer, layers


def _virtual_nodes(n: int, edges: Sequence[tuple[int, int]], layer: list[int],
                   layers: list[list[int]]
                   ) -> tuple[list[list[int]], list[list[int] | None]]:
    """Step 3: a virtual node in each layer a long edge crosses (shared by the edges of one
    pair of nodes), appended to ``layer`` and ``layers``; returns each node's neighbours
    and each edge's chain of nodes."""
    neighbours: list[list[int]] = [[] for _ in range(n)]
    spans: dict[tuple[int, int], list[int]] = {}
    chains: list[list[int] | None] = []
    for u, v in edges:
        if u == v:
            chains.append(None)
            continue
        lo, hi = (u, v) if layer[u] <= layer[v] else (v, u)
        key = (lo, hi)
        if key not in spans:
            path = [lo]
            for li in range(layer[lo] + 1, layer[hi]):
                vid = len(layer)
                layer.append(li)
                neighbours.append([])
                layers[li].append(vid)
                path.append(vid)
            path.append(hi)
            for a, b in itertools.pairwise(path):
                neighbours[a].append(b)
                neighbours[b].append(a)
            spans[key] = path
        path = spans[key]
        chains.append(list(path) if lo == u else list(reversed(path)))
    return neighbours, chains


def _barycentre_sweeps(layer: list[int], layers: list[list[int]],
                       neighbours: list[list[int]], sweeps: int = 4) -> None:
    """Step 4: order each layer by the mean position of its neighbours in the layer
    before (down sweeps) or after (up sweeps), ties by the current order; in place."""
    depth = len(layers)
    pos = [0.0] * len(layer)
    for row in layers:
        for k, v in enumerate(row):
            pos[v] = float(k)
    for sweep in range(sweeps):
        order = range(1, depth) if sweep % 2 == 0 else range(depth - 2, -1, -1)
        ref = -1 if sweep % 2 == 0 else 1
        for li in order:
            row = layers[li]

            def key_of(v: int, li: int = li, ref: int = ref) -> tuple[float, float]:
                near = [pos[w] for w in neighbours[v] if layer[w] == li + ref]
                return (sum(near) / len(near) if near else pos[v], pos[v])

            row.sort(key=key_of)
            for k, v in enumerate(row):
                pos[v] = float(k)


def sugiyama(n: int, edges: Sequence[tuple[int, int]], roots: Sequence[int] = ()) -> Layout:
    """A deterministic layered ("Sugiyama") layout of a directed graph on nodes ``0..n-1``.

    1. Edges into ``roots`` are turned around, so the roots start the first layer; the
       remaining cycles are broken by turning around the back edges of a depth-first search
       from ``roots`` (then every other node, in order). The result is acyclic.
    2. Each node's layer is its longest path from a source in that acyclic graph, so every
       edge joins different layers (only an edge between two roots may stay in one).
    3. Edges across several layers get a virtual node in each layer between.
    4. The order within layers comes from four barycentre sweeps, ties by the input order.
    """
    layer, layers = _longest_path_layers(n, _acyclic(n, edges, roots))
    neighbours, chains = _virtual_nodes(n, edges, layer, layers)
    _barycentre_sweeps(layer, layers, neighbours)
    return Layout(n=n, layer=layer, layers=layers, chains=chains)


def layered_layout(n: int, edges: Sequence[tuple[int, int]],
                   roots: Sequence[int] = ()) -> tuple[list[int], list[list[int]]]:
    """The layers of :func:`sugiyama` for the real nodes only.

    Returns ``(layer, layers)``: the layer of each node ``0..n-1`` and, for each layer, its
    nodes in drawing order.

    >>> layered_layout(4, [(0, 1), (1, 2), (2, 0), (0, 3)], roots=[0])[0]
    [0, 1, 2, 1]
    """
    lay = sugiyama(n, edges, roots)
    return lay.layer[:n], [[v for v in row if v < n] for row in lay.layers]


def _coordinates(layers: list[list[int]], n: int, along: list[float], across: list[float],
                 rankdir: str) -> np.ndarray:
    """Centre each layer; ``along``/``across`` are node extents along / across the flow."""
    xy = np.zeros((n, 2))
    step = 0.0
    for row in layers:
        depth = max((along[v] for v in row), default=0.0)
        spans = [across[v] for v in row]
        total = sum(spans)
        cursor = -total / 2
        for v, span in zip(row, spans, strict=True):
            c = cursor + span / 2
            cursor += span
            if rankdir == "LR":
                xy[v] = (step + depth / 2, -c)
            else:
                xy[v] = (c, -(step + depth / 2))
        step += depth
    return xy


# ----- canvas --------------------------------------------------------------------------------
def _format_of(path: str | os.PathLike[str]) -> str:
    """``svg`` or ``png`` from the extension of ``path``; InputError for another."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in ("svg", "png"):
        what = Path(path).suffix or "files without an extension"
        raise InputError(f"cannot draw pictures as {what} (use .svg or .png)", source=str(path))
    return fmt


def _figure(xy: np.ndarray, pad: float | tuple[float, float],
            title: str | None) -> tuple[Any, Any]:
    """A bare Figure and axes that fit the points ``xy`` with ``pad`` around, 1:1."""
    from matplotlib.figure import Figure

    margin = np.array(pad if isinstance(pad, tuple) else (pad, pad), dtype=float)
    if title:
        margin = margin + np.array([0.0, 0.3])
    if len(xy):
        lo, hi = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    else:
        lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    size = hi - lo
    scale = min(0.75, 60.0 / max(size.max(), 1e-9))
    fig = Figure(figsize=(max(size[0] * scale, 2.0), max(size[1] * scale, 1.5)))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.axis("off")
    if title:
        ax.text(lo[0] + 0.1, hi[1] - 0.1, title, ha="left", va="top", fontsize=10,
                fontweight="bold")
    return fig, ax


def save_figure(fig: Any, path: str | os.PathLike[str], fmt: str, *, dpi: int = 100) -> None:
    """Save a matplotlib figure atomically and reproducibly: fixed SVG hash salt, text as
    text, no dates or software stamps, so the same picture gives the same bytes."""
    import io

    import matplotlib

    from petrictl.fsutil import atomic_write

    buf = io.BytesIO()
    metadata: dict[str, Any] = {"Date": None} if fmt == "svg" else {"Software": None}
    with matplotlib.rc_context({"svg.hashsalt": "petrictl", "svg.fonttype": "none",
                                "path.simplify": False}):
        # an opaque white page whatever the user's matplotlibrc says (a transparent
        # picture is unreadable in a dark viewer)
        fig.savefig(buf, format=fmt, metadata=metadata, dpi=dpi, transparent=False,
                    facecolor="white", edgecolor="white")
    atomic_write(path, buf.getvalue())


def _clip(center: np.ndarray, direction: np.ndarray, shape: tuple[str, float, float]) -> float:
    """Distance from ``center`` along unit ``direction`` to the node's border."""
    kind, a, b = shape
    if kind == "circle":
        return a
    dx, dy = abs(direction[0]), abs(direction[1])
    tx = a / dx if dx > 1e-12 else math.inf
    ty = b / dy if dy > 1e-12 else math.inf
    return min(tx, ty)


def _arrow(ax: Any, p: np.ndarray, q: np.ndarray, sp: tuple[str, float, float],
           sq: tuple[str, float, float], *, rad: float = 0.0, color: str = "#333333",
           lw: float = 0.9, style: str = "-", gid: str | None = None,
           label: str | None = None, label_color: str = "#000000", fontsize: float = 7) -> None:
    """An arrow from node shape ``sp`` at ``p`` to ``sq`` at ``q``, clipped to both borders,
    bent by ``rad``, with an optional label at its middle."""
    from matplotlib.patches import FancyArrowPatch

    d = q - p
    dist = float(np.hypot(*d))
    if dist < 1e-9:
        return
    u = d / dist
    # A curved arc leaves at an angle; rotate the clip direction accordingly.
    ang = math.atan(rad * 2) if rad else 0.0
    ua = np.array([u[0] * math.cos(-ang) - u[1] * math.sin(-ang),
                   u[0] * math.sin(-ang) + u[1] * math.cos(-ang)])
    ub = np.array([u[0] * math.cos(ang) - u[1] * math.sin(ang),
                   u[0] * math.sin(ang) + u[1] * math.cos(ang)])
    a = p + ua * _clip(p, ua, sp)
    b = q - ub * _clip(q, ub, sq)
    patch = FancyArrowPatch(tuple(a), tuple(b), arrowstyle="-|>", mutation_scale=9,
                            connectionstyle=f"arc3,rad={rad}", color=color, lw=lw,
                            linestyle=style, shrinkA=0, shrinkB=0, zorder=1)
    if gid:
        patch.set_gid(gid)
    ax.add_patch(patch)
    if label:
        mid = (a + b) / 2
        normal = np.array([-u[1], u[0]])
        mid = mid - normal * rad * float(np.hypot(*(b - a))) / 2 + normal * 0.12
        ax.text(mid[0], mid[1], label, ha="center", va="center", fontsize=fontsize,
                color=label_color, zorder=4,
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})


def _chain_arrow(ax: Any, points: np.ndarray, sp: tuple[str, float, float],
                 sq: tuple[str, float, float], *, offset: float = 0.0, color: str = "#333333",
                 lw: float = 0.9, style: str = "-", gid: str | None = None,
                 label: str | None = None, label_color: str = "#000000",
                 fontsize: float = 7) -> None:
    """An arrow along a smooth curve through the virtual nodes of a long edge.

    ``points`` runs from the source's centre through the virtual nodes to the target's
    centre; ``offset`` shifts the inner points sideways (to keep two opposite edges apart).
    """
    from matplotlib.patches import FancyArrowPatch
    from matplotlib.path import Path as MplPath

    pts = [np.asarray(p, dtype=float) for p in points]
    d = pts[-1] - pts[0]
    if offset and float(np.hypot(*d)) > 1e-9:
        normal = np.array([-d[1], d[0]]) / float(np.hypot(*d))
        pts = [pts[0], *[p + normal * offset for p in pts[1:-1]], pts[-1]]
    first, last = pts[1] - pts[0], pts[-1] - pts[-2]
    u0 = first / max(float(np.hypot(*first)), 1e-9)
    u1 = last / max(float(np.hypot(*last)), 1e-9)
    a = pts[0] + u0 * _clip(pts[0], u0, sp)
    b = pts[-1] - u1 * _clip(pts[-1], u1, sq)
    seq = [a, *pts[1:-1], b]
    verts = [tuple(a)]
    codes = [MplPath.MOVETO]
    for i in range(1, len(seq) - 1):
        end = seq[i + 1] if i == len(seq) - 2 else (seq[i] + seq[i + 1]) / 2
        verts += [tuple(seq[i]), tuple(end)]
        codes += [MplPath.CURVE3, MplPath.CURVE3]
    patch = FancyArrowPatch(path=MplPath(verts, codes), arrowstyle="-|>", mutation_scale=9,
                            color=color, lw=lw, linestyle=style, zorder=1)
    if gid:
        patch.set_gid(gid)
    ax.add_patch(patch)
    if label:
        mid = seq[len(seq) // 2]
        ax.text(mid[0], mid[1] + 0.12, label, ha="center", va="center", fontsize=fontsize,
                color=label_color, zorder=4,
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})


def _wrap(text: str, width: int = 18) -> str:
    """Wrap a label onto lines of at most ``width`` characters."""
    return "\n".join(textwrap.wrap(text, width=width)) or text


_DOTS = {1: [(0, 0)], 2: [(-0.4, 0), (0.4, 0)], 3: [(-0.4, -0.3), (0.4, -0.3), (0, 0.4)],
         4: [(-0.4, -0.4), (0.4, -0.4), (-0.4, 0.4), (0.4, 0.4)],
         5: [(-0.45, -0.45), (0.45, -0.45), (-0.45, 0.45), (0.45, 0.45), (0, 0)]}


# ----- nets ----------------------------------------------------------------------------------
#: Node labels sit on an opaque white patch above the arcs, so no arc crosses their text.
LABEL_BOX = {"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 1.0}


def _draw_places(ax: Any, net: Net, xy: np.ndarray, m: np.ndarray, r: float) -> None:
    """Places as circles of radius ``r`` with their tokens (dots up to five, else a
    number), the id above and the name below."""
    from matplotlib.patches import Circle

    for i, p in enumerate(net.places):
        cx, cy = xy[i]
        circle = Circle((cx, cy), r, fc="white", ec="black", lw=1.2, zorder=2)
        circle.set_gid(f"place-{p.id}")
        ax.add_patch(circle)
        k = int(m[i])
        if 0 < k <= 5:
            for ox, oy in _DOTS[k]:
                ax.add_patch(Circle((cx + ox * r * 0.55, cy + oy * r * 0.55), r * 0.16,
                                    fc="black", ec="none", zorder=3))
        elif k > 5:
            ax.text(cx, cy, str(k), ha="center", va="center", fontsize=8, zorder=3)
        ax.text(cx, cy + r + 0.08, p.id, ha="center", va="bottom", fontsize=8,
                fontweight="bold", zorder=5, bbox=LABEL_BOX)
        if p.name and p.name != p.id:
            ax.text(cx, cy - r - 0.06, _wrap(p.name), ha="center", va="top",
                    fontsize=6, color="#444444", zorder=5, bbox=LABEL_BOX)


def _draw_transitions(ax: Any, net: Net, xy: np.ndarray, hw: float, hh: float) -> None:
    """Transitions as boxes filled by kind (an outcome dashed, a disturbance dotted red),
    the id above and the name or action below."""
    from matplotlib.patches import Rectangle

    for j, t in enumerate(net.transitions):
        cx, cy = xy[j]
        style, edge = KIND_BORDER.get(t.kind, ("-", "black"))
        box = Rectangle((cx - hw, cy - hh), 2 * hw, 2 * hh,
                        fc=KIND_FILL.get(t.kind, KIND_FILL["action"]), ec=edge,
                        lw=1.6 if t.kind == "disturbance" else 1.2, linestyle=style, zorder=2)
        box.set_gid(f"transition-{t.id}")
        ax.add_patch(box)
        ax.text(cx, cy + hh + 0.08, t.id, ha="center", va="bottom", fontsize=8,
                fontweight="bold", zorder=5, bbox=LABEL_BOX)
        label = t.name if t.name and t.name != t.id else (
            t.action.describe() if t.action else None)
        if t.kind != "action":
            label = f"[{t.kind}]" + (f" {label}" if label else "")
        if label:
            ax.text(cx, cy - hh - 0.06, _wrap(label), ha="center", va="top",
                    fontsize=6, color="#444444", zorder=5, bbox=LABEL_BOX)


def draw_net(net: Net, path: str | os.PathLike[str], *,
             marking: Sequence[int] | np.ndarray | None = None,
             title: str | None = None, tokens: bool = True) -> dict[str, tuple[float, float]]:
    """Draw ``net`` to ``path`` (``.svg`` or ``.png``), written atomically.

    Parameters
    ----------
    net : the net to draw.
    path : output file; the format is chosen by its extension.
    marking : the tokens to draw (default: the ``initial`` marking).
    title : an optional heading (default: the net's name).
    tokens : False draws the places empty (the layout still starts from ``marking``), for
        a viewer that draws each step's tokens itself (``petrictl report``).

    Returns
    -------
    The layout: ``{node id: (x, y)}`` for every place and transition, in data units.

    Raises InputError for another extension or a net too large to draw.
    """
    fmt = _format_of(path)
    n_p, n_t = net.n_places, net.n_transitions
    n = n_p + n_t
    if n > MAX_DRAW_NODES:
        raise InputError(f"net {net.name!r} has {n} nodes, too many to draw "
                         f"(the limit is {MAX_DRAW_NODES})", source=str(path))
    m = net.initial if marking is None else np.asarray(marking, dtype=np.int64)
    if m.shape != (n_p,):
        raise InputError(f"a marking of net {net.name!r} has {n_p} entries, not {m.size}")
    edges: list[tuple[int, int]] = []
    for ti in range(n_t):
        for pi in np.flatnonzero(net.pre[ti]):
            edges.append((int(pi), n_p + ti))
        for pi in np.flatnonzero(net.post[ti]):
            edges.append((n_p + ti, int(pi)))
    roots = [int(i) for i in np.flatnonzero(m)]
    lay = sugiyama(n, edges, roots)
    r, hw, hh = 0.32, 0.22, 0.32
    extra = lay.size - n
    along = [1.9] * n + [0.0] * extra
    across = [1.7] * n + [0.6] * extra
    xy = _coordinates(lay.layers, lay.size, along, across, "LR")

    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "petrictl", "svg.fonttype": "none"}):
        fig, ax = _figure(xy, 1.2, title if title is not None else net.name)
        shapes: list[tuple[str, float, float]] = [("circle", r, r)] * n_p + [
            ("box", hw, hh)] * n_t
        pairs = set(edges)
        for k, (u, v) in enumerate(edges):
            if u < n_p:
                w = int(net.pre[v - n_p, u])
                gid = f"arc-{net.places[u].id}-{net.transitions[v - n_p].id}"
            else:
                w = int(net.post[u - n_p, v])
                gid = f"arc-{net.transitions[u - n_p].id}-{net.places[v].id}"
            chain = lay.chains[k] or [u, v]
            label = str(w) if w > 1 else None
            if len(chain) > 2:
                _chain_arrow(ax, xy[chain], shapes[u], shapes[v], gid=gid, label=label,
                             offset=0.15 if (v, u) in pairs else 0.0)
            else:
                _arrow(ax, xy[u], xy[v], shapes[u], shapes[v], gid=gid, label=label,
                       rad=0.25 if (v, u) in pairs else 0.0)
        _draw_places(ax, net, xy, m if tokens else np.zeros_like(m), r)
        _draw_transitions(ax, net, xy[n_p:], hw, hh)
        save_figure(fig, path, fmt)
    ids = [p.id for p in net.places] + [t.id for t in net.transitions]
    return {nid: (float(xy[k][0]), float(xy[k][1])) for k, nid in enumerate(ids)}


# ----- graphs --------------------------------------------------------------------------------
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
    return _coordinates(lay.layers, lay.size, along, across, rankdir), lay.chains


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
            _chain_arrow(ax, xy[chain], shapes[u], shapes[v], offset=offset, color=color,
                         lw=lw, style=style, gid=f"edge-{k}", label=text,
                         label_color=color)
            continue
        rad = 0.0
        if nth or (v, u) in pair_set:
            rad = 0.2 * (nth + 1) * (1 if nth % 2 == 0 else -1) if nth else 0.2
        _arrow(ax, xy[u], xy[v], shapes[u], shapes[v], rad=rad, color=color, lw=lw,
               style=style, gid=f"edge-{k}", label=text, label_color=color)


def draw_graph(nodes: Sequence[Hashable], edges: Sequence[tuple[Any, ...]],
               path: str | os.PathLike[str], *,
               node_labels: Mapping[Hashable, str] | None = None,
               edge_labels: Mapping[tuple[Any, ...], str] | None = None,
               highlight_edges: Sequence[tuple[Any, ...]] = (),
               dotted_edges: Sequence[tuple[Any, ...]] = (),
               layout: str = "layered",
               node_colors: Mapping[Hashable, str] | None = None,
               highlight_nodes: Sequence[Hashable] = (),
               title: str | None = None,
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
    fmt = _format_of(path)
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
    from matplotlib.patches import FancyBboxPatch

    with matplotlib.rc_context({"svg.hashsalt": "petrictl", "svg.fonttype": "none"}):
        fig, ax = _figure(xy, (max(widths, default=1.0) / 2 + 0.6,
                               max(heights, default=0.5) / 2 + 0.6), title)
        shapes = [("box", w / 2, h / 2) for w, h in zip(widths, heights, strict=True)]
        _draw_edges(ax, edges, pairs, xy, chains, shapes, styles)
        red_nodes = set(highlight_nodes)
        for k, v in enumerate(nodes):
            cx, cy = xy[k]
            w, h = widths[k], heights[k]
            fill = (node_colors or {}).get(v, "#e8f0fe")
            box = FancyBboxPatch((cx - w / 2, cy - h / 2), w, h,
                                 boxstyle="round,pad=0,rounding_size=0.12", fc=fill,
                                 ec="#d0021b" if v in red_nodes else "black",
                                 lw=2.0 if v in red_nodes else 1.0, zorder=2)
            box.set_gid(f"node-{k}")
            ax.add_patch(box)
            ax.text(cx, cy, labels[k], ha="center", va="center", fontsize=7, zorder=3)
        save_figure(fig, path, fmt)
    return {v: (float(xy[k][0]), float(xy[k][1])) for k, v in enumerate(nodes)}
