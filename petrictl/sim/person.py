"""The simulated person: moves a block along a smooth lifted path, as a hand would.

The hand holds the block through a fixed constraint with a force limit, so the block moves
as if carried and still collides with what it meets. By default the camera does not see
the hand; with ``person: {hand: visible}`` in the scene (or ``--noise realistic``) it sees a
gloved hand and a sleeved forearm (:class:`Hand`: two visual-only boxes, the palm on the
held block's top and the forearm reaching back to the person's shoulder beside the table),
which hide the block's top and whatever lies under the arm, as a real demonstrator's do.

A move is a *lift*, a *carry* and a *lower*, each a minimum-jerk profile (Flash & Hogan
1985) over its own time window; the windows overlap a little so the hand never stops at a
corner, and the sum of smooth profiles is smooth. Seeded variation — lift height, a small
sideways bulge of the carry, the durations, a millimetre of aim — makes every
demonstration slightly different, as a person's are. The block is lowered to just above
its support, held still for a moment, then released, so stacks come out stable.

Every shape is moved so: into a container (``in``: lowered between its walls onto its
floor) and out of one, stood up from lying (lifted first, then turned upright by the least
rotation, :func:`upright`, at the height it is carried at: turned lower, it would roll into
its neighbours), or laid down toppled (``pose: lying``); :meth:`Person.knock` topples one
by a flick. A container is carried empty only: one with something in it is refused
(InputError), since what is in it would slide and spill.

Everything advances in whole video frames (``steps_per_frame`` physics steps each), and
``on_frame(k)`` is called once per frame, so a recorder can render exactly one picture per
frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from petrictl.errors import InputError
from petrictl.scenario.scene import Placement
from petrictl.sim.layout import quat_mul
from petrictl.sim.sensor import frames_differ
from petrictl.sim.world import World, quat_from_yaw, yaw_of

__all__ = ["FrameClock", "Hand", "MoveResult", "Person", "min_jerk", "steps_per_frame", "upright"]

#: The hand's force limit (N): a firm hold of a 100 g block that still yields in a collision.
HAND_FORCE = 25.0
#: Gap left below the block when it is released (m): it drops this far onto its support.
RELEASE_GAP = 0.0015
#: The colour of the person's glove when a hand covers a block: an unsaturated grey that
#: no block colour segmentation picks up (the table's grey, darker).
GLOVE_RGBA = (0.30, 0.30, 0.32, 1.0)
#: The person's sleeve: a dark, unsaturated grey-blue that no block colour picks up either.
SLEEVE_RGBA = (0.20, 0.21, 0.25, 1.0)
#: Half extents (m) of the visible palm and forearm.
PALM_HALF = (0.045, 0.040, 0.012)
FOREARM_HALF = (0.130, 0.035, 0.030)
#: The person's shoulder, from the camera's target (m): beside the table, to one side.
SHOULDER_FROM_TARGET = (0.30, 0.50, 0.40)
#: Longest a move may take to settle after the release (s) before it is reported unsettled.
SETTLE_SECONDS = 2.0


def min_jerk(s: np.ndarray | float) -> np.ndarray | float:
    """The minimum-jerk profile 10s³ − 15s⁴ + 6s⁵ on s ∈ [0, 1] (clipped outside)."""
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)


def steps_per_frame(world: World) -> int:
    """Physics steps per video frame (at least one)."""
    return max(1, round(1.0 / (world.scene.camera.fps * world.scene.time_step)))


class FrameClock:
    """Advances a world one video frame at a time and calls ``on_frame(k)`` after each."""

    def __init__(self, world: World, on_frame: Callable[[int], None] | None = None,
                 start: int = 0):
        self.world = world
        self.on_frame = on_frame
        self.frames = start
        self.spf = steps_per_frame(world)

    def tick(self) -> None:
        """One frame: ``spf`` physics steps, then the callback."""
        self.world.step(self.spf)
        if self.on_frame is not None:
            self.on_frame(self.frames)
        self.frames += 1

    def wait(self, seconds: float) -> None:
        """Let the world run for ``seconds`` (whole frames, at least one when positive)."""
        n = math.ceil(seconds * self.world.scene.camera.fps - 1e-9)
        for _ in range(max(0, n)):
            self.tick()

    def settle_seen(self, max_seconds: float, every: int = 2) -> bool:
        """Tick until two camera frames ``every`` frames apart show nothing moving (image
        differencing on depth, :func:`petrictl.sim.sensor.frames_differ`): how a robot
        that knows the world only by its camera waits for it to come to rest. Bounded by
        ``max_seconds``; returns whether it came to rest."""
        last = self.world.render()[1]
        fps = self.world.scene.camera.fps
        for _ in range(max(1, math.ceil(max_seconds * fps / every))):
            for _ in range(every):
                self.tick()
            now = self.world.render()[1]
            if not frames_differ(last, now):
                return True
            last = now
        return False

    def settle(self, max_seconds: float, still_frames: int = 3) -> bool:
        """Tick until every object is still at ``still_frames`` frames in a row (bounded)."""
        run = 0
        for _ in range(max(1, math.ceil(max_seconds * self.world.scene.camera.fps))):
            self.tick()
            run = run + 1 if self.world.is_still() else 0
            if run >= still_frames:
                return True
        return False


@dataclass(frozen=True)
class MoveResult:
    """How a move went: where the block came to rest and whether everything settled."""

    object: str
    placement: Placement
    target: tuple[float, float, float]
    landed: tuple[float, float, float]
    settled: bool
    frames: int


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions (x, y, z, w), ``s`` in [0, 1]."""
    q0 = q0 / np.linalg.norm(q0)
    q1 = q1 / np.linalg.norm(q1)
    dot = float(np.dot(q0, q1))
    if dot < 0.0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(dot)
    return (math.sin((1 - s) * theta) * q0 + math.sin(s * theta) * q1) / math.sin(theta)


