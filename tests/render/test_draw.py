"""Pictures (SVG/PNG) of nets and graphs, the layered layout, and the DOT writer."""

from __future__ import annotations

import itertools
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from conftest import KANBAN_PNML, ROOT, blocks3, example, kanban
from hypothesis import given, settings
from hypothesis import strategies as st
from nets_small import small_net

from petrictl.errors import InputError
from petrictl.io.dot import dump_dot, write_dot
from petrictl.net import NetBuilder
from petrictl.render import draw_graph, draw_net, layered_layout, sugiyama

SVG = "{http://www.w3.org/2000/svg}"


def svg_ids(path) -> list[str]:
    root = ET.parse(path).getroot()
    return [e.get("id") for e in root.iter() if e.get("id")]


def test_blocks3_svg_has_9_places_and_3_transitions(tmp_path) -> None:
    out = tmp_path / "b.svg"
    draw_net(blocks3(), out)
    ids = svg_ids(out)
    places = sorted(i for i in ids if i.startswith("place-"))
    transitions = sorted(i for i in ids if i.startswith("transition-"))
    assert places == [f"place-p{i}" for i in range(1, 10)]
    assert transitions == ["transition-t1", "transition-t2", "transition-t3"]
    arcs = [i for i in ids if i.startswith("arc-")]
    assert len(arcs) == blocks3().n_arcs
    text = out.read_text()
    assert ">p9<" in text and "move red to CR" in text  # labels are text, not paths


def test_tokens_are_drawn(tmp_path) -> None:
    """Marked places get token dots (small filled circles); 2000 tokens become a number."""
    def dots(net, marking=None) -> int:
        out = tmp_path / "x.svg"
        draw_net(net, out, marking=marking)
        return len(re.findall(r'<g id="patch_\d+">\s*<path d="M [^"]*z', out.read_text()))
    net = blocks3()
    empty = net.vector({})
    base = dots(net, empty)
    assert dots(net) - base == 3  # three tokens in mu1
    assert dots(net, net.vector({"p1": 2, "p4": 5})) - base == 7
    out = tmp_path / "k.svg"
    draw_net(kanban(2000), out)
    assert out.read_text().count(">2000<") == 4


def test_svg_is_deterministic(tmp_path) -> None:
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    draw_net(blocks3(), a)
    draw_net(blocks3(), b)
    assert a.read_bytes() == b.read_bytes()
    assert "<dc:date>" not in a.read_text()


def test_png_is_written(tmp_path) -> None:
    out = tmp_path / "b.png"
    pos = draw_net(blocks3(), out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(pos) == set(blocks3().place_ids) | set(blocks3().transition_ids)


def test_layout_flows_left_to_right_on_the_paper_net(tmp_path) -> None:
    pos = draw_net(blocks3(), tmp_path / "b.svg")
    x = {k: v[0] for k, v in pos.items()}
    assert x["p1"] == x["p2"] == x["p3"] < x["t1"] == x["t2"] < x["p4"] == x["p6"] < x["t3"]
    assert x["t3"] < x["p7"] == x["p8"] == x["p9"]
    assert len(set(pos.values())) == len(pos)  # no two nodes on one spot


@pytest.mark.parametrize("name", ["classic/workcell", "classic/philosophers",
                                  "classic/generator"])
def test_cyclic_nets_get_distinct_positions(name, tmp_path) -> None:
    net = example(name)
    pos = draw_net(net, tmp_path / "c.svg")
    assert len(set(pos.values())) == net.n_places + net.n_transitions
    ids = svg_ids(tmp_path / "c.svg")
    assert sum(i.startswith("place-") for i in ids) == net.n_places


def test_kinds_are_styled(tmp_path) -> None:
    net = small_net("a=1 b", {"act": "a -> 2*b", "fail": "a -> a", "fix": "b -> a"},
                    kinds={"fail": "outcome of act", "fix": "recovery"}, name="kinds")
    out = tmp_path / "k.svg"
    draw_net(net, out)
    root = ET.parse(out).getroot()
    groups = {g.get("id"): g for g in root.iter(f"{SVG}g") if g.get("id")}
    fail_style = groups["transition-fail"].find(f"{SVG}path").get("style")
    fix_style = groups["transition-fix"].find(f"{SVG}path").get("style")
    act_style = groups["transition-act"].find(f"{SVG}path").get("style")
    assert "stroke-dasharray" in fail_style and "stroke-dasharray" not in act_style
    assert "#f5a623" in fix_style
    assert ">2<" in out.read_text()  # the weight-2 arc is labelled
    dot = dump_dot(net)
    assert 'style="filled,dashed"' in dot and "#f5a623" in dot and '[label="2"]' in dot


def test_bad_extension_and_marking_are_refused(tmp_path) -> None:
    with pytest.raises(InputError, match=r"\.jpg"):
        draw_net(blocks3(), tmp_path / "b.jpg")
    with pytest.raises(InputError, match="has 9 entries, not 2"):
        draw_net(blocks3(), tmp_path / "b.svg", marking=[1, 0])
    assert not (tmp_path / "b.svg").exists()


def test_an_empty_graph_draws(tmp_path) -> None:
    assert draw_graph([], [], tmp_path / "e.svg") == {}
    assert (tmp_path / "e.svg").read_text().startswith("<?xml")


# ----- the layered layout --------------------------------------------------------------------
def test_layout_of_a_cycle_breaks_it_at_the_back_edge() -> None:
    layer, layers = layered_layout(4, [(0, 1), (1, 2), (2, 3), (3, 0)], roots=[0])
    assert layer == [0, 1, 2, 3]
    assert layers == [[0], [1], [2], [3]]


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 15).flatmap(lambda n: st.tuples(
    st.just(n), st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
                         max_size=30), st.lists(st.integers(0, n - 1), max_size=2,
                                                unique=True))))
