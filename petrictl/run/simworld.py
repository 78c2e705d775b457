"""The simulated world as the execution loop sees it: PyBullet, the Panda, a camera, a person.

:class:`SimWorld` implements :class:`petrictl.run.WorldInterface` over the parts of
:mod:`petrictl.sim`: a :class:`~petrictl.sim.world.World`, the robot's pick-and-place skill
(:class:`~petrictl.sim.robot.Robot`), perception (:func:`petrictl.learn.perception.observe_world`
on the camera image, or on ground truth with ``sense="truth"``) and the simulated
:class:`~petrictl.sim.person.Person`, who makes the perturbations happen and demonstrates
corrections.

Teaching: as in the paper, the person's correction is recorded in the robot's own world,
from the state the robot actually sees: the demonstration script's ``setup`` is skipped
(the run's world is already in the error state), the person performs its ``moves`` there
and the scene camera films them (:func:`petrictl.sim.recorder.record_in_world`, the same
files as ``petrictl record``), so the run goes on from the corrected world.

With ``video`` every simulated frame of the run (robot, person, settling) is rendered and
written (every ``video_every``-th frame, at the matching lower frame rate, to save time);
without it nothing is rendered except the camera images the robot looks at.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.learn.dmp import DMP
from petrictl.learn.perception import FrameObservation, observe_frame, observe_world
from petrictl.net import Action, ObjectState, Transition
from petrictl.run.words import action_caption, caption_for
from petrictl.run.world import WORLD_API, ActionOutcome
from petrictl.scenario.perturbation import Perturbation
from petrictl.scenario.scene import Placement, Scene
from petrictl.scenario.script import DemoScript
from petrictl.scenario.video import VideoWriter
from petrictl.sim import recorder
from petrictl.sim.belief import Belief, Seen
from petrictl.sim.overlay import overlay
from petrictl.sim.person import FrameClock, Person
from petrictl.sim.robot import Robot
from petrictl.sim.world import World

__all__ = ["LESSON_EVERY", "SETTLE_SECONDS", "SimWorld", "belief_of", "carry_path_of",
           "position_sigma"]

#: Longest the world may take to come to rest before the robot looks (simulated s).
SETTLE_SECONDS = 2.0
#: A correction taught during a run is filmed at every LESSON_EVERY-th camera frame (10 fps
#: for the shipped 30 fps camera): the person's moves last a second or more and the rests
#: 0.8 s, so a motion keeps a dozen frames and a rest eight; filming and perceiving a
#: lesson, half of a taught episode's time at 30 fps, cost a third as much (the paper's
#: demonstrations perceive to the same rests at 30, 15, 10 and 7.5 fps).
LESSON_EVERY = 3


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
            position_sigma(scene, n, p, None if blob is None else blob.area), **angles)
    return Belief(scene, seen)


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


def carry_path_of(motion_model: Mapping[str, Any] | None
                  ) -> Callable[[Any, Any, int], np.ndarray] | None:
    """The learned motion model as the robot's ``carry_path`` (a DMP rollout), or None."""
    if not motion_model:
        return None
    dmp = DMP.from_data(motion_model)

    def path(start: Any, goal: Any, n: int) -> np.ndarray:
        return dmp.rollout(np.asarray(start, float), np.asarray(goal, float), max(2, int(n)))

    return path


