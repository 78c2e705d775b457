"""Robot skills: a Franka Panda picks a block and places it, with checks at every step.

:meth:`Robot.pick_and_place` is the one skill the executor needs: every action of a task
net (object, target region, support) becomes one. It is built to fail loudly rather than
move badly:

- every pose is solved by inverse kinematics on a *shadow* copy of the arm (a second,
  private physics client), and the solution is checked by forward kinematics for its
  position and orientation residual and against the joint limits; an unreachable pose ends
  the skill before the arm moves, with the reason;
- the block is held by the two fingers under force control (position targets with a 40 N
  limit) and friction; the robot never teleports a block;
- the place target comes from :meth:`Scene.target_xy` with the supports' *measured*
  positions, and the block's offset in the hand is measured after the lift and compensated,
  so the block lands where it was meant to, not where the hand was sent (NOTES.md: an
  uncompensated grasp lands ~1.5 cm off);
- after the skill: did the grasp hold through the carry, are all objects still in the
  workspace, did the block land near its target.

Every phase is bounded by a number of frames. Motion advances in whole video frames, and
``on_frame(k)`` is called once per frame, as for the simulated person, so a run can be
filmed.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pybullet_data

from petrictl.errors import InputError
from petrictl.scenario.perturbation import NO_FAULT, ActionFault
from petrictl.scenario.scene import Camera, Placement
from petrictl.sim.belief import Belief, Unseen
from petrictl.sim.layout import Layout, quat_from_yaw, rects_overlap, yaw_of
from petrictl.sim.motion import (
    HEADROOM,
    Box,
    CarryPlan,
    HandShape,
    Held,
    carry_yaws,
    collisions,
    held_geometry,
    part_boxes,
    plan_carry,
)
from petrictl.sim.person import FrameClock, min_jerk
from petrictl.sim.sense import TRUTH, CameraSkillSense, Look, SkillSense
from petrictl.sim.world import (
    ARM_JOINTS,
    ARM_STILL,
    EE_LINK,
    FINGER_JOINTS,
    World,
    private_client,
)
from petrictl.sim.wrist import hand_for_camera, look_poses, wrist_camera

__all__ = ["IKSolution", "Robot", "SkillResult", "Unreachable", "view_obstacles"]

#: Motor limits (NOTES.md): arm joints, and the fingers' squeeze.
ARM_FORCE = 240.0
FINGER_FORCE = 40.0
FINGER_OPEN = 0.04
#: IK acceptance: position residual (m), orientation residual (rad), joint-limit slack (rad).
IK_POS_TOL = 0.002
IK_ANG_TOL = math.radians(2.0)
LIMIT_SLACK = 1e-3
#: A Cartesian motion solves IK at every IK_EVERY-th frame (and its last), the frames
#: between on the joint-space line (:meth:`Robot._cartesian`).
IK_EVERY = 3
#: How far below the block's top the fingertips' grasp frame goes (m, at most half the height).
GRASP_DEPTH = 0.02
#: The Panda's fingers, measured by ray casts on their collision shapes: the fingertips end
#: this far above the grasp frame (m), each finger is this thick along the closing axis and
#: this wide across it, and the hand's body starts this far above the grasp frame, with
#: these half sizes (along the closing axis, across it).
FINGERTIP_ABOVE = 0.004
FINGER_THICKNESS = 0.02
FINGER_WIDTH = 0.04
HAND_ABOVE = 0.04
HAND_HALF = np.array([0.105, 0.035])
#: The fingers open this much wider than the block on each side before they close (m):
#: enough to miss the block, narrow enough to pass between close neighbours.
PRESHAPE_GAP = 0.01
#: A block may be taken off its centre, along its long side, in steps of this much (m)
#: when the fingers at its centre would touch a neighbour: a long one while the fingers
#: keep this far from its end (m); one no longer than the fingers are wide while their
#: pads still reach this far past its middle (so it does not turn in the hand).
GRASP_SHIFT_STEP = 0.01
GRASP_END_MARGIN = 0.01
#: A deliberate miss (the ``miss`` fault) closes the fingers this far past the block (m).
MISS_GAP = 0.015
#: Gap under the block when it is released (m).
RELEASE_GAP = 0.002
#: Room (m) the lowering keeps from everything but what the block is put on (a container's
#: walls, a neighbour inside it): less than the carry's, since it ends beside them.
LOWER_MARGIN = 0.003
#: The block must stay within this distance of where it sat in the hand (m) while carried.
HOLD_TOLERANCE = 0.02
#: A block tilted further than this (degrees) from standing on a face is not grasped.
MAX_TILT = 15.0
#: A placement further than this from its target (m, on the table plane) is reported.
PLACE_TOLERANCE = 0.015
#: A block put down turned further than this from its target yaw (degrees, modulo its
#: symmetry) is taken again, when the camera checks the placement.
PLACE_YAW_TOLERANCE = 8.0
#: How many times a block the camera sees misplaced is picked up and put down again.
MAX_REGRASPS = 2
#: While carried, the fingers stand this close to the block's width (m): closed further,
#: the block slipped out of them; opened further, they no longer hold it.
HOLD_CLOSED = 0.008
HOLD_OPENED = 0.006

CarryPath = Callable[[np.ndarray, np.ndarray, int], np.ndarray]


class Unreachable(Exception):
    """A pose the arm cannot take (internal: becomes ``SkillResult(ok=False, reason)``)."""


@dataclass(frozen=True)
class IKSolution:
    """Joint angles for a hand pose, with the residual checked by forward kinematics."""

    q: tuple[float, ...]
    pos_error: float
    ang_error: float


@dataclass
class SkillResult:
    """What a skill did: ``ok`` and, when not, why; where the block ``landed``.

    ``target`` is where the block was meant to rest; ``held`` whether the grasp held through
    the carry; ``frames`` / ``steps`` the time taken in the world, ``wall_seconds`` the
    computer's time.
    """

    ok: bool
    reason: str | None
    landed: tuple[float, float, float]
    object: str = ""
    target: tuple[float, float, float] | None = None
    held: bool = False
    frames: int = 0
    steps: int = 0
    wall_seconds: float = 0.0
    phases: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """Plain data for run logs."""
        return {"ok": self.ok, "reason": self.reason, "object": self.object,
                "landed": [round(v, 5) for v in self.landed],
                "target": None if self.target is None else [round(v, 5) for v in self.target],
                "held": self.held, "frames": self.frames, "steps": self.steps,
                "wall_seconds": round(self.wall_seconds, 4), "phases": list(self.phases)}


def _quat_angle(a: Sequence[float], b: Sequence[float]) -> float:
    d = abs(float(np.dot(np.asarray(a, float), np.asarray(b, float))))
    return 2.0 * math.acos(min(1.0, d))


def _hand_clear(at: np.ndarray, closing: np.ndarray, half: float, angle: float,
                low: list[Any], tall: list[Any]) -> bool:
    """Whether the open fingers around a block of half width ``half`` taken at ``at``
    (closing along ``closing``, at ``angle``) miss the ``low`` footprints, and the hand's
    body the ``tall`` ones."""
    reach = half + PRESHAPE_GAP + FINGER_THICKNESS / 2
    finger_half = np.array([FINGER_THICKNESS / 2 + 0.002, FINGER_WIDTH / 2 + 0.002])
    fingers = [at + sgn * reach * closing for sgn in (-1, 1)]
    if any(rects_overlap(f, finger_half, angle, oc, oh, oy)
           for f in fingers for oc, oh, oy in low):
        return False
    return not any(rects_overlap(at, HAND_HALF, angle, oc, oh, oy) for oc, oh, oy in tall)


def _turn_xy(v: Sequence[float], angle: float) -> tuple[float, float]:
    """The horizontal part of ``v`` turned by ``angle`` (rad) about the vertical."""
    c, s = math.cos(angle), math.sin(angle)
    return c * v[0] - s * v[1], s * v[0] + c * v[1]


def _grasp_shifts(long_half: float) -> list[float]:
    """Grasp points along a block's long side, from its centre (m): 0, then +-1, +-2 ...
    steps while the fingers keep :data:`GRASP_END_MARGIN` from its end, or while their
    pads still reach :data:`GRASP_END_MARGIN` past its middle (a short block, as a small
    cube dropped beside a larger one: it does not turn in the hand)."""
    most = max(long_half - FINGER_WIDTH / 2, FINGER_WIDTH / 2) - GRASP_END_MARGIN
    steps = int(most / GRASP_SHIFT_STEP + 1e-9) if most > 0 else 0
    return [0.0, *(sgn * k * GRASP_SHIFT_STEP for k in range(1, steps + 1) for sgn in (1, -1))]


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


#: Shadow arms by (urdf, base): one kinematics-only client per process and robot.
_SHADOWS: dict[tuple[str, tuple[float, ...]], tuple[Any, int]] = {}


def _shadow_arm(urdf: str, base: tuple[float, ...]) -> tuple[Any, int]:
    """``(client, body)`` of the shadow arm for ``urdf`` at ``base``, made once per process:
    a private client of its own (:func:`~petrictl.sim.world.private_client`), so the skill
    never holds the raw ``pybullet`` module, which could reach the sealed world.

    Sharing it between robots (a campaign worker's episodes) cannot carry anything from one
    to the next: it is never stepped, and every IK or FK call first sets all seven arm
    joints (the fingers are never moved), so a call's result depends on its arguments only.
    """
    key = (urdf, base)
    if key not in _SHADOWS:
        client = private_client()
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        # IK, FK and contact tests only: never drawn, so without the meshes' visuals
        body = client.loadURDF(urdf, list(base), useFixedBase=True,
                               flags=client.URDF_IGNORE_VISUAL_SHAPES)
        _SHADOWS[key] = (client, body)
    return _SHADOWS[key]


def view_obstacles(view: Layout, skip: str | None = None) -> list[Box]:
    """The objects of ``view`` located there (but ``skip``, a carried one) as upright
    obstacle boxes: a lying or tilted one by its axis-aligned box, an upright container by
    its floor and each of its walls. In camera mode the view is the camera's belief: the
    one place the motion checks read where the objects are."""
    out = []
    for name in view.located_names():
        if name == skip:
            continue
        lo, hi = view.aabb(name)
        (cx, cy), half, yaw = view.footprint(name)
        upright = abs((hi[2] - lo[2]) - 2 * float(view.half_extents(name)[2])) <= 0.003
        if upright and view.scene.object(name).container:  # its floor and each wall
            out += part_boxes(view.scene.object(name).parts(), view.pose(name)[0], yaw, name)
            continue
        if not upright:
            (cx, cy), half, yaw = (lo[:2] + hi[:2]) / 2, (hi[:2] - lo[:2]) / 2, 0.0
        out.append(Box((float(cx), float(cy), float(lo[2] + hi[2]) / 2),
                       (float(half[0]), float(half[1]), float(hi[2] - lo[2]) / 2),
                       float(yaw), name))
    return out


class Robot:
    """The scene's Panda in a :class:`World`, with checked pick-and-place skills."""

    def __init__(self, world: World):
        self.world = world
        p = world.p  # the world's client: its constants, and sealed calls refused
        self.body = world.robot
        infos = [p.getJointInfo(self.body, j) for j in range(p.getNumJoints(self.body))]
        self._movable = [i[0] for i in infos if i[2] != p.JOINT_FIXED]
        self.lower = np.array([infos[j][8] for j in ARM_JOINTS])
        self.upper = np.array([infos[j][9] for j in ARM_JOINTS])
        self.home = np.array(world.scene.robot.home[:len(ARM_JOINTS)], float)
        # the two fingers move as one mechanism (as the real gripper's rack does): a gear
        # constraint with ratio -1 keeps them symmetric, so the block cannot drift between
        # two force-saturated fingers when the arm accelerates
        self._gear = p.createConstraint(self.body, FINGER_JOINTS[0], self.body, FINGER_JOINTS[1],
                                        p.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0])
        p.changeConstraint(self._gear, gearRatio=-1, erp=0.1, maxForce=50)
        # the shadow arm: IK and FK checks happen here, never on the arm in the world
        self._shadow_p, self._shadow = _shadow_arm(world.scene.robot.urdf,
                                                   tuple(world.scene.robot.base))
        lo = [infos[j][8] for j in self._movable]
        hi = [infos[j][9] for j in self._movable]
        self._ik_limits = {"lowerLimits": lo, "upperLimits": hi,
                           "jointRanges": [h - lo_ for lo_, h in zip(lo, hi, strict=True)],
                           "restPoses": list(self.home) + [FINGER_OPEN] * (len(lo) - 7)}
        world.on_close(self.close)

    def close(self) -> None:
        """Let go of the shadow arm (idempotent; the process keeps it for the next robot)."""
        self._shadow_p = None

    def __del__(self) -> None:  # interpreter shutdown may have torn PyBullet down already
        with contextlib.suppress(Exception):
            self.close()

    # ----- kinematics ---------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        """The arm's seven joint angles now."""
        return np.array([s[0] for s in self.world.p.getJointStates(self.body, list(ARM_JOINTS))])

    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and orientation of the grasp frame (link 11) now."""
        ls = self.world.p.getLinkState(self.body, EE_LINK, computeForwardKinematics=True)
        return np.array(ls[4], float), np.array(ls[5], float)

    def hand_pose_at(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Where the grasp frame is with the arm's seven joints at ``q``: forward kinematics
        on the shadow arm (nothing of the world is read)."""
        sp, body = self._shadow_p, self._shadow
        for j, v in zip(ARM_JOINTS, q, strict=True):
            sp.resetJointState(body, j, float(v))
        ls = sp.getLinkState(body, EE_LINK, computeForwardKinematics=True)
        return np.array(ls[4], float), np.array(ls[5], float)

    def wrist_camera(self, q: Sequence[float] | None = None) -> Camera | None:
        """The wrist camera placed by the arm's joints (now, or at ``q``); None when the
        scene gives the robot none (:mod:`petrictl.sim.wrist`)."""
        spec = self.world.scene.robot.wrist
        if spec is None:
            return None
        return wrist_camera(spec, *self.hand_pose_at(self.joint_positions() if q is None
                                                     else q))

    def look_at(self, point: Sequence[float], clock: FrameClock, seconds: float = 1.2,
                obstacles: Sequence[Box] = ()) -> Camera | None:
        """Move the arm so the wrist camera looks at ``point`` (the first view of
        :func:`~petrictl.sim.wrist.look_poses` that its inverse kinematics reaches and whose
        joint-space move, from where the arm is and back, keeps its links clear of
        ``obstacles``: :meth:`joint_move_touches`), let it come to rest, and return the
        camera where the joints put it; None (the arm not moved) when there is no wrist
        camera, or no view is reachable without a touch. The obstacles are where the robot
        believes the objects are (:func:`view_obstacles`); the truth is not read."""
        if self.world.scene.robot.wrist is None:
            return None
        here = self.joint_positions()
        for eye, target in look_poses(point, self.world.scene.robot.base):
            pos, orn = hand_for_camera(eye, target)
            try:
                q = np.array(self.solve(pos, orn, seed=self.home).q)
            except Unreachable:
                continue
            if obstacles and self.joint_move_touches(here, q, obstacles):
                continue  # the arm's links would sweep into an object: another view
            self._joints_to(clock, q, seconds)
            self._joints_settle(clock, q)
            return self.wrist_camera()
        return None

    def joint_move_touches(self, q0: Sequence[float], q1: Sequence[float],
                           obstacles: Sequence[Box], margin: float = 0.005) -> list[str]:
        """The ``obstacles`` that the arm's links come within ``margin`` of on the
        joint-space move from ``q0`` to ``q1`` (the straight joint line that
        :meth:`_joints_to` follows, sampled every 0.02 rad), checked on the shadow arm with
        the obstacles put there as boxes for the check and removed after. The shadow arm's
        fingers stay closed, so a finger opened wide is not seen."""
        sp, arm = self._shadow_p, self._shadow
        a, b = np.asarray(q0, float), np.asarray(q1, float)
        bodies = {}
        for ob in obstacles:
            shape = sp.createCollisionShape(sp.GEOM_BOX, halfExtents=list(ob.half))
            body = sp.createMultiBody(0.0, shape, basePosition=list(ob.centre),
                                      baseOrientation=quat_from_yaw(ob.yaw).tolist())
            bodies[body] = ob.name
        hit: list[str] = []
        try:
            n = max(1, math.ceil(float(np.max(np.abs(b - a))) / 0.02))
            for i in range(n + 1):
                for j, q in zip(ARM_JOINTS, a + (b - a) * (i / n), strict=True):
                    sp.resetJointState(arm, j, float(q))
                hit += [name for body, name in bodies.items() if name not in hit and
                        sp.getClosestPoints(arm, body, margin)]
        finally:
            for body in bodies:
                sp.removeBody(body)
        return hit

    def finger_opening(self) -> float:
        """The distance between the fingers (m)."""
        states = self.world.p.getJointStates(self.body, list(FINGER_JOINTS))
        return float(sum(s[0] for s in states))

    @staticmethod
    def down(yaw: float) -> np.ndarray:
        """The hand pointing straight down, turned by ``yaw`` about the vertical."""
        x, y, z, w = quat_from_yaw(yaw)
        # q_yaw * q_flip, with q_flip = rotation by pi about x = (1, 0, 0, 0)
        return np.array([w, z, -y, -x])

    def solve(self, pos: Sequence[float], orn: Sequence[float],
              seed: Sequence[float] | None = None) -> IKSolution:
        """Joint angles that put the grasp frame at ``pos`` / ``orn``, checked.

        Raises :class:`Unreachable` when the residual after refinement is over
        ``IK_POS_TOL`` / ``IK_ANG_TOL`` or a joint is outside its limits.
        """
        sp, body = self._shadow_p, self._shadow
        start = self.joint_positions() if seed is None else np.asarray(seed, float)
        pos = [float(v) for v in pos]
        orn = [float(v) for v in orn]
        best: IKSolution | None = None
        # plain damped least squares converges to ~0.01 mm but may wind the wrist past its
        # limits: then it is tried again from the wrist turned by quarter turns; the
        # null-space variant keeps joints inside their limits but stops ~2 mm short, so it
        # is the last resort
        seeds = [start]
        for k in (1, -1, 2, -2):
            s = start.copy()
            s[6] = start[6] + k * math.pi / 2
            if self.lower[6] <= s[6] <= self.upper[6]:
                seeds.append(s)
        attempts = [(s, {}) for s in seeds] + [(start, self._ik_limits)]
        for first, limits in attempts:
            for j, q in zip(ARM_JOINTS, first, strict=True):
                sp.resetJointState(body, j, float(q))
            for _ in range(4):  # bounded refinement from the last solution
                sol = sp.calculateInverseKinematics(body, EE_LINK, pos, orn,
                                                    maxNumIterations=200,
                                                    residualThreshold=1e-5, **limits)
                q = self._into_limits(np.array(sol[:len(ARM_JOINTS)]))
                for j, v in zip(ARM_JOINTS, q, strict=True):
                    sp.resetJointState(body, j, float(v))
                ls = sp.getLinkState(body, EE_LINK, computeForwardKinematics=True)
                cand = IKSolution(tuple(float(v) for v in q),
                                  float(np.linalg.norm(np.array(ls[4]) - pos)),
                                  _quat_angle(ls[5], orn))
                if cand.pos_error < 1e-4 and cand.ang_error < 1e-3:
                    break
            inside = self._inside(np.array(cand.q))
            if best is None or (inside and not self._inside(np.array(best.q))) or \
                    (inside == self._inside(np.array(best.q))
                     and cand.pos_error < best.pos_error):
                best = cand
            if inside and cand.pos_error < IK_POS_TOL and cand.ang_error < IK_ANG_TOL:
                break
        assert best is not None
        q = np.array(best.q)
        bad = [i for i in range(len(q)) if not
               self.lower[i] - LIMIT_SLACK <= q[i] <= self.upper[i] + LIMIT_SLACK]
        where = f"({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f})"
        if bad:
            i = bad[0]
            raise Unreachable(f"the hand pose at {where} needs joint {i + 1} at {q[i]:.2f} rad, "
                              f"outside its limits [{self.lower[i]:.2f}, {self.upper[i]:.2f}]")
        if best.pos_error > IK_POS_TOL or best.ang_error > IK_ANG_TOL:
            raise Unreachable(f"the hand cannot reach {where}: inverse kinematics is off by "
                              f"{best.pos_error * 100:.1f} cm and "
                              f"{math.degrees(best.ang_error):.1f} deg")
        return best

    def _into_limits(self, q: np.ndarray) -> np.ndarray:
        """The same arm pose with each joint moved by a whole turn when that brings it
        inside its limits (a revolute joint at q and q ± 2π puts the hand in one place)."""
        q = q.copy()
        for i in range(len(q)):
            for turn in (-2 * math.pi, 2 * math.pi):
                if not self.lower[i] <= q[i] <= self.upper[i] and \
                        self.lower[i] <= q[i] + turn <= self.upper[i]:
                    q[i] += turn
        return q

    def _inside(self, q: np.ndarray) -> bool:
        return bool(np.all(q >= self.lower - LIMIT_SLACK) and np.all(q <= self.upper + LIMIT_SLACK))

    # ----- low-level motion ---------------------------------------------------------------
    def _command(self, q: Sequence[float]) -> None:
        self.world.p.setJointMotorControlArray(
            self.body, list(ARM_JOINTS), self.world.p.POSITION_CONTROL,
            targetPositions=[float(v) for v in q], forces=[ARM_FORCE] * len(ARM_JOINTS))

    def _fingers(self, opening_each: float) -> None:
        for j in FINGER_JOINTS:
            self.world.p.setJointMotorControl2(self.body, j, self.world.p.POSITION_CONTROL,
                                               targetPosition=opening_each, force=FINGER_FORCE)

    def _frames(self, seconds: float) -> int:
        return max(1, math.ceil(seconds * self.world.scene.camera.fps))

    def _cartesian(self, clock: FrameClock, path: np.ndarray, yaw0: float, yaw1: float,
                   check: Callable[[], str | None] | None = None) -> str | None:
        """Follow hand positions ``path`` (one per frame), turning from ``yaw0`` to ``yaw1``.

        The hand pose is solved (IK) at every :data:`IK_EVERY`-th frame and the last; the
        frames between two solved ones are commanded on the joint-space line between them,
        within a fraction of a millimetre of the path at these speeds (three frames apart
        the joints move by hundredths of a radian). ``check()`` runs after every frame; a
        reason it returns stops the motion.
        """
        n = len(path)
        q = self.joint_positions()
        i = 0
        while i < n:
            j = min(i + IK_EVERY - 1, n - 1)  # the next frame whose pose is solved
            s = float(min_jerk((j + 1) / n))
            q_next = np.array(self.solve(path[j], self.down(yaw0 + (yaw1 - yaw0) * s),
                                         seed=q).q)
            for k in range(i, j + 1):
                self._command(q + (q_next - q) * ((k - i + 1) / (j - i + 1)))
                clock.tick()
                reason = check() if check is not None else None
                if reason:
                    return reason
            q, i = q_next, j + 1
        return None

    def _line(self, clock: FrameClock, a: np.ndarray, b: np.ndarray, seconds: float,
              yaw0: float, yaw1: float | None = None,
              check: Callable[[], str | None] | None = None) -> str | None:
        n = self._frames(seconds)
        s = min_jerk(np.arange(1, n + 1) / n)[:, None]
        return self._cartesian(clock, a + (b - a) * s, yaw0, yaw0 if yaw1 is None else yaw1,
                               check)

    def _joints_to(self, clock: FrameClock, q_goal: Sequence[float], seconds: float) -> None:
        q0 = self.joint_positions()
        q1 = np.asarray(q_goal, float)
        n = self._frames(seconds)
        for i in range(n):
            self._command(q0 + (q1 - q0) * float(min_jerk((i + 1) / n)))
            clock.tick()

    def _converge(self, clock: FrameClock, pos: np.ndarray, max_seconds: float = 0.5) -> None:
        for _ in range(self._frames(max_seconds)):
            if np.linalg.norm(self.hand_pose()[0] - pos) < 5e-4:
                return
            clock.tick()

    def _wait_fingers(self, clock: FrameClock, max_seconds: float) -> None:
        last = self.finger_opening()
        for _ in range(self._frames(max_seconds)):
            clock.tick()
            now = self.finger_opening()
            if abs(now - last) < 2e-4:
                return
            last = now

    def go_home(self, on_frame: Callable[[int], None] | None = None,
                seconds: float = 1.0) -> None:
        """Drive the arm back to its home pose (out of the camera's view of the blocks)."""
        self._home(FrameClock(self.world, on_frame), seconds)

    def _home(self, clock: FrameClock, seconds: float = 1.0) -> None:
        self._fingers(FINGER_OPEN)
        self._joints_to(clock, self.home, seconds)
        self._joints_settle(clock, self.home)

    def _joints_settle(self, clock: FrameClock, q_goal: np.ndarray,
                       max_seconds: float = 0.3) -> None:
        """Let the arm come to rest at ``q_goal`` (bounded): within half of
        :data:`~petrictl.sim.world.ARM_STILL` in every joint, as a camera on a robot waits
        for the arm to stop before it takes a picture; the camera then draws the arm at
        home once for all the looks of an episode."""
        for _ in range(self._frames(max_seconds)):
            if float(np.max(np.abs(self.joint_positions() - q_goal))) <= ARM_STILL / 2:
                return
            clock.tick()
        clock.wait(0.2)

    # ----- the skill ----------------------------------------------------------------------
    def _geometry(self, view: Layout, name: str
                  ) -> tuple[float, list[tuple[float, float]], float]:
        """How the block stands in ``view``: its vertical half height, its two horizontal
        axes as ``(direction angle, half extent)``, and how far (degrees) its
        nearest-vertical axis is tilted from the vertical."""
        half = view.half_extents(name)
        rot = np.array(self.world.p.getMatrixFromQuaternion(
            view.pose(name)[1].tolist())).reshape(3, 3)
        k = int(np.argmax(np.abs(rot[2])))
        if k != 2 and view.scene.object(name).round:
            return _lying_round(rot, half)
        tilt = math.degrees(math.acos(min(1.0, abs(float(rot[2, k])))))
        axes = [(math.atan2(rot[1, i], rot[0, i]), float(half[i])) for i in range(3) if i != k]
        return float(half[k]), axes, tilt

    def _grasp_ways(self, view: Layout, name: str, axes: list[tuple[float, float]]
                    ) -> list[tuple[float, np.ndarray]]:
        """Ways to take the block: ``(hand yaw, grasp xy)`` that close the fingers across
        its narrower horizontal side, best first.

        The fingers close along the hand's y axis, which points at hand yaw - 90 deg. A
        square block may be taken either way: only ways whose fingers (and hand) keep
        clear of the neighbours (as ``view`` places them) are given, at the block's centre
        first, the turn nearest the home wrist first. A block may also be taken off its
        centre along its long side (:func:`_grasp_shifts`, nearest the centre first): a bar
        lying against a neighbour is then taken at its free end, a small cube beside a
        larger one a step away from it.
        The place compensates the block's offset in the hand as it is measured. Raises
        Unreachable when the block is wider than the open hand or no way keeps clear.
        """
        narrow = min(h for _a, h in axes)
        if 2 * narrow > 2 * FINGER_OPEN - 0.006:
            raise Unreachable(f"{name} is {2 * narrow * 100:.1f} cm across its narrower side, "
                              f"wider than the open hand")
        pos = view.pose(name)[0]
        vhalf = self._geometry(view, name)[0]
        grasp_z = pos[2] + vhalf - min(GRASP_DEPTH, vhalf)
        others = [n for n in view.located_names() if n != name]
        low = [view.footprint(n) for n in others
               if view.aabb(n)[1][2] > grasp_z + FINGERTIP_ABOVE - 0.003]
        tall = [view.footprint(n) for n in others
                if view.aabb(n)[1][2] > grasp_z + HAND_ABOVE - 0.003]
        options = []
        for angle, h in axes:
            if h > narrow + 1e-3:
                continue
            closing = np.array([math.cos(angle), math.sin(angle)])
            along = np.array([-closing[1], closing[0]])
            for shift in _grasp_shifts(max(hh for _a, hh in axes)):
                at = pos[:2] + shift * along
                clear = _hand_clear(at, closing, h, angle, low, tall)
                for yaw in (_wrap(angle + math.pi / 2), _wrap(angle - math.pi / 2)):
                    options.append((not clear, abs(shift), abs(yaw), yaw, at))
        options.sort(key=lambda o: o[:3])
        if options[0][0]:
            raise Unreachable(f"the fingers cannot reach around {name} without touching a "
                              f"neighbour")
        return [(yaw, at) for blocked, _s, _a, yaw, at in options if not blocked]

    def pick_and_place(self, obj: str, placement: Placement, *,
                       carry_path: CarryPath | None = None,
                       fault: ActionFault = NO_FAULT,
                       on_frame: Callable[[int], None] | None = None,
                       belief: Belief | None = None, look: Look | None = None,
                       sense: SkillSense | None = None,
                       regrasps: int = MAX_REGRASPS) -> SkillResult:
        """Pick ``obj`` up and put it down at ``placement``.

        ``fault`` (:class:`~petrictl.scenario.perturbation.ActionFault`) is what goes wrong
        on purpose: its ``offset`` (m) and ``yaw`` (degrees) add a deliberate error to the
        placement (the paper's misalignment); its ``slip`` makes the grasp slip during the
        carry so the block drops (half way; ``drop_at``, a fraction of the carry, says where
        else);
        ``carry_path(start, goal, n)`` — the block's rest position and
        its place position, and a number of samples — returns the block's path as (n, 3)
        waypoints, which the hand follows (a learned motion model). Returns a
        :class:`SkillResult`; it never raises for a world that does not cooperate.

        Two ways to know where things are, one ``sense`` (:mod:`petrictl.sim.sense`;
        without one, ``look`` and ``belief`` make a camera sense, and no ``look`` the
        truth). By the truth the skill reads the world's poses (``--sense truth``). By the
        camera it runs sealed and acts on ``belief``
        (the last look, or a fresh one) and never on the simulator's poses: it checks the
        grasp by the fingers and a look after the lift, the hold by the fingers, and the
        placement by a look from home; a block the camera sees away from its target is
        taken again, at most ``regrasps`` times (the deliberate errors are part of the
        target: a misplacement the fault asked for is not undone).
        """
        if sense is None:
            sense = TRUTH if look is None else CameraSkillSense(look, belief)
        with sense.acting(self.world):
            view = sense.view(self.world)
            stood = self._stand_up(obj, placement, view, sense, on_frame)
            if stood is not None:
                if not stood[1].ok:
                    return stood[1]
                view = stood[0].after if sense.by_camera else self.world
            job = _Move(self, obj, placement, view=view, sense=sense,
                        carry_path=carry_path, fault=fault, on_frame=on_frame,
                        since=None if stood is None else stood[0])
            result = job.run()
            for _ in range(regrasps if sense.by_camera else 0):
                if job.after is None or not job.misplaced:
                    break
                job.phases.append("regrasp")
                job = _Move(self, obj, placement, view=job.after, sense=sense,
                            carry_path=carry_path, fault=fault.carry_free,
                            on_frame=on_frame, since=job)
                result = job.run()
        return result

    def _stand_up(self, obj: str, placement: Placement, view: Layout, sense: SkillSense,
                  on_frame: Callable[[int], None] | None) -> tuple[_Move, SkillResult] | None:
        """A lying cup to be put down upright is stood up first (:mod:`petrictl.sim.standup`):
        the attempt and its result; None when nothing needs standing up."""
        from petrictl.sim.standup import StandUp, needs_standing  # it builds on _Move

        if not needs_standing(self, view, obj, placement):
            return None
        job = StandUp(self, obj, placement, view=view, sense=sense, on_frame=on_frame)
        return job, job.run()