def test_layout_is_a_layering(graph) -> None:
    """Every node gets one slot; no edge stays inside a layer (but one between two roots);
    roots start the first layer; each layer is a longest path; long edges pass through one
    virtual node per layer; the result is deterministic."""
    n, edges, roots = graph
    lay = sugiyama(n, edges, roots)
    layer, layers = layered_layout(n, edges, roots)
    assert sorted(v for row in layers for v in row) == list(range(n))
    assert sorted(v for row in lay.layers for v in row) == list(range(lay.size))
    for li, row in enumerate(lay.layers):
        assert all(lay.layer[v] == li for v in row)
    assert all(layer[r] == 0 for r in roots)
    for (u, v), chain in zip(edges, lay.chains, strict=True):
        if u == v:
            assert chain is None
            continue
        assert chain[0] == u and chain[-1] == v
        assert all(x >= n for x in chain[1:-1])  # only virtual nodes between
        if not (u in roots and v in roots):
            assert layer[u] != layer[v]
            assert all(abs(lay.layer[a] - lay.layer[b]) == 1
                       for a, b in itertools.pairwise(chain))
    for v in range(n):
        if layer[v] > 0:
            assert any(layer[w] == layer[v] - 1 for a, b in edges for w in (a, b)
                       if v in (a, b) and w != v)
    assert layered_layout(n, edges, roots) == (layer, layers)
    acyclic = [(u, v) for u, v in edges if u < v]
    lay2, _ = layered_layout(n, acyclic)
    assert all(lay2[v] > lay2[u] for u, v in acyclic)  # a DAG keeps every edge forward


def test_long_arcs_are_routed_through_the_layers(tmp_path) -> None:
    """In the work cell, 'ship' feeds 'raw' far back: its arc is a curve, not a straight line
    through the nodes between."""
    net = example("classic/workcell")
    out = tmp_path / "w.svg"
    pos = draw_net(net, out)
    assert pos["raw"][0] == pos["slot_free"][0] == pos["robot_idle"][0]  # marked: first column
    root = ET.parse(out).getroot()
    groups = {g.get("id"): g for g in root.iter(f"{SVG}g") if g.get("id")}
    d = groups["arc-ship-raw"].find(f"{SVG}path").get("d")
    assert d.count(" Q ") + d.count("Q") >= 2  # quadratic pieces through virtual nodes