def upright(quat: np.ndarray) -> np.ndarray:
    """The least rotation of ``quat`` (x, y, z, w) that stands the block upright (its
    own z axis up), then that rotation applied: a lying block rolls onto its base about a
    horizontal axis and keeps its heading. (Not ``quat_from_yaw(yaw_of(quat))``: a
    block on its side has no Z-Y-X yaw, which then comes out anything, 0 or 178 degrees,
    and the turn to it swings the whole block round.) Upside down, it turns about its
    own x axis."""
    q = np.asarray(quat, float) / np.linalg.norm(quat)
    x, y, z, w = q
    up = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
    axis = np.cross(up, [0.0, 0.0, 1.0])
    sin = float(np.linalg.norm(axis))
    angle = math.atan2(sin, float(up[2]))
    if sin < 1e-9:
        if up[2] > 0:
            return q
        axis = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
        sin, angle = float(np.linalg.norm(axis)), math.pi
    swing = np.array([*(axis / sin * math.sin(angle / 2)), math.cos(angle / 2)])
    return quat_mul(swing, q)


class Hand:
    """The demonstrator's gloved hand and forearm as the camera sees them: two visual-only
    boxes (nothing collides with them), the palm flat on the held block's top and the
    forearm from the wrist towards the shoulder (:data:`SHOULDER_FROM_TARGET`)."""

    def __init__(self, world: World):
        self.world = world
        self.palm = world.add_prop(PALM_HALF, GLOVE_RGBA)
        self.forearm = world.add_prop(FOREARM_HALF, SLEEVE_RGBA)
        target = np.asarray(world.scene.camera.target, float)
        self.shoulder = target + np.asarray(SHOULDER_FROM_TARGET)

    def show(self, block: np.ndarray, top_z: float, yaw: float) -> None:
        """The hand on a block whose centre is ``block`` and top at ``top_z``."""
        palm = np.array([block[0], block[1], top_z + PALM_HALF[2] + 0.001])
        d = self.shoulder - palm
        d /= max(float(np.linalg.norm(d)), 1e-9)
        centre = palm + d * (FOREARM_HALF[0] + 0.02)
        pitch, heading = -math.asin(float(d[2])), math.atan2(float(d[1]), float(d[0]))
        arm = self.world.p.getQuaternionFromEuler([0.0, pitch, heading])
        self.world.move_prop(self.palm, palm, quat_from_yaw(yaw))
        self.world.move_prop(self.forearm, centre, arm)

    def hide(self) -> None:
        """The hand out of sight."""
        self.world.hide_prop(self.palm)
        self.world.hide_prop(self.forearm)


