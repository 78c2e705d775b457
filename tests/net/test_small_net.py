"""The tests' compact net constructor (tests/nets_small.py) builds what NetBuilder builds."""

from __future__ import annotations

import re

import pytest
from nets_small import small_net

from petrictl.net import NetBuilder


def test_same_net_as_the_builder_makes() -> None:
    b = NetBuilder("n")
    b.add_place("a", tokens=2)
    b.add_place("b")
    b.add_place("c")
    b.add_transition("go", cost=0.5)
    b.add_arc("a", "go", 2)
    b.add_arc("go", "b")
    b.add_transition("slip", kind="outcome", outcome_of="go")
    b.add_arc("a", "slip", 2)
    b.add_arc("slip", "c", 3)
    b.add_transition("storm", kind="disturbance")
    b.add_arc("storm", "c")
    want = b.build()
    got = small_net("a=2 b c", {"go": "2*a -> b", "slip": "2*a -> 3*c", "storm": "-> c"},
                    kinds={"slip": "outcome of go", "storm": "disturbance"},
                    costs={"go": 0.5})
    assert got.same_as(want)
    assert got.place_ids == ("a", "b", "c")
    assert got.transition("slip").outcome_of == "go" and got.transition("go").cost == 0.5
    assert got.marking_dict(got.fire(got.initial, "go")) == {"b": 1}


@pytest.mark.parametrize("places, transitions, kw, words", [
    ("a", {"t": "a -> b"}, {}, "place 'b' is not declared"),
    ("a", {"t": "a b"}, {}, "has no '->'"),
    ("a=x", {}, {}, "bad place 'a=x'"),
    ("a", {"t": "a ->"}, {"kinds": {"u": "disturbance"}}, "unknown transitions: ['u']"),
    ("a", {"t": "a ->"}, {"costs": {"u": 2.0}}, "unknown transitions: ['u']"),
])
def test_mistakes_in_a_spec_are_named(places, transitions, kw, words) -> None:
    with pytest.raises(ValueError, match=re.escape(words)):
        small_net(places, transitions, **kw)
