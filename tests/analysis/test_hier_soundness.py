"""The compositional check of a hierarchical net (petrictl.analysis.hier) agrees with the
check of its flattened net, says which it used, and checks a part used twice once."""

from __future__ import annotations

from conftest import NETS
from hier_strategies import Shape, compositions, sound_shapes
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from petrictl.analysis.hier import hier_soundness, split_components
from petrictl.analysis.soundness import task_soundness
from petrictl.io import read_hier_net
from petrictl.io.hier import HierNet, Refinement

_SETTINGS = settings(max_examples=120, deadline=None,
                     suppress_health_check=[HealthCheck.too_slow])


@_SETTINGS
@given(compositions())
def test_compositional_verdict_equals_the_flattened_one(h: HierNet) -> None:
    flat = task_soundness(h.flat())
    report = hier_soundness(h)
    assert report.sound == flat.sound, report.details["reason"]
    if report.details["compositional"]:
        assert report.sound  # the rules only ever conclude "sound"


@_SETTINGS
@given(compositions(mutate=False))
def test_compositions_of_sound_parts_are_checked_from_the_parts(h: HierNet) -> None:
    """Unmutated: every part is sound and safe, so no fallback but the documented ones."""
    report = hier_soundness(h)
    assert report.sound
    reason = report.details["reason"]
    assert report.details["compositional"] or "single-entry" in reason or \
        "entry place" in reason, reason


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_a_parallel_top_is_checked_component_by_component(data: st.DataObject) -> None:
    """Two independent sound nets side by side: sound from the parts, two components."""
    a, b = data.draw(sound_shapes("a")), data.draw(sound_shapes("b"))
    both = Shape("ab")
    for s, tag in ((a, "a"), (b, "b")):
        both.places += [tag + p for p in s.places]
        both.transitions.update({tag + t: ([tag + p for p in i], [tag + p for p in o])
                                 for t, (i, o) in s.transitions.items()})
        both.initial += [tag + p for p in s.initial]
        both.goal += [tag + p for p in s.goal]
    net = both.build()
    assert len(split_components(net)) == 2
    tid = next(t for t in net.transition_ids if t.startswith("a")
               and len(net.preset(t)) == len(net.postset(t)) == 1)
    report = hier_soundness(HierNet(net, {tid: _single(net, tid)}))
    assert report.sound and report.details["compositional"], report.details["reason"]
    assert "parallel product" in report.details["reason"]


def _single(net, tid: str) -> Refinement:
    """``tid`` refined by the smallest sound sub-net (one transition)."""
    s = Shape(f"sub_{tid}")
    i, o = s.fresh("p"), s.fresh("p")
    s.transitions["u"] = ([i], [o])
    s.initial, s.goal = [i], [o]
    (pin,), (pout,) = net.preset(tid), net.postset(tid)
    return Refinement(tid, HierNet(s.build()), {i: pin}, {o: pout})


def test_the_shipped_task_is_sound_from_its_parts() -> None:
    h = read_hier_net(NETS / "hier" / "task.yaml")
    report = hier_soundness(h)
    assert report.sound and report.details["compositional"]
    assert report.details["reason"].startswith("compositional: ")
    assert task_soundness(h.flat()).sound


def test_an_unsound_sub_net_falls_back_to_the_flattened_net_with_its_witness() -> None:
    top = Shape("top")
    i, o = top.fresh("p"), top.fresh("p")
    top.transitions["t"] = ([i], [o])
    top.initial, top.goal = [i], [o]
    sub = Shape("bad")
    a, b, dead = sub.fresh("p"), sub.fresh("p"), sub.fresh("p")
    sub.transitions.update({"ok": ([a], [b]), "oops": ([a], [dead])})
    sub.initial, sub.goal = [a], [b]
    h = HierNet(top.build(), {"t": Refinement("t", HierNet(sub.build()), {a: i}, {b: o})})
    report = hier_soundness(h)
    assert not report.sound and not report.details["compositional"]
    assert report.details["reason"] == "flattened: part bad of 'bad' (refining net 'top':t) " \
        "is not sound"
    assert any(v.witness == ["t.oops"] for v in report.violations)


