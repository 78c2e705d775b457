"""Pictures are readable: an opaque page whatever matplotlib's settings, node labels on a
white patch drawn above every arc, tree nodes named by marking name and marked places."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import numpy as np
from conftest import blocks3

from petrictl.analysis.tree import reachability_tree, render_text, write_tree
from petrictl.render.net import draw_net


def _alpha_min(path: Path) -> int:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    return int(img[..., 3].min()) if img.ndim == 3 and img.shape[2] == 4 else 255


def test_pictures_are_opaque_even_when_matplotlib_says_transparent(tmp_path: Path) -> None:
    net = blocks3()
    with matplotlib.rc_context({"savefig.transparent": True, "savefig.facecolor": "none",
                                "figure.facecolor": "none"}):
        draw_net(net, tmp_path / "net.png")
        write_tree(reachability_tree(net, net.marking_dict(net.initial)), tmp_path / "t.png")
        draw_net(net, tmp_path / "net.svg")
    assert _alpha_min(tmp_path / "net.png") == 255
    assert _alpha_min(tmp_path / "t.png") == 255
    svg = (tmp_path / "net.svg").read_text()
    page = svg[svg.index('<g id="patch_1">'):][:300]
    assert "fill: #ffffff" in page and "opacity" not in page


def test_node_labels_are_drawn_above_the_arcs_on_white(tmp_path: Path) -> None:
    draw_net(blocks3(), tmp_path / "net.svg")
    svg = (tmp_path / "net.svg").read_text()
    last_arc = max(m.start() for m in re.finditer(r'<g id="arc-', svg))
    label = svg.index(">move green to C on<")
    assert label > last_arc  # drawn after (above) every arc
    before = svg[last_arc:label]
    assert "fill: #ffffff" in before  # its white patch, between the arcs and the text


def test_tree_nodes_are_named_not_vectors() -> None:
    net = blocks3()
    tree = reachability_tree(net, np.asarray(net.initial))
    text = render_text(tree)
    assert "(1,1,1,0" not in text and "[0] mu1 p1,p2,p3" in text
    # a marking without a name still reads as its marked places
    b = net.to_builder()
    anon = b.build()
    unnamed = [n for n in reachability_tree(anon, np.asarray(anon.initial)).nodes
               if n.name is None]
    assert all(re.fullmatch(r"p\d+(,p\d+)*", n.text) for n in unnamed)


def test_a_run_tree_highlights_every_plan_from_its_own_marking() -> None:
    """The whole run: the start plan from the root, the replanning after an error from the
    node of the marking the robot saw (mu3: t1 t3)."""
    net = blocks3()
    start = net.marking_dict(net.initial)
    mu3 = net.marking_dict(net.marking("mu3"))
    tree = reachability_tree(net, np.asarray(net.initial),
                             plans=[(start, ["t1", "t2", "t3"]), (mu3, ["t1", "t3"])])
    by_id = {n.id: n for n in tree.nodes}
    hot = {(by_id[by_id[k].parent].name, by_id[k].transition) for k in tree.highlight_edges}
    assert {("mu1", "t1"), ("mu2", "t2"), ("mu4", "t3")} <= hot
    assert ("mu3", "t1") in hot  # the replanning, from the node of mu3
    assert ("mu1", "t2") not in hot  # the robot never chose t2 first
    assert tree.highlight_links  # mu3 t1 reaches mu4 again: its dotted link is followed
    # a plan from a marking the tree does not hold is left out, not an error
    other = {p: 1 for p in net.place_ids[:1]}
    assert reachability_tree(net, np.asarray(net.initial), plans=[(other, ["t1"])])
