"""Hierarchical nets (issue 28): the YAML ``refine:`` format, its errors with FILE:LINE,
flattening, and the round trip through PNML pages with reference places."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
from conftest import HIER_YAMLS, NETS

from petrictl.errors import FormatError
from petrictl.io import read_hier_net, read_net, write_net
from petrictl.io.hier import dump_hier, hier_to_data, parse_hier, read_hier, write_hier
from petrictl.io.pnml import read_pnml
from petrictl.io.pnmlhier import dump_pnml_hier, write_pnml_hier
from petrictl.io.yamlio import parse_yaml

TASK = NETS / "hier" / "task.yaml"
TOWER = NETS / "hier" / "sub" / "tower.yaml"

_SUB = """\
petrictl: 1
name: grasp-place
places:
  a: {state: {object: g, at: R}}
  h: {state: {object: g, at: hand}}
  b: {state: {object: g, at: C}}
transitions:
  grasp: {in: [a], out: [h]}
  place: {in: [h], out: [b]}
markings: {initial: [a], goal: [b]}
"""


def _top(refine: str, x_state: str = "{object: g, at: R}") -> str:
    return f"""\
petrictl: 1
name: top
places:
  x: {{state: {x_state}}}
  y: {{state: {{object: g, at: C}}}}
transitions:
  move:
    in: [x]
    out: [y]
    refine: {refine}
