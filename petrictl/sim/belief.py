"""What the robot believes about where the objects are: the poses one look gave.

In camera mode (``--sense camera``, the default) the skills never ask the simulator where
a block is: they act on a :class:`Belief`, filled from one camera frame by perception (the
run layer does the filling: perception sits beside this package, not below it). A belief
is a :class:`~petrictl.sim.layout.Layout`, so the placement geometry (supports, free
spots, what is in the way) is the same code whether the poses are true or perceived.

Perception sees a block's centre and its yaw about the vertical (a box's yaw is known only
modulo its symmetry: a quarter turn for a square top, a half turn otherwise); a block it
does not see is *unseen*, and asking where it is raises :class:`Unseen`. Each seen pose
carries its position uncertainty (one standard deviation, metres) and, from a depth look,
the measured tilt and yaw with their standard errors (degrees).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from petrictl.scenario.scene import Scene
from petrictl.sim.layout import Layout, quat_from_yaw

__all__ = ["Belief", "Seen", "Unseen"]


class Unseen(LookupError):
    """The belief holds no pose for an object: the camera did not see it."""


@dataclass(frozen=True)
class Seen:
    """One object's perceived pose: box centre (x, y, z), yaw (radians) and the position's
    standard deviation (m); with depth, also the pose's angles and their one-sigma
    uncertainty, for a belief over its pose states.

    ``pose`` is the depth estimate's word (``upright``, ``lying``, ``tilted``,
    ``undecided``; the turn is the yaw's); ``up_axis`` the body axis found vertical (2: its
    base); ``tilt`` the top face's angle from horizontal and ``tilt_sigma`` its standard
    error (degrees, None: not measured, a box whose top is covered); ``yaw_sigma`` the
    yaw's standard error (degrees; infinite: the turn was not measured). The thresholds
    and how the uncertainty decides are in docs/learning.md ("The pose from depth").
    """

    position: tuple[float, float, float]
    yaw: float
    sigma: float = 0.005
    #: The full orientation (x, y, z, w) when depth saw it other than upright (a cup
    #: lying on its side); None: upright, turned by ``yaw``.
    quat: tuple[float, float, float, float] | None = None
    pose: str | None = None
    up_axis: int | None = None
    tilt: float | None = None
    tilt_sigma: float | None = None
    yaw_sigma: float = math.inf


def _matrix(q: Sequence[float]) -> np.ndarray:
    """The rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class Belief(Layout):
    """The poses of one look: ``seen`` maps each object to a :class:`Seen`, or None when
    the camera did not see it. Blocks are believed upright, turned by their yaw, unless
    depth saw them otherwise (``Seen.quat``: a cup lying on its side)."""

    def __init__(self, scene: Scene, seen: Mapping[str, Seen | None]):
        self.scene = scene
        self.seen = {n: seen.get(n) for n in scene.object_names}

    @classmethod
    def from_poses(cls, scene: Scene,
                   poses: Mapping[str, tuple[Sequence[float], float] | None],
                   sigma: float = 0.005) -> Belief:
        """A belief from ``{name: (centre, yaw) or None}``."""
        return cls(scene, {n: None if p is None else
                           Seen(tuple(float(v) for v in p[0]), float(p[1]), sigma)
                           for n, p in poses.items()})

    def located(self, name: str) -> bool:
        return self.seen.get(name) is not None

    def _seen(self, name: str) -> Seen:
        s = self.seen.get(name)
        if s is None:
            raise Unseen(f"{name} was not seen")
        return s

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        s = self._seen(name)
        q = quat_from_yaw(s.yaw) if s.quat is None else np.array(s.quat, float)
        return np.array(s.position, float), q

    def aabb(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        s = self._seen(name)
        h = self.half_extents(name)
        centre = np.array(s.position, float)
        if s.quat is not None:  # the box round it as it lies
            reach = np.abs(_matrix(s.quat)) @ h
            return centre - reach, centre + reach
        c, k = abs(math.cos(s.yaw)), abs(math.sin(s.yaw))
        reach = np.array([h[0] * c + h[1] * k, h[0] * k + h[1] * c, h[2]])
        return centre - reach, centre + reach

    def sigma(self, name: str) -> float:
        """The position uncertainty (m) of a seen object."""
        return self._seen(name).sigma
