"""The PNML reader and writer: real contest models, tolerance, refusals, hardening, round trips."""

from __future__ import annotations

import re
import time
import xml.etree.ElementTree as PlainET

import numpy as np
import pytest
from conftest import BLOCKS3_PNML, FMS2_PNML, KANBAN_PNML, SHARED_MODELS, blocks3
from hostile_xml import BILLION_LAUGHS, EXTERNAL_ENTITY
from hypothesis import HealthCheck, given, settings
from nets_strategies import mutated, nets

from petrictl.errors import FormatError, InputError, NetValidationError, PetrictlError
from petrictl.fsutil import MAX_INPUT_BYTES
from petrictl.io import read_net, write_net
from petrictl.io.pnml import PNML_NS, PTNET_TYPE, dump_pnml, parse_pnml, read_pnml, write_pnml
from petrictl.io.yamlio import dump_yaml, parse_yaml
from petrictl.net import NetBuilder

NS = PNML_NS


def doc(body: str, *, net_type: str | None = PTNET_TYPE, page: bool = True,
        ns: str = NS) -> bytes:
    """A PNML document around ``body`` (the content of the page, or of the net)."""
    t = f' type="{net_type}"' if net_type is not None else ""
    inner = f'<page id="pg">{body}</page>' if page else body
    return (f'<?xml version="1.0"?><pnml xmlns="{ns}"><net id="n"{t}>{inner}</net></pnml>'
            ).encode()


# ----- the contest models ------------------------------------------------------------------
def test_kanban_counts() -> None:
    net = read_pnml(KANBAN_PNML)
    assert (net.n_places, net.n_transitions, net.n_arcs) == (16, 16, 40)
    assert net.marking_dict(net.initial) == {"P1": 2000, "P2": 2000, "P3": 2000, "P4": 2000}
    assert net.name == "Kanban-PT-02000"


def test_kanban_arc_count_matches_the_file() -> None:
    """Every <arc> of the Kanban file joins a distinct pair, so Net.n_arcs equals their count."""
    root = PlainET.parse(KANBAN_PNML).getroot()
    arcs = [(a.get("source"), a.get("target")) for a in root.iter(f"{{{NS}}}arc")]
    assert len(arcs) == len(set(arcs)) == read_pnml(KANBAN_PNML).n_arcs


def test_fms_counts() -> None:
    net = read_pnml(FMS2_PNML)
    assert (net.n_places, net.n_transitions) == (22, 20)
    root = PlainET.parse(FMS2_PNML).getroot()
    assert net.n_arcs == len(list(root.iter(f"{{{NS}}}arc")))
    assert net.marking_dict(net.initial) == {"P1": 2, "P2": 2, "P3": 2, "M1": 3, "M2": 1,
                                             "M3": 2}


def test_positions_and_names_are_kept() -> None:
    net = read_pnml(KANBAN_PNML)
    p3 = net.place("P3")
    assert p3.position == (456.0, 367.0)
    assert p3.name == "P3"


@pytest.mark.parametrize("path", SHARED_MODELS, ids=lambda p: p.name)
def test_shared_models_survive_pnml_yaml_pnml(path, tmp_path) -> None:
    """PNML -> YAML -> PNML keeps places, transitions, arcs and the initial marking."""
    first = read_pnml(path)
    write_net(first, tmp_path / "m.yaml")
    write_net(read_net(tmp_path / "m.yaml"), tmp_path / "m.pnml")
    again = read_pnml(tmp_path / "m.pnml")
    assert again.place_ids == first.place_ids
    assert again.transition_ids == first.transition_ids
    assert np.array_equal(again.pre, first.pre) and np.array_equal(again.post, first.post)
    assert np.array_equal(again.initial, first.initial)
    assert again.same_as(first)


def test_blocks3_twin_is_the_yaml_net() -> None:
    """nets/blocks3/net.pnml is the PNML twin of net.yaml, annotations included."""
    twin = read_pnml(BLOCKS3_PNML)
    assert twin.same_as(blocks3())
    assert twin.place("p9").state.on == ("blue", "red")
    assert twin.transition("t3").action.to == "C"
    assert twin.marking_dict(twin.goal) == {"p7": 1, "p8": 1, "p9": 1}