# ----- generic graphs ------------------------------------------------------------------------
def test_draw_graph_ids_labels_and_styles(tmp_path) -> None:
    nodes = ["m0", "m1", "m2", "m3"]
    edges = [("m0", "m1"), ("m0", "m2"), ("m1", "m3", "t3"), ("m1", "m3", "t4"), ("m3", "m0"),
             ("m3", "m3")]
    out = tmp_path / "g.svg"
    pos = draw_graph(nodes, edges, out,
                     node_labels={"m0": "p1,p2,p3\n(initial)"},
                     edge_labels={("m0", "m1"): "t1", ("m1", "m3", "t4"): "t4"},
                     highlight_edges=[("m0", "m1")], dotted_edges=[("m3", "m0")],
                     highlight_nodes=["m2"], node_colors={"m3": "#ccffcc"}, title="RG")
    ids = svg_ids(out)
    assert sorted(i for i in ids if re.fullmatch(r"node-\d+", i)) == [f"node-{k}" for k in
                                                                      range(4)]
    assert sorted(i for i in ids if re.fullmatch(r"edge-\d+", i)) == [f"edge-{k}" for k in
                                                                      range(6)]
    text = out.read_text()
    assert "(initial)" in text and ">t1<" in text and ">t4<" in text
    root = ET.parse(out).getroot()
    groups = {g.get("id"): g for g in root.iter(f"{SVG}g") if g.get("id")}
    assert "#d0021b" in groups["edge-0"].find(f"{SVG}path").get("style")
    assert "stroke-dasharray" in groups["edge-4"].find(f"{SVG}path").get("style")
    assert "#ccffcc" in groups["node-3"].find(f"{SVG}path").get("style")
    assert pos["m0"][1] > pos["m1"][1] > pos["m3"][1]  # top to bottom from the root


def test_draw_graph_layouts_and_errors(tmp_path) -> None:
    nodes = list(range(6))
    edges = [(k, (k + 1) % 6) for k in range(6)]
    circ = draw_graph(nodes, edges, tmp_path / "c.png", layout="circular")
    assert len(set(circ.values())) == 6
    lr = draw_graph(nodes, edges, tmp_path / "l.svg", rankdir="LR")
    assert lr[0][0] < lr[1][0] < lr[2][0]
    with pytest.raises(InputError, match="unknown node 9"):
        draw_graph(nodes, [(0, 9)], tmp_path / "x.svg")
    with pytest.raises(InputError, match="unknown layout"):
        draw_graph(nodes, edges, tmp_path / "x.svg", layout="spring")
    with pytest.raises(InputError, match="listed twice"):
        draw_graph([1, 1], [], tmp_path / "x.svg")


def test_draw_graph_is_deterministic(tmp_path) -> None:
    nodes = ["a", "b", "c"]
    edges = [("a", "b"), ("b", "c"), ("c", "a")]
    draw_graph(nodes, edges, tmp_path / "1.svg")
    draw_graph(nodes, edges, tmp_path / "2.svg")
    assert (tmp_path / "1.svg").read_bytes() == (tmp_path / "2.svg").read_bytes()


# ----- DOT -----------------------------------------------------------------------------------
def test_dot_of_blocks3(tmp_path) -> None:
    text = dump_dot(blocks3())
    assert text.startswith('digraph "blocks3" {')
    assert text.count("shape=circle") == 9 and text.count("shape=box") == 3
    assert len(re.findall(r" -> ", text)) == 12
    assert '"p:p1" -> "t:t1";' in text and '"t:t3" -> "p:p9";' in text
    assert 'label="p1\\n\u25cf"' in text  # one token
    write_dot(blocks3(), tmp_path / "b.dot")
    assert (tmp_path / "b.dot").read_text() == text == dump_dot(blocks3())


def test_dot_escapes_quotes() -> None:
    b = NetBuilder('a "quoted" net')
    b.add_place('p"1', name="back\\slash")
    b.add_transition("t")
    b.add_arc('p"1', "t")
    text = dump_dot(b.build())
    assert 'digraph "a \\"quoted\\" net"' in text and '"p:p\\"1"' in text
    assert '"back\\\\slash"' in text


def test_svg_does_not_depend_on_the_hash_seed(tmp_path) -> None:
    """Two processes with different string hashing draw the same bytes (no set-order leaks)."""

    outs = []
    for seed in ("1", "2"):
        out = tmp_path / f"k{seed}.svg"
        env = {**os.environ, "PYTHONHASHSEED": seed}
        subprocess.run([sys.executable, "-m", "petrictl", "convert", str(KANBAN_PNML), "-o",
                        str(out)], check=True, env=env, cwd=ROOT, timeout=120,
                       capture_output=True)
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
