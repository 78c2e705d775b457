"""Collision-checked carries: the hand's path, with the block in it, against the other objects
and the table, and a planner for when the path would hit something.

Everything here is plain geometry on NumPy arrays (no PyBullet), so it is cheap to test. The
world is a set of upright :class:`Box` es (centre, half extents, a turn about the vertical):
the objects other than the carried one. What moves with the hand is a :class:`Held` set of
boxes given in the hand's frame: the carried block, the two fingers closed on it and the
hand's body (:func:`held_geometry` builds it from the Panda's measured sizes, which
``sim/robot.py`` passes in). A path is one hand position per video frame, and the hand turns
from ``yaw0`` to ``yaw1`` along it on the same min-jerk schedule as the robot's Cartesian
motion (:func:`carry_yaws`), so what is checked is what the arm will do.

:func:`collisions` says which stretches of a path touch an obstacle (grown by a margin) or
come closer to the table than the margin; the path is checked between its samples too, every
few millimetres. :func:`plan_carry` returns a path that is free, or says there is none:

1. a free path is returned unchanged (the learned motion model's shape is kept whole);
2. else the colliding stretches are *raised*: a smooth bump lifts just those stretches over
   the obstacles they hit (the path keeps its shape and timing elsewhere), a few rounds;
3. else the stretch between the last free sample before the first hit and the first free
   sample after the last hit is planned with OMPL's RRT-Connect in the hand's position space,
   with a check that holds for any turn of the hand (a vertical cylinder around its axis),
   shortened and smoothed by OMPL's path simplifier, and spliced into the path;
4. the result is checked again, exactly, on the schedule it will run at; a path that still
   hits something is never returned: the verdict is then "no collision-free carry".

Every step is bounded: rounds of raising, OMPL's planning time, and the whole call.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from petrictl.scenario.scene import Part
from petrictl.sim.person import min_jerk

__all__ = ["HEADROOM", "Box", "CarryPlan", "HandShape", "Held", "carry_yaws", "collisions",
           "held_geometry", "held_sideways", "part_boxes", "plan_carry", "rects_overlap_many",
           "turn_sweep"]

#: Spacing (m) at which a path is checked between its samples.
CHECK_STEP = 0.004
#: Clearance kept from obstacles and the table while carrying (m).
MARGIN = 0.01
#: Raising: how far before and after a colliding stretch the bump starts (m of path).
RAMP = 0.05
#: Raising rounds before the planner is asked.
RAISE_ROUNDS = 6
#: OMPL's planning time for one carry (s).
PLAN_SECONDS = 1.0
#: How far a carry may rise above its start and end to pass over what is in the way (m).
HEADROOM = 0.25


@dataclass(frozen=True)
class Box:
    """An upright box turned by ``yaw`` (rad) about the vertical: centre xyz, half extents."""

    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float = 0.0
    name: str = ""

    @property
    def top(self) -> float:
        """Height of the box's top face."""
        return self.centre[2] + self.half[2]


def part_boxes(parts: Sequence[Part], centre: Sequence[float], yaw: float,
               name: str) -> list[Box]:
    """An upright object's rigid pieces (:meth:`SceneObject.parts`: a container's floor
    and each of its walls) as obstacle boxes, its body at ``centre`` turned by ``yaw``; a
    round piece (a bowl's floor) by the square round it. So a carry, and the lowering into
    a container, are checked against each wall, not against the box round the container
    (which would leave no room inside it). Each box is named ``name`` (``name floor`` for
    the floor, the first piece of a container)."""
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for k, part in enumerate(parts):
        x, y, z = part.centre
        label = f"{name} floor" if k == 0 and len(parts) > 1 else name
        out.append(Box((centre[0] + c * x - s * y, centre[1] + s * x + c * y, centre[2] + z),
                       part.half, yaw + part.yaw, label))
    return out