def test_blocks3_twin_is_up_to_date() -> None:
    """The checked-in twin is what the writer produces now."""
    assert BLOCKS3_PNML.read_text(encoding="utf-8") == dump_pnml(blocks3())


# ----- the writer is strict ----------------------------------------------------------------
def test_written_pnml_is_strict() -> None:
    root = PlainET.fromstring(dump_pnml(blocks3()))
    assert root.tag == f"{{{NS}}}pnml"
    (net,) = root.findall(f"{{{NS}}}net")
    assert net.get("type") == PTNET_TYPE
    pages = net.findall(f"{{{NS}}}page")
    assert len(pages) == 1
    ids = [e.get("id") for e in root.iter() if e.get("id") is not None]
    assert len(ids) == len(set(ids)), "XML ids are unique"
    assert all(re.fullmatch(r"[A-Za-z_][\w.\-]*", i) for i in ids)
    kinds = {e.tag.rsplit("}", 1)[-1] for e in pages[0]}
    assert kinds == {"place", "transition", "arc"}
    for arc in pages[0].findall(f"{{{NS}}}arc"):
        assert {arc.get("source"), arc.get("target")} <= {i for i in ids}
    # every petrictl block is JSON and carries the version
    blocks = [e for e in root.iter(f"{{{NS}}}toolspecific") if e.get("tool") == "petrictl"]
    assert blocks and all(b.get("version") == "1" for b in blocks)


def test_odd_ids_and_names_round_trip() -> None:
    b = NetBuilder("odd net")
    b.add_place("1", name=" padded\r\n", tokens=2)
    b.add_place("a b", name="ctl\x01char & <tag>")
    b.add_place("a1")
    b.add_transition("x<y", name="t\tab")
    b.add_arc("1", "x<y", 2)
    b.add_arc("x<y", "a b")
    b.add_arc("x<y", "a1", 3)
    net = b.build()
    text = dump_pnml(net)
    PlainET.fromstring(text)  # well-formed
    assert parse_pnml(text.encode()).same_as(net)


def test_write_is_atomic_and_readable(tmp_path) -> None:
    out = tmp_path / "b.pnml"
    out.write_text("old")
    write_pnml(blocks3(), out)
    assert read_pnml(out).same_as(blocks3())
    assert [p.name for p in tmp_path.iterdir()] == ["b.pnml"]


# ----- tolerant reading --------------------------------------------------------------------
def test_nested_pages_are_flattened_and_marking_defaults() -> None:
    body = ('<place id="a"><initialMarking><text> 3 </text></initialMarking></place>'
            '<page id="inner"><place id="b"/><transition id="t"/>'
            '<page id="deeper"><arc id="x1" source="a" target="t">'
            '<inscription><text>2</text></inscription></arc></page></page>'
            '<arc id="x2" source="t" target="b"/>')
    net = parse_pnml(doc(body))
    assert net.place_ids == ("a", "b")
    assert net.marking_dict(net.initial) == {"a": 3}
    assert net.preset("t") == {"a": 2} and net.postset("t") == {"b": 1}
    assert net.place("a").name is None  # only ids


def test_many_top_level_pages() -> None:
    body = ('<page id="p1"><place id="a"/></page><page id="p2"><transition id="t"/>'
            '<arc id="e" source="a" target="t"/></page>')
    net = parse_pnml(doc(body, page=False))
    assert net.n_places == 1 and net.n_arcs == 1


def test_reference_nodes_resolve_through_chains() -> None:
    body = ('<place id="a"><initialMarking><text>1</text></initialMarking></place>'
            '<transition id="t"/><place id="b"/>'
            '<page id="other"><referencePlace id="ra" ref="a"/>'
            '<referencePlace id="rra" ref="ra"/><referenceTransition id="rt" ref="t"/>'
            '<arc id="e1" source="rra" target="rt"/><arc id="e2" source="rt" target="b"/>'
            '</page>')
    net = parse_pnml(doc(body))
    assert net.place_ids == ("a", "b")
    assert net.preset("t") == {"a": 1} and net.postset("t") == {"b": 1}