class Person:
    """A person who moves blocks in a :class:`World` (see the module text).

    ``hand`` is the hand's position while it holds a block and None otherwise (the
    recorder writes it to the trace).
    """

    def __init__(self, world: World, rng: np.random.Generator | None = None):
        self.world = world
        self.rng = rng if rng is not None else world.rng
        self.hand: np.ndarray | None = None
        self.frames = 0
        self.visible = Hand(world) if world.scene.hand_visible else None

    # ----- planning the path --------------------------------------------------------------
    def plan(self, obj: str, placement: Placement) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray, np.ndarray]:
        """The hand's path for a move: ``(times (N,), positions (N, 3), quats (N, 4),
        target xyz)``, sampled once per physics step."""
        w = self.world
        start, q0 = w.pose(obj)
        target, q_goal = w.placement_pose(obj, placement, clearance=RELEASE_GAP)
        rng = self.rng
        target[:2] += rng.normal(0.0, 0.0008, 2).clip(-0.0015, 0.0015)
        # a little yaw of the hand's own, about the vertical (a lying goal stays lying)
        q_goal = quat_mul(quat_from_yaw(math.radians(float(rng.normal(0.0, 0.4)))), q_goal)
        half = w.half_extents(obj)
        others = [n for n in w.object_names if n != obj]
        top = max([w.top_z(n) for n in others] + [w.scene.table_height])
        clear = max(top + float(np.max(half)) + 0.035, start[2] + 0.05, target[2] + 0.04)
        clear += float(rng.uniform(0.0, 0.02))
        dist = float(np.linalg.norm(target[:2] - start[:2]))
        t_lift = 0.45 * float(rng.uniform(0.9, 1.1))
        t_carry = (0.55 + dist / 0.35) * float(rng.uniform(0.9, 1.1))
        t_lower = 0.55 * float(rng.uniform(0.9, 1.1))
        overlap = 0.3
        c0 = (1.0 - overlap) * t_lift
        l0 = c0 + t_carry - overlap * t_lower
        total = l0 + t_lower
        dt = w.scene.time_step
        times = np.arange(0.0, total + dt / 2, dt)
        s_lift = min_jerk(times / t_lift)
        s_carry = min_jerk((times - c0) / t_carry)
        s_lower = min_jerk((times - l0) / t_lower)
        d_xy = target[:2] - start[:2]
        perp = np.array([-d_xy[1], d_xy[0]]) / dist if dist > 1e-6 else np.zeros(2)
        bulge = float(rng.normal(0.0, 0.008)) * np.sin(np.pi * s_carry)
        pos = np.empty((len(times), 3))
        pos[:, 0] = start[0] + d_xy[0] * s_carry + perp[0] * bulge
        pos[:, 1] = start[1] + d_xy[1] * s_carry + perp[1] * bulge
        pos[:, 2] = start[2] + (clear - start[2]) * s_lift - (clear - target[2]) * s_lower
        # turned (stood upright, then to the goal's yaw) only once it is lifted as high as
        # it is carried: turned lower, a lying block's section rolls into its neighbours
        q_flat = upright(q0)
        s_rot = min_jerk((times - t_lift) / (c0 + t_carry - t_lift))
        quats = np.array([_slerp(q0, q_flat, min(1.0, 4 * float(s))) if s < 0.25 else
                          _slerp(q_flat, q_goal, (float(s) - 0.25) / 0.75) for s in s_rot])
        return times, pos, quats, target

    # ----- moving -------------------------------------------------------------------------
    def move(self, obj: str, placement: Placement,
             on_frame: Callable[[int], None] | None = None) -> MoveResult:
        """Pick ``obj`` up, carry it along a smooth lifted path and put it down at
        ``placement`` (offset / turned when the placement says so), release it and let the
        world settle. ``on_frame(k)`` is called once per video frame."""
        w = self.world
        if obj not in w.object_names:
            raise InputError(f"the scene has no object {obj!r}", source=w.scene.source)
        full = w.contents(obj)
        if full:  # a container is carried empty: what is in it would slide and spill
            raise InputError(f"the person does not carry {obj} with {', '.join(full)} in it "
                             f"(take {'it' if len(full) == 1 else 'them'} out first)",
                             source=w.scene.source)
        times, pos, quats, target = self.plan(obj, placement)
        first = self.frames
        clock = FrameClock(w, on_frame, start=first)
        p, pb = w.p, w._pb
        body = w.object_id(obj)
        p0, q0 = w.pose(obj)
        cid = p.createConstraint(body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                 p0.tolist(), childFrameOrientation=q0.tolist())
        p.changeConstraint(cid, p0.tolist(), q0.tolist(), maxForce=HAND_FORCE)
        k = [0]
        hold = int(0.15 / w.scene.time_step)
        n = len(times)

        top = float(w.half_extents(obj)[2])

        def drive() -> None:
            i = min(k[0], n - 1)
            self.hand = pos[i].copy()
            p.changeConstraint(cid, pos[i].tolist(), quats[i].tolist(), maxForce=HAND_FORCE)
            if self.visible is not None:
                self.visible.show(pos[i], float(pos[i][2]) + top, yaw_of(quats[i]))
            k[0] += 1

        remove = w.add_step_hook(drive)
        try:
            while k[0] < n + hold:  # bounded: the path has n samples, then a short hold
                clock.tick()
        finally:
            remove()
            p.removeConstraint(cid)
            self.hand = None
            if self.visible is not None:
                self.visible.hide()
        settled = clock.settle(SETTLE_SECONDS)
        self.frames = clock.frames
        landed = w.pose(obj)[0]
        return MoveResult(obj, placement, tuple(float(v) for v in target),
                          tuple(float(v) for v in landed), settled, clock.frames - first)

    # ----- knocking over, covering ----------------------------------------------------------
    def knock(self, obj: str, push: float, toward: float,
              on_frame: Callable[[int], None] | None = None) -> bool:
        """Knock ``obj`` over: its top is flicked at ``push`` m/s towards ``toward``
        degrees (about +z from +x), so the block tips about its lower edge; whatever it
        meets (a neighbour, the block below) decides whether it ends tilted or fallen.
        The world then settles; returns whether it did."""
        w = self.world
        if obj not in w.object_names:
            raise InputError(f"the scene has no object {obj!r}", source=w.scene.source)
        d = np.array([math.cos(math.radians(toward)), math.sin(math.radians(toward)), 0.0])
        height = 2.0 * float(w.half_extents(obj)[2])
        omega = float(push) / max(height, 0.01)  # the top moves at push about the edge
        w.p.resetBaseVelocity(w.object_id(obj), linearVelocity=(d * push / 2.0).tolist(),
                              angularVelocity=(np.cross([0.0, 0.0, 1.0], d) * omega).tolist())
        clock = FrameClock(w, on_frame, start=self.frames)
        settled = clock.settle(SETTLE_SECONDS)
        self.frames = clock.frames
        return settled

    def cover(self, obj: str) -> int:
        """Hold a hand (a grey-gloved palm, no collision, so nothing moves) over ``obj``,
        on the camera's line of sight 6 cm above its top, large enough to hide it from the
        scene camera. Returns the hand's body id for :meth:`uncover`."""
        w = self.world
        if obj not in w.object_names:
            raise InputError(f"the scene has no object {obj!r}", source=w.scene.source)
        eye = np.asarray(w.scene.camera.eye, float)
        pos, quat = w.pose(obj)
        top = np.array([pos[0], pos[1], w.top_z(obj)])
        lift = 0.06
        s = (eye[2] - (top[2] + lift)) / max(eye[2] - top[2], 1e-6)
        at = eye + s * (top - eye)
        size = float(np.max(w.half_extents(obj))) * 2.0 + 0.04
        # a prop, so the layered camera draws it with the blocks (an unknown body would
        # make every frame of the occlusion a whole-world drawing)
        hand = w.add_prop([size / 2, size / 2, 0.012], GLOVE_RGBA)
        w.move_prop(hand, at.tolist(), quat_from_yaw(yaw_of(quat)).tolist())
        return hand

    def uncover(self, hand: int) -> None:
        """Take the hand of :meth:`cover` away (out of the camera's sight)."""
        self.world.hide_prop(hand)
