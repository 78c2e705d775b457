"""The simulated world: PyBullet with a table, a Franka Panda and the scene's blocks.

One :class:`World` is one physics client (DIRECT by default, a window with ``gui=True``)
built from a :class:`~petrictl.scenario.scene.Scene`: a ground plane at the table height, the
robot from ``pybullet_data`` on its fixed base at its home pose, and every object as a
rigid body of its shape (a box, a cylinder, or a container's floor and walls as one
compound body: :func:`object_shape`) with the scene's colour, size and mass (lateral
friction 1.0). The time step is fixed (``scene.time_step``) and the world owns a seeded
random generator (``World.rng``) that the simulated person and perturbations draw from, so
a run with the same seed is the same run.

PyBullet is imported here and only here (and in the modules that use a World), so the
analysis commands never pay for it.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
import pybullet_data

from petrictl.errors import InputError, PetrictlError
from petrictl.scenario.scene import Camera, Placement, Scene, SceneObject
from petrictl.sim.layout import FREE_MARGIN, Layout, quat_from_yaw, rects_overlap, yaw_of
from petrictl.sim.sensor import SensorNoise

__all__ = [
    "ARM_JOINTS",
    "EE_LINK",
    "FINGER_JOINTS",
    "FREE_MARGIN",
    "LayeredCamera",
    "TruthRead",
    "World",
    "WorldError",
    "import_pybullet",
    "object_shape",
    "private_client",
    "quat_from_yaw",
    "rects_overlap",
    "yaw_of",
]

#: Panda (pybullet_data) joint indices: the 7 arm joints, the two fingers, the grasp frame.
ARM_JOINTS = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS = (9, 10)
EE_LINK = 11

#: Friction of the blocks and the table (NOTES.md: 1.0 holds in a finger grasp).
BLOCK_FRICTION = 1.0
#: Rolling friction of round objects (a cylinder, a bowl): a cup lying on its side comes
#: to rest where it was put, as a real one on a cloth would, instead of rolling for ever
#: on an ideal table.
ROLLING_FRICTION = 0.002
#: Colour of the table top: a grey that no block colour segmentation picks up.
TABLE_RGBA = (0.62, 0.60, 0.57, 1.0)
#: An object counts as still below these speeds (m/s, rad/s).
STILL_LINEAR = 0.003
STILL_ANGULAR = 0.03
#: The scene camera's light (TinyRenderer).
LIGHT_DIRECTION = (0.4, 0.2, 1.0)
#: Draw camera frames in layers (:class:`LayeredCamera`); False draws them in one piece.
LAYERED_RENDER = True
#: The arm's layer is drawn again once a joint has moved more than this (rad or m) since
#: it was last drawn: the arm is then drawn at most half a millimetre from where it is, a
#: tenth of a pixel at the camera's distance (about 5 mm a pixel). (The arm settling at
#: home creeps by about 1e-4 rad a frame: a finer limit would redraw it every frame.)
ARM_STILL = 5e-4
#: Arm images a camera keeps for the world it draws (the newest first): the arm comes back
#: to rest at home after every skill, so its home image is drawn once an episode.
ARM_IMAGES = 3
#: Where a prop waits out of sight (below the table, beyond the camera's far plane).
PROP_AWAY = [0.0, 0.0, -50.0]
#: The blocks' layer is drawn again once a block has moved more than this (m, or a
#: quaternion component: about 4e-5 rad) since it was last drawn: a block at rest creeps
#: by about 1e-6 m a frame, and 2e-5 m is a 250th of a pixel at the camera's distance.
BLOCKS_STILL = 2e-5


class WorldError(PetrictlError):
    """The simulator could not be started or asked to do something impossible (exit 2)."""


class TruthRead(WorldError):
    """Ground truth was read while the world was sealed (:meth:`World.sealed`): a skill that
    must act on what the camera saw asked the simulator where an object is. A bug, never
    an outcome of the world: the run loop lets it through (``fatal``) rather than taking it
    for a world that failed."""

    fatal = True


#: What a sealed world allows (:meth:`World.sealed`): an allow-list, so a PyBullet call
#: nobody thought of (``rayTest`` finds a block, ``getContactPoints`` says what touches
#: what) is refused by default. Allowed are the robot's own motion (stepping, its motor
#: commands) and pure arithmetic on poses; everything else raises :class:`TruthRead`
#: unless the world's own sensor or physics is running (rendering, step hooks).
SEALED_CALLS = frozenset({
    "stepSimulation", "setJointMotorControl2", "setJointMotorControlArray",
    "getMatrixFromQuaternion", "getQuaternionFromEuler", "getEulerFromQuaternion",
    "multiplyTransforms", "invertTransform", "getDifferenceQuaternion",
    "getAxisAngleFromQuaternion", "getQuaternionFromAxisAngle", "isNumpyEnabled"})
#: Proprioception: allowed while sealed for the robot's own body only (its joints and
#: links are the robot's, not the simulator's secret); for any other body, refused.
OWN_BODY_CALLS = frozenset({"getJointState", "getJointStates", "getLinkState", "getLinkStates",
                            "getNumJoints", "getJointInfo"})
#: Kept for readers of the old name: the calls that read where bodies are, how they move or
#: what they touch (a sealed world refuses these and every other call not allowed).
TRUTH_CALLS = frozenset({"getBasePositionAndOrientation", "getBaseVelocity", "getAABB",
                         "getContactPoints", "getClosestPoints", "getOverlappingObjects",
                         "rayTest", "rayTestBatch"})


def import_pybullet() -> Any:
    """Import PyBullet without its "build time" banner on stderr (it is written by C code
    at import, so it is silenced at the file-descriptor level)."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