@pytest.mark.parametrize("body, words", [
    ('<place id="a"/><transition id="t"/><referencePlace id="r1" ref="r2"/>'
     '<referencePlace id="r2" ref="r1"/><arc id="e" source="r1" target="t"/>', "cycle"),
    ('<place id="a"/><transition id="t"/><referencePlace id="r" ref="zz"/>'
     '<arc id="e" source="r" target="t"/>', "unknown node 'zz'"),
    ('<place id="a"/><transition id="t"/><referencePlace id="r" ref="t"/>'
     '<arc id="e" source="a" target="r"/>', "referencePlace r refers to transition t"),
])
def test_bad_references_are_refused(body, words) -> None:
    with pytest.raises(FormatError, match=re.escape(words)):
        parse_pnml(doc(body))


def test_parallel_arcs_add_their_weights() -> None:
    body = ('<place id="a"/><transition id="t"/><arc id="e1" source="a" target="t"/>'
            '<arc id="e2" source="a" target="t"><inscription><text>2</text></inscription>'
            '</arc>')
    net = parse_pnml(doc(body))
    assert net.n_arcs == 1 and net.preset("t") == {"a": 3}


def test_other_tools_blocks_are_kept_verbatim_through_a_round_trip() -> None:
    body = ('<place id="a"><toolspecific tool="tapaal" version="3.0"><x k="1">keep  me'
            '<y/></x></toolspecific></place><transition id="t">'
            '<toolspecific tool="other" version="2"><z xmlns="urn:z">q</z></toolspecific>'
            '</transition><arc id="e" source="a" target="t"/>')
    text = doc(body).replace(b'<page id="pg">',
                             b'<toolspecific tool="net-tool" version="1"><n/></toolspecific>'
                             b'<page id="pg">')
    net = parse_pnml(text)
    (block,) = net.place("a").toolspecific
    assert block == ('<toolspecific tool="tapaal" version="3.0"><x k="1">keep  me<y/></x>'
                     '</toolspecific>')
    assert net.transition("t").toolspecific == (
        '<toolspecific tool="other" version="2"><z xmlns="urn:z">q</z></toolspecific>',)
    assert net.toolspecific == ('<toolspecific tool="net-tool" version="1"><n/></toolspecific>',)
    again = parse_pnml(dump_pnml(net).encode())
    assert again.same_as(net)
    assert again.toolspecific == net.toolspecific
    assert dump_pnml(again) == dump_pnml(net)


def test_blocks_using_outer_prefixes_are_serialised_whole() -> None:
    """A block whose source text needs a prefix declared outside it is kept as equivalent XML."""
    text = (f'<pnml xmlns="{NS}" xmlns:q="urn:q"><net id="n" type="{PTNET_TYPE}"><page id="g">'
            f'<place id="a"><toolspecific tool="o" version="1"><q:v>1</q:v></toolspecific>'
            f'</place></page></net></pnml>').encode()
    (block,) = parse_pnml(text).place("a").toolspecific
    assert "urn:q" in block and PlainET.fromstring(block)[0].tag == "{urn:q}v"
    again = parse_pnml(dump_pnml(parse_pnml(text)).encode())
    assert again.place("a").toolspecific == (block,)


def test_empty_and_self_closing_blocks_are_kept() -> None:
    body = ('<place id="a"><toolspecific tool="o" version="1" note="a&gt;b"/>'
            '<toolspecific tool="p" version="1" ></toolspecific></place>')
    blocks = parse_pnml(doc(body)).place("a").toolspecific
    assert blocks == ('<toolspecific tool="o" version="1" note="a&gt;b"/>',
                      '<toolspecific tool="p" version="1" ></toolspecific>')