class _Move:
    """One :meth:`Robot.pick_and_place` attempt: the block, the placement, the geometry and
    the targets, with one method per phase. A phase returns a :class:`SkillResult` to end
    the skill there, or None to go on; the phases run in order, so the simulator sees the
    same calls in the same order as one long function would make.

    ``view`` is where the objects are believed to be (the world itself, or a
    :class:`~petrictl.sim.belief.Belief`); ``sense`` how the skill knows the world. A
    re-grasp is a new attempt ``since`` the last one: the same clock, phases and counts.
    """

    def __init__(self, robot: Robot, obj: str, placement: Placement, *, view: Layout,
                 sense: SkillSense, carry_path: CarryPath | None,
                 fault: ActionFault, on_frame: Callable[[int], None] | None,
                 since: _Move | None = None) -> None:
        self.robot, self.w, self.view, self.sense = robot, robot.world, view, sense
        if since is None:
            self.wall0, self.steps0 = time.perf_counter(), self.w.steps
            self.clock, self.phases = FrameClock(self.w, on_frame), []
        else:
            self.wall0, self.steps0 = since.wall0, since.steps0
            self.clock, self.phases = since.clock, since.phases
        self.obj, self.placement = obj, placement
        self.carry_path, self.fault = carry_path, fault
        self.target: np.ndarray | None = None
        self.pos0: np.ndarray | None = None  # where the block stood (set by ``where``)
        #: Camera mode: the look after placing, and whether it saw the block misplaced.
        self.after: Belief | None = None
        self.misplaced = False
        self.seen_at: np.ndarray | None = None

    def run(self) -> SkillResult:
        """The phases in order (:meth:`plan_phases`, then :meth:`motion_phases`; the first
        result one returns ends the attempt), then the verdict; an unreachable pose on the
        way ends the attempt too."""
        try:
            for phase in self.plan_phases():
                refusal = phase()
                if refusal is not None:
                    return refusal
        except Unseen as exc:
            return self.result(False, f"{self.cannot()}: {exc}")
        try:
            for phase in self.motion_phases():
                stop = phase()
                if stop is not None:
                    return stop
        except Unreachable as exc:  # a pose on the way (IK per frame) failed
            return self._give_up(f"{self.doing()}: {exc}")
        return self.verdict()

    def plan_phases(self) -> tuple[Callable[[], SkillResult | None], ...]:
        """The phases before the arm moves (each may refuse)."""
        return (self.refusals, self.where, self.choose_yaw)

    def motion_phases(self) -> tuple[Callable[[], SkillResult | None], ...]:
        """The phases that move the arm (each may stop the attempt)."""
        return (self.pick, self.carry, self.place)

    def cannot(self) -> str:
        """How a refusal of this attempt starts."""
        return f"cannot move {self.obj}"

    def doing(self) -> str:
        """What this attempt does, for a pose on the way that cannot be reached."""
        return f"moving {self.obj} to {self.placement.at}"

    @property
    def camera(self) -> bool:
        """Whether the skill knows the world by looking only (its sense says)."""
        return self.sense.by_camera

    def result(self, ok: bool, reason: str | None, held: bool = False,
               target: np.ndarray | None = None) -> SkillResult:
        """The skill's result: where the block landed is the world's truth without a
        camera, else where it was last seen (or its target, or where it stood)."""
        w = self.w
        if not self.camera:
            landed = w.pose(self.obj)[0]
        elif self.seen_at is not None:
            landed = self.seen_at
        elif target is not None:
            landed = target
        else:
            landed = self.pos0 if self.pos0 is not None else np.zeros(3)
        return SkillResult(ok=ok, reason=reason,
                           landed=tuple(float(v) for v in landed), object=self.obj,
                           target=None if target is None else tuple(float(v) for v in target),
                           held=held, frames=self.clock.frames, steps=w.steps - self.steps0,
                           wall_seconds=time.perf_counter() - self.wall0, phases=self.phases)

    def refusals(self) -> SkillResult | None:
        """Bad input raises InputError; a block with another resting on it is refused."""
        w, v, obj, placement = self.w, self.view, self.obj, self.placement
        if obj not in w.object_names:
            raise InputError(f"the scene has no object {obj!r}", source=w.scene.source)
        if placement.at not in w.scene.regions:
            raise InputError(f"the scene has no region {placement.at!r}", source=w.scene.source)
        for s in placement.on:
            if s not in w.object_names or s == obj:
                raise InputError(f"bad support {s!r} for {obj}", source=w.scene.source)
        inside = placement.inside
        if inside is not None and (inside == obj or inside not in w.object_names
                                   or not w.scene.object(inside).container):
            raise InputError(f"cannot put {obj} in {inside!r}: not a container of the scene",
                             source=w.scene.source)
        blockers = v.resting_on(obj)
        if blockers:
            return self.result(False, f"cannot pick {obj}: {', '.join(blockers)} rests on it")
        held = v.contents(obj)
        if held:  # a top grasp of one wall would tip what is in it out
            return self.result(False, f"cannot pick {obj}: {', '.join(held)} "
                               f"{'is' if len(held) == 1 else 'are'} in it (a container is "
                               f"carried empty)")
        return None

    def where(self) -> SkillResult | None:
        """Grasp, place target, clearance and carry height, all from the view's poses;
        refuses a tilted or ungraspable block, supports elsewhere, and no room."""
        v, obj, placement, place_offset = self.view, self.obj, self.placement, self.fault.offset
        half = v.half_extents(obj)
        self.pos0, self.q0 = v.pose(obj)
        vhalf, self.axes, tilt = self.robot._geometry(v, obj)
        if tilt > MAX_TILT:
            return self.result(False, f"cannot grasp {obj}: it is tilted {tilt:.0f} deg")
        self.upright = abs(vhalf - half[2]) < 1e-6 and tilt < MAX_TILT
        if not self.upright and placement.pose == "upright" and v.scene.object(obj).round:
            return self.result(False, f"cannot stand {obj} up: it lies on its side, and a "
                               f"top grasp puts a lying cup down lying (no skill turns it)")
        try:
            self.ways = self.robot._grasp_ways(v, obj, self.axes)
        except Unreachable as exc:
            return self.result(False, f"cannot grasp {obj}: {exc}")
        self.depth = depth = min(GRASP_DEPTH, vhalf)
        grasp_z = self.pos0[2] + vhalf - depth
        # a turn left out (no-rotate): the block keeps the yaw it stands at now
        yaw = math.degrees(yaw_of(self.q0)) if self.fault.no_rotate else placement.yaw
        deliberate = replace(placement, offset=(placement.offset[0] + place_offset[0],
                                                placement.offset[1] + place_offset[1]),
                             yaw=yaw + self.fault.yaw)
        target, q_target = v.placement_pose(obj, deliberate, clearance=RELEASE_GAP)
        self.target = target
        refusal = self._supports_and_room(deliberate, target, q_target)
        if refusal is not None:
            return refusal
        if deliberate.pose != "lying":  # (a lying placement's height is its own)
            target[2] += vhalf - half[2]  # a block on its side stands taller or lower
        others = [n for n in v.located_names() if n != obj]
        top = max([v.top_z(n) for n in others] + [v.scene.table_height])
        self.carry_z = max(top + 2 * vhalf + 0.04, grasp_z + 0.08, target[2] + 0.06)
        self.vhalf = vhalf
        # the block's yaw in the hand does not change: place yaw = hand yaw + (block - hand);
        # a block lying on its side is put down as it is held
        self.target_yaw = yaw_of(q_target)
        self.sym = math.pi / 2 if abs(half[0] - half[1]) < 1e-3 else math.pi
        #: A round object standing has no yaw to keep (its place is checked by position).
        self.round = v.scene.object(obj).round and self.upright
        return None

    def _take_at(self, xy: np.ndarray) -> None:
        """The grasp, lift and pre-grasp poses for taking the block at ``xy``."""
        depth = self.depth
        self.grasp = grasp = np.array([xy[0], xy[1], self.pos0[2] + self.vhalf - depth])
        self.lift = np.array([grasp[0], grasp[1], self.carry_z + (self.vhalf - depth)])
        self.pre = grasp + np.array([0.0, 0.0, max(0.10, self.carry_z - grasp[2])])

    def _estimated_place(self, hand_yaw: float, place_hand_yaw: float
                         ) -> tuple[np.ndarray, np.ndarray]:
        """Where the hand goes down to and above, before the block in the hand is measured:
        the target, plus the grasp's offset from the block's centre turned as the hand
        turns."""
        d = _turn_xy(self.grasp - self.pos0, place_hand_yaw - hand_yaw)
        est = self.target + np.array([d[0], d[1], self.vhalf - self.depth])
        return est, np.array([est[0], est[1], self.lift[2]])

    def _supports_and_room(self, deliberate: Placement, target: np.ndarray,
                           q_target: np.ndarray) -> SkillResult | None:
        """Refuses supports that stand outside the target region, and a place taken."""
        v, obj, placement = self.view, self.obj, self.placement
        if placement.on:
            region = v.scene.regions[placement.at]
            aim = v.scene.target_xy(Placement(placement.at),
                                    [v.pose(s)[0][:2] for s in placement.on])
            if math.dist(aim, region.center) > region.radius + 0.02:
                where = ", ".join(f"{s} at {v.scene.region_of(v.pose(s)[0][:2]) or 'no region'}"
                                  for s in placement.on)
                return self.result(False, f"cannot put {obj} on {' and '.join(placement.on)} "
                                   f"at {placement.at}: the supports are elsewhere ({where})",
                                   target=target)
        blocked = v.blocking(obj, target[:2], yaw_of(q_target), deliberate.on,
                             inside=deliberate.inside)
        if blocked:
            where = f"on {' and '.join(deliberate.on)}" if deliberate.on else \
                f"at {placement.at}"
            return self.result(False, f"no room for {obj} {where}: {', '.join(blocked)} "
                               f"{'is' if len(blocked) == 1 else 'are'} in the way",
                               target=target)
        return None

    def _plan(self, hand_yaw: float) -> tuple[tuple[float, ...], float]:
        """The pre-grasp joints and the place hand yaw for ``hand_yaw``, with every key pose
        solved (Unreachable when one is not)."""
        robot = self.robot
        if self.upright:
            rel = yaw_of(self.q0) - hand_yaw
            place_hand_yaw = hand_yaw + _wrap_sym(self.target_yaw - rel - hand_yaw, self.sym)
        else:
            place_hand_yaw = hand_yaw
        est_place, est_above = self._estimated_place(hand_yaw, place_hand_yaw)
        q_pre = robot.solve(self.pre, robot.down(hand_yaw), seed=robot.home).q
        for pose, yaw in ((self.grasp, hand_yaw), (self.lift, hand_yaw),
                          (est_above, place_hand_yaw), (est_place, place_hand_yaw)):
            robot.solve(pose, robot.down(yaw), seed=q_pre)
        return q_pre, place_hand_yaw

    def choose_yaw(self) -> SkillResult | None:
        """The first way to take the block (hand yaw and grasp point) whose key poses all
        solve and whose approach touches nothing; refuses when none does."""
        failure: Unreachable | None = None
        home = self.robot.joint_positions()
        for hand_yaw, xy in self.ways:  # every key pose is checked before the arm moves
            self._take_at(xy)
            try:
                q_pre, place_hand_yaw = self._plan(hand_yaw)
            except Unreachable as exc:
                failure = failure or exc
                continue
            touched = self._joint_move_touches(home, q_pre)
            if touched:  # the arm's links would sweep into a neighbour on the approach
                failure = failure or Unreachable(f"the approach would touch "
                                                 f"{', '.join(touched)}")
                continue
            est_place, est_above = self._estimated_place(hand_yaw, place_hand_yaw)
            walls = self._lowering_touches(est_above, est_place, place_hand_yaw,
                                           self._held(self.pos0 - self.grasp, hand_yaw))
            if walls:  # taken this way, the fingers would not fit in the container
                failure = failure or Unreachable(f"the lowering into "
                                                 f"{self.placement.inside} would touch "
                                                 f"{', '.join(sorted(walls))}")
                continue
            self.q_pre, self.place_hand_yaw, self.hand_yaw = q_pre, place_hand_yaw, hand_yaw
            return None
        return self.result(False, f"cannot move {self.obj} to {self.placement.at}: {failure}",
                           target=self.target)

    def _beside(self) -> np.ndarray:
        """Where a grasp misses the block (the ``miss`` fault): its centre moved along the
        fingers' width past the block's end, the fingers clear of it by
        :data:`MISS_GAP`, on the side farther from the other objects the view has."""
        yaw = self.hand_yaw  # the fingers close along hand yaw - 90 deg: width along yaw
        along = np.array([math.cos(yaw), math.sin(yaw)])
        half = self.view.half_extents(self.obj)
        reach = float(max(half[0], half[1])) + FINGER_WIDTH / 2 + MISS_GAP
        centre = self.pos0[:2]
        others = [self.view.pose(n)[0][:2] for n in self.view.located_names() if n != self.obj]

        def room(sign: float) -> float:
            at = centre + sign * reach * along
            return min((float(np.linalg.norm(at - o)) for o in others), default=1.0)

        return centre + max((1.0, -1.0), key=room) * reach * along

    def _give_up(self, reason: str) -> SkillResult:
        """Open the hand, go home, and fail with ``reason``."""
        self.robot._fingers(FINGER_OPEN)
        self.robot._home(self.clock)
        return self.result(False, reason, target=self.target)

    def pick(self) -> SkillResult | None:
        """Approach, descend, grasp, lift; then measure the block in the hand and
        compensate the place target."""
        robot, clock, obj = self.robot, self.clock, self.obj
        if self.fault.miss:  # the deliberate miss: the hand closes beside the block
            self._take_at(self._beside())
        grasp, lift, pre, hand_yaw = self.grasp, self.lift, self.pre, self.hand_yaw
        self.phases.append("approach")
        self.preshape = min(FINGER_OPEN, min(h for _a, h in self.axes) + PRESHAPE_GAP)
        robot._fingers(self.preshape)
        robot._joints_to(clock, self.q_pre, 1.0)
        robot._converge(clock, pre)
        self.phases.append("descend")
        robot._line(clock, pre, grasp, 0.6, hand_yaw)
        robot._converge(clock, grasp)
        self.phases.append("grasp")
        robot._fingers(0.0)
        clock.wait(0.1)
        robot._wait_fingers(clock, 0.6)
        self.width = width = float(2 * min(h for _a, h in self.axes))
        opening = robot.finger_opening()
        if opening < width - 0.01:
            return self._give_up(f"the grasp of {obj} missed (fingers closed to "
                                 f"{opening * 100:.1f} cm on a {width * 100:.1f} cm block)")
        self.phases.append("lift")
        robot._line(clock, grasp, lift, 0.6, hand_yaw)
        robot._converge(clock, lift, 0.3)
        self.hand, hand_q = robot.hand_pose()
        lifted = self._block_after_lift(hand_q)
        if lifted is None:
            return self._give_up(f"the grasp of {obj} did not hold in the lift")
        self.block, block_q = lifted
        # measure the block in the hand and compensate the place target
        rot = np.array(robot.world.p.getMatrixFromQuaternion(hand_q.tolist())).reshape(3, 3)
        self.offset_local = rot.T @ (self.block - self.hand)
        if self.upright:
            rel = yaw_of(block_q) - yaw_of(hand_q)
            self.place_hand_yaw = hand_yaw + _wrap_sym(self.target_yaw - rel - hand_yaw,
                                                       self.sym)
        rot_place = np.array(robot.world.p.getMatrixFromQuaternion(
            robot.down(self.place_hand_yaw).tolist())).reshape(3, 3)
        self.place_at = self.target - rot_place @ self.offset_local
        self.above = np.array([self.place_at[0], self.place_at[1], self.lift[2]])
        return None

    def _block_after_lift(self, hand_q: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Where the block is after the lift, or None when it stayed behind.

        Without a camera: the world's truth. With one: the fingers must still be closed
        on the block's width, and a look must not see the block down where it stood. Its
        pose in the hand is then the grasp's geometry (it sits ``vhalf - depth`` under the
        grasp frame, turned as it stood): measured against the truth, that is within a
        millimetre, where a look at a block in the hand is a centimetre off (the fingers
        hide half of it), so the look decides only whether the block came along."""
        lift, grasp = self.lift, self.grasp
        if not self.camera:
            block, block_q = self.w.pose(self.obj)
            return None if block[2] < self.pos0[2] + 0.5 * (lift[2] - grasp[2]) else \
                (block, block_q)
        if self._finger_slack() is not None:
            return None
        seen = self.sense.look()
        if seen.located(self.obj) and \
                seen.pose(self.obj)[0][2] < self.pos0[2] + 0.5 * (lift[2] - grasp[2]):
            return None
        pb = self.w.p
        rot = np.array(pb.getMatrixFromQuaternion(hand_q.tolist())).reshape(3, 3)
        at_grasp = np.array(pb.getMatrixFromQuaternion(
            self.robot.down(self.hand_yaw).tolist())).reshape(3, 3)
        local = at_grasp.T @ (self.pos0 - self.grasp)  # the block from the hand, as taken
        return self.hand + rot @ local, self.q0

    def _finger_slack(self) -> str | None:
        """Why the fingers no longer hold the block (closed past it, or opened), or None."""
        opening = self.robot.finger_opening()
        if opening < self.width - HOLD_CLOSED:
            return f"the fingers closed to {opening * 100:.1f} cm"
        if opening > self.width + HOLD_OPENED:
            return f"the fingers opened to {opening * 100:.1f} cm"
        return None

    def held(self) -> str | None:
        """Why the block is no longer where it sat in the hand, or None while it is: by the
        world's truth without a camera, by the fingers with one."""
        dropped = f"the grasp of {self.obj} slipped during the carry: it dropped"
        if self.camera:
            return None if self._finger_slack() is None else dropped
        b = self.w.pose(self.obj)[0]
        h, hq = self.robot.hand_pose()
        r = np.array(self.robot.world.p.getMatrixFromQuaternion(hq.tolist())).reshape(3, 3)
        if np.linalg.norm(b - (h + r @ self.offset_local)) > HOLD_TOLERANCE:
            return dropped
        return None

    def _rest(self, seconds: float) -> None:
        """Let the world come to rest (bounded by ``seconds``) as the sense can tell: by
        its velocities without a camera, by image differencing with one."""
        self.sense.rest(self.clock, seconds)

    def _carry_hand_path(self, n: int) -> CarryPlan:
        """The hand's carry from the lift to above the place, checked for collisions.

        With a motion model, its block path (a rollout from the block in the hand to the
        block's position with the hand above the place: the carry ends there, the lowering
        is its own phase) moved to the hand, with its own shape and timing; without one, a
        straight min-jerk line. The path is checked against the other objects and the table
        with the block and the hand in it, and replanned where it would touch
        (:func:`petrictl.sim.motion.plan_carry`): the verdict is a free path or the reason
        there is none. Raises Unreachable for a motion model that gives no usable path.
        """
        lift, above = self.lift, self.above
        if self.carry_path is not None:
            goal = self.block + (above - self.hand)
            pts = np.asarray(self.carry_path(self.block.copy(), goal, n), float)
            if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2 or \
                    not np.all(np.isfinite(pts)):
                raise Unreachable("the motion model gave no usable path")
            path = pts + (self.hand - self.block)  # the block's path → the hand's path
            # end exactly above the place: the model's small residual, blended out
            ramp = min_jerk(np.linspace(0.0, 1.0, len(path)))[:, None]
            path = path + ramp * (above - path[-1])
            path[0] = self.hand
        else:
            s = min_jerk(np.arange(1, n + 1) / n)[:, None]
            path = lift + (above - lift) * s
        return plan_carry(path, self.hand_yaw, self.place_hand_yaw, self._held(),
                          self._obstacles(), table_z=self.w.scene.table_height,
                          ceiling=max(lift[2], above[2]) + HEADROOM)

    def _held(self, d: np.ndarray | None = None, hand_yaw: float | None = None) -> Held:
        """The block in the hand and the hand round it (:func:`held_geometry`): the block
        ``d`` from the hand (as measured after the lift unless given) taken at
        ``hand_yaw`` (the chosen one unless given)."""
        vhalf, axes, _tilt = self.robot._geometry(self.view, self.obj)
        d = self.block - self.hand if d is None else d
        hand_yaw = self.hand_yaw if hand_yaw is None else hand_yaw
        offset = (*_turn_xy(d, -hand_yaw), d[2])  # in the hand's yaw frame
        hand = HandShape(FINGERTIP_ABOVE, FINGER_THICKNESS, FINGER_WIDTH, HAND_ABOVE,
                         (float(HAND_HALF[0]), float(HAND_HALF[1])))
        return held_geometry(hand, offset, (axes[0][1], axes[1][1], vhalf),
                             axes[0][0] - hand_yaw, min(h for _a, h in axes))

    def _lowering_touches(self, above: np.ndarray | None = None,
                          place_at: np.ndarray | None = None, yaw: float | None = None,
                          held: Held | None = None) -> set[str]:
        """What the lowering (straight down from ``above`` to ``place_at``, the hand at
        ``yaw``: the measured place unless given) would touch, the block's supports and a
        container's floor apart (they are what it is put on), with :data:`LOWER_MARGIN` of
        room: a block put into a container must come down between its walls, and so must
        the fingers round it. Only placements into a container are checked."""
        if self.placement.inside is None:
            return set()
        support = {*self.placement.on, f"{self.placement.inside} floor"}
        obstacles = [b for b in self._obstacles() if b.name not in support]
        line = np.linspace(self.above if above is None else above,
                           self.place_at if place_at is None else place_at, 24)
        yaw = self.place_hand_yaw if yaw is None else yaw
        hit, names = collisions(line, np.full(len(line), yaw),
                                self._held() if held is None else held, obstacles,
                                margin=LOWER_MARGIN)
        return names if hit.any() else set()

    def _obstacles(self) -> list[Box]:
        """The objects other than the carried one as obstacle boxes, as the view has them
        (the camera's belief in camera mode): :func:`view_obstacles`."""
        return view_obstacles(self.view, skip=self.obj)

    def _reachable(self, path: np.ndarray) -> None:
        """Solve every few poses of the carry on the shadow arm (Unreachable if one fails),
        so a carry the arm cannot follow is refused before it starts."""
        robot, q = self.robot, self.robot.joint_positions()
        yaws = carry_yaws(len(path), self.hand_yaw, self.place_hand_yaw)
        for i in sorted({*range(0, len(path), 4), len(path) - 1}):
            q = robot.solve(path[i], robot.down(float(yaws[i])), seed=q).q

    def _put_back(self, reason: str) -> SkillResult:
        """No carry: lower the block back where it was, let go, go home, fail with
        ``reason`` (dropping it from the lift could knock its neighbours)."""
        robot, clock = self.robot, self.clock
        self.phases.append("put back")
        robot._line(clock, robot.hand_pose()[0], self.grasp, 0.6, self.hand_yaw)
        robot._converge(clock, self.grasp, 0.4)
        robot._fingers(self.preshape)
        robot._wait_fingers(clock, 0.5)
        robot._line(clock, self.grasp, self.pre, 0.5, self.hand_yaw)
        robot._home(clock)
        self._rest(1.5)
        return self.result(False, reason, held=False, target=self.target)

    def carry(self) -> SkillResult | None:
        """Plan the carry (refused, the block put back, when there is no collision-free,
        reachable one), then carry the block above its place, with the deliberate slip or
        drop if asked and the hold checked every frame."""
        robot, clock = self.robot, self.clock
        self.phases.append("carry")
        d = float(np.linalg.norm(self.above[:2] - self.lift[:2]))
        n = robot._frames(0.6 + d / 0.3)
        self.carry_plan = plan = self._carry_hand_path(n)
        where = f"of {self.obj} to {self.placement.at}"
        if plan.path is None:
            return self._put_back(f"no collision-free carry {where}: {plan.reason}")
        touched = self._lowering_touches()
        if touched:
            into = f" into {self.placement.inside}" if self.placement.inside else ""
            return self._put_back(f"no room to lower {self.obj}{into}: it or the fingers "
                                  f"would touch {', '.join(sorted(touched))}")
        try:
            self._reachable(plan.path)
        except Unreachable as exc:
            return self._put_back(f"no reachable collision-free carry {where}: {exc}")
        path, n = plan.path, len(plan.path)
        slip_at = n // 2 if self.fault.slip else -1
        if self.fault.drop_at is not None:  # the fingers open this far through the carry
            slip_at = min(n, max(1, round(n * float(self.fault.drop_at))))
        check_count = [0]

        def carry_check() -> str | None:
            check_count[0] += 1
            if check_count[0] == slip_at:
                robot._fingers(FINGER_OPEN)  # the deliberate slip
            return self.held()

        reason = robot._cartesian(clock, path, self.hand_yaw, self.place_hand_yaw, carry_check)
        if reason is None:
            robot._converge(clock, self.above, 0.3)
            reason = self.held()
        if reason is not None:
            robot._fingers(FINGER_OPEN)
            robot._home(clock)
            self._rest(2.0)
            return self.result(False, reason, held=False, target=self.target)
        return None

    def _joint_move_touches(self, q0: Sequence[float], q1: Sequence[float],
                            margin: float = 0.005) -> list[str]:
        """The objects (but the carried one) that the arm's links come within ``margin`` of
        on the joint-space move from ``q0`` to ``q1`` (:meth:`Robot.joint_move_touches`
        with :meth:`_obstacles`). For the approach (home to pre-grasp) and the retreat
        (above the place to home)."""
        return self.robot.joint_move_touches(q0, q1, self._obstacles(), margin)

    def place(self) -> SkillResult | None:
        """Lower the block, release it, retreat and go home (it never stops the attempt)."""
        robot, clock, place, yaw = self.robot, self.clock, self.place_at, self.place_hand_yaw
        self.phases.append("lower")
        robot._line(clock, self.above, place, 0.7, yaw)
        robot._converge(clock, place, 0.4)
        self.phases.append("release")
        robot._fingers(self.preshape)
        robot._wait_fingers(clock, 0.5)
        self.phases.append("retreat")
        up = place + np.array([0.0, 0.0, 0.10])
        robot._line(clock, place, up, 0.4, yaw)
        robot._joints_to(clock, robot.home, 1.0)
        robot._joints_settle(clock, robot.home)
        self._rest(1.5)
        return None

    def verdict(self) -> SkillResult:
        """After the skill: everything still in the workspace, the block near its target
        (by the world's truth, or by a look from home in camera mode)."""
        if self.camera:
            return self._verdict_seen()
        w, obj, target = self.w, self.obj, self.target
        outside = [n for n in w.object_names if not w.in_workspace(n)]
        if outside:
            return self.result(False, f"{', '.join(outside)} left the workspace", held=True,
                               target=target)
        landed = w.pose(obj)[0]
        miss = float(np.linalg.norm(landed[:2] - target[:2]))
        if miss > PLACE_TOLERANCE:
            return self.result(False, f"{obj} landed {miss * 100:.1f} cm from its target",
                               held=True, target=target)
        return self.result(True, None, held=True, target=target)

    def _verdict_seen(self) -> SkillResult:
        """The verdict by looking: the block must be seen within :data:`PLACE_TOLERANCE`
        and :data:`PLACE_YAW_TOLERANCE` of its target; seen further off, it is
        ``misplaced`` (the caller may take it again); not seen, the skill cannot tell."""
        obj, target = self.obj, self.target
        assert target is not None
        self.after = seen = self.sense.look()
        outside = [n for n in seen.located_names() if not seen.in_workspace(n)]
        if outside:
            return self.result(False, f"{', '.join(outside)} left the workspace", held=True,
                               target=target)
        if not seen.located(obj):
            return self.result(False, f"{obj} is not seen where it was put", held=True,
                               target=target)
        landed, q = seen.pose(obj)
        self.seen_at = landed
        miss = float(np.linalg.norm(landed[:2] - target[:2]))
        turn = abs(math.degrees(_wrap_sym(yaw_of(q) - self.target_yaw, self.sym)))
        if miss > PLACE_TOLERANCE or (self.upright and not self.round
                                      and turn > PLACE_YAW_TOLERANCE):
            self.misplaced = True
            return self.result(False, f"{obj} is seen {miss * 100:.1f} cm and {turn:.0f} deg "
                               f"from its target", held=True, target=target)
        return self.result(True, None, held=True, target=target)


def _lying_round(rot: np.ndarray, half: np.ndarray
                 ) -> tuple[float, list[tuple[float, float]], float]:
    """:meth:`Robot._geometry` of a round object lying on its curved side (a cup on its
    side): it stands its radius high whatever its roll about its own axis, its horizontal
    axes are that axis (half its length) and the one across it (its radius, where the
    fingers close), and its tilt is how far its axis leans from the horizontal."""
    axis = rot[:, 2]
    along = math.atan2(float(axis[1]), float(axis[0]))
    tilt = math.degrees(math.asin(min(1.0, abs(float(axis[2])))))
    return float(half[0]), [(along, float(half[2])), (along + math.pi / 2, float(half[0]))], tilt


def _wrap_sym(angle: float, period: float) -> float:
    """``angle`` moved by whole ``period`` s into [-period/2, period/2)."""
    return (angle + period / 2) % period - period / 2
