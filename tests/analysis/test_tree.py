"""Tests for petrictl.analysis.tree: the paper's reachability trees (Figures 4 and 5) and their
renderings, and properties of the tree against a plain reachability search."""

from __future__ import annotations

import re
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nets_small import small_net

from petrictl.analysis.tree import reachability_tree, render_dot, render_text, write_tree
from petrictl.errors import InputError
from petrictl.io import read_net
from petrictl.net import Net, NetBuilder

ROOT = Path(__file__).resolve().parents[2]
BLOCKS = ROOT / "nets" / "blocks3" / "net.yaml"
VIB = ROOT / "tests" / "data" / "nets" / "blocks3-vib.yaml"


@pytest.fixture(scope="module")
def blocks() -> Net:
    return read_net(BLOCKS)


def reachable(net: Net, src: tuple[int, ...]) -> set[tuple[int, ...]]:
    """Every marking reachable from ``src`` by a plain queue search (finite nets)."""
    seen = {src}
    q = deque([src])
    while q:
        m = np.array(q.popleft())
        for tid in net.enabled(m):
            s = tuple(int(x) for x in net.fire(m, tid))
            if s not in seen:
                seen.add(s)
                q.append(s)
    return seen


def test_figure_4_tree_from_mu1(blocks: Net) -> None:
    tree = reachability_tree(blocks, blocks.marking("mu1"))
    names = [(n.id, n.parent, n.transition, n.name) for n in tree.nodes]
    assert names == [(0, None, None, "mu1"), (1, 0, "t1", "mu2"), (2, 0, "t2", "mu3"),
                     (3, 1, "t2", "mu4"), (4, 2, "t1", "mu4"), (5, 3, "t3", "mu5")]
    assert tree.distinct == 5 and tree.complete
    repeated = [n for n in tree.nodes if n.repeated]
    assert [(n.id, n.first) for n in repeated] == [(4, 3)]
    assert [n.id for n in tree.nodes if n.terminal] == [5]
    assert {n.marking for n in tree.nodes} == {tuple(blocks.markings[f"mu{k}"])
                                               for k in range(1, 6)}


@pytest.mark.parametrize(("start", "shape"), [
    ("mu3", [(None, None), ("t1", "mu4"), ("t3", "mu5")]),   # Figure 5a
    ("mu4", [(None, None), ("t3", "mu5")]),                  # Figure 5b
    ("mu2", [(None, None), ("t2", "mu4"), ("t3", "mu5")]),   # Figure 5c
    ("mu5", [(None, None)]),                                 # no tree needed: at the goal
])
def test_figure_5_trees(blocks: Net, start: str, shape: list) -> None:
    tree = reachability_tree(blocks, blocks.marking(start))
    got = [(n.transition, n.name if n.parent is not None else None) for n in tree.nodes]
    assert got == shape
    assert tree.nodes[-1].terminal and not any(n.repeated for n in tree.nodes)


def test_highlighted_path_follows_the_dotted_link(blocks: Net) -> None:
    tree = reachability_tree(blocks, blocks.marking("mu1"), highlight=[["t2", "t1", "t3"]])
    assert tree.highlight_edges == {2, 4, 5}  # t2 -> mu3, t1 -> mu4 (repeated), t3 -> mu5
    assert tree.highlight_links == {4}
    tree = reachability_tree(blocks, blocks.marking("mu1"), highlight=[["t1", "t2", "t3"]])
    assert tree.highlight_edges == {1, 3, 5} and not tree.highlight_links


def test_outcome_branches_and_choosable_only() -> None:
    net = read_net(VIB)
    tree = reachability_tree(net, net.marking("mu4"))
    kinds = [(n.transition, n.kind) for n in tree.nodes if n.parent is not None]
    assert ("t4", "outcome") in kinds and ("t5", "recovery") in kinds
    assert tree.distinct == 3  # mu4, mu5, the tilted error state
    only = reachability_tree(net, net.marking("mu4"), choosable_only=True)
    assert [n.transition for n in only.nodes] == [None, "t3"]


def test_text_rendering(blocks: Net) -> None:
    tree = reachability_tree(blocks, blocks.marking("mu1"), highlight=[["t1", "t2", "t3"]])
    text = render_text(tree)
    lines = text.splitlines()
    assert lines[0] == "reachability tree of blocks3: 6 nodes, 5 distinct markings"
    assert lines[1] == "[0] mu1 p1,p2,p3"
    assert "|-* t1 -> [1] mu2 p3,p4,p5" in lines
    assert any(line.endswith("<repeated: see [3]>") and "t1 -> [4] mu4" in line
               for line in lines)
    assert any("t3 -> [5] mu5" in line and "<terminal>" in line for line in lines)
    assert "`-- t2 -> [2] mu3 p1,p2,p6" in lines  # not on the highlighted path