def test_a_shared_input_of_a_multi_entry_refinement_falls_back() -> None:
    """Why the seam rule: the top (t takes x and y; or u takes y and then v takes x) and the
    sub-net (s1 takes x, s2 takes y) are sound and safe, yet the flattened net is not: s1
    starts on x, u takes y, and both wait for ever. The rule sends it to the flat check."""
    top = Shape("top")
    x, y, z, w = (top.fresh("p") for _ in range(4))
    top.transitions.update({"t": ([x, y], [z]), "u": ([y], [w]), "v": ([x, w], [z])})
    top.initial, top.goal = [x, y], [z]
    sub = Shape("two")
    a, b, c, d = (sub.fresh("p") for _ in range(4))
    sub.transitions.update({"s1": ([a], [c]), "s2": ([c, b], [d])})
    sub.initial, sub.goal = [a, b], [d]
    assert task_soundness(top.build()).sound and task_soundness(sub.build()).sound
    h = HierNet(top.build(), {"t": Refinement("t", HierNet(sub.build()), {a: x, b: y},
                                              {d: z})})
    report = hier_soundness(h)
    assert not report.details["compositional"]
    assert "t of net 'top' is not single-entry and shares its input place" in \
        report.details["reason"]
    assert not report.sound and not task_soundness(h.flat()).sound
    assert any(v.witness == ["t.s1", "u"] for v in report.violations)


def test_a_sub_net_used_twice_is_checked_once() -> None:
    top = Shape("top")
    p0, p1, p2 = (top.fresh("p") for _ in range(3))
    top.transitions.update({"t1": ([p0], [p1]), "t2": ([p1], [p2])})
    top.initial, top.goal = [p0], [p2]
    net = top.build()
    cache: dict = {}
    h = HierNet(net, {"t1": _single(net, "t1"), "t2": _single(net, "t2")})
    report = hier_soundness(h, cache=cache)
    assert report.details["compositional"]
    assert len(report.details["parts"]) == 2  # the top and the one sub-net, not three
    assert "1 from the cache" in report.details["reason"]
    again = hier_soundness(h, cache=cache)
    assert again.details["parts"] == [] and "3 from the cache" in again.details["reason"]


def test_the_part_cache_on_disk_spares_the_next_check(tmp_path) -> None:
    h = read_hier_net(NETS / "hier" / "task.yaml")
    first = hier_soundness(h, cache_dir=tmp_path)
    # 6 parts, 4 structures: the top's two components (one transition each) are alike, and
    # so are the line's two moves: each structure is checked once
    assert len(first.details["parts"]) == 4 and len(list(tmp_path.glob("*.json"))) == 4
    assert "(2 from the cache)" in first.details["reason"]
    second = hier_soundness(h, cache_dir=tmp_path)  # a new process would see the same
    assert second.sound and second.details["parts"] == []
    assert "(6 from the cache)" in second.details["reason"]
    for f in tmp_path.glob("*.json"):  # damaged files are checked again, then rewritten
        f.write_text("{not json")
    third = hier_soundness(h, cache_dir=tmp_path)
    assert third.sound and len(third.details["parts"]) == 4
    assert hier_soundness(h, cache_dir=tmp_path).details["parts"] == []


@_SETTINGS
@given(compositions())
def test_the_small_search_decides_each_part_as_the_engine_does(h: HierNet) -> None:
    """small_verdict against task_soundness (and the graph's safety and proper completion)
    on every level of random compositions, mutated ones included."""
    from petrictl.analysis.hier import _space_facts, small_verdict
    levels = [h.net, *(sub.net for _, sub in h.parts())]
    for net in [c for lv in levels for c in split_components(lv)]:
        small = small_verdict(net)
        if small is None:
            continue
        engine = task_soundness(net)
        assert small == (engine.sound, small[1], engine.states)
        facts: dict[str, bool] = {}
        task_soundness(net, on_space=_space_facts(net, net.goal, facts))
        assert facts["safe"] and facts["proper"] == small[1]


def test_a_sub_task_for_other_objects_is_checked_once() -> None:
    """The cache key is the structure: two parts alike but for their ids share a verdict."""
    from petrictl.analysis.hier import structure_hash
    a, b = (split_components(read_hier_net(NETS / "hier" / "sub" / "line.yaml").net))
    assert a.place_ids != b.place_ids and structure_hash(a) == structure_hash(b)
    tower = read_hier_net(NETS / "hier" / "sub" / "tower.yaml").net
    assert structure_hash(tower) != structure_hash(a)
