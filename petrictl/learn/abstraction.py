"""State abstraction: object poses → each object's symbolic state ``{object, at, on, under}``.

The same rules serve learning (poses perceived in a recorded video, or the recorder's
ground-truth trace) and execution (the robot's camera or the simulator's truth), so a
state learned from a demonstration is recognised during a run. Clean states are exactly
the places of ``nets/blocks3/net.yaml``: ``ObjectState(object, at, on, under)`` with no
further attributes.

Rules, for each object with a pose (centre ``pos``, quaternion ``quat`` = x, y, z, w) and
the bounding box of its shape in the scene (a cylinder's and a container's too: their
contacts are those of the box round them):

1. **Not seen** (no pose) → ``None``.
2. **Up axis and pose quality.** The body axis closest to world z is the up axis; the tilt
   is its angle from vertical. If the box lies on a face of another size than its base
   (the green bar toppled onto its side, or standing on its end) it is ``pose: lying``;
   else if the tilt is over
   :data:`TILT_DEG` it is ``pose: tilted``; else if its yaw differs from the table's axes
   (modulo 90°) by more than :data:`YAW_DEG` it is ``pose: turned``. (The table axes are
   the frame in which every object starts and every region is laid out; a box's yaw is
   measured modulo 90° because its faces repeat every quarter turn.) Every other shape
   (a cylinder, a bowl, a tray) is ``lying`` when its own up axis (z) is no longer the
   body axis nearest the vertical, i.e. tilted past 45° (a cylinder on its curved side, a
   container toppled), and ``tilted`` past :data:`TILT_DEG` as a box is. A round object (a
   cylinder, a bowl) has no yaw: it is never ``turned``, a turned cylinder is the same
   state.
2b. **In a container.** An object is ``in: C`` (an attribute beside ``at`` and ``on``) when
   C is an upright ``bowl`` or ``tray``, the object's centre lies over C's inner floor (in
   C's own frame, plus :data:`FOOTPRINT_MARGIN`) and its lowest point lies between C's
   bottom and its rim; what rests on an object in C with its centre over C's floor is in
   C too (a cup on a block in a tray). In C, C's floor takes the table's part (rule 3: it
   rests on the floor, ``on`` empty, or on what is in C); C itself is never in its
   ``on``. Nothing is in a container that lies or tilts. The container's own state does
   not list its contents (they carry ``in``).
3. **Contacts.** The underside of the box is sampled on a grid. The box rests *on*
   another object B when some underside point lies within B's top face (plus
   :data:`FOOTPRINT_MARGIN`) and the lowest such point is within ``[-PENETRATION,
   CONTACT_GAP]`` of B's top face (measured along B's own up axis, so a tilted support
   works too). It rests on the table when its lowest corner is within ``CONTACT_GAP``
   of the table plane. ``on`` lists the supporting objects (the table is implicit:
   empty ``on`` = the table); ``under`` is the inverse relation. A bar that rests on
   one of its two intended supports is simply ``on: [red]`` — a state of its own.
4. **Not resting** (neither on the table nor on an object: carried, falling) → ``None``.
5. **Region.** ``at`` = :meth:`Scene.region_of` of the centre's (x, y); outside every
   region ``at`` is :data:`OFF_REGION` (``table``: on the table, in no named region),
   never rounded to the nearest region. It is a state a place can carry, so a correction
   from a block put down between regions can be learned and is recognised next time
   wherever outside the regions the block lies (the recovery's motion starts from where
   the robot sees it).
6. **Hysteresis** (``previous``, the last states): a previous region is kept while the
   centre stays within its radius plus :data:`REGION_MARGIN`; a previous contact is kept
   with a gap tolerance :data:`CONTACT_HYSTERESIS` larger; a previous ``turned`` /
   ``tilted`` needs to fall 2° below its threshold to clear. :class:`StateFilter` adds
   the consecutive-frames rule for streams: a reported state changes only after the new
   one has held for ``n`` observations.

Attributes other than ``pose`` are never added, so every clean state compares equal to
the net's place for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.net import ObjectState
from petrictl.scenario.scene import ROUND, Scene

__all__ = [
    "CONTACT_GAP",
    "OFF_REGION",
    "TILT_DEG",
    "YAW_DEG",
    "BoxPose",
    "StateFilter",
    "abstract_states",
    "box_pose",
    "pose_limits",
    "quat_from_yaw",
    "quat_to_matrix",
    "yaw_deviation",
]

#: The ``at`` of an object resting outside every named region (a scene may not name a
#: region so).
OFF_REGION = "table"
#: Largest gap (m) between an underside and a top face that still counts as contact.
CONTACT_GAP = 0.012
#: Largest penetration (m) that still counts as contact (simulation and perception noise).
PENETRATION = 0.012
#: Extra gap tolerance (m) for a contact that held in the previous observation.
CONTACT_HYSTERESIS = 0.006
#: How far (m) beyond a support's top face an underside point may lie and still touch it.
FOOTPRINT_MARGIN = 0.004
#: Tilt (degrees from vertical) beyond which a box is ``pose: tilted``.
TILT_DEG = 8.0
#: Yaw deviation (degrees from the table axes, modulo 90) beyond which it is ``turned``.
YAW_DEG = 8.0
#: How far (m) an object may leave its previous region's radius before it changes region.
REGION_MARGIN = 0.01
#: How far below a threshold (degrees) a previous ``turned``/``tilted`` must fall to clear.
ANGLE_HYSTERESIS = 2.0
_GRID = 9

Pose = tuple[Sequence[float], Sequence[float]]


def quat_to_matrix(quat: Sequence[float]) -> np.ndarray:
    """Rotation matrix of a quaternion ``(x, y, z, w)`` (PyBullet's order); normalised first."""
    x, y, z, w = (float(v) for v in quat)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-12:
        return np.eye(3)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """The quaternion ``(x, y, z, w)`` of a turn by ``yaw`` radians about world z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def yaw_deviation(yaw_deg: float) -> float:
    """Signed deviation (degrees, in [-45, 45)) of a yaw from the table axes, modulo 90°."""
    return (yaw_deg + 45.0) % 90.0 - 45.0


@dataclass(frozen=True)
class BoxPose:
    """A box in the world: centre, rotation, half extents, and derived quantities."""

    name: str
    pos: np.ndarray
    rot: np.ndarray
    half: np.ndarray
    #: The scene object's shape (``box``, ``cylinder``, ``bowl``, ``tray``).
    shape: str = "box"
    up_axis: int = field(init=False)
    up_sign: float = field(init=False)

    def __post_init__(self) -> None:
        col = np.abs(self.rot[2, :])
        i = int(np.argmax(col))
        object.__setattr__(self, "up_axis", i)
        object.__setattr__(self, "up_sign", 1.0 if self.rot[2, i] >= 0 else -1.0)

    @property
    def tilt_deg(self) -> float:
        """Angle (degrees) between the up axis and world z."""
        c = min(1.0, abs(float(self.rot[2, self.up_axis])))
        return math.degrees(math.acos(c))

    @property
    def yaw_deg(self) -> float:
        """Yaw (degrees) of the first horizontal body axis, projected on the table plane."""
        j = (self.up_axis + 1) % 3
        axis = self.rot[:, j]
        return math.degrees(math.atan2(float(axis[1]), float(axis[0])))

    @property
    def lying(self) -> bool:
        """True when it lies on a face whose height differs from its base height (a box),
        or its own up axis (z) is no longer the one nearest the vertical (every other
        shape: a cylinder on its curved side, a container toppled)."""
        if self.shape != "box":
            return self.up_axis != 2
        h_up, h_base = float(self.half[self.up_axis]), float(self.half[2])
        return abs(h_up - h_base) > 0.1 * max(h_up, h_base)

    @property
    def round(self) -> bool:
        """Whether it has no yaw of its own (a cylinder, a bowl)."""
        return self.shape in ROUND

    def corners(self) -> np.ndarray:
        """The 8 corners (8, 3) in world coordinates."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return self.pos + (signs * self.half) @ self.rot.T

    def underside(self, n: int = _GRID) -> np.ndarray:
        """A grid (n*n, 3) of points on the bottom face (the face whose normal points down)."""
        i = self.up_axis
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.linspace(-1.0, 1.0, n)
        a, b = np.meshgrid(s, s, indexing="ij")
        local = np.zeros((n * n, 3))
        local[:, i] = -self.up_sign * self.half[i]
        local[:, j] = a.reshape(-1) * self.half[j]
        local[:, k] = b.reshape(-1) * self.half[k]
        return self.pos + local @ self.rot.T

    def height_above_top(self, points: np.ndarray, margin: float = FOOTPRINT_MARGIN
                         ) -> np.ndarray:
        """For each point: its height above this box's top face, or NaN when it is not
        over the top face (outside the footprint plus ``margin``)."""
        q = (points - self.pos) @ self.rot  # body coordinates
        i = self.up_axis
        j, k = (i + 1) % 3, (i + 2) % 3
        height = self.up_sign * q[:, i] - self.half[i]
        inside = (np.abs(q[:, j]) <= self.half[j] + margin) & \
                 (np.abs(q[:, k]) <= self.half[k] + margin)
        return np.where(inside, height, np.nan)


def box_pose(name: str, pose: Pose, scene: Scene) -> BoxPose:
    """The :class:`BoxPose` of scene object ``name`` at ``pose`` = (centre, quaternion)."""
    pos, quat = pose
    obj = scene.object(name)
    size = np.asarray(obj.size, float)
    return BoxPose(name, np.asarray(pos, float).reshape(3), quat_to_matrix(quat), size / 2.0,
                   obj.shape)


def pose_limits(previous: ObjectState | None) -> tuple[float, float]:
    """``(tilt, yaw)`` thresholds in degrees for an object whose last state was
    ``previous``: lowered by the hysteresis for the pose it already had, so a pose near
    its threshold does not flicker between looks."""
    prev = dict(previous.attrs).get("pose") if previous is not None else None
    return (TILT_DEG - (ANGLE_HYSTERESIS if prev == "tilted" else 0.0),
            YAW_DEG - (ANGLE_HYSTERESIS if prev == "turned" else 0.0))


def _pose_attr(box: BoxPose, previous: ObjectState | None) -> str | None:
    if box.lying:
        return "lying"
    tilt_limit, yaw_limit = pose_limits(previous)
    if box.tilt_deg > tilt_limit:
        return "tilted"
    if not box.round and abs(yaw_deviation(box.yaw_deg)) > yaw_limit:
        return "turned"
    return None


def _containment(boxes: Mapping[str, BoxPose], scene: Scene) -> dict[str, tuple[str, float]]:
    """Each object directly in a container: ``{object: (container, floor top z)}``.

    An object is in an upright container when its centre lies over the inner floor (in
    the container's own frame, plus :data:`FOOTPRINT_MARGIN`) and its lowest point lies
    between the container's bottom (less :data:`PENETRATION`) and its rim. (What rests on
    such an object, above the rim, is in the container too: :func:`abstract_states`
    adds it from the contacts.)"""
    out: dict[str, tuple[str, float]] = {}
    for c, cont in boxes.items():
        obj = scene.object(c)
        if not obj.container or cont.lying or cont.tilt_deg > TILT_DEG:
            continue
        floor = float(cont.pos[2] - cont.half[2] + obj.floor_top)
        rim = float(cont.corners()[:, 2].max())
        bottom = float(cont.corners()[:, 2].min())
        for a, box in boxes.items():
            if a == c or a in out:
                continue
            local = (box.pos - cont.pos) @ cont.rot
            lowest = float(box.corners()[:, 2].min())
            if obj.inside_footprint(local[:2], FOOTPRINT_MARGIN) and \
                    bottom - PENETRATION <= lowest < rim:
                out[a] = (c, floor)
    return out


def _region(scene: Scene, xy: Sequence[float], previous: ObjectState | None) -> str | None:
    if previous is not None and previous.at in scene.regions:
        r = scene.regions[previous.at]
        if math.dist(xy, r.center) <= r.radius + REGION_MARGIN:
            return previous.at
    return scene.region_of(xy)


def abstract_states(poses: Mapping[str, Pose | None], scene: Scene, *,
                    previous: Mapping[str, ObjectState | None] | None = None
                    ) -> dict[str, ObjectState | None]:
    """Each scene object's symbolic state from its pose (the rules in the module docstring).

    ``poses`` maps object names to ``(centre xyz, quaternion xyzw)``; a missing name or
    ``None`` means the object was not seen. ``previous`` (the last states) adds the
    hysteresis margins. Returns ``{name: ObjectState | None}`` for every scene object.
    """
    previous = previous or {}
    boxes: dict[str, BoxPose] = {}
    for name in scene.object_names:
        pose = poses.get(name)
        if pose is None:
            continue
        pos = np.asarray(pose[0], float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            continue
        boxes[name] = box_pose(name, pose, scene)

    on: dict[str, list[str]] = {n: [] for n in boxes}
    resting: dict[str, bool] = {}
    inside = _containment(boxes, scene)
    for a, box in boxes.items():
        under_pts = box.underside()
        prev = previous.get(a)
        lowest = float(box.corners()[:, 2].min())
        gap_table = CONTACT_GAP + (CONTACT_HYSTERESIS if prev is not None and not prev.on
                                   else 0.0)
        # in a container its floor is the table: what carries it there
        floor = inside[a][1] if a in inside else scene.table_height
        touches_table = abs(lowest - floor) <= gap_table
        for b, support in boxes.items():
            if b == a or (a in inside and b == inside[a][0]):
                continue
            h = support.height_above_top(under_pts)
            if np.all(np.isnan(h)):
                continue
            low = float(np.nanmin(h))
            gap = CONTACT_GAP + (CONTACT_HYSTERESIS if prev is not None and b in prev.on
                                 else 0.0)
            # Only a support below the box's centre can carry it (not one resting on it).
            if -PENETRATION <= low <= gap and support.pos[2] < box.pos[2]:
                on[a].append(b)
        resting[a] = touches_table or bool(on[a])

    _stacked_inside(inside, on, boxes, scene)
    for a, (c, _floor) in inside.items():  # in it, never on it (its rim is no support)
        if c in on[a]:
            on[a].remove(c)
    under: dict[str, list[str]] = {n: [] for n in boxes}
    for a, supports in on.items():
        if resting[a]:
            for b in supports:
                under[b].append(a)

    out: dict[str, ObjectState | None] = {}
    for name in scene.object_names:
        box = boxes.get(name)
        if box is None or not resting[name]:
            out[name] = None
            continue
        prev = previous.get(name)
        at = _region(scene, box.pos[:2], prev) or OFF_REGION
        attr = _pose_attr(box, prev)
        attrs: tuple[tuple[str, Any], ...] = (("pose", attr),) if attr else ()
        if name in inside:
            attrs = tuple(sorted((*attrs, ("in", inside[name][0]))))
        out[name] = ObjectState(object=name, at=at, on=tuple(sorted(on[name])),
                                under=tuple(sorted(under[name])), attrs=attrs)
    return out


def _stacked_inside(inside: dict[str, tuple[str, float]], on: Mapping[str, list[str]],
                    boxes: Mapping[str, BoxPose], scene: Scene) -> None:
    """Add to ``inside`` what rests on an object in a container with its centre over that
    container's floor (a cup on a block in a tray, its bottom above the rim), until
    nothing more is added."""
    grew = True
    while grew:
        grew = False
        for a, supports in on.items():
            if a in inside or not supports:
                continue
            held = {inside[b][0] for b in supports if b in inside}
            for c in held:
                cont, obj = boxes[c], scene.object(c)
                if obj.inside_footprint(((boxes[a].pos - cont.pos) @ cont.rot)[:2],
                                        FOOTPRINT_MARGIN):
                    inside[a] = (c, inside[next(b for b in supports if b in inside)][1])
                    grew = True
                    break


class StateFilter:
    """The consecutive-observations rule of the hysteresis, for a stream of states.

    :meth:`update` takes the raw states of one observation and returns the filtered
    ones: an object's reported state changes only after the new raw state has been seen
    in ``n`` consecutive observations (the first observation is taken as it is).
    """

    def __init__(self, n: int = 3):
        if n < 1:
            raise ValueError("n must be at least 1")
        self.n = n
        self.current: dict[str, ObjectState | None] = {}
        self._candidate: dict[str, ObjectState | None] = {}
        self._count: dict[str, int] = {}

    def update(self, raw: Mapping[str, ObjectState | None]) -> dict[str, ObjectState | None]:
        """Feed one observation's raw states; return the filtered states."""
        for name, state in raw.items():
            if name not in self.current:
                self.current[name] = state
                self._count[name] = 0
                continue
            if state == self.current[name]:
                self._count[name] = 0
                continue
            if self._count.get(name, 0) and self._candidate.get(name) == state:
                self._count[name] += 1
            else:
                self._candidate[name] = state
                self._count[name] = 1
            if self._count[name] >= self.n:
                self.current[name] = state
                self._count[name] = 0
        return dict(self.current)
