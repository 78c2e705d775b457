"""Running by level (run/levels.py): the sub-task of a flattened transition, named in the
run's account and story."""

from __future__ import annotations

from pathlib import Path

from petrictl.io import read_net
from petrictl.run.levels import level_of
from petrictl.run.log import ActionEvent, ErrorEvent
from petrictl.run.words import Narrator, run_story

NET = Path(__file__).resolve().parents[2] / "nets" / "hier12" / "net.yaml"


def test_level_of_a_flattened_transition():
    assert level_of("tower.t3") == "tower"
    assert level_of("tower.move_green.grasp") == "tower.move_green"
    assert level_of("t3") is None and level_of(None) is None
    assert level_of("a.b", sub_tasks=("tower",)) is None


def events():
    return [ActionEvent(step=1, index=1, transition="tower.t2", action=None, ok=True,
                        reason=None, landed=None),
            ErrorEvent(step=2, after="tower.t2", kind="known", observed="p6,p7",
                       expected="p7,p8", unknown=[])]


def test_the_account_and_the_story_name_the_sub_task():
    net = read_net(NET)
    lines: list[str] = []
    narrate = Narrator(net, lines.append)
    for e in events():
        narrate(e)
    assert lines[0].startswith("act 1: in sub-task tower: tower.t2 (move cyan to TC")
    assert lines[1].startswith("  in sub-task tower: error after tower.t2")
    story = run_story(events(), net)
    assert story[0] == "the robot did in sub-task tower: tower.t2 (move cyan to TC on purple)"
    assert story[1].startswith("in sub-task tower: after tower.t2 the robot saw")


def test_a_flat_net_is_told_as_before():
    lines: list[str] = []
    Narrator(None, lines.append)(ActionEvent(step=1, index=1, transition="t1", action=None,
                                             ok=True, reason=None, landed=None))
    assert lines == ["act 1: t1 (t1) -> ok"]