def test_latin1_documents_and_empty_inscriptions() -> None:
    text = (f'<?xml version="1.0" encoding="ISO-8859-1"?><pnml xmlns="{NS}"><net id="n" '
            f'type="{PTNET_TYPE}"><page id="g"><place id="a"><name><text>caf\xe9</text></name>'
            f'<toolspecific tool="x" version="1"><v>\xfc</v></toolspecific></place>'
            f'<transition id="t"/><arc id="e" source="a" target="t"><inscription><text> '
            f'</text></inscription></arc></page></net></pnml>').encode("latin-1")
    net = parse_pnml(text)
    assert net.place("a").name == "caf\xe9"
    assert net.place("a").toolspecific == ('<toolspecific tool="x" version="1"><v>\xfc</v>'
                                           '</toolspecific>',)
    assert net.preset("t") == {"a": 1}
    assert parse_pnml(dump_pnml(net).encode()).same_as(net)


def test_arc_type_normal_is_accepted() -> None:
    body = ('<place id="a"/><transition id="t"/><arc id="e" source="a" target="t" '
            'type="normal"/><arc id="f" source="t" target="a"><type value="normal"/></arc>')
    assert parse_pnml(doc(body)).n_arcs == 2


def test_the_2004_pt_type_is_read() -> None:
    body = '<place id="a"/>'
    net = parse_pnml(doc(body, net_type="http://www.informatik.hu-berlin.de/top/pntd/ptNetb"))
    assert net.n_places == 1


# ----- refusals ----------------------------------------------------------------------------
_BASE = '<place id="a"/><transition id="t"/>'


@pytest.mark.parametrize("text, words", [
    (doc(_BASE + '<arc id="e" source="a" target="t"><type value="inhibitor"/></arc>'),
     "arc e is an inhibitor arc"),
    (doc(_BASE + '<arc id="e" source="a" target="t" type="inhibitor"/>'), "inhibitor arc"),
    (doc(_BASE + '<arc id="e" source="a" target="t"><type value="reset"/></arc>'),
     "arc e is a reset arc"),
    (doc(_BASE + '<arc id="e" source="a" target="t"><type value="read"/></arc>'),
     "read (test) arc"),
    (doc(_BASE, net_type="http://www.pnml.org/version-2009/grammar/symmetricnet"),
     "has type http://www.pnml.org/version-2009/grammar/symmetricnet"),
    (doc(_BASE, net_type=None), "net n has no type"),
    (doc('<declaration><structure/></declaration>' + _BASE),
     "declaration (coloured / high-level net)"),
    (doc('<place id="a"><hlinitialMarking><text>1</text></hlinitialMarking></place>'),
     "high-level initial marking"),
    (doc('<place id="a"><type><text>Dot</text></type></place>'), "coloured net"),
    (doc(_BASE.replace('<transition id="t"/>',
                       '<transition id="t"><delay><interval/></delay></transition>')),
     "timed net"),
    (b"<pnml><net/>", "XML syntax error"),
    (b"<petri/>", "root element is <petri>"),
    (f'<pnml xmlns="{NS}"/>'.encode(), "holds no <net>"),
    (f'<pnml xmlns="{NS}"><net id="a" type="{PTNET_TYPE}"/><net id="b" type="{PTNET_TYPE}"/>'
     f'</pnml>'.encode(), "holds 2 nets (a, b)"),
    (doc('<place id="a"><toolspecific tool="petrictl" version="1">{not json'
         '</toolspecific></place>'), "not valid JSON"),
    (doc('<place id="a"><toolspecific tool="petrictl" version="7">{}</toolspecific></place>'),
     "version '7'"),
    (doc('<place id="a"><graphics><position x="left" y="0"/></graphics></place>'),
     "graphics position is not a number"),
])
def test_unsupported_constructs_are_refused_by_name(text, words) -> None:
    with pytest.raises(FormatError, match=re.escape(words)) as info:
        parse_pnml(text, "x.pnml")
    assert str(info.value).startswith("x.pnml")


