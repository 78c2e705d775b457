"""The world's transitions (outcomes, disturbances) are uncontrollable in ``live`` and in
rules 2 and 3 of the recovery check.

Nets are small and hand-made: a part that the robot moves between A and B, a disturbance
that knocks it to the floor, and either only the world (``put_back``) or a recovery
(``pick``) that brings it back. A property-based test compares the robot's levels with a
naive definition evaluated marking by marking on random small nets of all four kinds.
"""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner
from hypothesis import example, given, settings
from hypothesis import strategies as st
from nets_small import small_net

from petrictl.analysis.properties import liveness, net_liveness
from petrictl.analysis.soundness import recovery_check
from petrictl.analysis.statespace import Unbounded, explore
from petrictl.cli.main import cli
from petrictl.io import write_net
from petrictl.net import Net, NetBuilder


def loop(*, knock: bool = False, put_back: bool = False, pick: bool = False,
         lost: bool = False) -> Net:
    """The part's loop A <-> B with the chosen extras (all on the part's places)."""
    b = NetBuilder("loop")
    b.add_place("a", tokens=1, state={"object": "part", "at": "A"})
    b.add_place("b", state={"object": "part", "at": "B"})
    for tid, src, dst in (("to_b", "a", "b"), ("to_a", "b", "a")):
        b.add_transition(tid, action={"object": "part", "to": dst.upper()})
        b.add_arc(src, tid)
        b.add_arc(tid, dst)
    extras = []
    if knock or put_back or pick:
        b.add_place("floor", state={"object": "part", "at": "floor"})
    if lost:
        b.add_place("lost", state={"object": "part", "at": "lost"})
        extras.append(("found", "disturbance", "lost", "a"))
    if knock:
        extras.append(("knock", "disturbance", "b", "floor"))
    if put_back:
        extras.append(("put_back", "disturbance", "floor", "a"))
    if pick:
        extras.append(("pick", "recovery", "floor", "b"))
    for tid, kind, src, dst in extras:
        b.add_transition(tid, kind=kind)
        b.add_arc(src, tid)
        b.add_arc(tid, dst)
    b.set_marking("goal", {"b": 1})
    return b.build()


def test_action_live_only_with_the_worlds_help_is_not_live() -> None:
    lv = liveness(explore(loop(knock=True, put_back=True)))
    assert lv.levels == {"to_b": "L4", "to_a": "L4", "knock": "L4", "put_back": "L4"}
    assert lv.robot_levels == {"to_b": "L3", "to_a": "L3"}
    assert lv.robot_witness["to_b"] == ["to_b", "knock"]  # the part on the floor
    assert lv.uncontrollable == ["knock", "put_back"] and lv.live is False


def test_a_recovery_makes_the_actions_live_again() -> None:
    lv = liveness(explore(loop(knock=True, pick=True)))
    assert lv.robot_levels == {"to_b": "L4", "to_a": "L4", "pick": "L4"}
    assert lv.live is True and not lv.robot_witness


def test_without_uncontrollable_transitions_the_readings_agree() -> None:
    lv = liveness(explore(loop()))
    assert lv.robot_levels == lv.levels and lv.live is True and lv.uncontrollable == []


def test_rule_2_names_the_disturbance_that_breaks_it() -> None:
    base = loop()
    report = recovery_check(loop(knock=True, put_back=True), base)
    drops = [v for v in report.violations if v.rule == "liveness_kept"]
    assert [v.message.split()[1] for v in drops] == ["to_b", "to_a"]
    assert all("L4 to L3" in v.message and "robot alone" in v.message for v in drops)
    assert all("after the world's knock (disturbance)" in v.message for v in drops)
    assert drops[0].witness == ["to_b", "knock"] and drops[0].marking == {"floor": 1}
    assert report.details["uncontrollable"] == ["knock", "put_back"]
    # rule 4 names it too
    otc = next(v for v in report.violations if v.rule == "option_to_complete")
    assert "knock (disturbance)" in otc.message
    good = recovery_check(loop(knock=True, pick=True), base)
    assert good.sound, good.violations
    assert good.details["levels"]["extended"] == {"to_b": "L4", "to_a": "L4", "knock": "L4",
                                                 "pick": "L4"}


def test_rule_2_does_not_judge_the_worlds_transitions() -> None:
    # the base has a disturbance that is L4; a recovery that keeps the part at B more
    # often is fine, and the disturbance's level is not compared
    base = loop(knock=True, pick=True)
    lv = liveness(explore(base))
    assert lv.levels["knock"] == "L4"
    report = recovery_check(base, base)
    assert report.rules["liveness_kept"] == "ok"


def test_rule_3_names_the_dead_disturbance() -> None:
    report = recovery_check(loop(lost=True), loop())
    v = next(v for v in report.violations if v.rule == "new_transitions_fire")
    assert v.message.startswith("new disturbance found is dead (L0)")