def test_dot_rendering(blocks: Net) -> None:
    dot = render_dot(reachability_tree(blocks, blocks.marking("mu1"),
                                       highlight=[["t2", "t1", "t3"]]))
    assert dot.startswith('digraph "tree blocks3" {') and dot.rstrip().endswith("}")
    assert re.search(r"n4 -> n3 \[style=dotted, constraint=false, arrowhead=none, "
                     r'color="red"', dot)
    assert 'n5 [label="mu5\\np7,p8,p9", peripheries=2];' in dot
    assert dot.count(" -> ") == 6  # five branches and one dotted link


def test_svg_and_png(blocks: Net, tmp_path: Path) -> None:
    tree = reachability_tree(blocks, blocks.marking("mu1"), highlight=[["t1", "t2", "t3"]])
    svg = tmp_path / "tree.svg"
    write_tree(tree, svg)
    text = svg.read_text()
    nodes = set(re.findall(r'id="node-(\d+)"', text))
    links = set(re.findall(r'id="link-(\d+)"', text))
    assert nodes == {str(k) for k in range(6)}
    assert links == {"4"}
    assert len(nodes) - len(links) == 5  # distinct markings
    again = tmp_path / "again.svg"
    write_tree(tree, again)
    assert again.read_bytes() == svg.read_bytes()  # deterministic
    png = tmp_path / "tree.png"
    write_tree(tree, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    txt = tmp_path / "tree.txt"
    write_tree(tree, txt)
    assert txt.read_text() == render_text(tree)
    with pytest.raises(InputError, match=r"\.pdf"):
        write_tree(tree, tmp_path / "tree.pdf")


def test_node_bound_on_an_unbounded_net() -> None:
    net = small_net("a=1 c", {"t": "a -> a c"}, name="gen")
    tree = reachability_tree(net, net.initial, max_nodes=7)
    assert len(tree.nodes) == 7 and not tree.complete
    assert [n.marking for n in tree.nodes] == [(1, k) for k in range(7)]
    assert [n.id for n in tree.nodes if not n.expanded] == [6]
    assert "cut short" in render_text(tree)
    with pytest.raises(InputError):
        reachability_tree(net, net.initial, max_nodes=0)


@st.composite
def bounded_nets(draw: st.DrawFn) -> Net:
    """Random conservative nets (every transition moves as many tokens as it takes), which
    are bounded, so the whole tree can be built."""
    n_p = draw(st.integers(1, 4))
    n_t = draw(st.integers(1, 4))
    b = NetBuilder("random")
    for i in range(n_p):
        b.add_place(f"p{i}", tokens=draw(st.integers(0, 2)))
    for j in range(n_t):
        b.add_transition(f"t{j}")
        ins = draw(st.lists(st.integers(0, n_p - 1), min_size=0, max_size=2))
        outs = draw(st.lists(st.integers(0, n_p - 1), min_size=len(ins), max_size=len(ins)))
        for i in ins:
            b.add_arc(f"p{i}", f"t{j}")
        for i in outs:
            b.add_arc(f"t{j}", f"p{i}")
    return b.build()


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(net=bounded_nets())
def test_tree_matches_reachability(net: Net) -> None:
    tree = reachability_tree(net, net.initial, max_nodes=5000)
    assert tree.complete
    src = tuple(int(x) for x in net.initial)
    firsts = [n for n in tree.nodes if not n.repeated]
    assert {n.marking for n in firsts} == reachable(net, src)
    assert len({n.marking for n in firsts}) == len(firsts)  # each marking once
    for n in tree.nodes:
        if n.parent is None:
            continue
        parent = tree.nodes[n.parent]
        assert not parent.repeated and parent.id < n.id
        assert n.transition in net.enabled(np.array(parent.marking))
        assert n.marking == tuple(int(x) for x in net.fire(np.array(parent.marking),
                                                            n.transition))
        if n.repeated:
            assert n.first < n.id and tree.nodes[n.first].marking == n.marking
            assert not tree.children(n.id)
    for n in firsts:
        assert n.terminal == (not net.enabled(np.array(n.marking)))
        assert len(tree.children(n.id)) == len(net.enabled(np.array(n.marking)))
