"""The AHA failure modes as fault kinds: miss, wrong-object, skip, reorder, in perturbation
files and fault models, each mapped to its mode."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import blocks3

from petrictl.errors import FormatError
from petrictl.scenario.faults import (
    FAILURE_MODES,
    FAULT_KINDS,
    draw_faults,
    failure_mode,
    parse_faults,
)
from petrictl.scenario.perturbation import ActionFault, parse_perturbations

NEW = ("miss", "wrong-object", "skip", "reorder", "no-rotate")


def test_the_seven_modes_and_every_kind_maps_to_one():
    assert FAILURE_MODES == ("no-grasp", "slip", "translation", "rotation", "no-rotation",
                             "wrong-sequence", "wrong-object")
    for kind in FAULT_KINDS:
        assert failure_mode(kind) in (*FAILURE_MODES, "disturbance")
    assert [failure_mode(k) for k in (*NEW, "rotate")] == [
        "no-grasp", "wrong-object", "wrong-sequence", "wrong-sequence", "no-rotation",
        "rotation"]
    # every mode has a kind of its own
    assert {failure_mode(k) for k in FAULT_KINDS} == {*FAILURE_MODES, "disturbance"}
    assert failure_mode("move-off") == "disturbance" and failure_mode("drop") == "slip"
    with pytest.raises(ValueError, match="unknown fault kind"):
        failure_mode("teleport")


def test_the_new_kinds_in_a_perturbation_file_round_trip_and_make_one_fault():
    plan = parse_perturbations("""
perturbations:
  - {when: during, action: 1, miss: true}
  - {when: during, action: 2, wrong-object: {object: red}}
  - {when: during, action: t3, wrong-object: true}
  - {when: during, action: 1, skip: true}
  - {when: during, action: 1, reorder: true}
  - {when: during, action: 2, no-rotate: true}
""")
    kinds = [p.kind for p in plan.items]
    assert kinds == ["miss", "wrong-object", "wrong-object", "skip", "reorder", "no-rotate"]
    again = parse_perturbations(__import__("yaml").safe_dump(plan.to_dict()))
    assert again.items == tuple(p for p in again.items) and \
        [p.to_dict() for p in again.items] == [p.to_dict() for p in plan.items]
    assert plan.items[1].object == "red" and plan.items[2].object is None
    assert all(p.describe() for p in plan.items)
    first = ActionFault.of(plan.take("during", 1, "t1"))
    assert first.miss and first.skip and not first.wrong_object
    second = ActionFault.of(plan.take("during", 2, "t2"))
    assert second.wrong_object and second.instead == "red" and second.no_rotate
    assert second.carry_free.no_rotate  # a re-grasp still leaves the turn out


@pytest.mark.parametrize("entry, message", [
    ("{when: during, action: 1, miss: yes please}", "write 'miss: true'"),
    ("{when: after, action: 1, skip: true}", "'skip' happens 'during' an action"),
    ("{when: before, reorder: true}", "can happen before the run"),
    ("{when: during, action: 1, wrong-object: {object: 3}}", "'wrong-object.object' must be"),
    ("{when: during, action: 1, wrong-object: {thing: red}}", "thing"),
])
def test_bad_new_kinds_are_refused_with_file_and_line(entry, message):
    text = f"perturbations:\n  - {{when: during, action: 1, slip: true}}\n  - {entry}\n"
    with pytest.raises(FormatError, match=message) as info:
        parse_perturbations(text, "p.yaml")
    assert str(info.value).startswith("p.yaml:3:")


def test_a_wrong_object_naming_no_object_of_the_scene_is_refused():
    from petrictl.scenario.scene import load_scene

    plan = parse_perturbations("perturbations:\n"
                               "  - {when: during, action: 1, wrong-object: {object: mauve}}\n",
                               "p.yaml")
    with pytest.raises(FormatError, match="no object 'mauve'") as info:
        plan.check(load_scene("nets/blocks3/scene.yaml"), source="p.yaml")
    assert str(info.value).startswith("p.yaml:2:")


def test_a_fault_model_draws_the_new_kinds_as_perturbations_that_parse():
    model = parse_faults("""petrictl_faults: 1
faults_per_episode: 4
actions: [1, 3]
kinds:
  - {kind: miss}
  - {kind: wrong-object, objects: [blue]}
  - {kind: skip}
  - {kind: reorder}
  - {kind: no-rotate}
  - {kind: rotate, yaw: [20, 30]}
""", "f.yaml")
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(20):
        entries, kinds = draw_faults(model, rng, blocks3(), ["L", "R", "C", "CL", "CR"])
        seen.update(kinds)
        plan = parse_perturbations(__import__("yaml").safe_dump({"perturbations": entries}))
        for p, kind in zip(plan.items, kinds, strict=True):
            assert p.when == "during"
            if kind == "rotate":  # on target, turned: a misplacement with no offset
                assert p.kind == "misplace" and p.offset == (0.0, 0.0)
                assert 20 <= abs(p.yaw) <= 30
                continue
            assert p.kind == kind
            if kind == "wrong-object":
                assert p.object == "blue"
    assert seen == {*NEW, "rotate"}


@pytest.mark.parametrize("kind", (*NEW, "rotate"))
def test_the_new_kinds_happen_during_an_action_only(kind):
    text = f"petrictl_faults: 1\nkinds:\n  - {{kind: {kind}, when: [after]}}\n"
    with pytest.raises(FormatError, match=f"'when' of {kind} is one or more of during") as info:
        parse_faults(text, "f.yaml")
    assert str(info.value).startswith("f.yaml:3:")
