"""Pictures of Petri nets (SVG or PNG): places as circles with their tokens (dots, or a
number above five), transitions as boxes (an ``outcome`` transition dashed, a
``disturbance`` pink with a dotted red border, a ``recovery`` transition orange), arcs as
arrows with weights above 1 written on them, and labels. In the SVG, elements carry the
ids ``place-<id>`` and ``transition-<id>``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.net import Net
from petrictl.render.figure import (
    KIND_BORDER,
    KIND_FILL,
    LABEL_BOX,
    MAX_DRAW_NODES,
    TOKEN_DOTS,
    arrow,
    chain_arrow,
    new_figure,
    save_figure,
    wrap_label,
)
from petrictl.render.formats import picture_format
from petrictl.render.layout import coordinates, sugiyama

__all__ = ["draw_net"]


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
            for ox, oy in TOKEN_DOTS[k]:
                ax.add_patch(Circle((cx + ox * r * 0.55, cy + oy * r * 0.55), r * 0.16,
                                    fc="black", ec="none", zorder=3))
        elif k > 5:
            ax.text(cx, cy, str(k), ha="center", va="center", fontsize=8, zorder=3)
        ax.text(cx, cy + r + 0.08, p.id, ha="center", va="bottom", fontsize=8,
                fontweight="bold", zorder=5, bbox=LABEL_BOX)
        if p.name and p.name != p.id:
            ax.text(cx, cy - r - 0.06, wrap_label(p.name), ha="center", va="top",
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
            ax.text(cx, cy - hh - 0.06, wrap_label(label), ha="center", va="top",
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
    fmt = picture_format(path)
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
    xy = coordinates(lay.layers, lay.size, along, across, "LR")

    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "petrictl", "svg.fonttype": "none"}):
        fig, ax = new_figure(xy, 1.2, title if title is not None else net.name)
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
                chain_arrow(ax, xy[chain], shapes[u], shapes[v], gid=gid, label=label,
                             offset=0.15 if (v, u) in pairs else 0.0)
            else:
                arrow(ax, xy[u], xy[v], shapes[u], shapes[v], gid=gid, label=label,
                       rad=0.25 if (v, u) in pairs else 0.0)
        _draw_places(ax, net, xy, m if tokens else np.zeros_like(m), r)
        _draw_transitions(ax, net, xy[n_p:], hw, hh)
        save_figure(fig, path, fmt)
    ids = [p.id for p in net.places] + [t.id for t in net.transitions]
    return {nid: (float(xy[k][0]), float(xy[k][1])) for k, nid in enumerate(ids)}


