"""The ``disturbance`` transition kind: in the net, in every format, never chosen.

A disturbance is a change the world makes to objects no action touched. Like an outcome
it is in the net so the analysis sees it, and like an outcome the planner never takes it;
unlike an outcome it belongs to no action, so its preset is free.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import jsonschema
import pytest
import yaml
from click.testing import CliRunner

from petrictl.analysis.soundness import recovery_check, task_soundness
from petrictl.cli.main import cli
from petrictl.errors import NetValidationError, NoPath
from petrictl.io import read_net, write_net
from petrictl.io.dot import dump_dot
from petrictl.io.pnml import dump_pnml, parse_pnml
from petrictl.io.yamlio import dump_yaml, parse_yaml
from petrictl.net import NetBuilder
from petrictl.plan import plan
from petrictl.render.net import draw_net
from petrictl.schema import net_schema

SVG = "{http://www.w3.org/2000/svg}"


def _two_objects(*, bump_leads_home: bool = True, with_bump: bool = True) -> NetBuilder:
    """A task of two objects: the robot moves ``a`` from a0 to a1; ``b`` stays at b0.

    The disturbance ``bump`` moves ``b`` from b0 to b1 (the world, not the robot); the
    recovery ``fix`` moves it back (or, without ``bump_leads_home``, nowhere useful).
    """
    b = NetBuilder("two")
    places = [("a0", "a", "L"), ("a1", "a", "R"), ("b0", "b", "C")]
    for pid, obj, at in places + ([("b1", "b", "X")] if with_bump else []):
        b.add_place(pid, state={"object": obj, "at": at})
    b.set_marking("initial", {"a0": 1, "b0": 1})
    b.set_marking("goal", {"a1": 1, "b0": 1})
    b.add_transition("t1", action={"object": "a", "to": "R"})
    b.add_arc("a0", "t1")
    b.add_arc("t1", "a1")
    if with_bump:
        b.add_transition("bump", kind="disturbance", name="b pushed to X")
        b.add_arc("b0", "bump")
        b.add_arc("bump", "b1")
        if bump_leads_home:
            b.add_transition("fix", kind="recovery", action={"object": "b", "to": "C"})
            b.add_arc("b1", "fix")
            b.add_arc("fix", "b0")
    return b


def test_a_disturbance_is_a_kind_that_is_never_choosable() -> None:
    net = _two_objects().build()
    bump = net.transition("bump")
    assert bump.kind == "disturbance" and not bump.choosable
    assert net.transition("fix").choosable and net.transition("t1").choosable
    assert list(net.choosable) == [True, False, True]
    assert bump.annotations() == {"kind": "disturbance"}


def test_a_disturbance_has_no_outcome_of_and_a_bad_kind_is_named() -> None:
    b = _two_objects()
    b.add_transition("odd", kind="disturbance", outcome_of="t1")
    b.add_arc("a0", "odd")
    with pytest.raises(NetValidationError, match="outcome_of is only for outcome"):
        b.build()
    b = _two_objects()
    b.add_transition("odd", kind="accident")
    with pytest.raises(NetValidationError, match="disturbance"):
        b.build()


def test_the_planner_never_takes_a_disturbance() -> None:
    # the only way from b1 back to b0 would be ... none: and the goal needs b1
    b = _two_objects(bump_leads_home=False)
    b.set_marking("goal", {"a1": 1, "b1": 1})
    net = b.build()
    with pytest.raises(NoPath):
        plan(net, net.initial, cover=net.marking_dict(net.goal))
    # the same net with bump as an action: now it is a plan
    data = yaml.safe_load(dump_yaml(net))
    data["transitions"]["bump"].pop("kind")
    as_action = parse_yaml(yaml.safe_dump(data))
    found = plan(as_action, as_action.initial, cover=as_action.marking_dict(as_action.goal))
    assert sorted(found.paths[0]) == ["bump", "t1"]


def test_yaml_and_pnml_keep_the_kind_and_the_schema_accepts_it(tmp_path) -> None:
    net = _two_objects().build()
    text = dump_yaml(net)
    data = yaml.safe_load(text)
    assert data["transitions"]["bump"]["kind"] == "disturbance"
    jsonschema.validate(data, net_schema())
    assert parse_yaml(text).same_as(net)
    back = parse_pnml(dump_pnml(net).encode())
    assert back.same_as(net) and back.transition("bump").kind == "disturbance"
    for suffix in (".yaml", ".pnml"):
        write_net(net, tmp_path / f"n{suffix}")
        assert read_net(tmp_path / f"n{suffix}").transition("bump").kind == "disturbance"
    data["transitions"]["bump"]["outcome_of"] = "t1"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, net_schema())


def test_pictures_tell_a_disturbance_apart(tmp_path) -> None:
    net = _two_objects().build()
    dot = dump_dot(net)
    bump_line = next(line for line in dot.splitlines() if '"t:bump"' in line and "shape" in line)
    t1_line = next(line for line in dot.splitlines() if '"t:t1"' in line and "shape" in line)
    assert 'style="filled,dotted"' in bump_line and "#c0392b" in bump_line
    assert "dotted" not in t1_line and "#c0392b" not in t1_line
    out = tmp_path / "n.svg"
    draw_net(net, out)
    groups = {g.get("id"): g for g in ET.parse(out).getroot().iter(f"{SVG}g") if g.get("id")}
    bump = groups["transition-bump"].find(f"{SVG}path").get("style")
    act = groups["transition-t1"].find(f"{SVG}path").get("style")
    assert "stroke-dasharray" in bump and "#c0392b" in bump
    assert "stroke-dasharray" not in act and "#c0392b" not in act
    assert "[disturbance]" in out.read_text()


def test_soundness_treats_a_disturbance_as_uncontrollable() -> None:
    # with the recovery: after the bump the robot can still finish
    assert task_soundness(_two_objects().build()).sound
    # without it: the bump leads where no choosable sequence reaches the goal
    report = task_soundness(_two_objects(bump_leads_home=False).build())
    assert report.rules["option_to_complete"] == "violated"
    (v,) = [v for v in report.violations if v.rule == "option_to_complete"]
    assert "bump" in v.witness and v.marking.get("b1") == 1


def test_the_recovery_check_refuses_a_disturbance_without_a_way_back() -> None:
    base = _two_objects(with_bump=False).build()
    good = recovery_check(_two_objects().build(), base)
    assert good.sound, good.violations
    bad = recovery_check(_two_objects(bump_leads_home=False).build(), base)
    assert not bad.sound
    (v,) = [v for v in bad.violations if v.rule == "option_to_complete"]
    assert "bump" in v.witness and v.marking.get("b1") == 1


def test_check_names_the_kinds_in_text_and_json(tmp_path) -> None:
    base, bad = tmp_path / "base.yaml", tmp_path / "bad.yaml"
    write_net(_two_objects(with_bump=False).build(), base)
    write_net(_two_objects(bump_leads_home=False).build(), bad)
    runner = CliRunner()
    res = runner.invoke(cli, ["check", str(bad), "--against", str(base)])
    assert res.exit_code == 1, res.output
    assert "1 disturbance" in res.output and "bump[disturbance]" in res.output
    res = runner.invoke(cli, ["check", str(bad), "--against", str(base), "--json"])
    data = json.loads(res.stdout)
    assert data["kinds"]["bump"] == "disturbance" and data["kind_counts"]["disturbance"] == 1
    (v,) = [v for v in data["violations"] if v["rule"] == "option_to_complete"]
    assert [data["kinds"][t] for t in v["witness"]] == ["disturbance"]
