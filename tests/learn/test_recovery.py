"""Recovery subnets (the paper's VI-B) from synthetic perception results, checked for real."""

from __future__ import annotations

import shutil

import pytest
from learn_fakes import BLOCKS_NET, OBJECTS, fake_perception, paper_states

from petrictl.analysis.soundness import recovery_check
from petrictl.errors import InputError
from petrictl.io import read_net, write_net
from petrictl.io.yamlio import read_yaml
from petrictl.learn.history import read_history, undo
from petrictl.learn.recovery import ExtensionRefused, apply_extension, extend_from_perception
from petrictl.net import Action, ObjectState
from petrictl.plan import plan

S = paper_states()
GREEN_TURNED = ObjectState("green", "CR", ("red",), (), (("pose", "turned"),))
ERROR = {"red": S["p7"], "green": GREEN_TURNED, "blue": S["p6"]}
FIXED = {"red": S["p7"], "green": S["p9"], "blue": S["p8"]}
BLUE_BACK = {"red": S["p7"], "green": GREEN_TURNED, "blue": S["p3"]}


def base():
    return read_yaml(BLOCKS_NET)


def extend(rests, failed="t3", net=None):
    return extend_from_perception(net or base(), failed, fake_perception(rests), OBJECTS,
                                  recording="/tmp/d3")


def test_paper_unknown_error_gives_one_place_an_outcome_and_a_recovery():
    ext = extend([ERROR, FIXED])
    net = ext.net
    assert ext.added_places == ["p10"] and ext.added_transitions == ["t4", "t5"]
    assert net.place("p10").state == GREEN_TURNED
    t4, t5 = net.transition("t4"), net.transition("t5")
    assert (t4.kind, t4.outcome_of) == ("outcome", "t3")
    assert net.preset("t4") == net.preset("t3")
    assert set(net.postset("t4")) == {"p6", "p7", "p10"}
    assert t5.kind == "recovery"
    assert t5.action == Action("green", "move", "C", ("blue", "red"))
    assert set(net.preset("t5")) == {"p6", "p10"} and set(net.postset("t5")) == {"p8", "p9"}
    assert t5.motion_model["type"] == "dmp"
    assert ext.error_marking == {"p7": 1, "p10": 1, "p6": 1}
    assert net.marking_dict(net.marking("error_t4")) == {"p6": 1, "p7": 1, "p10": 1}
    report = recovery_check(net, base())
    assert report.sound, report.violations
    # the error branch is never planned; from the error marking the recovery alone
    assert plan(net, net.initial).path == ["t1", "t2", "t3"]
    assert plan(net, net.marking("error_t4")).path == ["t5"]


def test_the_same_correction_again_adds_nothing():
    first = extend([ERROR, FIXED])
    again = extend([ERROR, FIXED], net=first.net)
    assert not again.added
    assert again.outcome == "t4" and again.recovery == ["t5"]
    assert set(again.reused) == {"t4", "t5"}
    assert again.net.same_as(first.net)


def test_a_correction_in_two_motions_reuses_the_task_action():
    # green lifted back to R first (known states), then the task's own t3 finishes
    via = {"red": S["p4"], "green": S["p5"], "blue": S["p6"]}
    ext = extend([ERROR, via, FIXED])
    net = ext.net
    assert ext.added_transitions == ["t4", "t5"]
    assert ext.recovery == ["t5", "t3"] and "t3" in ext.reused
    assert set(net.preset("t5")) == {"p7", "p10"} and set(net.postset("t5")) == {"p4", "p5"}
    assert recovery_check(net, base()).sound


def test_bad_correction_is_refused_by_option_to_complete(tmp_path):
    ext = extend([ERROR, BLUE_BACK])
    path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, path)
    before = path.read_bytes()
    with pytest.raises(ExtensionRefused) as err:
        apply_extension(path, ext)
    msg = str(err.value)
    assert "option_to_complete" in msg and "witness: t1 t2 t4" in msg
    assert err.value.exit_code == 1
    assert path.read_bytes() == before
    assert not (tmp_path / "net.yaml.history.jsonl").exists()
    # forced, it is written and the history says it was forced and unsound
    result = apply_extension(path, ext, force=True)
    assert result.written and result.record["forced"] is True
    assert result.record["check"]["sound"] is False
    assert read_yaml(path).same_as(ext.net)