@dataclass(frozen=True)
class Held:
    """What moves with the hand: boxes in the hand's frame (``centre`` is the offset from the
    hand position in a frame turned by the hand's yaw, ``yaw`` the turn relative to it)."""

    boxes: tuple[Box, ...]

    def at(self, pos: Sequence[float], yaw: float) -> list[Box]:
        """The boxes in the world with the hand at ``pos``, turned by ``yaw``."""
        c, s = math.cos(yaw), math.sin(yaw)
        out = []
        for b in self.boxes:
            ox, oy, oz = b.centre
            out.append(Box((pos[0] + c * ox - s * oy, pos[1] + s * ox + c * oy, pos[2] + oz),
                           b.half, yaw + b.yaw, b.name))
        return out

    @property
    def radius(self) -> float:
        """Horizontal reach of any part from the hand's axis, whatever the hand's turn."""
        return max(math.hypot(b.centre[0], b.centre[1]) + math.hypot(b.half[0], b.half[1])
                   for b in self.boxes)

    @property
    def below(self) -> float:
        """How far the lowest part reaches below the hand position (m)."""
        return max(b.half[2] - b.centre[2] for b in self.boxes)

    @property
    def above(self) -> float:
        """How far the highest part reaches above the hand position (m)."""
        return max(b.centre[2] + b.half[2] for b in self.boxes)


@dataclass(frozen=True)
class HandShape:
    """The hand's collision sizes (m), as measured on the Panda (``sim/robot.py``): the
    fingertips end ``fingertip_above`` the grasp frame, a finger is ``finger_thickness``
    along the closing axis and ``finger_width`` across it, the hand's body starts
    ``hand_above`` the grasp frame with half sizes ``hand_half`` (along the closing axis,
    across it) and is ``hand_height`` tall."""

    fingertip_above: float
    finger_thickness: float
    finger_width: float
    hand_above: float
    hand_half: tuple[float, float]
    hand_height: float = 0.07


def held_geometry(hand: HandShape, block_offset: Sequence[float],
                  block_half: Sequence[float], block_yaw: float, grip: float) -> Held:
    """The carried block and the hand around it, in the hand's frame.

    ``block_offset`` is the block's centre from the hand position in the hand's yaw frame,
    ``block_half`` its half extents (x, y along its own turn ``block_yaw`` relative to the
    hand; z vertical), ``grip`` the half gap between the closed fingers. The fingers close
    along the hand's y axis (its yaw - 90 deg), so in this frame they sit at ``y = ±(grip +
    thickness / 2)`` and the hand's body is long along y.
    """
    f_lo, f_hi = hand.fingertip_above, hand.hand_above
    fz = ((f_lo + f_hi) / 2, (f_hi - f_lo) / 2)
    reach = grip + hand.finger_thickness / 2
    fingers = tuple(Box((0.0, sgn * reach, fz[0]),
                        (hand.finger_width / 2, hand.finger_thickness / 2, fz[1]), 0.0,
                        "finger") for sgn in (-1.0, 1.0))
    body = Box((0.0, 0.0, hand.hand_above + hand.hand_height / 2),
               (hand.hand_half[1], hand.hand_half[0], hand.hand_height / 2), 0.0, "hand")
    block = Box(tuple(float(v) for v in block_offset), tuple(float(v) for v in block_half),
                float(block_yaw), "block")
    return Held((block, *fingers, body))


