"""Runs of the execution loop on the symbolic FakeWorld whose event streams, made by the
code before the belief (main at 6514d20^), are kept in tests/data/runs/confidence0.json:
``--confidence 0`` must give them unchanged (tests/run/test_belief_run.py). Written against
the API both have, so the same file makes the reference on the old code:

    PYTHONPATH=/tmp/old-main:tests python -P -c "import belief_scenarios as b; b.write()"
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from conftest import blocks3
from fakeworld import FakeLearner, FakeWorld

from petrictl.net import ObjectState
from petrictl.run.loop import Limits, execute
from petrictl.scenario.perturbation import perturbations_from_data
from petrictl.scenario.script import load_script

ROOT = Path(__file__).resolve().parent.parent
FIX_GREEN = ROOT / "nets" / "blocks3" / "demos" / "fix-green.yaml"
GOLDEN = Path(__file__).resolve().parent / "data" / "runs" / "confidence0.json"
#: Keys of an event that depend on the clock.
CLOCK = ("t", "seconds", "video_t")


class Hiding(FakeWorld):
    """A FakeWorld in which ``obj`` is not seen in the looks numbered in ``hidden_at``."""

    def __init__(self, net: Any, hidden_at: set[int], obj: str):
        super().__init__(net)
        self.hidden_at, self.obj, self.looks = hidden_at, obj, 0
        self.waits: list[float] = []

    def observe(self) -> Mapping[str, ObjectState | None]:
        self.looks += 1
        self.hidden = {self.obj} if self.looks in self.hidden_at else set()
        return self.states()

    def wait(self, seconds: float) -> None:
        self.waits.append(seconds)


def _perturb(*items: dict) -> Any:
    return perturbations_from_data({"perturbations": list(items)})


def scenarios() -> tuple[Any, dict[str, tuple[Any, dict[str, Any]]]]:
    """The net, and name -> (world, execute's keyword arguments but the limits)."""
    net = blocks3()
    misaligned = {"when": "during", "action": 3, "misplace": {"offset": [0.01, 0.0]}}
    taught = FakeWorld(net)
    return net, {
        "clean": (FakeWorld(net), {}),
        "moved-after-t1": (FakeWorld(net), {"perturbations": _perturb(
            {"when": "after", "action": 1, "move": [{"object": "blue", "to": "CL"}]})}),
        "misaligned-stop": (FakeWorld(net), {"perturbations": _perturb(misaligned)}),
        "misaligned-taught": (taught, {"perturbations": _perturb(misaligned),
                                       "on_unknown": lambda s: load_script(FIX_GREEN),
                                       "extender": FakeLearner(taught)}),
        "red-hidden-once": (Hiding(net, {2}, "red"), {}),
        "red-hidden-at-goal": (Hiding(net, set(range(4, 40)), "red"), {}),
        "slip": (FakeWorld(net), {"perturbations": _perturb(
            {"when": "during", "action": 2, "slip": True})}),
    }


def events(**limits: Any) -> dict[str, list[dict[str, Any]]]:
    """Each scenario's events (without the clock's keys), run with ``Limits(**limits)``."""
    out = {}
    net, runs = scenarios()
    for name, (world, kw) in runs.items():
        got: list[dict[str, Any]] = []
        execute(net, world, listener=got.append, limits=Limits(**limits), **kw)
        out[name] = [{k: v for k, v in e.items() if k not in CLOCK} for e in got]
    return json.loads(json.dumps(out, default=str).replace(str(ROOT), "ROOT"))


def write() -> None:
    """Write the reference streams (run this on the old code)."""
    GOLDEN.write_text(json.dumps(events(), indent=1, sort_keys=True) + "\n", encoding="utf-8")