def test_apply_writes_atomically_with_history_and_dry_run_writes_nothing(tmp_path):
    ext = extend([ERROR, FIXED])
    path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, path)
    dry = apply_extension(path, ext, dry_run=True)
    assert dry.report.sound and not dry.written
    assert path.read_bytes() == BLOCKS_NET.read_bytes()
    res = apply_extension(path, ext)
    assert res.written and read_yaml(path).same_as(ext.net)
    hist = read_history(path)
    assert [r["op"] for r in hist.entries] == ["extend"]
    rec = hist.entries[0]
    assert rec["added_places"] == ["p10"] and rec["added_transitions"] == ["t4", "t5"]
    assert rec["recording"] == "/tmp/d3" and rec["check"]["sound"] is True
    # -o OUT leaves the base alone and keeps the history beside OUT
    out = tmp_path / "out.yaml"
    apply_extension(path, extend([ERROR, FIXED]), out=out)
    assert out.exists() and read_history(out).entries[0]["failed"] == "t3"


def test_nothing_new_writes_nothing(tmp_path):
    ext = extend([ERROR, FIXED])
    again = extend([ERROR, FIXED], net=ext.net)
    res = apply_extension(tmp_path / "x.yaml", again)
    assert not res.written and not (tmp_path / "x.yaml").exists()


def test_correction_ending_in_unknown_places_is_refused():
    away = {"red": S["p7"], "green": ObjectState("green", "L", ("blue",), ()), "blue": S["p3"]}
    with pytest.raises(InputError, match="does not end in known places"):
        extend([ERROR, away])


def test_recording_that_shows_no_error_or_no_correction_is_refused():
    meant = {"red": S["p7"], "green": S["p9"], "blue": S["p8"]}
    with pytest.raises(InputError, match="meant to produce"):
        extend([meant, meant])
    with pytest.raises(InputError, match="no correction"):
        extend([ERROR, ERROR])


def test_a_known_error_with_a_plan_is_refused_replanning_recovers_it():
    # t3 "failed" and the world is in mu4 (p4, p5, p6): every state is a place and t3
    # itself leads on, so this is the paper's known error (replan), not a new subnet
    mu4 = {"red": S["p4"], "green": S["p5"], "blue": S["p6"]}
    with pytest.raises(InputError, match=r"known error of t3 .* replanning \(t3\)"):
        extend([mu4, FIXED])
    mu1 = {"red": S["p1"], "green": S["p2"], "blue": S["p3"]}
    with pytest.raises(InputError, match=r"known places \(p1, p2, p3\).*\(t1 t2 t3\)"):
        extend([mu1, {"red": S["p4"], "green": S["p5"], "blue": S["p3"]}])


def test_a_known_state_without_a_plan_may_be_taught():
    # every object in a place of the net, but a combination from which no plan exists
    # (blue back at L under a finished stack): the executor treats it as unknown
    stuck = {"red": S["p7"], "green": S["p9"], "blue": S["p3"]}
    ext = extend([stuck, FIXED])
    assert ext.added_places == [] and ext.outcome == "t4"
    assert ext.net.transition("t4").kind == "outcome"


def test_unknown_state_of_an_object_the_action_does_not_touch_is_refused():
    odd = {"red": S["p4"], "green": S["p5"], "blue": ObjectState("blue", "C")}
    fixed = {"red": S["p4"], "green": S["p5"], "blue": S["p6"]}
    with pytest.raises(InputError, match="t1 does not involve blue"):
        extend([odd, fixed], failed="t1")


def test_failed_must_be_an_action_of_the_net():
    with pytest.raises(InputError, match="no transition 't9'"):
        extend([ERROR, FIXED], failed="t9")
    ext = extend([ERROR, FIXED])
    with pytest.raises(InputError, match="outcome transition"):
        extend([ERROR, FIXED], failed="t4", net=ext.net)


def test_unknown_state_in_the_recording_is_refused():
    with pytest.raises(InputError, match="state of blue is unknown"):
        extend([{**ERROR, "blue": None}, FIXED])


def test_new_ids_continue_the_numbering():
    b = base().to_builder()
    b.add_place("p12", state=ObjectState("yellow", "L"))
    b.add_place("x", state=ObjectState("purple", "L"))
    net = b.build()
    ext = extend_from_perception(net, "t3", fake_perception([ERROR, FIXED]), OBJECTS)
    assert ext.added_places == ["p13"] and ext.added_transitions == ["t4", "t5"]


def test_extension_of_a_pnml_net_keeps_the_format_and_undoes(tmp_path):
    path = tmp_path / "net.pnml"
    write_net(base(), path)
    before = path.read_bytes()
    net = read_net(path)
    ext = extend_from_perception(net, "t3", fake_perception([ERROR, FIXED]), OBJECTS)
    res = apply_extension(path, ext)
    assert res.written and path.read_bytes().lstrip().startswith(b"<?xml")
    again = read_net(path)
    assert again.n_places == 10 and again.transition("t5").kind == "recovery"
    assert again.place("p10").state == GREEN_TURNED
    undo(path)
    assert path.read_bytes() == before