def held_sideways(hand: HandShape, block_offset: Sequence[float] | None,
                  block_half: Sequence[float], grip: float) -> Held:
    """An upright cup and the hand round it with the hand *pointing sideways* (its approach
    axis horizontal, the fingers closing across the cup at its side): how the stand-up
    skill puts a cup down upright and draws the hand back (``sim/robot.py``).

    The frame is turned by the hand's approach direction: x along the approach (towards
    the fingertips), y along the closing axis, z up. The fingers lie behind the grasp frame
    from ``fingertip_above`` to ``hand_above`` along x, ``finger_width`` tall; the hand's
    body lies behind them, long along the closing axis and ``hand_half[1]`` high either side
    of the grasp frame. ``block_offset`` is the cup's centre from the hand position in this
    frame (None: the hand has let go, no cup), ``block_half`` its half extents (x, y, z),
    ``grip`` the half gap between the fingers. Every part is an upright box in this frame,
    so :func:`collisions` checks it as it checks a carry.
    """
    f_lo, f_hi = hand.fingertip_above, hand.hand_above
    reach = grip + hand.finger_thickness / 2
    fingers = tuple(Box((-(f_lo + f_hi) / 2, sgn * reach, 0.0),
                        ((f_hi - f_lo) / 2, hand.finger_thickness / 2, hand.finger_width / 2),
                        0.0, "finger") for sgn in (-1.0, 1.0))
    body = Box((-(hand.hand_above + hand.hand_height / 2), 0.0, 0.0),
               (hand.hand_height / 2, hand.hand_half[0], hand.hand_half[1]), 0.0, "hand")
    if block_offset is None:
        return Held((*fingers, body))
    block = Box(tuple(float(v) for v in block_offset), tuple(float(v) for v in block_half),
                0.0, "block")
    return Held((block, *fingers, body))


def turn_sweep(reach: float, below: float) -> Held:
    """One box that holds everything a hand turning about its position can sweep:
    ``reach`` (m) round it on every side and above, ``below`` under it (what hangs lowest
    while it turns). Checked free of obstacles before the stand-up turns the hand, since
    the turning parts are not upright boxes."""
    return Held((Box((0.0, 0.0, (reach - below) / 2), (reach, reach, (reach + below) / 2),
                     0.0, "turn"),))


def carry_yaws(m: int, yaw0: float, yaw1: float) -> np.ndarray:
    """The hand's yaw at each of ``m`` path samples: the robot's Cartesian schedule."""
    s = min_jerk(np.arange(1, m + 1) / m)
    return yaw0 + (yaw1 - yaw0) * s


def rects_overlap_many(c1: np.ndarray, h1: Sequence[float], yaw1: np.ndarray,
                       c2: Sequence[float], h2: Sequence[float], yaw2: float) -> np.ndarray:
    """Separating-axis test of many rectangles (centres ``c1`` (m, 2), yaws ``yaw1`` (m,), one
    half size ``h1``) against one (``c2``, ``h2``, ``yaw2``): True where they overlap
    (touching edges count as apart)."""
    c1 = np.asarray(c1, float).reshape(-1, 2)
    yaw1 = np.broadcast_to(np.asarray(yaw1, float), (len(c1),))
    d = np.asarray(c2, float)[None, :] - c1
    u1 = np.stack([np.cos(yaw1), np.sin(yaw1)], axis=1)
    v1 = np.stack([-np.sin(yaw1), np.cos(yaw1)], axis=1)
    u2 = np.array([math.cos(yaw2), math.sin(yaw2)])
    v2 = np.array([-math.sin(yaw2), math.cos(yaw2)])
    overlap = np.ones(len(c1), bool)
    for ax in (u1, v1, np.broadcast_to(u2, u1.shape), np.broadcast_to(v2, u1.shape)):
        r1 = h1[0] * np.abs(np.sum(u1 * ax, axis=1)) + h1[1] * np.abs(np.sum(v1 * ax, axis=1))
        r2 = h2[0] * np.abs(ax @ u2) + h2[1] * np.abs(ax @ v2)
        overlap &= np.abs(np.sum(d * ax, axis=1)) < r1 + r2
    return overlap


