"""How the simulated robot senses its world, chosen once: by the camera or by the truth.

:class:`~petrictl.run.simworld.SimWorld` builds one :class:`Sense` in its constructor
(``sense="camera"`` or ``"truth"``, :func:`make_sense`) and asks it everything that
depends on that choice, so no other code tests the choice:

- how the world's rest is judged before a look (image differencing, or velocities);
- what a look gives (the camera image perceived, or the simulator's truth abstracted);
- where the last look saw each object (for the run's record);
- what the robot's skill acts on (:mod:`petrictl.sim.sense`: the camera's belief with the
  world sealed, or the truth), and which objects the run itself sees leave the workspace.

The camera's sense keeps what its last look saw (:attr:`CameraSense.belief`): the skills
act on it, and anything that changes the world (the person) makes it :meth:`forget`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from petrictl.learn.perception import FrameObservation, observe_frame, observe_world
from petrictl.net import ObjectState
from petrictl.scenario.scene import Camera, Scene
from petrictl.sim.belief import Belief, Seen
from petrictl.sim.person import FrameClock
from petrictl.sim.sense import TRUTH, CameraSkillSense, SkillSense
from petrictl.sim.world import World

__all__ = ["SENSES", "CameraSense", "Sense", "TruthSense", "belief_of", "make_sense",
           "position_sigma", "with_view"]

#: The names of the senses (``--sense``).
SENSES = ("camera", "truth")
States = Mapping[str, ObjectState | None]


class Sense(Protocol):
    """What the robot knows its world by (one per :class:`SimWorld`)."""

    #: ``camera`` or ``truth``, as given.
    name: str

    def settle(self, clock: FrameClock, seconds: float) -> bool:
        """Let the world come to rest before a look, as this sense can tell (bounded)."""

    def observe(self, previous: States | None, settle: FrameClock, seconds: float
                ) -> dict[str, ObjectState | None]:
        """Let the world rest (unless a look was taken this instant), look, abstract."""

    def seen_poses(self) -> dict[str, tuple[Any, Any] | None]:
        """Where the last look saw each object, ``(position, quaternion xyzw)`` or None."""

    def skill(self) -> SkillSense:
        """What the next skill acts on (the last look is used up by it)."""

    def leaving(self) -> list[str]:
        """The objects the run itself finds out of the workspace after an action (the
        camera leaves that to its skill's look)."""

    def forget(self) -> None:
        """The world changed (the person acted): the next look is a fresh one."""

    def measurement(self, previous: States | None, states: States) -> tuple[Any, ...]:
        """What the last look measured, for the belief over states
        (:meth:`petrictl.run.simworld.SimWorld.belief`): ``(states,)`` when the look is
        certain, else ``(observation, perceived poses, previous states)``."""


class TruthSense:
    """``--sense truth``: the simulator's poses, rest by velocities, skills unsealed."""

    name = "truth"

    def __init__(self, world: World, scene: Scene):
        self.world, self.scene = world, scene

    def settle(self, clock: FrameClock, seconds: float) -> bool:
        return clock.settle(seconds)

    def observe(self, previous: States | None, settle: FrameClock, seconds: float
                ) -> dict[str, ObjectState | None]:
        self.settle(settle, seconds)
        return dict(observe_world(self.world, self.scene, sense="truth", previous=previous))

    def seen_poses(self) -> dict[str, tuple[Any, Any] | None]:
        return dict(self.world.poses())

    def skill(self) -> SkillSense:
        return TRUTH

    def leaving(self) -> list[str]:
        return [n for n in self.scene.object_names if not self.world.in_workspace(n)]

    def forget(self) -> None:
        return None

    def measurement(self, previous: States | None, states: States) -> tuple[Any, ...]:
        return (dict(states),)


class CameraSense:
    """The camera (the default): an RGB-D frame perceived; rest by image differencing; the
    skills act on the last look's belief, sealed from the truth."""

    name = "camera"

    def __init__(self, world: World, scene: Scene):
        self.world, self.scene = world, scene
        #: Where the last look saw the objects (the next skill acts on it).
        self.belief: Belief | None = None
        self._last_look: tuple[int, FrameObservation] | None = None
        #: A wrist camera's look taken for the next :meth:`observe` (its frame perceived,
        #: the beliefs of its poses, the scene seen from it), and the objects the last look
        #: took from it.
        self._wrist: tuple[FrameObservation, Belief, Scene] | None = None
        self.from_wrist: frozenset[str] = frozenset()

    def settle(self, clock: FrameClock, seconds: float) -> bool:
        return clock.settle_seen(seconds)

    def observe(self, previous: States | None, settle: FrameClock, seconds: float
                ) -> dict[str, ObjectState | None]:
        if not self.looked_now():
            self.settle(settle, seconds)
        obs = self.perceive()
        self.belief = belief_of(obs, self.scene)
        self.from_wrist = frozenset()
        if self._wrist is not None:
            view, view_belief, view_scene = self._wrist
            undecided = (obs.decide(self.scene, previous)[1],
                         view.decide(view_scene, previous)[1])
            obs, self.belief, self.from_wrist = with_view(obs, self.belief, view, view_belief,
                                                          undecided)
            self._last_look = (self.world.steps, obs)
            self._wrist = None
        return dict(obs.states(self.scene, previous))

    def wrist_look(self, camera: Camera) -> None:
        """Take a frame of the wrist camera placed at ``camera`` (by the arm's joints) and
        perceive it with that camera's pose: the next :meth:`observe` combines it with the
        scene camera's frame (:func:`with_view`)."""
        rgb, depth, _seg = self.world.render_view(camera)
        view = dataclasses.replace(self.scene, camera=camera)
        obs = observe_frame(rgb, view, depth=depth)
        self._wrist = (obs, belief_of(obs, view), view)

    def seen_poses(self) -> dict[str, tuple[Any, Any] | None]:
        seen = {} if self.belief is None else self.belief.seen
        return {n: None if s is None else
                (s.position, (0.0, 0.0, math.sin(s.yaw / 2), math.cos(s.yaw / 2)))
                for n, s in seen.items()}

    def skill(self) -> SkillSense:
        belief, self.belief = self.belief, None
        return CameraSkillSense(self.look, belief)

    def leaving(self) -> list[str]:
        return []

    def forget(self) -> None:
        self.belief = self._last_look = self._wrist = None

    def measurement(self, previous: States | None, states: States) -> tuple[Any, ...]:
        assert self._last_look is not None  # observe() just looked
        return (self._last_look[1], self.belief, previous)

    def looked_now(self) -> bool:
        """Whether the last look was taken at this very simulated instant (a skill's
        final look, with nothing run since): a look now would show the same."""
        return self._last_look is not None and self._last_look[0] == self.world.steps

    def perceive(self) -> FrameObservation:
        """One camera frame, perceived (the objects drawn at their exact poses); the last
        look's, when it was taken at this instant."""
        if self.looked_now():
            assert self._last_look is not None
            return self._last_look[1]
        self.world.fresh_frame()
        rgb, depth, _seg = self.world.render()
        obs = observe_frame(rgb, self.scene, depth=depth)
        self._last_look = (self.world.steps, obs)
        return obs

    def look(self) -> Belief:
        """A look during a skill: where the camera sees the objects now."""
        return belief_of(self.perceive(), self.scene)


def make_sense(name: str, world: World, scene: Scene) -> Sense:
    """The sense called ``name`` (:data:`SENSES`); ValueError for another name."""
    if name == "camera":
        return CameraSense(world, scene)
    if name == "truth":
        return TruthSense(world, scene)
    raise ValueError(f"sense must be 'camera' or 'truth', not {name!r}")


def belief_of(obs: FrameObservation, scene: Scene) -> Belief:
    """What one frame's perception makes the robot believe: each seen object's centre and
    yaw with its uncertainty (:func:`position_sigma`), and with depth its pose's angles
    with their standard errors (:attr:`FrameObservation.readings`); unseen ones unknown."""
    seen: dict[str, Seen | None] = {}
    for n, p in obs.positions.items():
        blob = obs.blobs.get(n)
        r = obs.readings.get(n)
        angles = {} if r is None else {"pose": r.state, "up_axis": r.up_axis, "tilt": r.tilt_deg,
                                       "tilt_sigma": r.tilt_sigma, "yaw_sigma": r.yaw_sigma}
        seen[n] = None if p is None else Seen(
            tuple(float(v) for v in p), float(obs.yaw.get(n, 0.0)),
            position_sigma(scene, n, p, None if blob is None else blob.area),
            obs.quats.get(n) if scene.object(n).round else None,  # a cup lying
            **angles)
    return Belief(scene, seen)


#: Two cameras' readings of one object are fused only when they agree within this many
#: combined standard errors, in the centre and in the yaw; else the better view's is taken.
FUSE_Z = 3.0


def with_view(obs: FrameObservation, belief: Belief, view: FrameObservation,
              view_belief: Belief,
              undecided: tuple[Mapping[str, str], Mapping[str, str]] | None = None
              ) -> tuple[FrameObservation, Belief, frozenset[str]]:
    """The scene camera's look with another camera's (the wrist's), taken at the same rest.

    Each object the view located is taken from the view, unless the view could not decide
    its pose while the scene camera could (``undecided``: each camera's undecided objects,
    :meth:`FrameObservation.decide`, a turn or tilt too near its threshold included; by
    default the depth estimate's alone). Where both cameras located an upright object
    and their readings agree (:data:`FUSE_Z`), the two are *fused*: the centre, the yaw
    and the tilt are the inverse-variance means of the two measurements, and their
    standard errors shrink accordingly (two cameras at different poses err independently:
    other pixels, other faces, other depth noise). The rest comes from the scene camera.
    Returns the combined look, its belief of poses, and the objects taken from the view."""
    ours, theirs = undecided if undecided is not None else (obs.undecided, view.undecided)
    fused = {n: f for n in view.positions
             if (f := _fused(n, obs, belief, view, view_belief)) is not None}
    taken = frozenset(
        n for n, p in view.positions.items() if p is not None and
        (n in fused or n not in theirs or obs.positions.get(n) is None or n in ours))
    if not taken:
        return obs, belief, taken

    def pick(ours: Mapping[str, Any], theirs: Mapping[str, Any]) -> dict[str, Any]:
        out = {n: v for n, v in ours.items() if n not in taken}
        out.update({n: v for n, v in theirs.items() if n in taken})
        return out

    merged = dataclasses.replace(
        obs, positions={**obs.positions, **{n: view.positions[n] for n in taken}},
        visible={**obs.visible, **{n: True for n in taken}},
        blobs=pick(obs.blobs, view.blobs), yaw=pick(obs.yaw, view.yaw),
        supports=pick(obs.supports, view.supports), quats=pick(obs.quats, view.quats),
        undecided=pick(obs.undecided, view.undecided), angles=pick(obs.angles, view.angles),
        readings=pick(obs.readings, view.readings))
    seen = {**belief.seen, **{n: view_belief.seen.get(n) for n in taken}}
    for n, (seen_n, reading) in fused.items():
        merged.positions[n] = np.asarray(seen_n.position, float)
        merged.yaw[n] = seen_n.yaw
        merged.angles[n] = (seen_n.tilt or 0.0, seen_n.tilt_sigma or 0.0, seen_n.yaw_sigma)
        merged.readings[n] = reading
        seen[n] = seen_n
    return merged, Belief(belief.scene, seen), taken


def _mean(a: float, sa: float, b: float, sb: float) -> tuple[float, float]:
    """The inverse-variance mean of two measurements and its standard error."""
    wa, wb = 1.0 / sa ** 2, 1.0 / sb ** 2
    return (wa * a + wb * b) / (wa + wb), 1.0 / math.sqrt(wa + wb)


def _fused(n: str, obs: FrameObservation, belief: Belief, view: FrameObservation,
           view_belief: Belief) -> tuple[Seen, Any] | None:
    """Object ``n``'s pose fused from both cameras' readings (:func:`with_view`), with its
    pose reading; None unless both saw it upright by depth, its turn measured by each,
    and the two agree within :data:`FUSE_Z` combined standard errors."""
    a, b = belief.seen.get(n), view_belief.seen.get(n)
    ra, rb = obs.readings.get(n), view.readings.get(n)
    if a is None or b is None or ra is None or rb is None or a.quat is not None or \
            b.quat is not None or n in obs.undecided or n in view.undecided or \
            ra.state != "upright" or rb.state != "upright" or \
            not (math.isfinite(a.yaw_sigma) and math.isfinite(b.yaw_sigma)):
        return None
    pa, pb = np.asarray(a.position, float), np.asarray(b.position, float)
    if float(np.linalg.norm(pa[:2] - pb[:2])) > FUSE_Z * math.hypot(a.sigma, b.sigma):
        return None
    size = belief.scene.object(n).size
    period = 180.0 if max(size[:2]) >= 1.5 * min(size[:2]) else 90.0
    dyaw = (math.degrees(b.yaw - a.yaw) + period / 2) % period - period / 2
    if abs(dyaw) > FUSE_Z * math.hypot(a.yaw_sigma, b.yaw_sigma):
        return None
    w = a.yaw_sigma ** -2 / (a.yaw_sigma ** -2 + b.yaw_sigma ** -2)
    yaw = math.radians(math.degrees(a.yaw) + (1.0 - w) * dyaw)
    _, yaw_sigma = _mean(0.0, a.yaw_sigma, 0.0, b.yaw_sigma)
    wp = a.sigma ** -2 / (a.sigma ** -2 + b.sigma ** -2)
    centre = wp * pa + (1.0 - wp) * pb
    _, sigma = _mean(0.0, a.sigma, 0.0, b.sigma)
    tilt, tilt_sigma = a.tilt, a.tilt_sigma
    if a.tilt_sigma and b.tilt_sigma and a.tilt is not None and b.tilt is not None:
        tilt, tilt_sigma = _mean(a.tilt, a.tilt_sigma, b.tilt, b.tilt_sigma)
    elif b.tilt_sigma:
        tilt, tilt_sigma = b.tilt, b.tilt_sigma
    seen = dataclasses.replace(b, position=tuple(float(v) for v in centre), yaw=yaw,
                               sigma=sigma, tilt=tilt, tilt_sigma=tilt_sigma,
                               yaw_sigma=yaw_sigma)
    reading = dataclasses.replace(rb, yaw=yaw, yaw_sigma=yaw_sigma, tilt_deg=tilt,
                                  tilt_sigma=tilt_sigma)
    return seen, reading


def position_sigma(scene: Scene, name: str, centre: Any, area: float | None) -> float:
    """A seen object's position uncertainty (m, one standard deviation), from a model of
    the camera: half a pixel's footprint at the object's distance, grown by the share of
    the object the camera does not see (a block half hidden is located half as well), plus
    the depth noise at that distance. A model, not a fit's covariance: it ranks looks
    (a far, half-hidden block is less certain than a near, whole one) and says how good a
    look at best is; measured errors are in benchmarks/perception.py."""
    cam = scene.camera
    dist = float(np.linalg.norm(np.asarray(centre, float) - np.asarray(cam.eye, float)))
    pixel = dist * 2.0 * math.tan(math.radians(cam.fov) / 2.0) / cam.height
    size = scene.object(name).size
    # the top and one side of a box, as seen from about 45 degrees: its expected pixels
    full = (size[0] * size[1] + size[0] * size[2]) / pixel ** 2
    share = 1.0 if not area else min(1.0, max(0.05, float(area) / max(full, 1.0)))
    return 0.5 * pixel / math.sqrt(share) + cam.noise.depth_sigma * dist ** 2