# ----- the lesson starts from what the robot saw ---------------------------------------
GREEN_LEVEL = ObjectState("green", "CR", ("red",), ())  # the recording's look: not turned


def test_a_lesson_starts_from_the_robots_look_when_the_recording_differs_in_attributes():
    net = base()
    seen = dict(ERROR)  # the robot's look: green turned on red
    ext = extend_from_perception(net, "t3", fake_perception([
        {**ERROR, "green": GREEN_LEVEL}, FIXED]), OBJECTS, seen=seen)
    assert ext.net.place("p10").state == GREEN_TURNED
    assert set(ext.net.preset(ext.recovery[0])) == {"p6", "p10"}
    plain = extend_from_perception(net, "t3", fake_perception([
        {**ERROR, "green": GREEN_LEVEL}, FIXED]), OBJECTS)
    assert plain.net.place("p10").state == GREEN_LEVEL  # without the look: the recording's


def test_a_recording_that_disagrees_on_what_rests_on_what_is_not_reconciled():
    seen = {**ERROR, "green": ObjectState("green", "CR", (), (), (("pose", "turned"),))}
    ext = extend_from_perception(base(), "t3", fake_perception([ERROR, FIXED]), OBJECTS,
                                 seen=seen)
    assert ext.net.place("p10").state == GREEN_TURNED  # the recording's, relations and all


def test_anchoring_stops_at_the_objects_first_change_in_the_recording():
    from petrictl.learn.induction import anchor_rests

    rests = [{**ERROR, "green": GREEN_LEVEL}, {**ERROR, "green": GREEN_LEVEL}, dict(FIXED)]
    anchor_rests(rests, ERROR)
    assert [r["green"] for r in rests] == [GREEN_TURNED, GREEN_TURNED, FIXED["green"]]
    assert [r["red"] for r in rests] == [ERROR["red"]] * 2 + [FIXED["red"]]


def extend_general(rests, failed="t3", net=None):
    return extend_from_perception(net or base(), failed, fake_perception(rests), OBJECTS,
                                  recording="/tmp/d3", generalise=True)


def test_a_generalised_lesson_also_covers_the_error_state_across_the_turned_threshold():
    ext = extend_general([ERROR, FIXED])
    net = ext.net
    upright = ObjectState("green", "CR", ("red",))
    assert ext.added_places == ["p10", "p11"] and ext.generalised == {"p10": "p11"}
    assert net.place("p11").state == upright
    assert ext.added_transitions == ["t4", "t5", "t6", "t7"]
    t6, t7 = net.transition("t6"), net.transition("t7")
    assert (t6.kind, t6.outcome_of) == ("outcome", "t3")
    assert net.preset("t6") == net.preset("t3")
    assert set(net.postset("t6")) == {"p6", "p7", "p11"}
    assert t7.kind == "recovery" and t7.action == net.transition("t5").action
    assert t7.motion_model == net.transition("t5").motion_model
    assert set(net.preset("t7")) == {"p6", "p11"} and set(net.postset("t7")) == {"p8", "p9"}
    assert "green at CR on red pose=turned" not in t6.name and "green at CR on red" in t6.name
    report = recovery_check(net, base())
    assert report.sound, report.violations
    assert plan(net, {"p6": 1, "p7": 1, "p11": 1}).path == ["t7"]
    assert any("generalised: p11" in line for line in ext.describe())
    assert ext.to_dict()["generalised"] == {"p10": "p11"}


def test_the_history_record_of_a_generalised_lesson_names_its_twins(tmp_path):
    path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, path)
    res = apply_extension(path, extend_general([ERROR, FIXED]))
    assert res.written and res.report.sound
    rec = read_history(path).entries[0]
    assert rec["generalised"] == {"p10": "p11"} and rec["added_places"] == ["p10", "p11"]


def test_an_upright_error_state_gets_its_turned_twin_and_a_known_twin_is_not_repeated():
    upright = ObjectState("green", "CR", ("red",))
    first = extend_general([{**ERROR, "green": upright}, FIXED])
    assert first.net.place("p11").state == GREEN_TURNED
    # the turned state is known now: the same lesson shown turned adds nothing new
    again = extend_general([ERROR, FIXED], net=first.net)
    assert not again.added


def test_a_tilted_error_state_is_not_generalised():
    tilted = ObjectState("green", "CR", ("red",), (), (("pose", "tilted"),))
    ext = extend_general([{**ERROR, "green": tilted}, FIXED])
    assert ext.added_places == ["p10"] and ext.generalised == {}
    assert ext.added_transitions == ["t4", "t5"]


def test_without_generalise_the_net_learns_exactly_the_state_shown():
    ext = extend([ERROR, FIXED])
    assert ext.generalised == {} and "generalised" not in ext.to_dict()