def test_live_command_shows_the_kinds_apart(tmp_path) -> None:
    path = tmp_path / "knock.yaml"
    write_net(loop(knock=True, put_back=True), path)
    res = CliRunner().invoke(cli, ["live", str(path), "--json"])
    d = json.loads(res.output)
    assert res.exit_code == 1 and d["live"] is False
    assert d["transitions"] == {"to_b": "L3", "to_a": "L3", "knock": "L4", "put_back": "L4"}
    assert d["graph_levels"]["to_b"] == "L4" and d["uncontrollable"] == ["knock", "put_back"]
    assert d["kinds"]["knock"] == "disturbance"
    assert d["not_live_witness"]["to_b"] == ["to_b", "knock"]
    res = CliRunner().invoke(cli, ["live", str(path)])
    lines = res.output.splitlines()
    i = next(k for k, line in enumerate(lines) if "uncontrollable" in line)
    assert "knock" in lines[i + 1] and "[disturbance]" in lines[i + 1]
    assert any("to_b" in line and "by the robot alone after to_b knock" in line
               for line in lines[:i])
    path2 = tmp_path / "pick.yaml"
    write_net(loop(knock=True, pick=True), path2)
    res = CliRunner().invoke(cli, ["live", str(path2)])
    assert res.exit_code == 0 and "knock: live" not in res.output and ": live (" in res.output


def test_unbounded_dead_disturbance_does_not_decide_the_verdict() -> None:
    net = small_net("p=1 q never", {"make": "p -> p q", "storm": "never -> q"},
                    kinds={"storm": "disturbance"}, name="grow")
    r = net_liveness(net)
    assert r.levels["storm"] == "L0" and r.live is None


# ----- property: the robot's levels against a naive definition ---------------------------------
@st.composite
def kinds_nets(draw: st.DrawFn) -> Net:
    """Small nets of all four kinds: often a ring of actions (so that actions are L4 on
    the whole graph) with extra transitions of any kind, some leaving the ring for places
    of their own; or free random nets (weights 1)."""
    n_p, n_x = draw(st.integers(2, 4)), draw(st.integers(0, 2))  # x: places off the ring
    ring = draw(st.booleans())
    places = [f"p{i}" for i in range(n_p)] + [f"x{i}" for i in range(n_x)]
    b = NetBuilder("random")
    for i, p in enumerate(places):
        b.add_place(p, tokens=1 if i == 0 or (not ring and draw(st.booleans())) else 0)
    arcs = [([f"p{i}"], [f"p{(i + 1) % n_p}"], "action") for i in range(n_p)] if ring else []
    kinds = st.sampled_from(["action", "recovery", "disturbance", "disturbance", "disturbance"])
    size = (1, 1) if ring else (1, 2)  # a ring keeps its one token: the net stays safe
    for _ in range(draw(st.integers(1, 5))):
        pre = draw(st.lists(st.sampled_from(places), min_size=size[0], max_size=size[1],
                            unique=True))
        post = draw(st.lists(st.sampled_from(places), min_size=size[0], max_size=size[1],
                             unique=True))
        arcs.append((pre, post, draw(kinds)))
    for j, (pre, post, kind) in enumerate(arcs):
        b.add_transition(f"t{j}", kind=kind)
        for p in pre:
            b.add_arc(p, f"t{j}")
        for p in post:
            b.add_arc(f"t{j}", p)
    return b.build()


def naive_robot_can_fire(net: Net, m: np.ndarray, tid: str) -> bool:
    """Forward search from ``m`` along choosable transitions for a marking enabling ``tid``."""
    seen, todo = {tuple(m)}, [m]
    while todo:
        cur = todo.pop()
        if tid in net.enabled(cur):
            return True
        for t in net.enabled(cur):
            nxt = net.fire(cur, t)
            if net.transition(t).choosable and tuple(nxt) not in seen:
                seen.add(tuple(nxt))
                todo.append(nxt)
    return False


@settings(max_examples=150, deadline=None)
@given(kinds_nets())
@example(loop(knock=True, put_back=True))  # L4 only with the world's help: rare at random
@example(loop(knock=True, pick=True))
def test_robot_levels_match_naive_definition(net: Net) -> None:
    try:
        ss = explore(net, max_states=200)
    except Unbounded:
        return
    if not ss.complete:
        return
    lv = liveness(ss)
    for t in net.transitions:
        if not t.choosable:
            assert t.id not in lv.robot_levels
            continue
        if t.kind == "recovery" or lv.levels[t.id] != "L4":
            assert lv.robot_levels[t.id] == lv.levels[t.id]
            continue
        alone = all(naive_robot_can_fire(net, m, t.id) for m in ss.markings)
        assert lv.robot_levels[t.id] == ("L4" if alone else "L3")
        if not alone:
            m = net.fire_sequence(net.initial, lv.robot_witness[t.id])[-1]
            assert not naive_robot_can_fire(net, m, t.id)
    judged = [t.id for t in net.transitions if t.choosable]
    expect = (all(lv.robot_levels[t] == "L4" for t in judged) if judged
              else all(v == "L4" for v in lv.levels.values()))
    assert lv.live == expect