class _Client:
    """Calls into one PyBullet physics client: ``c.stepSimulation()`` means
    ``pybullet.stepSimulation(physicsClientId=cid)``, and only ever this client (a call
    that names another ``physicsClientId`` is refused). (pybullet_utils' BulletClient
    prints ``argv[0]=`` on stdout, which would spoil ``--json`` output.)

    While ``sealed`` and not ``sensing``, only :data:`SEALED_CALLS`, the
    :data:`OWN_BODY_CALLS` on a body of ``own`` and constants are let through; any other
    call raises :class:`TruthRead`.
    """

    def __init__(self, pb: Any, cid: int):
        self._pb = pb
        self.cid = cid
        self.sealed = 0
        self.sensing = 0
        #: The bodies whose joints and links are proprioception (the robot's).
        self.own: frozenset[int] = frozenset()

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._pb, name)
        if not callable(attr):
            return attr  # a constant
        if name == "isNumpyEnabled":
            return attr
        cid = self.cid

        def call(*args: Any, **kwargs: Any) -> Any:  # checked when called, not fetched
            if kwargs.setdefault("physicsClientId", cid) != cid:
                raise WorldError(f"{name}: this client calls physics client {cid} only")
            if self.sealed and not self.sensing:
                self._check_sealed(name, args, kwargs)
            return attr(*args, **kwargs)

        return call

    def _check_sealed(self, name: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
        """Raise :class:`TruthRead` unless call ``name`` is allowed in a sealed world."""
        if name in SEALED_CALLS:
            return
        if name not in OWN_BODY_CALLS:
            raise TruthRead(f"{name} is not allowed while the world is sealed (the skills "
                            f"act on perceived poses only)")
        body = args[0] if args else kwargs.get("bodyUniqueId")
        if body not in self.own:
            raise TruthRead(f"{name} of body {body} reads the simulator's ground truth while "
                            f"the world is sealed (only the robot's own joints and links "
                            f"are proprioception)")


def private_client() -> _Client:
    """A new DIRECT physics client of its own, behind a :class:`_Client` (the robot's
    kinematics-only shadow arm): the caller never holds the raw ``pybullet`` module, so
    nothing it calls can reach another client (a sealed world's)."""
    pb = import_pybullet()
    return _Client(pb, pb.connect(pb.DIRECT))


class World(Layout):
    """A PyBullet world built from a scene; use as a context manager (``with World(s) as w``).

    The contract with the person, the robot, perception and the executor:
    :meth:`reset`, :meth:`step`, :meth:`settle`, :meth:`poses`, :meth:`render`,
    :meth:`save_state` / :meth:`restore_state`, :meth:`place_object` (teleport, for setting
    a scene up only), :meth:`object_id`, :meth:`in_workspace`, :meth:`close`.

    ``arm_visuals``: load the arm's meshes for drawing into this world's own client. A
    headless world draws its frames in layers (:class:`LayeredCamera`, which has its own
    arm), so by default only a window or ``LAYERED_RENDER = False`` loads them: parsing
    the Panda's visual meshes was most of a world's construction, a twentieth of a campaign
    episode. A frame drawn in one piece without them takes the arm from the layers.
    """

    def __init__(self, scene: Scene, *, gui: bool = False, seed: int | None = None,
                 arm_visuals: bool | None = None):
        pb = import_pybullet()
        self.scene = scene
        self.arm_visuals = bool(gui or not LAYERED_RENDER if arm_visuals is None
                                else arm_visuals)
        self.seed = scene.seed if seed is None else int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.sensor = SensorNoise(scene.camera.noise, self.seed)
        #: The sensor of another camera's frames (the wrist's), made on its first frame.
        self._view_sensor: SensorNoise | None = None
        self.gui = gui
        self.time = 0.0
        self.steps = 0
        self._step_hooks: list[Callable[[], None]] = []
        self._close_hooks: list[Callable[[], None]] = []
        self._wall0: float | None = None
        self._sim0 = 0.0
        self._fresh = False
        self._last_frame: tuple[Any, tuple[np.ndarray, ...]] | None = None
        if gui and sys.platform.startswith("linux") and not (
                os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            # PyBullet's window code calls exit() when it finds no X server: refuse first
            raise WorldError("--gui needs a display, and DISPLAY is not set "
                             "(run without --gui, or under xvfb-run)")
        cid = pb.connect(pb.GUI if gui else pb.DIRECT)
        if cid < 0:
            raise WorldError("cannot start the simulator" +
                             (" window (is there a display? try without --gui)" if gui else ""))
        self.p = _Client(pb, cid)
        self._pb = pb
        self._closed = False
        try:
            self._build(pybullet_data.getDataPath())
        except BaseException:
            self.close()
            raise

    # ----- construction -------------------------------------------------------------------
    def _build(self, data_path: str) -> None:
        """Load the table, the robot and the scene's objects (bottom-up) into PyBullet."""
        p, scene = self.p, self.scene
        p.resetSimulation()
        p.setAdditionalSearchPath(data_path)
        p.setGravity(0, 0, -9.81)
        p.setTimeStep(scene.time_step)
        # 50 solver iterations (PyBullet's default) hold a grasped block and a stack as 100
        # did (the campaign's episodes end alike), in a sixth less time a step
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, numSolverIterations=50)
        if self.gui:
            p.configureDebugVisualizer(self._pb.COV_ENABLE_GUI, 0)
            cam = scene.camera
            d = np.asarray(cam.target) - np.asarray(cam.eye)
            p.resetDebugVisualizerCamera(
                float(np.linalg.norm(d)), math.degrees(math.atan2(d[1], d[0])) - 90.0,
                math.degrees(math.atan2(d[2], math.hypot(d[0], d[1]))), list(cam.target))
        self.plane = p.loadURDF("plane.urdf", [0, 0, scene.table_height])
        p.changeDynamics(self.plane, -1, lateralFriction=BLOCK_FRICTION)
        # a plain, unsaturated table top: the default checker texture is light blue, which
        # colour segmentation would mistake for the blue block
        p.changeVisualShape(self.plane, -1, textureUniqueId=-1, rgbaColor=list(TABLE_RGBA))
        urdf = scene.robot.urdf
        if not os.path.isabs(urdf) and not os.path.exists(os.path.join(data_path, urdf)):
            raise InputError(f"robot urdf {urdf!r} is not in pybullet_data", source=scene.source)
        try:
            # no self-collision: the motions are planned clear of the arm's own links (IK
            # within joint limits), and testing every pair of the Panda's meshes each step
            # was a tenth of the physics
            self.robot = p.loadURDF(urdf, list(scene.robot.base), useFixedBase=True,
                                    flags=0 if self.arm_visuals
                                    else self._pb.URDF_IGNORE_VISUAL_SHAPES)
            p.own = frozenset({self.robot})
        except self._pb.error as exc:
            raise InputError(f"cannot load robot urdf {urdf!r}: {exc}",
                             source=scene.source) from None
        if not self.arm_visuals:  # TinyRenderer draws the collision shapes instead: hide them
            for link in range(-1, p.getNumJoints(self.robot)):
                p.changeVisualShape(self.robot, link, rgbaColor=[0.0, 0.0, 0.0, 0.0])
        for j in FINGER_JOINTS:
            p.changeDynamics(self.robot, j, lateralFriction=1.5, spinningFriction=0.001)
        self._ids: dict[str, int] = {}
        self._half: dict[str, np.ndarray] = {}
        for obj in scene.objects:
            half = np.asarray(obj.size, float) / 2.0
            col = object_shape(p, self._pb, obj, collision=True)
            vis = object_shape(p, self._pb, obj, collision=False)
            body = p.createMultiBody(baseMass=obj.mass, baseCollisionShapeIndex=col,
                                     baseVisualShapeIndex=vis,
                                     basePosition=[0, 0, 1.0 + len(self._ids)])
            p.changeDynamics(body, -1, lateralFriction=BLOCK_FRICTION, spinningFriction=0.001,
                             rollingFriction=ROLLING_FRICTION if obj.round else 0.0,
                             restitution=0.0, linearDamping=0.04, angularDamping=0.04)
            self._ids[obj.name] = body
            self._half[obj.name] = half
        self._names = {v: k for k, v in self._ids.items()}
        #: Visual-only bodies (the person's hand): body id -> (half extents, rgba).
        self._props: dict[int, tuple[tuple[float, ...], tuple[float, ...]]] = {}
        self.reset()

    def reset(self) -> None:
        """Objects at their start placements (stacks built bottom-up), robot at home, settled."""
        self.home_robot()
        order = self._bottom_up({o.name: o.start for o in self.scene.objects})
        for i, name in enumerate(self.scene.object_names):  # park them apart first
            self.p.resetBasePositionAndOrientation(self._ids[name], [5.0 + i, 5.0, 0.5],
                                                   [0, 0, 0, 1])
        for name in order:
            self.place_object(name, self.scene.object(name).start)
        self.settle(480)

    def home_robot(self) -> None:
        """Put the arm at its home joint angles with the fingers open (teleport)."""
        home = list(self.scene.robot.home)
        for j, q in zip(ARM_JOINTS, home, strict=False):
            self.p.resetJointState(self.robot, j, q)
            self.p.setJointMotorControl2(self.robot, j, self._pb.POSITION_CONTROL,
                                         targetPosition=q, force=240)
        for j in FINGER_JOINTS:
            self.p.resetJointState(self.robot, j, 0.04)
            self.p.setJointMotorControl2(self.robot, j, self._pb.POSITION_CONTROL,
                                         targetPosition=0.04, force=40)

    @staticmethod
    def _bottom_up(placements: Mapping[str, Placement]) -> list[str]:
        """Objects ordered so that every support comes before what rests on it."""
        done: list[str] = []
        visiting: set[str] = set()

        def visit(n: str) -> None:
            if n in done:
                return
            if n in visiting:
                raise InputError(f"start placements form a cycle through {n!r}")
            visiting.add(n)
            for s in placements[n].on if n in placements else ():
                visit(s)
            visiting.discard(n)
            done.append(n)

        for name in placements:
            visit(name)
        return done

    # ----- the contract -------------------------------------------------------------------
    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def on_close(self, hook: Callable[[], None]) -> None:
        """Call ``hook()`` when the world closes (a robot's private IK client, say)."""
        self._close_hooks.append(hook)

    def close(self) -> None:
        """Disconnect from the physics server (idempotent)."""
        if not self._closed:
            self._closed = True
            for hook in self._close_hooks:
                with contextlib.suppress(Exception):
                    hook()
            with contextlib.suppress(self._pb.error):
                self._pb.disconnect(physicsClientId=self.p.cid)

    def __del__(self) -> None:  # a forgotten world must not keep a physics server alive
        with contextlib.suppress(Exception):
            self.close()

    def object_id(self, name: str) -> int:
        """The PyBullet body id of object ``name`` (KeyError for an unknown object)."""
        return self._ids[name]

    def object_name(self, body: int) -> str | None:
        """The object whose body id is ``body`` (None for the robot, the table, background)."""
        return self._names.get(body)

    def half_extents(self, name: str) -> np.ndarray:
        """Half the object's size (x, y, z) in its own frame."""
        return self._half[name].copy()

    def add_step_hook(self, hook: Callable[[], None]) -> Callable[[], None]:
        """Call ``hook()`` before every physics step (the person's hand, perturbations).
        Returns a function that removes it."""
        self._step_hooks.append(hook)

        def remove() -> None:
            if hook in self._step_hooks:
                self._step_hooks.remove(hook)

        return remove

    def step(self, n: int = 1) -> None:
        """Advance the simulation by ``n`` fixed time steps.

        With a window (``gui=True``) the simulation is paced to real time, so a person
        watching sees it at its true speed; without one it runs as fast as it can.
        """
        for _ in range(int(n)):
            if self._step_hooks:
                with self._sensing():
                    for hook in tuple(self._step_hooks):
                        hook()
            self.p.stepSimulation()
            self.steps += 1
            self.time += self.scene.time_step
            if self.gui:
                self._pace()

    def _pace(self) -> None:
        """With a window, sleep so that simulated time runs no faster than real time."""
        now = time.perf_counter()
        if self._wall0 is None or now - self._wall0 > self.time - self._sim0 + 1.0:
            self._wall0, self._sim0 = now, self.time  # (re)start the clock after a stall
        ahead = (self.time - self._sim0) - (now - self._wall0)
        if ahead > 0:
            time.sleep(min(ahead, 0.1))

    # ----- props: what the camera sees but nothing touches -----------------------------------
    def add_prop(self, half_extents: Sequence[float], rgba: Sequence[float]) -> int:
        """A visual-only box (no mass, no collision: nothing it passes through moves), put
        away out of sight; :meth:`move_prop` shows it. The layered camera draws it with the
        blocks. Returns its body id."""
        half = tuple(float(v) for v in half_extents)
        colour = tuple(float(v) for v in rgba)
        vis = self.p.createVisualShape(self._pb.GEOM_BOX, halfExtents=list(half),
                                       rgbaColor=list(colour))
        body = int(self.p.createMultiBody(baseMass=0, baseCollisionShapeIndex=-1,
                                          baseVisualShapeIndex=vis, basePosition=PROP_AWAY))
        self._props[body] = (half, colour)
        return body

    def move_prop(self, body: int, pos: Sequence[float], quat: Sequence[float]) -> None:
        """Put prop ``body`` at ``pos`` turned by ``quat``."""
        self.p.resetBasePositionAndOrientation(body, list(pos), list(quat))

    def hide_prop(self, body: int) -> None:
        """Put prop ``body`` away, out of the camera's sight."""
        self.p.resetBasePositionAndOrientation(body, PROP_AWAY, [0, 0, 0, 1])

    def props(self) -> dict[int, tuple[tuple[float, ...], tuple[float, ...]]]:
        """The props: body id -> (half extents, rgba)."""
        return dict(self._props)

    def is_still(self, names: Sequence[str] | None = None) -> bool:
        """Whether every named object (default all) moves slower than the still thresholds."""
        for name in names or self.object_names:
            lin, ang = self.p.getBaseVelocity(self._ids[name])
            if np.linalg.norm(lin) > STILL_LINEAR or np.linalg.norm(ang) > STILL_ANGULAR:
                return False
        return True

    def settle(self, max_steps: int = 480, *, still_steps: int = 12,
               on_step: Callable[[], None] | None = None) -> bool:
        """Step until every object has been still for ``still_steps`` steps in a row.

        Bounded by ``max_steps``; returns whether the objects settled. ``on_step`` is called
        after every step (the recorder writes video frames from it).
        """
        run = 0
        for _ in range(int(max_steps)):
            self.step()
            if on_step is not None:
                on_step()
            run = run + 1 if self.is_still() else 0
            if run >= still_steps:
                return True
        return False

    def poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Ground truth: ``{name: (position xyz, quaternion xyzw)}`` of every object."""
        out = {}
        for name in self.object_names:
            pos, orn = self.p.getBasePositionAndOrientation(self._ids[name])
            out[name] = (np.array(pos, float), np.array(orn, float))
        return out

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Position and quaternion of one object."""
        pos, orn = self.p.getBasePositionAndOrientation(self._ids[name])
        return np.array(pos, float), np.array(orn, float)

    def aabb(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box (min xyz, max xyz) of one object."""
        lo, hi = self.p.getAABB(self._ids[name])
        return np.array(lo, float), np.array(hi, float)

    # ----- the seal: what a skill in camera mode may not read ----------------------------
    @contextlib.contextmanager
    def sealed(self) -> Iterator[None]:
        """While inside, only the calls of an allow-list reach the simulator: stepping, the
        robot's motor commands, its own joints and links, arithmetic on poses
        (:data:`SEALED_CALLS`, :data:`OWN_BODY_CALLS`); every other call (object poses,
        velocities, boxes, contacts, ray tests, teleports ...) raises :class:`TruthRead`,
        except by the world's own sensor and physics (rendering, step hooks). The robot's
        skills run sealed in camera mode, so a skill that peeks at the simulator fails
        loudly in any test. They hold no raw ``pybullet`` module to go around the seal
        with: :mod:`petrictl.sim.robot` calls the world through this client and its
        private IK arm through one of its own (:func:`shadow_client`)."""
        self.p.sealed += 1
        try:
            yield
        finally:
            self.p.sealed -= 1

    @property
    def is_sealed(self) -> bool:
        """Whether ground truth is refused now."""
        return self.p.sealed > 0 and not self.p.sensing

    def referee(self) -> contextlib.AbstractContextManager[None]:
        """Read truth inside a sealed skill to *judge* it (a benchmark counting knocks, a
        test), never to help it: what is read here must not reach the robot."""
        return self._sensing()

    @contextlib.contextmanager
    def _sensing(self) -> Iterator[None]:
        """The world's own machinery (the camera, step hooks) reads truth even when sealed."""
        self.p.sensing += 1
        try:
            yield
        finally:
            self.p.sensing -= 1

    def render(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One frame of the scene camera (TinyRenderer, no shadows).

        Returns ``(rgb HxWx3 uint8, depth HxW float32 metres along the view axis,
        seg HxW int32 body id, -1 for background)``, the colour and depth spoilt as the
        scene's ``camera.noise`` says (:mod:`petrictl.sim.sensor`; depth 0.0 where the
        sensor lost it; the segmentation stays exact). Without a window the frame is drawn
        in layers (:class:`LayeredCamera`: the same pixels, a tenth of the time while the
        arm stands still); with one, or with bodies the layers do not know, in one piece.
        """
        with self._sensing():
            return self._render()

    def _render(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cam = self.scene.camera
        layers = None
        if LAYERED_RENDER and not self.gui and \
                self.p.getNumBodies() == 2 + len(self._ids) + len(self._props):
            layers = LayeredCamera.for_scene(self._pb, self.scene)
        if layers is not None:
            frame = layers.render(self)
            if self._last_frame is not None and self._last_frame[0] is frame:
                # the layers gave their last frame again: so is the clean result
                return self._sensed(self._last_frame[1])
            rgba, depth, seg = frame
        else:
            frame = None
            rgba, depth, seg = self._whole_frame()
        h, w = cam.height, cam.width
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()
        depth_m = cam.depth_to_metres(np.asarray(depth, dtype=np.float64).reshape(h, w))
        seg_arr = np.asarray(seg, dtype=np.int64).reshape(h, w)
        seg_arr = np.where(seg_arr < 0, -1, seg_arr & ((1 << 24) - 1)).astype(np.int32)
        out = (rgb, depth_m.astype(np.float32), seg_arr)
        self._last_frame = None if frame is None else (frame, out)
        return self._sensed(out)

    def _whole_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rgba, depth buffer, body ids)`` of this world's own client in one TinyRenderer
        frame; without the arm's meshes here, the arm of the layers is composed over it."""
        rgba, depth, seg = _camera_image(self._pb, self.scene, self.p.cid)
        if self.arm_visuals:
            return rgba, depth, seg
        arm = LayeredCamera.for_scene(self._pb, self.scene).arm_image(self.joint_positions())
        front, rgba, depth = _arm_over(arm, rgba, depth)
        return rgba, depth, np.where(front, self.robot, seg)

    def _sensed(self, clean: tuple[np.ndarray, np.ndarray, np.ndarray]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A clean frame as the camera's sensor gives it (fresh noise), in new arrays: a
        noisy sensor makes them, a clean one is copied."""
        rgb, depth, seg = clean
        if self.sensor.noise.clean:
            return rgb.copy(), depth.copy(), seg.copy()
        noisy_rgb, noisy_depth = self.sensor.apply(rgb, depth)
        return noisy_rgb, noisy_depth, seg.copy()

    def render_view(self, camera: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One frame of ``camera`` (the wrist's, placed by the arm's joints), as
        :meth:`render` gives the scene camera's: its own sensor's noise (``camera.noise``,
        drawn from a generator of its own), the segmentation exact. Drawn in one piece in
        this world's own client; the arm's meshes are drawn only where the world has them
        (``arm_visuals``), so the wrist camera sees the objects, never its own gripper."""
        with self._sensing():
            rgba, depth, seg = _camera_image(self._pb, self.scene, self.p.cid, camera)
        h, w = camera.height, camera.width
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()
        depth_m = camera.depth_to_metres(np.asarray(depth, dtype=np.float64).reshape(h, w))
        seg_arr = np.asarray(seg, dtype=np.int64).reshape(h, w)
        seg_arr = np.where(seg_arr < 0, -1, seg_arr & ((1 << 24) - 1)).astype(np.int32)
        if camera.noise.clean:
            return rgb, depth_m.astype(np.float32), seg_arr
        if self._view_sensor is None or self._view_sensor.noise != camera.noise:
            self._view_sensor = SensorNoise(camera.noise, seed=self.seed + 1)
        noisy_rgb, noisy_depth = self._view_sensor.apply(rgb, depth_m.astype(np.float32))
        return noisy_rgb, noisy_depth, seg_arr

    def fresh_frame(self) -> None:
        """Draw the blocks at their exact poses in the next frame (the robot's own looks,
        which measure depth: not even :data:`BLOCKS_STILL` of creep is left in them)."""
        self._fresh = True

    def joint_positions(self) -> np.ndarray:
        """Every joint position of the robot (radians or metres), in joint order."""
        n = self.p.getNumJoints(self.robot)
        return np.array([s[0] for s in self.p.getJointStates(self.robot, list(range(n)))])

    def save_state(self) -> int:
        """Snapshot the physics state in memory; returns an id for :meth:`restore_state`."""
        return int(self.p.saveState())

    def restore_state(self, state_id: int) -> None:
        """Go back to a snapshot taken by :meth:`save_state` (same bodies, same constraints)."""
        try:
            self.p.restoreState(stateId=int(state_id))
        except self._pb.error as exc:
            raise WorldError(f"cannot restore state {state_id}: {exc}") from None

    # ----- placing objects (setup only: the robot and the person never teleport) ----------
    def place_object(self, name: str, placement: Placement) -> None:
        """Teleport ``name`` to rest at ``placement`` (its supports must be in place first).

        For setting a scene up only: the robot and the person move objects physically.
        """
        if name not in self._ids:
            raise InputError(f"the scene has no object {name!r}", source=self.scene.source)
        pos, orn = self.placement_pose(name, placement, clearance=0.0005)
        body = self._ids[name]
        self.p.resetBasePositionAndOrientation(body, pos.tolist(), orn.tolist())
        self.p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])

    # ----- checks -------------------------------------------------------------------------
    def contacts(self, a: str, b: str | None = None) -> list[str]:
        """Names of the objects (or 'table', 'robot') touching object ``a`` (or only ``b``)."""
        out = []
        for c in self.p.getContactPoints(bodyA=self._ids[a]):
            other = c[2]
            label = ("table" if other == self.plane else "robot" if other == self.robot
                     else self._names.get(other))
            if label and label not in out and (b is None or label == b):
                out.append(label)
        return out

    def iter_objects(self) -> Iterator[tuple[str, int]]:
        """``(name, body id)`` of every object in scene order."""
        for name in self.object_names:
            yield name, self._ids[name]


class LayeredCamera:
    """The scene camera drawn in layers, composed by depth: the same pixels as one
    TinyRenderer frame of the whole world, at a fraction of the cost.

    Drawing the Panda's meshes is two thirds of a frame's time and the table that fills the
    frame most of the rest; the table never moves, and the arm stands still while the
    person moves blocks, while a lesson is filmed and whenever the robot looks. So a frame
    is three layers drawn in two render-only PyBullet clients (no physics is ever stepped
    in them): the table, drawn once; the arm alone, drawn again only when a joint has
    moved more than :data:`ARM_STILL` from every pose of the last :data:`ARM_IMAGES`
    drawings (the arm at rest at home is drawn once a world); and the blocks at the
    world's poses, drawn again only when a block has moved more than :data:`BLOCKS_STILL`
    since (while the world rests, a frame is the last one again). Each pixel takes the
    nearest layer's colour, depth and body (TinyRenderer shades a pixel from its nearest
    triangle only and there are no shadows, so the composite is the whole frame; the tests
    compare them). The clients are kept per process and scene layout: a campaign worker
    builds them once for all its episodes.
    """

    _cache: ClassVar[dict[tuple, LayeredCamera]] = {}

    def __init__(self, pb: Any, scene: Scene):
        self._pb = pb
        self.scene = scene
        data = pybullet_data.getDataPath()
        self._arm = pb.connect(pb.DIRECT)
        self._rest = pb.connect(pb.DIRECT)
        for cid in (self._arm, self._rest):
            pb.setAdditionalSearchPath(data, physicsClientId=cid)
        self._robot = pb.loadURDF(scene.robot.urdf, list(scene.robot.base),
                                  useFixedBase=True,
                                  flags=pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
                                  physicsClientId=self._arm)
        self._plane = pb.loadURDF("plane.urdf", [0, 0, scene.table_height],
                                  physicsClientId=self._rest)
        pb.changeVisualShape(self._plane, -1, textureUniqueId=-1,
                             rgbaColor=list(TABLE_RGBA), physicsClientId=self._rest)
        self._blocks: dict[str, int] = {}
        for obj in scene.objects:
            vis = object_shape(pb, pb, obj, collision=False, physicsClientId=self._rest)
            self._blocks[obj.name] = pb.createMultiBody(
                baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=vis,
                basePosition=[0, 0, 5.0], physicsClientId=self._rest)
        # the table never moves: drawn once, then taken out of the blocks' layer
        self._table_img = self._draw(self._rest, only=self._plane)
        self._joints = list(range(pb.getNumJoints(self._robot, physicsClientId=self._arm)))
        #: The world's last arm drawings, newest first: (joints, arm image, arm over table).
        self._arms: list[tuple[np.ndarray, tuple[np.ndarray, ...], tuple[np.ndarray, ...]]] = []
        self._world: World | None = None
        #: Frames drawn, and how many of them drew the arm anew (the benchmark prints them).
        self.frames = 0
        self.arm_draws = 0
        self._arm_img: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # rgba, depth, mask
        #: The world's props mirrored in the blocks' client: world body -> mirror body.
        self._props: dict[int, int] = {}
        self.blocks_draws = 0
        self._base: tuple[np.ndarray, ...] = ()
        self._blocks_img: tuple[np.ndarray, ...] | None = None
        self._blocks_poses: list[tuple[Any, Any]] = []
        self._frame: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @classmethod
    def for_scene(cls, pb: Any, scene: Scene) -> LayeredCamera:
        """The layers of ``scene``'s layout (robot, table, blocks), made once per process."""
        key = (scene.robot.urdf, tuple(scene.robot.base), scene.table_height,
               tuple((o.name, o.shape, tuple(o.size), o.inner, o.wall, tuple(o.colour))
                     for o in scene.objects),
               scene.camera)
        if key not in cls._cache:
            cls._cache[key] = cls(pb, scene)
        return cls._cache[key]

    def _draw(self, cid: int, only: int | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One TinyRenderer frame of client ``cid`` (with ``only``: of that body alone, the
        blocks parked beyond the far plane first, and ``only`` removed after)."""
        if only is not None:
            for body in self._blocks.values():
                self._pb.resetBasePositionAndOrientation(body, [0, 0, -50.0], [0, 0, 0, 1],
                                                         physicsClientId=cid)
        frame = _camera_image(self._pb, self.scene, cid)
        if only is not None:  # drawn for good: out of the client
            self._pb.removeBody(only, physicsClientId=cid)
        return frame

    def render(self, world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rgba, depth buffer, body ids)`` of ``world`` as its own camera sees it.

        The arm is composed over the table once per drawing of the arm, and the blocks'
        layer is drawn again only when a block has moved more than :data:`BLOCKS_STILL`
        since it was last drawn; when neither layer changed, the last frame is given again
        (the same tuple: the caller copies what it keeps). A block over the table wins
        where it is nearer than the table and no farther than the arm, which is the order
        table, blocks, arm of a composition in three steps, tie for tie.
        """
        q = world.joint_positions()
        if self._world is not world:  # a new world draws its arm afresh: what a frame
            self._world, self._arms = world, []  # shows never depends on earlier worlds
            for mirror in self._props.values():
                self._pb.removeBody(mirror, physicsClientId=self._rest)
            self._props = {}
            self._blocks_img = self._frame = None
        self._arm_layer(world, q)
        poses = [world.p.getBasePositionAndOrientation(world.object_id(n))
                 for n in self._blocks]
        poses += [world.p.getBasePositionAndOrientation(b) for b in world.props()]
        if self._blocks_img is None or world._fresh or _moved(poses, self._blocks_poses):
            world._fresh = False
            self._blocks_img = self._blocks_layer(world, poses)
            self._blocks_poses = poses
            self.blocks_draws += 1
            self._frame = None
        self.frames += 1
        if self._frame is None:
            rgba, depth, seg = (a.copy() for a in self._base[:3])
            layer_rgba, layer_depth, mask, body = self._blocks_img
            front = mask & (layer_depth < self._table_img[1]) & (layer_depth <= self._base[3])
            rgba[front] = layer_rgba[front]
            depth[front] = layer_depth[front]
            seg[front] = body[front]
            self._frame = (rgba, depth, seg)
        return self._frame  # the same tuple while nothing moved (World.render copies)

    def _arm_layer(self, world: World, q: np.ndarray) -> None:
        """Make ``self._arm_img`` / ``self._base`` the arm at joints ``q``: a kept drawing
        within :data:`ARM_STILL` of ``q`` in every joint, else a new one."""
        kept = next((a for a in self._arms if float(np.max(np.abs(q - a[0]))) <= ARM_STILL),
                    None)
        if kept is None:
            self._arm_img = self.arm_image(q)
            self.arm_draws += 1
            kept = (q, self._arm_img, self._over_table(world))
            self._arms = [kept, *self._arms][:ARM_IMAGES]
        if kept[2] is not self._base:
            self._arm_img, self._base = kept[1], kept[2]  # type: ignore[assignment]
            self._frame = None

    def arm_image(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The arm alone at joints ``q``: ``(rgba, depth buffer, where the arm is)``."""
        for j in self._joints:
            self._pb.resetJointState(self._robot, j, float(q[j]), physicsClientId=self._arm)
        rgba, depth, seg = self._draw(self._arm)
        return rgba, depth, seg >= 0

    def _over_table(self, world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
        """The arm over the table: ``(rgba, depth, world body ids, the arm's depth)``,
        the arm's depth infinite where the arm is not."""
        t_rgba, t_depth, t_seg = self._table_img
        _a_rgba, a_depth, a_mask = self._arm_img  # type: ignore[misc]
        front, rgba, depth = _arm_over(self._arm_img, t_rgba, t_depth)  # type: ignore[arg-type]
        seg = np.where(front, world.robot, np.where(t_seg >= 0, world.plane, -1))
        return rgba, depth, seg, np.where(a_mask, a_depth, np.inf)

    def _blocks_layer(self, world: World, poses: Sequence[tuple[Any, Any]]
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The blocks at ``poses`` (the world's, in layer order; the props' after them) and
        the props at theirs: ``(rgba, depth, mask, world body ids)``."""
        pb = self._pb
        blocks = poses[:len(self._blocks)]
        for body, (pos, orn) in zip(self._blocks.values(), blocks, strict=True):
            pb.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=self._rest)
        mirrors = self._mirror_props(world)
        rgba, depth, seg = self._draw(self._rest)
        ids = _remap(seg, {**{b: world.object_id(n) for n, b in self._blocks.items()},
                           **{m: body for body, m in mirrors.items()}})
        return rgba, depth, ids >= 0, ids

    def _mirror_props(self, world: World) -> dict[int, int]:
        """The world's props in the blocks' client, each at its world pose (made the first
        time a prop is seen)."""
        pb = self._pb
        for body, (half, rgba) in world.props().items():
            if body not in self._props:
                vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=list(half),
                                           rgbaColor=list(rgba), physicsClientId=self._rest)
                self._props[body] = pb.createMultiBody(
                    baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=vis,
                    basePosition=PROP_AWAY, physicsClientId=self._rest)
            pos, orn = world.p.getBasePositionAndOrientation(body)
            pb.resetBasePositionAndOrientation(self._props[body], pos, orn,
                                               physicsClientId=self._rest)
        return self._props


def object_shape(api: Any, pb: Any, obj: SceneObject, *, collision: bool,
                 **client: Any) -> int:
    """The collision (or visual) shape of scene object ``obj``, made through ``api`` (a
    world's client, or the ``pybullet`` module with ``physicsClientId`` in ``client``).

    A box is one box shape, as ever; a cylinder a PyBullet cylinder; a container one
    compound shape of its floor and walls (:meth:`SceneObject.parts`), so its walls
    collide and it moves as one rigid body."""
    parts = obj.parts()
    rgba = [*obj.colour, 1.0]
    if len(parts) == 1 and parts[0].kind == "box":
        half = list(parts[0].half)
        if collision:
            return api.createCollisionShape(pb.GEOM_BOX, halfExtents=half, **client)
        return api.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba, **client)
    if len(parts) == 1:
        r, length = parts[0].half[0], 2 * parts[0].half[2]
        if collision:
            return api.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=length,
                                            **client)
        return api.createVisualShape(pb.GEOM_CYLINDER, radius=r, length=length,
                                     rgbaColor=rgba, **client)
    kinds = [pb.GEOM_BOX if q.kind == "box" else pb.GEOM_CYLINDER for q in parts]
    arrays = {"shapeTypes": kinds, "halfExtents": [list(q.half) for q in parts],
              "radii": [q.half[0] for q in parts],
              "lengths": [2 * q.half[2] for q in parts]}
    frames = [list(q.centre) for q in parts]
    turns = [[0.0, 0.0, math.sin(q.yaw / 2), math.cos(q.yaw / 2)] for q in parts]
    if collision:
        return api.createCollisionShapeArray(**arrays, collisionFramePositions=frames,
                                             collisionFrameOrientations=turns, **client)
    return api.createVisualShapeArray(**arrays, rgbaColors=[rgba] * len(parts),
                                      visualFramePositions=frames,
                                      visualFrameOrientations=turns, **client)


def _camera_image(pb: Any, scene: Scene, cid: int, camera: Camera | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One TinyRenderer frame of client ``cid`` from ``scene``'s camera (or ``camera``):
    ``(rgba, depth buffer, segmentation)`` as (H, W, 4) uint8, (H, W) float64 and (H, W)
    int64 arrays."""
    cam = scene.camera if camera is None else camera
    _w, _h, rgba, depth, seg = pb.getCameraImage(
        cam.width, cam.height, viewMatrix=cam.view_matrix(),
        projectionMatrix=cam.projection_matrix(), shadow=0,
        lightDirection=list(LIGHT_DIRECTION), renderer=pb.ER_TINY_RENDERER,
        physicsClientId=cid)
    shape = (cam.height, cam.width)
    return (np.asarray(rgba, dtype=np.uint8).reshape(*shape, 4),
            np.asarray(depth, dtype=np.float64).reshape(shape),
            np.asarray(seg, dtype=np.int64).reshape(shape))


def _arm_over(arm: tuple[np.ndarray, np.ndarray, np.ndarray], rgba: np.ndarray,
              depth: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arm's image ``(rgba, depth, mask)`` composed over a frame by depth: ``(where the
    arm is in front, rgba, depth)``."""
    a_rgba, a_depth, a_mask = arm
    front = a_mask & (a_depth < depth)
    return front, np.where(front[..., None], a_rgba, rgba), np.where(front, a_depth, depth)


def _moved(poses: Sequence[tuple[Any, Any]], drawn: Sequence[tuple[Any, Any]]) -> bool:
    """Whether a block (or prop) of ``poses`` is more than :data:`BLOCKS_STILL` from where
    it was drawn (position in metres, or a quaternion component), or one was added."""
    if len(poses) != len(drawn):
        return True
    for (pos, orn), (pos0, orn0) in zip(poses, drawn, strict=True):
        if max(abs(a - b) for a, b in zip(pos, pos0, strict=True)) > BLOCKS_STILL or \
                max(abs(a - b) for a, b in zip(orn, orn0, strict=True)) > BLOCKS_STILL:
            return True
    return False


def _remap(seg: np.ndarray, ids: Mapping[int, int]) -> np.ndarray:
    """Body ids of a layer's segmentation mask as the world's ids (-1 stays -1)."""
    body = np.where(seg < 0, -1, seg & ((1 << 24) - 1))
    out = np.full(body.shape, -1, dtype=np.int64)
    for mine, theirs in ids.items():
        out[body == mine] = theirs
    return out
