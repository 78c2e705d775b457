"""A run judged against the world's ground truth: did "goal reached" hold, was a stop right?

The robot's verdict comes from what its camera saw; a benchmark or a campaign wants to know
whether the world agreed. A world that can tell its ground truth has ``truth(previous=...)``
(:meth:`petrictl.run.simworld.SimWorld.truth`: the simulator's poses abstracted as the
robot's observations are, ``previous`` the states to apply the abstraction's hysteresis
from). A :class:`Referee` listens to a run's events while its world is open: at every look
it reads the truth (its own chain of truths as the hysteresis prior, never the robot's
camera states), and at the verdict the truth the run ended in. :func:`classify` then names
the run's outcome (:data:`OUTCOMES`): "goal reached" is judged by the truth at the end; a
stop for help by the truth at the look the robot stopped on (its last), since what came
after it — the person's correction, shown before a lesson was refused — changed the world
the robot was asking about. A world without ``truth`` cannot be judged: the referee says
so (``judged`` is False) and nothing is claimed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from petrictl.net import Net, ObjectState
from petrictl.run.loop import GOAL_REACHED, NEEDS_HELP, RunResult
from petrictl.run.world import Observation, covers, observe_marking

__all__ = ["OUTCOMES", "Referee", "classify"]

#: What the truth makes of a run: the goal held, "goal reached" said where the truth denies
#: it, a stop for help on a genuinely unknown state or on a known one, any other end.
OUTCOMES = ("goal", "wrong-goal", "stopped-right", "stopped-wrong", "gave-up")


def classify(result: RunResult, truth: Observation,
             looked: Observation | None = None) -> tuple[str, str]:
    """The run's outcome (one of :data:`OUTCOMES`) and its reason, judged against the ground
    truth ``truth`` of the world at the end of the run (strictly: a turned block is not at
    the goal); a stop for help against ``looked``, the truth at the robot's last look
    (default: ``truth``)."""
    goal = result.net.goal
    if result.verdict == GOAL_REACHED:
        if goal is not None and truth.marking is not None and covers(truth.marking, goal):
            return "goal", result.reason
        where = truth.describe_unknown() or "a marking other than the goal"
        return "wrong-goal", f"{result.reason} (ground truth: {where})"
    final = result.final
    if result.verdict != NEEDS_HELP:
        return "gave-up", result.reason
    truth = truth if looked is None else looked
    if final is None or not final.unknown or truth.known:
        return "stopped-wrong", f"{result.reason} (ground truth is a known marking)"
    seen, real = sorted(final.unknown), sorted(truth.unknown)
    if seen != real:
        return "stopped-wrong", (f"{result.reason} (the camera named {', '.join(seen)} "
                                 f"unknown, ground truth {', '.join(real)})")
    return "stopped-right", result.reason


class Referee:
    """A run's listener that reads the world's ground truth at each look and at the end.

    Made with the run's world (:attr:`petrictl.run.session.SessionConfig.referee` makes it
    once the world is); ``final`` is the truth the run ended in (None before the verdict,
    or when the world has no ``truth``), ``looked`` the truth at the run's last look.
    """

    def __init__(self, world: Any) -> None:
        self._truth = getattr(world, "truth", None)
        self._previous: Mapping[str, ObjectState | None] | None = None
        self.final: dict[str, ObjectState | None] | None = None
        self.looked: dict[str, ObjectState | None] | None = None

    @property
    def judged(self) -> bool:
        """True when the world told its truth at the end of the run."""
        return self.final is not None

    def __call__(self, event: Mapping[str, Any]) -> None:
        if self._truth is None or event.get("event") not in ("observation", "verdict"):
            return
        states = dict(self._truth(previous=self._previous))
        self._previous = states
        if event.get("event") == "verdict":
            self.final = states
        else:
            self.looked = states

    def outcome(self, result: RunResult, net: Net | None = None) -> tuple[str, str] | None:
        """:func:`classify` of ``result`` against the final truth (a stop: the truth at
        the last look), mapped onto ``net`` (default: the run's final net, lessons
        included); None when nothing was judged."""
        if self.final is None:
            return None
        net = net or result.net
        looked = None if self.looked is None else observe_marking(net, self.looked)
        return classify(result, observe_marking(net, self.final), looked)
