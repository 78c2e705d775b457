"""Task soundness and the recovery check, on the paper's net, real models and bad nets.

Every violation's witness is replayed with the token game and must end in the marking the
violation names. A property-based test compares the verdicts and liveness levels with
naive definitions evaluated marking by marking.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pnml_plain import fms2, kanban
from statespace_plain import PlainUnbounded, plain_explore

from petrictl.analysis.soundness import (
    CYCLIC_RULES,
    RECOVERY_RULES,
    TASK_RULES,
    liveness_levels,
    recovery_check,
    task_soundness,
)
from petrictl.analysis.statespace import explore
from petrictl.errors import BudgetExceeded, InputError
from petrictl.io import read_net
from petrictl.net import Net, NetBuilder

ROOT = Path(__file__).resolve().parents[2]
BLOCKS3 = ROOT / "nets" / "blocks3" / "net.yaml"
BAD = ROOT / "nets" / "blocks3" / "bad-recovery.yaml"
DATA = ROOT / "tests" / "data" / "nets"


def replay(net: Net, witness: list[str]) -> dict[str, int]:
    """The marking after firing ``witness`` from the initial marking."""
    return net.marking_dict(net.fire_sequence(net.initial, witness)[-1])


def assert_witnesses(net: Net, report) -> None:
    for v in report.violations:
        assert replay(net, v.witness) == v.marking, v


def reaches_goal(net: Net, m: np.ndarray, goal: np.ndarray) -> bool:
    """Naive forward search along choosable transitions from ``m``."""
    seen = {tuple(m)}
    queue = deque([np.asarray(m)])
    while queue:
        cur = queue.popleft()
        if np.all(cur >= goal):
            return True
        for tid in net.enabled(cur):
            if net.transition(tid).choosable:
                nxt = net.fire(cur, tid)
                if tuple(nxt) not in seen:
                    seen.add(tuple(nxt))
                    queue.append(nxt)
    return False


# ----- task soundness ----------------------------------------------------------------------------
def test_blocks3_is_task_sound() -> None:
    report = task_soundness(read_net(BLOCKS3))
    assert report.sound
    assert report.rules == dict.fromkeys(TASK_RULES, "ok")
    assert report.states == 5 and report.edges == 5
    assert report.details["deadlocks"] == 1
    assert report.violations == []


def test_blocks3_partial_goal_and_a_wrong_goal() -> None:
    net = read_net(BLOCKS3)
    assert task_soundness(net, net.vector({"p9": 1})).sound
    report = task_soundness(net, net.marking("mu4"))
    assert not report.sound
    assert report.rules["option_to_complete"] == "violated"
    assert report.rules["no_deadlock_but_goal"] == "violated"
    assert report.rules["no_dead_transitions"] == "ok"
    stuck = next(v for v in report.violations if v.rule == "option_to_complete")
    assert stuck.marking == {"p7": 1, "p8": 1, "p9": 1}
    assert stuck.witness in (["t1", "t2", "t3"], ["t2", "t1", "t3"])
    assert_witnesses(net, report)


def test_philosophers_deadlock_with_witness() -> None:
    net = read_net(DATA / "philosophers3.yaml")
    report = task_soundness(net)
    assert not report.sound
    dl = next(v for v in report.violations if v.rule == "no_deadlock_but_goal")
    assert sorted(dl.witness) == ["take_left0", "take_left1", "take_left2"]
    assert dl.marking == {"left0": 1, "left1": 1, "left2": 1}
    assert net.enabled(net.vector(dl.marking)) == []
    assert report.rules["option_to_complete"] == "violated"
    assert_witnesses(net, report)


def test_unbounded_net_fails_bounded() -> None:
    net = read_net(DATA / "producer.yaml")
    report = task_soundness(net)
    assert not report.sound
    assert report.rules["bounded"] == "violated"
    assert report.rules["option_to_complete"] == "unknown"
    (v,) = report.violations
    assert v.rule == "bounded" and "buffer" in v.message
    m = net.fire_sequence(net.initial, v.witness)[-1]
    assert m[net.place_index["buffer"]] > net.initial[net.place_index["buffer"]]


def test_real_models_are_sound_with_the_initial_marking_as_goal() -> None:
    for net in (kanban(1), fms2()):
        report = task_soundness(net, net.initial)
        assert report.sound, report.violations
        assert report.details["deadlocks"] == 0
    assert task_soundness(kanban(1), kanban(1).initial).states == 160


def test_no_goal_checks_a_cyclic_net() -> None:
    for net in (kanban(1), fms2()):
        report = task_soundness(net)
        assert report.cyclic and tuple(report.rules) == CYCLIC_RULES
        assert report.sound, report.violations
        assert report.goal == net.marking_dict(net.initial)
    phil = read_net(ROOT / "nets" / "classic" / "philosophers.yaml")
    report = task_soundness(phil)
    assert report.cyclic and not report.sound
    assert report.rules == {"bounded": "ok", "reversible": "violated",
                            "no_dead_transitions": "ok", "no_deadlocks": "violated"}
    dl = next(v for v in report.violations if v.rule == "no_deadlocks")
    assert dl.marking == phil.marking_dict(phil.marking("deadlock"))
    assert_witnesses(phil, report)
    gen = read_net(ROOT / "nets" / "classic" / "generator.yaml")
    report = task_soundness(gen)
    assert report.cyclic and report.rules["bounded"] == "violated"
    assert {r for r, v in report.rules.items() if v == "unknown"} == set(CYCLIC_RULES[1:])


def test_cyclic_reversibility_is_exact_not_covering() -> None:
    """A net that piles tokens up still covers M0 but cannot return to it exactly."""
    b = NetBuilder("pile")
    b.add_place("a", tokens=1)
    b.add_place("b")
    b.add_transition("go")
    b.add_arc("a", "go")
    b.add_arc("go", "b")
    b.add_transition("back")
    b.add_arc("b", "back")
    b.add_arc("back", "a")
    net = b.build()
    assert task_soundness(net).sound
    b.add_transition("stop")
    b.add_arc("b", "stop")
    b.add_place("done")
    b.add_arc("stop", "done")
    net = b.build()
    report = task_soundness(net)
    (rev,) = [v for v in report.violations if v.rule == "reversible"]
    assert rev.marking == {"done": 1} and rev.witness == ["go", "stop"]
    assert report.rules["no_deadlocks"] == "violated"
    # the explicit goal 'initial' asks only for a marking covering M0: the same verdicts
    explicit = task_soundness(net, net.initial)
    assert not explicit.cyclic and explicit.rules["option_to_complete"] == "violated"
    # a stored goal wins over the cyclic default
    b.set_marking("goal", {"done": 1})
    assert not task_soundness(b.build()).cyclic


def _cyclic_loop(fix_to: str | None) -> Net:
    """a <-> b (go, back); with ``fix_to``, an outcome slip a -> c and a recovery c -> fix_to."""
    b = NetBuilder("loop")
    for p in ("a", "b"):
        b.add_place(p, tokens=int(p == "a"))
    for t, src, dst in (("go", "a", "b"), ("back", "b", "a")):
        b.add_transition(t)
        b.add_arc(src, t)
        b.add_arc(t, dst)
    if fix_to is not None:
        for p in ("c", fix_to):
            if p not in ("a", "b"):
                b.add_place(p)
        b.add_transition("slip", kind="outcome", outcome_of="go")
        b.add_arc("a", "slip")
        b.add_arc("slip", "c")
        b.add_transition("fix", kind="recovery")
        b.add_arc("c", "fix")
        b.add_arc("fix", fix_to)
    return b.build()


def test_recovery_check_without_goal_asks_for_the_initial_marking() -> None:
    base = _cyclic_loop(None)
    report = recovery_check(_cyclic_loop("a"), base)
    assert report.cyclic and report.sound, report.violations
    bad = _cyclic_loop("d")
    report = recovery_check(bad, base)
    assert report.cyclic and report.rules["option_to_complete"] == "violated"
    v = next(v for v in report.violations if v.rule == "option_to_complete")
    assert "initial marking is no longer reachable" in v.message
    assert_witnesses(bad, report)


def test_budget_is_exit_3() -> None:
    with pytest.raises(BudgetExceeded) as info:
        task_soundness(kanban(2), kanban(2).initial, max_states=100)
    assert info.value.exit_code == 3
    assert "markings" in str(info.value)


def test_dead_transition_reported() -> None:
    b = read_net(BLOCKS3).to_builder()
    b.add_place("q")
    b.add_transition("never")
    b.add_arc("q", "never")
    b.add_arc("never", "p9")
    net = b.build()
    report = task_soundness(net)
    assert report.rules["no_dead_transitions"] == "violated"
    assert [v.message.split()[1] for v in report.violations] == ["never"]


# ----- the recovery check ------------------------------------------------------------------------
def test_paper_vib_extension_passes() -> None:
    ext = read_net(DATA / "blocks3-vib.yaml")
    report = recovery_check(ext, read_net(BLOCKS3))
    assert report.sound, report.violations
    assert report.rules == dict.fromkeys(RECOVERY_RULES, "ok")
    assert report.states == 6  # Table III plus green tilted (p6, p7, p10)
    assert report.details["levels"]["extended"]["t4"] == "L1"
    assert report.details["levels"]["extended"]["t5"] == "L1"
    assert report.details["extended_invariants"]["object green"] == {
        "p2": 1, "p5": 1, "p9": 1, "p10": 1}
    # an order artefact of the base net, rightly broken by the recovery, is only reported
    assert {"p3": 1, "p6": 1, "p7": 1} in report.details["invariants_not_extended"]
    # and the extended net is task-sound on its own
    assert task_soundness(ext).sound


def test_bad_recovery_refused_by_option_to_complete() -> None:
    ext = read_net(BAD)
    report = recovery_check(ext, read_net(BLOCKS3))
    assert not report.sound
    assert [v.rule for v in report.violations] == ["option_to_complete"]
    (v,) = report.violations
    assert v.witness in (["t1", "t2", "t4"], ["t2", "t1", "t4"])
    assert v.marking == {"p6": 1, "p7": 1, "p10": 1}
    assert "error marking" in v.message
    assert not reaches_goal(ext, ext.vector(v.marking), ext.goal)
    assert_witnesses(ext, report)


def test_recovery_duplicating_an_object_breaks_rule_5() -> None:
    ext = read_net(DATA / "blocks3-dup-green.yaml")
    report = recovery_check(ext, read_net(BLOCKS3))
    assert [v.rule for v in report.violations] == ["invariants_kept"]
    (v,) = report.violations
    assert "green" in v.message and "t5" in v.message
    marked = {p for p in v.marking if ext.place(p).state.object == "green"}
    assert len(marked) == 2
    assert_witnesses(ext, report)


def test_unsafe_recovery_breaks_rule_1() -> None:
    ext = read_net(DATA / "blocks3-double-blue.yaml")
    report = recovery_check(ext, read_net(BLOCKS3))
    assert report.rules["bounds_kept"] == "violated"
    assert report.rules["invariants_kept"] == "violated"
    v = next(v for v in report.violations if v.rule == "bounds_kept")
    assert v.marking["p8"] == 2 and "p8" in v.message
    assert_witnesses(ext, report)


def test_dead_recovery_breaks_rule_3() -> None:
    report = recovery_check(read_net(DATA / "blocks3-dead-recovery.yaml"), read_net(BLOCKS3))
    assert [v.rule for v in report.violations] == ["new_transitions_fire"]
    assert "t6" in report.violations[0].message


def test_liveness_drop_breaks_rule_2() -> None:
    base = read_net(DATA / "loop-base.yaml")
    ext = read_net(DATA / "loop-dropped.yaml")
    report = recovery_check(ext, base)
    drops = [v for v in report.violations if v.rule == "liveness_kept"]
    assert {v.message.split()[1] for v in drops} == {"to_b", "to_a"}
    assert all("L4 to L3" in v.message for v in drops)
    assert drops[0].witness == ["drop", "pick"] and drops[0].marking == {"parked": 1}
    assert report.rules["option_to_complete"] == "violated"
    assert_witnesses(ext, report)
    good = recovery_check(read_net(DATA / "loop-recovered.yaml"), base)
    assert good.sound
    assert set(good.details["levels"]["extended"].values()) == {"L4"}


def test_not_an_extension_is_input_error() -> None:
    with pytest.raises(InputError, match="not an extension"):
        recovery_check(read_net(DATA / "loop-base.yaml"), read_net(BLOCKS3))
    b = read_net(BLOCKS3).to_builder()
    b.add_arc("t3", "p1")
    with pytest.raises(InputError, match="t3 has different arcs"):
        recovery_check(b.build(), read_net(BLOCKS3))


def test_unbounded_base_and_unbounded_extension() -> None:
    prod = read_net(DATA / "producer.yaml")
    with pytest.raises(InputError, match="unbounded"):
        recovery_check(prod, prod)
    b = read_net(BLOCKS3).to_builder()
    b.add_place("junk")
    b.add_transition("spin", kind="recovery")
    b.add_arc("p3", "spin")
    b.add_arc("spin", "p3")
    b.add_arc("spin", "junk")
    report = recovery_check(b.build(), read_net(BLOCKS3))
    assert report.rules["bounds_kept"] == "violated"
    assert "junk" in report.violations[0].message


# ----- against naive definitions on random nets --------------------------------------------------
@st.composite
def small_task_nets(draw: st.DrawFn) -> tuple[Net, np.ndarray]:
    """Small safe-ish nets (weights 1) with some outcome transitions and a random goal."""
    n_p = draw(st.integers(2, 5))
    n_t = draw(st.integers(1, 5))
    b = NetBuilder("random")
    for i in range(n_p):
        b.add_place(f"p{i}", tokens=draw(st.integers(0, 1)))
    pres = []
    for j in range(n_t):
        pre = draw(st.lists(st.integers(0, n_p - 1), min_size=1, max_size=2, unique=True))
        post = draw(st.lists(st.integers(0, n_p - 1), min_size=0, max_size=2, unique=True))
        match = [k for k, other in enumerate(pres) if other == sorted(pre)]
        outcome = bool(match) and draw(st.booleans())
        b.add_transition(f"t{j}", kind="outcome" if outcome else "action",
                         outcome_of=f"t{match[0]}" if outcome else None)
        pres.append(sorted(pre) if not outcome else None)
        for i in pre:
            b.add_arc(f"p{i}", f"t{j}")
        for i in post:
            b.add_arc(f"t{j}", f"p{i}")
    goal = np.array(draw(st.lists(st.integers(0, 1), min_size=n_p, max_size=n_p)))
    return b.build(), goal


def reaches_exactly(net: Net, m: np.ndarray, target: np.ndarray) -> bool:
    """Naive forward search along choosable transitions from ``m`` for ``target`` itself."""
    seen = {tuple(m)}
    todo = [np.asarray(m)]
    while todo:
        cur = todo.pop()
        if np.array_equal(cur, target):
            return True
        for tid in net.enabled(cur):
            nxt = net.fire(cur, tid)
            if net.transition(tid).choosable and tuple(nxt) not in seen:
                seen.add(tuple(nxt))
                todo.append(nxt)
    return False


def naive_levels(net: Net, ss) -> dict[str, str]:
    states = [tuple(m) for m in ss.markings]
    succ: dict[tuple, list[tuple[str, tuple]]] = {s: [] for s in states}
    for a, b, t in zip(ss.src, ss.dst, ss.tr, strict=True):
        succ[states[a]].append((net.transition_ids[t], states[b]))

    def reach(s: tuple) -> set[tuple]:
        seen, todo = {s}, [s]
        while todo:
            for _, n in succ[todo.pop()]:
                if n not in seen:
                    seen.add(n)
                    todo.append(n)
        return seen

    closure = {s: reach(s) for s in states}
    out = {}
    for tid in net.transition_ids:
        edges = [(s, n) for s in states for t, n in succ[s] if t == tid]
        if not edges:
            out[tid] = "L0"
        elif all(any(any(t == tid for t, _ in succ[r]) for r in closure[s]) for s in states):
            out[tid] = "L4"
        elif any(s in closure[n] for s, n in edges):
            out[tid] = "L3"
        else:
            out[tid] = "L1"
    return out


@settings(max_examples=120, deadline=None)
@given(small_task_nets())
def test_verdicts_match_naive_definitions(case: tuple[Net, np.ndarray]) -> None:
    net, goal = case
    try:
        ss = plain_explore(net, max_states=300)
    except PlainUnbounded:
        assert task_soundness(net, goal).rules["bounded"] == "violated"
        return
    if not ss.complete:
        return
    engine = explore(net)
    assert {tuple(m) for m in engine.markings} == {tuple(m) for m in ss.markings}
    assert engine.n_edges() == ss.n_edges()
    report = task_soundness(net, goal)
    stuck = [m for m in ss.markings if not reaches_goal(net, m, goal)]
    assert (report.rules["option_to_complete"] == "ok") == (not stuck)
    fired = {net.transition_ids[t] for t in ss.tr}
    assert (report.rules["no_dead_transitions"] == "ok") == (fired == set(net.transition_ids))
    bad_dead = [m for m in ss.markings if not net.enabled(m) and not np.all(m >= goal)]
    assert (report.rules["no_deadlock_but_goal"] == "ok") == (not bad_dead)
    assert liveness_levels(engine) == naive_levels(net, ss)
    assert_witnesses(net, report)
    # no goal stored: the cyclic check, reversibility to M0 exactly, no deadlock at all
    cyc = task_soundness(net)
    m0 = net.initial
    not_back = [m for m in ss.markings if not reaches_exactly(net, m, m0)]
    assert (cyc.rules["reversible"] == "ok") == (not not_back)
    dead_ends = [m for m in ss.markings if not net.enabled(m)]
    assert (cyc.rules["no_deadlocks"] == "ok") == (not dead_ends)
    assert cyc.rules["no_dead_transitions"] == report.rules["no_dead_transitions"]
    assert_witnesses(net, cyc)


def test_classic_example_nets() -> None:
    phil = read_net(ROOT / "nets" / "classic" / "philosophers.yaml")
    report = task_soundness(phil, phil.initial)
    assert report.rules["no_deadlock_but_goal"] == "violated"
    dl = next(v for v in report.violations if v.rule == "no_deadlock_but_goal")
    assert dl.marking == phil.marking_dict(phil.marking("deadlock"))
    assert len(dl.witness) == 5
    assert_witnesses(phil, report)
    gen = read_net(ROOT / "nets" / "classic" / "generator.yaml")
    report = task_soundness(gen, gen.initial)
    assert report.rules["bounded"] == "violated" and not report.sound


def _plain_loop(extra: list[tuple[str, str, dict[str, int], dict[str, int]]]) -> Net:
    """a <-> b without object states, plus extra (id, kind, in, out) transitions."""
    b = NetBuilder("plain")
    b.add_place("a", tokens=1)
    b.add_place("b")
    b.add_transition("go")
    b.add_transition("back")
    b.add_arc("a", "go")
    b.add_arc("go", "b")
    b.add_arc("b", "back")
    b.add_arc("back", "a")
    for tid, kind, pre, post in extra:
        for p in {**pre, **post}:
            if not b.has_node(p):
                b.add_place(p)
        b.add_transition(tid, kind=kind, outcome_of="go" if kind == "outcome" else None)
        for p, w in pre.items():
            b.add_arc(p, tid, w)
        for p, w in post.items():
            b.add_arc(tid, p, w)
    b.set_marking("goal", {"b": 1})
    return b.build()


def test_rule_5_on_nets_without_object_states() -> None:
    base = _plain_loop([])
    good = _plain_loop([("slip", "outcome", {"a": 1}, {"c": 1}),
                        ("fix", "recovery", {"c": 1}, {"b": 1})])
    report = recovery_check(good, base)
    assert report.sound and report.details["extended_invariants"] == {
        "invariant a + b": {"a": 1, "b": 1, "c": 1}}
    # a fix that also leaves a token in a spare place d pumps d on every round: unbounded
    pumped = _plain_loop([("slip", "outcome", {"a": 1}, {"c": 1}),
                          ("fix", "recovery", {"c": 1}, {"b": 1, "d": 1})])
    report = recovery_check(pumped, base)
    assert report.rules["bounds_kept"] == "violated" and "d" in report.violations[0].message
    assert report.rules["invariants_kept"] == "unknown" and not report.sound
    # a "fix" that throws the part away: bounded, but a + b is lost (and the goal too)
    lost = _plain_loop([("slip", "outcome", {"a": 1}, {"c": 1}),
                        ("discard", "recovery", {"c": 1}, {})])
    report = recovery_check(lost, base)
    assert report.rules["invariants_kept"] == "violated"
    assert report.rules["option_to_complete"] == "violated"
    v = next(v for v in report.violations if v.rule == "invariants_kept")
    assert "invariant a + b does not extend" in v.message and "slip" in v.message
    assert v.witness == ["slip"] and v.marking == {"c": 1}
    assert_witnesses(lost, report)