@pytest.mark.parametrize("body, words", [
    ('<place id="a"/><place id="a"/>', "duplicate id 'a'"),
    (_BASE + '<arc id="e" source="a" target="zz"/>', "unknown target 'zz'"),
    (_BASE + '<place id="b"/><arc id="e" source="a" target="b"/>', "joins two places"),
    (_BASE + '<arc id="e" source="a" target="t"><inscription><text>0</text></inscription>'
             '</arc>', "weight 0 is not positive"),
    (_BASE + '<arc id="e" source="a" target="t"><inscription><text>1.5</text></inscription>'
             '</arc>', "is not an integer"),
    ('<place id="a"><initialMarking><text>-1</text></initialMarking></place>',
     "negative tokens"),
    ('<place id="a"><initialMarking><text>two</text></initialMarking></place>',
     "is not an integer"),
])
def test_invalid_nets_are_refused_with_the_element(body, words) -> None:
    with pytest.raises(NetValidationError, match=re.escape(words)):
        parse_pnml(doc(body), "x.pnml")


def test_billion_laughs_is_refused_at_once() -> None:
    start = time.perf_counter()
    with pytest.raises(FormatError, match="declares an entity") as info:
        parse_pnml(BILLION_LAUGHS, "bomb.pnml")
    assert "bomb.pnml" in str(info.value)
    assert time.perf_counter() - start < 5  # generous: a bomb would not finish at all


def test_external_entity_is_refused() -> None:
    with pytest.raises(FormatError, match="external entity"):
        parse_pnml(EXTERNAL_ENTITY, "xxe.pnml")


def test_external_dtd_is_not_fetched() -> None:
    text = doc('<place id="a"/>').replace(
        b"<pnml", b'<!DOCTYPE pnml SYSTEM "http://127.0.0.1:9/pnml.dtd"><pnml', 1)
    assert parse_pnml(text).n_places == 1


@pytest.mark.parametrize("depth, ok", [(150, True), (50_000, False)])
def test_deep_nesting(depth, ok) -> None:
    """Very deep XML is refused cleanly (the XML library's copying would overflow the stack)."""
    body = ('<place id="a"><toolspecific tool="x" version="1">' + "<x>" * depth +
            "</x>" * depth + "</toolspecific></place>")
    if ok:
        assert len(parse_pnml(doc(body)).place("a").toolspecific) == 1
    else:
        with pytest.raises(FormatError, match="nested more than 200 levels"):
            parse_pnml(doc(body))


def test_size_cap(tmp_path) -> None:
    path = tmp_path / "big.pnml"
    with path.open("wb") as fh:  # sparse: costs no disk
        fh.write(doc('<place id="a"/>'))
        fh.truncate(MAX_INPUT_BYTES + 1)
    with pytest.raises(InputError, match="limit") as info:
        read_pnml(path)
    assert "big.pnml" in str(info.value)


# ----- round trips on generated nets -------------------------------------------------------
@pytest.mark.slow  # many generated examples: the full suite runs it
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nets())
def test_random_nets_survive_pnml(net) -> None:
    text = dump_pnml(net)
    PlainET.fromstring(text)
    back = parse_pnml(text.encode())
    assert back.same_as(net)
    assert back.description == net.description
    assert dump_pnml(back) == text


@pytest.mark.slow  # many generated examples: the full suite runs it
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nets())
def test_random_nets_survive_yaml_to_pnml_to_yaml(net) -> None:
    via_yaml = parse_yaml(dump_yaml(net))
    assert via_yaml.same_as(net)
    again = parse_yaml(dump_yaml(parse_pnml(dump_pnml(via_yaml).encode())))
    assert again.same_as(net)


# ----- mutated files: a clean error or a net, nothing else ----------------------------------
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated(BLOCKS3_PNML.read_bytes()))
def test_mutated_files_give_a_net_or_one_clean_error(data) -> None:
    try:
        parse_pnml(data, "m.pnml")
    except PetrictlError as exc:
        assert exc.exit_code == 2
        assert "\n" not in str(exc) and str(exc).startswith("m.")
