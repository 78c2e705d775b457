"""How a skill knows the world: by the camera's looks, or by the simulator's ground truth.

One value chosen once (by the run layer's sense, :mod:`petrictl.run.sense`) and handed to
:meth:`petrictl.sim.robot.Robot.pick_and_place`, so the skill never works out for itself
which way it knows things:

- :class:`CameraSkillSense`: the skill starts from the last look (a
  :class:`~petrictl.sim.belief.Belief`, or a fresh one), checks itself by new looks, waits
  for the world to rest by image differencing, and runs with the world sealed
  (:meth:`petrictl.sim.world.World.sealed`: a read of ground truth raises);
- :data:`TRUTH`: the skill reads the simulator's poses and velocities (``--sense truth``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from petrictl.sim.belief import Belief
from petrictl.sim.layout import Layout
from petrictl.sim.person import FrameClock
from petrictl.sim.world import World

__all__ = ["TRUTH", "CameraSkillSense", "Look", "SkillSense", "TruthSkillSense"]

#: A look with the camera: where each object is seen now (the run layer gives it).
Look = Callable[[], Belief]


class SkillSense(Protocol):
    """What a skill knows the world by."""

    #: True when the skill knows the world by looking only (then :meth:`look` works).
    by_camera: bool

    def view(self, world: World) -> Layout:
        """The poses the skill starts from."""

    def look(self) -> Belief:
        """A new look (camera only)."""

    def rest(self, clock: FrameClock, seconds: float) -> bool:
        """Let the world come to rest, as this sense can tell (bounded by ``seconds``)."""

    def acting(self, world: World) -> contextlib.AbstractContextManager[None]:
        """The context the skill runs in (sealed for the camera)."""


@dataclass(frozen=True)
class TruthSkillSense:
    """The skill reads the simulator's truth: poses from the world, rest by velocities."""

    by_camera: bool = False

    def view(self, world: World) -> Layout:
        return world

    def look(self) -> Belief:
        raise RuntimeError("a skill that reads the truth takes no looks")

    def rest(self, clock: FrameClock, seconds: float) -> bool:
        return clock.settle(seconds)

    def acting(self, world: World) -> contextlib.AbstractContextManager[None]:
        return contextlib.nullcontext()


@dataclass(frozen=True)
class CameraSkillSense:
    """The skill knows the world by the camera: ``belief`` (the last look, or None for a
    fresh one) to start from, ``looker`` for new looks; it runs sealed."""

    looker: Look
    belief: Belief | None = None
    by_camera: bool = True

    def view(self, world: World) -> Layout:
        return self.belief if self.belief is not None else self.looker()

    def look(self) -> Belief:
        return self.looker()

    def rest(self, clock: FrameClock, seconds: float) -> bool:
        return clock.settle_seen(seconds)

    def acting(self, world: World) -> contextlib.AbstractContextManager[None]:
        return world.sealed()


#: The one truth sense (it has no state).
TRUTH = TruthSkillSense()