markings: {{initial: [x], goal: [y]}}
"""


def _write(tmp_path, top: str, sub: str = _SUB) -> str:
    (tmp_path / "sub").mkdir(exist_ok=True)
    (tmp_path / "sub" / "gp.yaml").write_text(sub)
    path = tmp_path / "top.yaml"
    path.write_text(top)
    return str(path)


# ----- reading and flattening ------------------------------------------------------------------
def test_a_refined_transition_flattens_into_its_sub_net(tmp_path) -> None:
    path = _write(tmp_path, _top("{net: sub/gp.yaml, entry: {a: x}, exit: {b: y}}"))
    flat = read_net(path)
    assert flat.place_ids == ("x", "y", "move.h")
    assert flat.transition_ids == ("move.grasp", "move.place")
    assert flat.preset("move.grasp") == {"x": 1} and flat.postset("move.place") == {"y": 1}
    assert flat.marking_dict(flat.goal) == {"y": 1}


def test_a_binding_left_out_is_found_by_object_state(tmp_path) -> None:
    path = _write(tmp_path, _top("{net: sub/gp.yaml}"))
    r = read_hier(path).refinements["move"]
    assert (r.entry, r.exit) == ({"a": "x"}, {"b": "y"})


def test_places_without_states_are_bound_by_id(tmp_path) -> None:
    inline = "{net: {places: {x: {}, m: {}, y: {}}, transitions: {u: {in: [x], out: [m]}, " \
             "v: {in: [m], out: [y]}}, markings: {initial: [x], goal: [y]}}}"
    plain = _top(inline).replace("{state: {object: g, at: R}}", "{}").replace(
        "{state: {object: g, at: C}}", "{}")
    h = parse_hier(plain, str(tmp_path / "top.yaml"))
    assert (h.refinements["move"].entry, h.refinements["move"].exit) == ({"x": "x"},
                                                                         {"y": "y"})
    assert h.flat().place_ids == ("x", "y", "move.m")


def test_an_inline_sub_net_reads_like_a_file(tmp_path) -> None:
    inline = "{net: {places: {a: {}, b: {}}, transitions: {u: {in: [a], out: [b]}}, " \
             "markings: {initial: [a], goal: [b]}}, entry: {a: x}, exit: {b: y}}"
    h = parse_hier(_top(inline), str(tmp_path / "top.yaml"))
    assert h.flat().transition_ids == ("move.u",) and h.refinements["move"].ref is None


@pytest.mark.parametrize(("refine", "sub", "x_state", "message", "line"), [
    ("{net: sub/nope.yaml}", _SUB, "{object: g, at: R}", "sub-net file 'sub/nope.yaml' not "
     "found", 10),
    ("{net: sub/gp.yaml, entry: {a: x}}", _SUB.replace("markings: {initial: [a], goal: [b]}",
                                                       "markings: {initial: [a]}"),
     "{object: g, at: R}", "has no goal marking", 10),
    ("{net: sub/gp.yaml, entry: {a: x}, exit: {}}", _SUB, "{object: g, at: R}",
     "exit: sub-net place b is unbound", 10),
    ("{net: sub/gp.yaml, entry: {h: x}, exit: {b: y}}", _SUB, "{object: g, at: R}",
     "'h' is not an entry place", 10),
    ("{net: sub/gp.yaml, entry: {a: y}, exit: {b: y}}", _SUB, "{object: g, at: R}",
     "'y' is not an input place of move", 10),
    ("{net: sub/gp.yaml, entry: {a: x}, exit: {b: y}}", _SUB, "{object: g, at: L}",
     "the object states at the seam differ", 10),
    ("{net: sub/gp.yaml, enter: {a: x}}", _SUB, "{object: g, at: R}",
     "unknown key 'enter' (did you mean 'entry'?)", 10),
])
def test_bad_refinements_are_refused_with_file_and_line(tmp_path, refine, sub, x_state,
                                                        message, line) -> None:
    path = _write(tmp_path, _top(refine, x_state), sub)
    with pytest.raises(FormatError) as err:
        read_hier_net(path)
    assert message in str(err.value)
    assert str(err.value).startswith(f"{path}:{line}: transition move")


def test_a_cycle_of_references_is_refused(tmp_path) -> None:
    loop = _top("{net: top.yaml, entry: {x: x}, exit: {y: y}}")
    path = tmp_path / "top.yaml"
    path.write_text(loop)
    with pytest.raises(FormatError, match=r"top\.yaml:10: .*form a cycle \(top\.yaml -> "
                                          r"top\.yaml\)"):
        read_hier(path)


def test_inline_sub_nets_nested_too_deeply_are_refused(tmp_path) -> None:
    net = "{places: {a: {}, b: {}}, transitions: {u: {in: [a], out: [b]}}, " \
          "markings: {initial: [a], goal: [b]}}"
    for _ in range(40):
        net = ("{places: {a: {}, b: {}}, transitions: {u: {in: [a], out: [b], refine: {net: "
               + net + "}}}, markings: {initial: [a], goal: [b]}}")
    with pytest.raises(FormatError, match="refinements nested deeper than 32"):
        parse_hier(net, str(tmp_path / "deep.yaml"))


def test_the_flat_yaml_reader_refuses_a_hierarchy_clearly() -> None:
    with pytest.raises(FormatError, match=r"task\.yaml:\d+: transition tower is refined by a "
                                          r"sub-net"):
        parse_yaml(TASK.read_bytes(), str(TASK))


# ----- writing and round trips -----------------------------------------------------------------
@pytest.mark.parametrize("path", HIER_YAMLS, ids=lambda p: str(p.relative_to(NETS)))
def test_hierarchical_yaml_round_trips_inline(path, tmp_path) -> None:
    h = read_hier(path)
    write_hier(h, tmp_path / "x.yaml", inline=True)
    back = read_hier(tmp_path / "x.yaml")
    assert hier_to_data(back, inline=True) == hier_to_data(h, inline=True)
    assert back.flat().same_as(h.flat())
    assert dump_hier(back) == dump_hier(h, inline=True)


@pytest.mark.parametrize("path", HIER_YAMLS, ids=lambda p: str(p.relative_to(NETS)))
def test_yaml_to_pnml_pages_to_yaml_gives_the_same_net(path, tmp_path) -> None:
    """The acceptance round trip: same hierarchy, same flattened net."""
    h = read_hier(path)
    write_pnml_hier(h, tmp_path / "x.pnml")
    back = read_hier_net(tmp_path / "x.pnml")
    assert hier_to_data(back, inline=True) == hier_to_data(h, inline=True)
    assert back.flat().same_as(h.flat())
    write_hier(back, tmp_path / "y.yaml", inline=True)
    again = read_hier(tmp_path / "y.yaml")
    assert hier_to_data(again) == hier_to_data(h, inline=True)
    # the references are kept in the pages' blocks, so the files' names come back
    assert [r.ref for r in back.refinements.values()] == \
        [r.ref for r in h.refinements.values()]


def test_pnml_pages_nest_and_refer_to_the_parent_places() -> None:
    root = ET.fromstring(dump_pnml_hier(read_hier(TASK)))
    ns = {"p": "http://www.pnml.org/version-2009/grammar/pnml"}
    top = root.find("p:net/p:page", ns)
    pages = top.findall("p:page", ns)
    assert [p.get("id") for p in pages] == ["tower.page", "line.page"]
    nested = pages[0].findall("p:page", ns)
    assert [p.get("id") for p in nested] == ["tower.move_green.page"]
    refs = {r.get("id"): r.get("ref") for r in nested[0].findall("p:referencePlace", ns)}
    # the grandchild's entry refers to the child's own place, its exit to the child's
    assert refs == {"tower.move_green.g_R": "tower.green_R", "tower.move_green.g_C":
                    "tower.green_C"}


def _canonical(net) -> tuple:
    """A net up to the order of its nodes: what a reader of pages in document order and
    the flattening agree on."""
    return (net.name, sorted(net.places, key=lambda p: p.id),
            sorted(net.transitions, key=lambda t: t.id),
            sorted((t, tuple(sorted(net.preset(t).items())),
                    tuple(sorted(net.postset(t).items()))) for t in net.transition_ids),
            {n: net.marking_dict(v) for n, v in net.markings.items()})


def test_a_flat_reader_sees_the_flattened_net_of_pnml_pages(tmp_path) -> None:
    h = read_hier(TASK)
    write_pnml_hier(h, tmp_path / "x.pnml")
    assert _canonical(read_pnml(tmp_path / "x.pnml")) == _canonical(h.flat())


def test_the_flattened_pnml_has_one_page_and_no_references(tmp_path) -> None:
    write_net(read_net(TASK), tmp_path / "flat.pnml")
    text = (tmp_path / "flat.pnml").read_text()
    assert text.count("<page ") == 1 and "referencePlace" not in text


def test_the_flattened_pnml_loads_in_pm4py(tmp_path) -> None:
    """pm4py is AGPL and never a dependency: this runs only where it is installed."""
    pm4py = pytest.importorskip("pm4py")
    write_net(read_net(TASK), tmp_path / "flat.pnml")
    net, initial, _final = pm4py.read_pnml(str(tmp_path / "flat.pnml"))
    flat = read_net(TASK)
    assert len(net.places) == flat.n_places and len(net.transitions) == flat.n_transitions
    assert sum(initial.values()) == int(flat.initial.sum())