class SimWorld:
    """A run's world in PyBullet; use as a context manager, or call :meth:`close`."""

    world_api = WORLD_API

    def __init__(self, scene: Scene, *, sense: str = "camera", seed: int | None = None,
                 gui: bool = False, video: str | os.PathLike[str] | None = None,
                 teach_dir: str | os.PathLike[str] | None = None,
                 video_every: int = 1):
        if sense not in ("camera", "truth"):
            raise ValueError(f"sense must be 'camera' or 'truth', not {sense!r}")
        self.scene = scene
        self.sense = sense
        self.seed = scene.seed if seed is None else int(seed)
        self.world = World(scene, gui=gui, seed=self.seed)
        self.robot = Robot(self.world)
        self.person = Person(self.world)
        self.teach_dir = None if teach_dir is None else Path(teach_dir)
        self.video_every = max(1, int(video_every))
        self.lessons: list[str] = []
        #: The caption burned into the video's frames (the run's latest event, in words).
        self.caption: str | None = None
        self._previous: dict[str, ObjectState | None] | None = None
        #: Camera mode: where the last look saw the objects (the skills act on it).
        self._belief: Belief | None = None
        self._last_look: tuple[int, FrameObservation] | None = None
        self._video = None
        self.frames = 0
        #: Hands the person holds over blocks: body id -> looks left before it is taken away.
        self._hands: dict[int, int] = {}
        if video is not None:
            cam = scene.camera
            self._video = VideoWriter(video, cam.width, cam.height,
                                      cam.fps / self.video_every)
            self._frame()

    # ----- lifecycle ----------------------------------------------------------------------
    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Finish the video and stop the simulator."""
        if self._video is not None:
            self._video.close()
            self._video = None
        self.world.close()

    def _frame(self, _k: int | None = None) -> None:
        if self._video is not None and self.frames % self.video_every == 0:
            rgb, _depth, _seg = self.world.render()
            self._video.write(overlay(rgb, self.caption, self._hand_pixel()))
        self.frames += 1

    def _hand_pixel(self) -> tuple[float, float] | None:
        """Where the person's hand is in the camera image, while it holds a block."""
        hand = self.person.hand
        if hand is None:
            return None
        u, v = self.scene.camera.project([hand])[0]
        return (float(u), float(v))

    def note(self, event: Mapping[str, Any]) -> None:
        """Caption the video with a run event (the loop's listener calls this)."""
        text = caption_for(event)
        if text is not None:
            self.caption = text
            if event.get("event") in ("error", "verdict", "learned", "ask"):
                self._hold()

    def _hold(self, seconds: float = 1.5) -> None:
        """Film the world still for ``seconds``, so a caption can be read."""
        if self._video is None:
            return
        for _ in range(int(seconds * self.scene.camera.fps)):
            self._frame()

    @property
    def _on_frame(self) -> Callable[[int], None] | None:
        return self._frame if self._video is not None else None

    def _settle(self) -> bool:
        """Let the world come to rest before a look (bounded): in camera mode as the
        camera sees it (image differencing), with ``sense="truth"`` by the velocities."""
        clock = FrameClock(self.world, self._on_frame)
        if self.sense == "camera":
            return clock.settle_seen(SETTLE_SECONDS)
        return clock.settle(SETTLE_SECONDS)

    # ----- the WorldInterface -------------------------------------------------------------
    def observe(self) -> dict[str, ObjectState | None]:
        """Let the world come to rest, then look (camera or truth) and abstract."""
        if self.sense != "camera" or not self._looked_now():
            self._settle()
        if self.sense == "camera":
            obs = self._perceive()
            self._belief = belief_of(obs, self.scene)
            states = obs.states(self.scene, self._previous)
        else:
            states = observe_world(self.world, self.scene, sense="truth",
                                   previous=self._previous)
        self._previous = dict(states)
        for hand, looks in list(self._hands.items()):  # a covering hand stays n looks
            if looks <= 1:
                self.person.uncover(hand)
                self._last_look = None
                del self._hands[hand]
            else:
                self._hands[hand] = looks - 1
        return dict(states)

    def seen_poses(self) -> dict[str, dict[str, list[float]] | None]:
        """Where the last look saw each object (camera: the perceived centre and yaw;
        ``sense="truth"``: the simulator's pose), in the run log's pose form; None for an
        object not seen. For the record (an MCAP log's transforms), never for acting."""
        if self.sense != "camera":
            return {n: _pose(pos, quat) for n, (pos, quat) in self.world.poses().items()}
        seen = {} if self._belief is None else self._belief.seen
        return {n: None if s is None else
                _pose(s.position, (0.0, 0.0, math.sin(s.yaw / 2), math.cos(s.yaw / 2)))
                for n, s in seen.items()}

    def robot_links(self) -> dict[str, dict[str, list[float]]]:
        """The pose of each of the robot's links now (its base and every joint's child
        link, by the URDF's names): what its joints put where, for an MCAP log."""
        p, body = self.world.p, self.world.robot
        pos, quat = p.getBasePositionAndOrientation(body)
        base = p.getBodyInfo(body)[0]
        out = {base.decode() if isinstance(base, bytes) else str(base): _pose(pos, quat)}
        for j in range(p.getNumJoints(body)):
            name = p.getJointInfo(body, j)[12]
            state = p.getLinkState(body, j, computeForwardKinematics=True)
            out[name.decode() if isinstance(name, bytes) else str(name)] = \
                _pose(state[4], state[5])
        return out

    def _looked_now(self) -> bool:
        """Whether the robot's last look was taken at this very simulated instant (a
        skill's final look, with nothing run since): a look now would show the same."""
        return self._last_look is not None and self._last_look[0] == self.world.steps

    def _perceive(self) -> FrameObservation:
        """One camera frame, perceived (the objects drawn at their exact poses); the last
        look's, when it was taken at this instant."""
        if self._looked_now():
            assert self._last_look is not None
            return self._last_look[1]
        self.world.fresh_frame()
        rgb, depth, _seg = self.world.render()
        obs = observe_frame(rgb, self.scene, depth=depth)
        self._last_look = (self.world.steps, obs)
        return obs

    def look(self) -> Belief:
        """A look during a skill: where the camera sees the objects now."""
        return belief_of(self._perceive(), self.scene)

    def wait(self, seconds: float) -> None:
        """Let the world run for ``seconds`` (whole frames, filmed when filming), before
        the robot looks again at an object it did not see."""
        FrameClock(self.world, self._on_frame).wait(seconds)

    def truth(self, previous: Mapping[str, ObjectState | None] | None = None
              ) -> dict[str, ObjectState | None]:
        """The simulator's ground truth, abstracted as the robot's observations are (for
        judging what the robot saw: a benchmark's referee, never the robot's own sense).

        ``previous`` are the states to apply the abstraction's hysteresis from (a block
        stays in its region within a small margin), as the robot's own look did.
        """
        return dict(observe_world(self.world, self.scene, sense="truth", previous=previous))

    def perform(self, transition: Transition, action: Action | None,
                motion_model: Mapping[str, Any] | None, *,
                perturbations: Sequence[Perturbation] = ()) -> ActionOutcome:
        """Pick and place the action's object onto its target (misplaced or slipping when a
        ``during`` perturbation says so); then the ``during`` moves of the person."""
        if action is not None:  # the video says what the robot is doing while it does it
            self.caption = action_caption(transition.id, action)
        if action is None or action.to is None:
            return ActionOutcome(False, f"transition {transition.id} has no action to perform")
        if action.object not in self.scene.object_names:
            return ActionOutcome(False, f"the scene has no object {action.object!r}")
        if action.to not in self.scene.regions:
            return ActionOutcome(False, f"the scene has no region {action.to!r}")
        dx = sum(p.offset[0] for p in perturbations if p.kind == "misplace")
        dy = sum(p.offset[1] for p in perturbations if p.kind == "misplace")
        yaw = sum(p.yaw for p in perturbations if p.kind == "misplace")
        slip = any(p.kind == "slip" for p in perturbations)
        drops = [p.at for p in perturbations if p.kind == "drop"]
        placement = Placement(at=action.to, on=tuple(action.on))
        try:
            carry = carry_path_of(motion_model)
        except Exception:  # a bad stored model: move without it rather than not at all
            carry = None
        res = self._pick_and_place(action.object, placement, carry, (dx, dy), yaw, slip,
                                   min(drops) if drops else None)
        for p in perturbations:
            if p.kind == "move":
                self.intervene(p)
        landed = getattr(res, "landed", None)
        out_of = [] if self.sense == "camera" else \
            [n for n in self.scene.object_names if not self.world.in_workspace(n)]
        reason = getattr(res, "reason", None)
        ok = bool(getattr(res, "ok", False))
        if out_of:
            ok = False
            reason = (reason + "; " if reason else "") + \
                f"out of the workspace: {', '.join(out_of)}"
        return ActionOutcome(ok, reason, None if landed is None else
                             tuple(float(v) for v in landed))

    def _pick_and_place(self, obj: str, placement: Placement, carry: Any,
                        offset: tuple[float, float], yaw: float, slip: bool,
                        drop_at: float | None) -> Any:
        """The robot's skill: in camera mode on what the last look saw, with the world
        sealed (a read of ground truth by the skill raises); with ``sense="truth"`` on
        the simulator's poses."""
        kwargs = {"carry_path": carry, "place_offset": offset, "place_yaw": yaw,
                  "slip": slip, "drop_at": drop_at, "on_frame": self._on_frame}
        if self.sense != "camera":
            return self.robot.pick_and_place(obj, placement, **kwargs)
        belief, self._belief = self._belief, None
        with self.world.sealed():
            return self.robot.pick_and_place(obj, placement, belief=belief,
                                             look=self.look, **kwargs)

    def intervene(self, perturbation: Perturbation) -> None:
        """The person performs a ``move`` perturbation, one move after the other; knocks
        an object over (``knock``); or leaves a hand over one (``occlude``) for the
        robot's next ``looks`` looks."""
        self._belief = self._last_look = None  # the person changes the world: look again
        if perturbation.kind == "knock" and perturbation.object is not None:
            self.person.knock(perturbation.object, perturbation.push, perturbation.toward,
                              on_frame=self._on_frame)
        elif perturbation.kind == "occlude" and perturbation.object is not None:
            self._hands[self.person.cover(perturbation.object)] = perturbation.looks
        for m in perturbation.moves:
            self.person.move(m.object, m.placement, on_frame=self._on_frame)

    def teach(self, script: DemoScript) -> str:
        """The person demonstrates the correction here, in the run's world, filmed by the
        scene camera (:func:`petrictl.sim.recorder.record_in_world`): the world is already
        in the state the robot saw, so the script's ``setup`` is skipped and its ``moves``
        are performed and recorded from that state, and the run goes on from the corrected
        world. The camera is an RGB-D one: the lesson keeps its depth frames
        (``depth.npz``), so it is perceived as the robot's own look is. Returns the
        recording directory, ``lesson-<k>`` in ``teach_dir`` with the first ``k`` not taken
        (a lesson of an earlier run in the same directory is never overwritten)."""
        script.check(self.scene)
        self._belief = self._last_look = None
        for hand in list(self._hands):  # the person needs the hand to show the correction
            self.person.uncover(hand)
            del self._hands[hand]
        if self.teach_dir is None:
            self.teach_dir = Path(tempfile.mkdtemp(prefix="petrictl-teach-"))
        k = len(self.lessons) + 1
        while (self.teach_dir / f"lesson-{k}").exists():  # keep earlier runs' lessons
            k += 1
        out = self.teach_dir / f"lesson-{k}"
        recorder.record_in_world(self.world, script.moves, out, person=self.person,
                                 source=script.source, on_frame=self._on_frame,
                                 every=LESSON_EVERY, depth=True)
        self.lessons.append(str(out))
        self._previous = None
        return str(out)


def _pose(position: Sequence[float], rotation: Sequence[float]) -> dict[str, list[float]]:
    """A pose in the run log's form (rounded to a tenth of a millimetre / 1e-5)."""
    return {"position": [round(float(v), 5) for v in position],
            "rotation": [round(float(v), 5) for v in rotation]}