def _dense(path: np.ndarray, yaws: np.ndarray, step: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The path sampled every ``step`` m at most: points, yaws, and the index of the segment
    (or sample) each dense point belongs to."""
    pts, ys, seg = [path[:1]], [yaws[:1]], [np.zeros(1, int)]
    for i in range(1, len(path)):
        k = max(1, math.ceil(float(np.linalg.norm(path[i] - path[i - 1])) / step))
        t = np.arange(1, k + 1) / k
        pts.append(path[i - 1] + (path[i] - path[i - 1]) * t[:, None])
        ys.append(yaws[i - 1] + (yaws[i] - yaws[i - 1]) * t)
        seg.append(np.full(k, i))
    return np.concatenate(pts), np.concatenate(ys), np.concatenate(seg)


def _hits_dense(pts: np.ndarray, ys: np.ndarray, held: Held, obstacles: Sequence[Box],
                table_z: float | None, margin: float) -> tuple[np.ndarray, set[str]]:
    """Which dense poses collide, and the names of what they hit (``table`` included)."""
    hit = np.zeros(len(pts), bool)
    names: set[str] = set()
    c, s = np.cos(ys), np.sin(ys)
    for b in held.boxes:
        ox, oy, oz = b.centre
        centres = np.stack([pts[:, 0] + c * ox - s * oy, pts[:, 1] + s * ox + c * oy], axis=1)
        lo, hi = pts[:, 2] + oz - b.half[2], pts[:, 2] + oz + b.half[2]
        # broad phase: an obstacle beyond the reach of every centre (their bounding box
        # grown by both boxes' half diagonals) cannot be hit; the exact test is skipped
        box_lo, box_hi = centres.min(axis=0), centres.max(axis=0)
        reach = math.hypot(float(b.half[0]), float(b.half[1])) + margin
        if table_z is not None:
            low = lo < table_z + margin
            if low.any():
                names.add("table")
            hit |= low
        for ob in obstacles:
            far = reach + math.hypot(float(ob.half[0]), float(ob.half[1]))
            if np.any(np.asarray(ob.centre[:2]) < box_lo - far) or \
                    np.any(np.asarray(ob.centre[:2]) > box_hi + far):
                continue
            zs = (lo < ob.top + margin) & (hi > ob.centre[2] - ob.half[2] - margin)
            if not zs.any():
                continue
            grown = (ob.half[0] + margin, ob.half[1] + margin)
            xy = rects_overlap_many(centres, b.half[:2], ys + b.yaw, ob.centre[:2], grown, ob.yaw)
            both = zs & xy
            if both.any():
                names.add(ob.name or "an obstacle")
            hit |= both
    return hit, names


def collisions(path: np.ndarray, yaws: np.ndarray, held: Held, obstacles: Sequence[Box], *,
               table_z: float | None = None, margin: float = MARGIN,
               step: float = CHECK_STEP) -> tuple[np.ndarray, set[str]]:
    """Per sample of ``path`` (m, 3): True where the held boxes hit an obstacle grown by
    ``margin`` or come within ``margin`` of the table plane ``table_z``, at the sample or on
    the way from the previous one (checked every ``step`` m); and the names of what is hit.
    """
    path = np.asarray(path, float).reshape(-1, 3)
    yaws = np.broadcast_to(np.asarray(yaws, float), (len(path),))
    pts, ys, seg = _dense(path, yaws, step)
    hit, names = _hits_dense(pts, ys, held, obstacles, table_z, margin)
    out = np.zeros(len(path), bool)
    out[seg[hit]] = True
    return out, names


@dataclass
class CarryPlan:
    """The planner's verdict: ``path`` (m, 3) hand positions, or None with ``reason``.

    ``how`` is ``free`` (the path was free and is returned unchanged), ``raised`` (its
    colliding stretches were lifted), ``planned`` (a stretch was planned with OMPL) or
    ``none``; ``hits`` names what the given path would have hit; ``seconds`` is wall time.
    """

    path: np.ndarray | None
    how: str
    reason: str | None = None
    hits: tuple[str, ...] = ()
    seconds: float = 0.0
    rounds: int = 0

    @property
    def ok(self) -> bool:
        """Whether a collision-free path was found."""
        return self.path is not None

    def to_dict(self) -> dict:
        """The verdict as plain data (the path's length, not its points)."""
        return {"ok": self.ok, "how": self.how, "reason": self.reason, "hits": list(self.hits),
                "seconds": round(self.seconds, 4), "rounds": self.rounds,
                "samples": None if self.path is None else len(self.path)}


def _arc(path: np.ndarray) -> np.ndarray:
    """Horizontal arc length (m) at each sample of ``path``."""
    seg = np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def _needed_z(path: np.ndarray, yaws: np.ndarray, idx: np.ndarray, held: Held,
              obstacles: Sequence[Box], table_z: float | None, margin: float) -> np.ndarray:
    """For the samples ``idx``: the lowest hand height at which every held box that overlaps
    an obstacle horizontally (at the sample or the one before) passes over it."""
    need = np.full(len(idx), -np.inf)
    if table_z is not None:
        need[:] = table_z + margin + held.below
    c, s = np.cos(yaws), np.sin(yaws)
    for prev in (0, 1):
        j = np.maximum(idx - prev, 0)
        for b in held.boxes:
            ox, oy, oz = b.centre
            centres = np.stack([path[j, 0] + c[j] * ox - s[j] * oy,
                                path[j, 1] + s[j] * ox + c[j] * oy], axis=1)
            for ob in obstacles:
                grown = (ob.half[0] + margin, ob.half[1] + margin)
                xy = rects_overlap_many(centres, b.half[:2], yaws[j] + b.yaw, ob.centre[:2],
                                        grown, ob.yaw)
                need = np.where(xy, np.maximum(need, ob.top + margin + b.half[2] - oz), need)
    return need + 1e-3


def _raise(path: np.ndarray, yaws: np.ndarray, held: Held, obstacles: Sequence[Box],
           table_z: float | None, margin: float, ceiling: float, ramp: float
           ) -> tuple[np.ndarray | None, int]:
    """Lift the colliding stretches of ``path`` over what they hit with smooth bumps (the
    ends stay where they are); None when the ends collide, the bump would pass
    ``ceiling``, or rounds run out. Returns the path and the rounds taken."""
    path = path.copy()
    arc = _arc(path)
    for rounds in range(RAISE_ROUNDS + 1):
        hit, _ = collisions(path, yaws, held, obstacles, table_z=table_z, margin=margin)
        if not hit.any():
            return path, rounds
        if rounds == RAISE_ROUNDS or hit[0] or hit[-1]:
            return None, rounds
        idx = np.flatnonzero(hit)
        need = _needed_z(path, yaws, idx, held, obstacles, table_z, margin)
        if np.max(need) > ceiling:
            return None, rounds
        lift = np.zeros(len(path))
        for j, z_need in zip(idx, need, strict=True):
            room = min(ramp, arc[j] - arc[0], arc[-1] - arc[j])
            if room <= 1e-6:
                return None, rounds
            d = np.abs(arc - arc[j])
            bump = np.where(d < room, 1.0 - min_jerk(d / room), 0.0)
            bump[j] = 1.0
            lift = np.maximum(lift, bump * np.maximum(0.0, z_need - path[:, 2]))
        lift[0] = lift[-1] = 0.0
        path[:, 2] += lift
        ramp *= 1.5  # a bump that made new hits next time starts further out
    return None, RAISE_ROUNDS


def _cylinder_free(held: Held, obstacles: Sequence[Box], table_z: float | None,
                   margin: float):
    """A check of one hand position that holds for any turn of the hand: the held boxes'
    vertical cylinder around the hand's axis against the obstacles and the table."""
    r, below, above = held.radius, held.below, held.above
    obs = [(np.array(ob.centre[:2]), ob.half[0] + margin, ob.half[1] + margin,
            math.cos(ob.yaw), math.sin(ob.yaw), ob.centre[2] - ob.half[2] - margin,
            ob.top + margin) for ob in obstacles]

    def free(x: float, y: float, z: float) -> bool:
        if table_z is not None and z - below < table_z + margin:
            return False
        for c, hx, hy, co, si, lo, hi in obs:
            if z - below >= hi or z + above <= lo:
                continue
            dx, dy = x - c[0], y - c[1]
            u, v = co * dx + si * dy, -si * dx + co * dy
            if math.hypot(max(abs(u) - hx, 0.0), max(abs(v) - hy, 0.0)) < r:
                return False
        return True

    return free


def _ompl_stretch(a: np.ndarray, b: np.ndarray, free, lo: np.ndarray, hi: np.ndarray,
                  seconds: float, step: float) -> np.ndarray | None:
    """A free path from ``a`` to ``b`` inside the box ``lo``..``hi`` by OMPL's RRT-Connect,
    simplified (shortcuts, smoothing) and sampled every ``step`` m; None when none is found
    in ``seconds``."""
    # OMPL is a compiled library loaded only when a carry needs it (like pybullet)
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    _quiet_ompl(ou)
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for k in range(3):
        bounds.setLow(k, float(lo[k]))
        bounds.setHigh(k, float(hi[k]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda s: free(s[0], s[1], s[2]))
    start, goal = space.allocState(), space.allocState()
    for k in range(3):
        start[k], goal[k] = float(a[k]), float(b[k])
    setup.setStartAndGoalStates(start, goal)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(step / max(float(np.max(hi - lo)), 1e-6))
    setup.setPlanner(og.RRTConnect(info))
    solved = setup.solve(seconds)
    if not solved or not setup.haveExactSolutionPath():
        setup.clear()
        return None
    found = setup.getSolutionPath()
    og.PathSimplifier(info).simplifyMax(found)
    pts = np.array([[found.getState(i)[k] for k in range(3)]
                    for i in range(found.getStateCount())])
    setup.clear()
    return pts


_OMPL_READY: list[bool] = []


def _quiet_ompl(ou) -> None:
    """Silence OMPL's console log and seed its random numbers, once per process (OMPL's seed
    can be set only before its first random draw), so carries plan the same way each run."""
    if not _OMPL_READY:
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(12)
        _OMPL_READY.append(True)


def _spaced(points: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` m (about) along the polyline ``points``, its ends kept."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    k = max(2, math.ceil(s[-1] / max(step, 1e-6)) + 1)
    u = np.linspace(0.0, s[-1], k)
    return np.stack([np.interp(u, s, points[:, i]) for i in range(3)], axis=1)


def _resample_min_jerk(points: np.ndarray, m: int) -> np.ndarray:
    """``m`` samples along the polyline ``points`` on a min-jerk schedule of its length (the
    hand starts and stops gently), the first and last points kept."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u = s[-1] * min_jerk(np.linspace(0.0, 1.0, m))
    return np.stack([np.interp(u, s, points[:, k]) for k in range(3)], axis=1)


def _planned(path: np.ndarray, hit: np.ndarray, held: Held, obstacles: Sequence[Box],
             table_z: float | None, margin: float, ceiling: float, seconds: float
             ) -> tuple[np.ndarray | None, str | None]:
    """The path with its colliding stretch replanned by OMPL (from the last sample before
    the first hit that is free for any turn of the hand, to the first such after the last
    hit), the whole retimed on a min-jerk schedule; or None and why."""
    free = _cylinder_free(held, obstacles, table_z, margin)
    idx = np.flatnonzero(hit)
    a = int(idx[0]) - 1
    while a >= 0 and not free(*path[a]):
        a -= 1
    b = int(idx[-1]) + 1
    while b < len(path) and not free(*path[b]):
        b += 1
    if a < 0 or b >= len(path):
        return None, "the carry cannot leave its start or reach its end without a touch"
    lo = np.concatenate([np.min(path[:, :2], axis=0) - 0.25,
                         [table_z + margin + held.below if table_z is not None
                          else float(np.min(path[:, 2])) - 0.1]])
    hi = np.concatenate([np.max(path[:, :2], axis=0) + 0.25, [ceiling]])
    if np.any(path[[a, b]] < lo) or np.any(path[[a, b]] > hi):
        return None, "the carry's ends are outside the planning space"
    stretch = _ompl_stretch(path[a], path[b], free, lo, hi, seconds, CHECK_STEP)
    if stretch is None:
        return None, f"the planner found no way round in {seconds:g} s"
    joined = np.vstack([path[:a], _spaced(stretch, CHECK_STEP), path[b + 1:]])
    spacing = max(float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) /
                  max(len(path) - 1, 1), 1e-4)
    length = float(np.sum(np.linalg.norm(np.diff(joined, axis=0), axis=1)))
    return _resample_min_jerk(joined, max(len(path), math.ceil(length / spacing) + 1)), None


def plan_carry(path: np.ndarray, yaw0: float, yaw1: float, held: Held,
               obstacles: Sequence[Box], *, table_z: float | None, ceiling: float,
               margin: float = MARGIN, seconds: float = PLAN_SECONDS,
               ramp: float = RAMP) -> CarryPlan:
    """A collision-free carry along ``path`` (m, 3 hand positions, one per frame, the hand
    turning from ``yaw0`` to ``yaw1`` on :func:`carry_yaws`' schedule), or the verdict that
    there is none.

    A free path comes back unchanged (``how='free'``); else its colliding stretches are
    raised (``'raised'``, never above ``ceiling``), else the stretch is planned with OMPL
    within ``seconds`` (``'planned'``). Whatever is returned has been checked exactly on the
    schedule it will run at; otherwise ``path`` is None and ``reason`` says why.

    >>> held = Held((Box((0.0, 0.0, -0.02), (0.02, 0.02, 0.02), 0.0, "block"),))
    >>> wall = Box((0.3, 0.0, 0.05), (0.02, 0.2, 0.05), 0.0, "wall")
    >>> line = np.linspace([0.0, 0.0, 0.08], [0.6, 0.0, 0.08], 60)
    >>> plan = plan_carry(line, 0.0, 0.0, held, [wall], table_z=0.0, ceiling=0.4)
    >>> plan.how, plan.hits, bool(plan.path[:, 2].max() > 0.14)
    ('raised', ('wall',), True)
    >>> plan_carry(line, 0.0, 0.0, held, [], table_z=0.0, ceiling=0.4).how
    'free'
    """
    t0 = time.perf_counter()
    path = np.asarray(path, float).reshape(-1, 3)
    yaws = carry_yaws(len(path), yaw0, yaw1)
    hit, names = collisions(path, yaws, held, obstacles, table_z=table_z, margin=margin)
    hits = tuple(sorted(names))
    if not hit.any():
        return CarryPlan(path, "free", seconds=time.perf_counter() - t0)
    if hit[0] or hit[-1]:
        end = "start" if hit[0] else "end"
        return CarryPlan(None, "none", f"the carry's {end} touches {', '.join(hits)}",
                         hits, time.perf_counter() - t0)
    raised, rounds = _raise(path, yaws, held, obstacles, table_z, margin, ceiling, ramp)
    if raised is not None:
        return CarryPlan(raised, "raised", None, hits, time.perf_counter() - t0, rounds)
    planned, why = _planned(path, hit, held, obstacles, table_z, margin, ceiling, seconds)
    if planned is not None:
        again, _ = collisions(planned, carry_yaws(len(planned), yaw0, yaw1), held, obstacles,
                              table_z=table_z, margin=margin)
        if not again.any():
            return CarryPlan(planned, "planned", None, hits, time.perf_counter() - t0, rounds)
        why = "the planned carry still touches something"
    return CarryPlan(None, "none", f"no collision-free carry past {', '.join(hits)}: {why}",
                     hits, time.perf_counter() - t0, rounds)
