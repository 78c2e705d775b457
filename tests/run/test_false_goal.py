"""The camera never believes a false goal: the soak's episodes that ended "goal reached"
while the ground truth denied it (issue 25), replayed; the episodes that stopped for help
wrongly or gave up, replayed; and the soak's referee that judges the end of a run
with its own truth chain (issue 26)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest

from petrictl.io import read_net
from petrictl.net import ObjectState
from petrictl.run.loop import GOAL_REACHED

ROOT = Path(__file__).resolve().parents[2]


def _soak() -> Any:
    spec = importlib.util.spec_from_file_location("soak", ROOT / "benchmarks" / "soak.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _episode(tmp_path: Path, seed: int, k: int) -> dict[str, Any]:
    soak = _soak()
    return soak.episode(k, seed, tmp_path, "camera", soak.NET, "realistic")


@pytest.mark.slow  # the simulator
@pytest.mark.parametrize("seed, k, what", [
    (5, 7, "the robot's misplacement of green in t3 (offset (0.028, 0.019) m, yaw 5 deg) "
           "rolls the bar onto its side on its supports"),
    (1, 193, "green put down turned by about 9.5 deg on its supports, just past the turn "
             "threshold"),
])
def test_a_soak_episode_that_said_goal_wrongly_no_longer_does(tmp_path: Path, seed: int,
                                                              k: int, what: str) -> None:
    """World seed ``seed * 1000 + k`` with the realistic camera: the old camera saw the goal
    where the truth is not the goal. Now the run must end otherwise (or reach the real
    goal), and no look may believe a wrong marking."""
    row = _episode(tmp_path, seed, k)
    assert row["outcome"] != "crash", row.get("traceback")
    assert row["outcome"] != "wrong-goal", f"{what}: {row['reason']}"
    if row["verdict"] == GOAL_REACHED:
        assert row["outcome"] == "goal"
    wrong = [look for look in row["looks"] if look["verdict"].startswith("false-known")]
    assert not wrong, f"{what}: {wrong}"


@pytest.mark.slow  # the simulator
@pytest.mark.parametrize("seed, k, outcome, what", [
    (1, 34, "goal",
     "green put down turned 7.5 deg on its supports (the misplacement's 7.9 deg), 2 mm "
     "inside the edge of C: the scene camera and the wrist, each alone, cannot decide the "
     "turn; the two fused can"),
    (1, 65, "stopped-right",
     "the person pulls red from under the bar: green leans on blue, and blue, under it, "
     "is tipped 27 deg; the camera took blue, its top covered, as upright (a state the "
     "truth denies) and named only red and green"),
])
def test_a_soak_episode_that_ended_wrongly_now_ends_right(tmp_path: Path, seed: int, k: int,
                                                            outcome: str, what: str) -> None:
    """The soak stopped for help here wrongly (the truth was the goal, or other objects
    were in unknown states than those the robot named), or gave up on a task whose truth
    stayed known; now the run reaches the goal, or stops naming exactly the objects the
    truth has in unknown states."""
    row = _episode(tmp_path, seed, k)
    assert row["outcome"] != "crash", row.get("traceback")
    assert row["outcome"] == outcome, f"{what}: {row['outcome']}: {row['reason']}"
    wrong = [look for look in row["looks"] if look["verdict"].startswith("false-known")]
    assert not wrong, f"{what}: {wrong}"


@pytest.mark.slow  # the simulator
def test_the_robot_no_longer_grasps_beside_a_block_the_wrist_saw_cut_off(tmp_path: Path
                                                                          ) -> None:
    """Soak seed 1, episode 49: the wrist, looking at red, saw the bar at R cut by its
    image's edge, 33 mm off, and took it for the bar; the robot grasped beside it until it
    gave up. Now the frame's edge hides the bar from the wrist, every action succeeds, and
    the run does not give up (it ends asking whether red, the person's move having left it
    3 mm inside CR's hysteresis edge, is at CR: within the belief's doubt)."""
    row = _episode(tmp_path, 1, 49)
    assert row["outcome"] not in ("crash", "gave-up"), row["reason"]
    events = [json.loads(line) for line in Path(row["log"]).read_text().splitlines()]
    actions = [e for e in events if e["event"] == "action"]
    assert actions and all(e["ok"] for e in actions), [e["reason"] for e in actions]
    assert not [look for look in row["looks"] if look["verdict"].startswith("false-known")]


class _Inner:
    """A world whose camera and truth disagree: the camera sees green placed, the truth
    (with the previous states it is given) says turned; it records the priors it got."""

    def __init__(self) -> None:
        self.priors: list[Any] = []
        self.robot = type("R", (), {"pick_and_place": staticmethod(lambda *a, **k: None)})()
        self.placed = ObjectState("green", "C", ("blue", "red"), ())
        self.turned = ObjectState("green", "C", ("blue", "red"), (), (("pose", "turned"),))

    def _rest(self) -> dict[str, ObjectState]:
        return {"red": ObjectState("red", "CR", (), ("green",)),
                "blue": ObjectState("blue", "CL", (), ("green",))}

    def observe(self) -> dict[str, ObjectState | None]:
        return {**self._rest(), "green": self.placed}

    def truth(self, previous: Any = None) -> dict[str, ObjectState | None]:
        self.priors.append(previous)
        return {**self._rest(), "green": self.turned}


def test_the_referee_judges_the_end_with_its_own_truth_chain() -> None:
    soak = _soak()
    net = read_net(soak.NET)
    inner = _Inner()
    world = soak.JudgedWorld(inner, net)
    seen = world.observe()
    final = world.final_truth()
    # the prior of the final judgement is the referee's own last truth, never the camera's
    assert inner.priors[-1]["green"] == inner.turned != seen["green"]
    assert final.known is False and "green" in final.unknown


def test_a_false_goal_fails_the_soak() -> None:
    soak = _soak()
    base = {"outcomes": dict.fromkeys(soak.OUTCOMES, 0),
            "looks": {"false-known": 0, "false-known-turn": 0}}
    assert soak.passed(base)
    assert not soak.passed({**base, "outcomes": {**base["outcomes"], "wrong-goal": 1}})
    assert not soak.passed({**base, "looks": {"false-known": 0, "false-known-turn": 1}})


def test_the_judged_world_passes_the_loop_every_optional_world_method() -> None:
    """The soak's referee wraps the simulated world; every optional method the run loop
    calls on a world that has it (its belief, remembering a look, looking again from the
    wrist, waiting) must reach the inner world, or the soak would judge a robot other than
    a run's. (Without ``remember_look`` the soak's robot saw no motion and held no hidden
    block where it was last seen.)"""
    import re

    soak = _soak()
    loop = (ROOT / "petrictl" / "run" / "loop.py").read_text()
    optional = set(re.findall(r'getattr\(self\.world, "(\w+)"', loop))
    assert {"belief", "remember_look", "look_from", "wait"} <= optional
    calls: list[str] = []

    class Inner:
        robot = type("R", (), {"pick_and_place": staticmethod(lambda *a, **k: None)})()

        def __getattr__(self, name: str) -> Any:
            return lambda *args: calls.append(name)

    world = soak.JudgedWorld(Inner(), read_net(soak.NET))
    for name in sorted(optional):
        method = getattr(world, name, None)
        assert callable(method), f"the soak's world has no {name}"
        method(*([["red"]] if name == "look_from" else [0.5] if name == "wait" else []))
    assert sorted(calls) == sorted(optional)
