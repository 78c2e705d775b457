"""The one rendering home: pictures of nets, reachability graphs and trees.

* :mod:`petrictl.render.layout` — layered (Sugiyama) layouts, computed here rather than by
  Graphviz so pictures work on a fresh machine;
* :mod:`petrictl.render.figure` — the matplotlib canvas, arrows, reproducible saving, and
  the styles by transition kind (also used by DOT output);
* :mod:`petrictl.render.net` (:func:`draw_net`), :mod:`petrictl.render.graph`
  (:func:`draw_graph`), :mod:`petrictl.render.tree` (text, DOT and pictures of trees);
* :mod:`petrictl.render.dot` — the one DOT quoting helper;
* :mod:`petrictl.render.formats` — the one format-by-extension dispatcher.

It stands on :mod:`petrictl.net` and the core only; :mod:`petrictl.io` calls it for
pictures of nets and :mod:`petrictl.analysis` for pictures of what it computes.
matplotlib is imported only when a picture is drawn.
"""

from __future__ import annotations

from petrictl.render.figure import save_figure
from petrictl.render.graph import draw_graph
from petrictl.render.layout import Layout, layered_layout, sugiyama
from petrictl.render.net import draw_net

__all__ = ["Layout", "draw_graph", "draw_net", "layered_layout", "save_figure", "sugiyama"]
