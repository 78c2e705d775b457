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

import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.learn.beliefstate import (
    LookBelief,
    LookInput,
    certain_look,
    look_distributions,
    moved,
)
from petrictl.learn.dmp import DMP
from petrictl.learn.perception import observe_world
from petrictl.net import Action, ObjectState, Transition
from petrictl.run.sense import SENSES, CameraSense, Sense, belief_of, make_sense, position_sigma
from petrictl.run.words import action_caption, caption_for
from petrictl.run.world import WORLD_API, ActionOutcome
from petrictl.scenario.perturbation import ActionFault, Perturbation
from petrictl.scenario.scene import Placement, Scene
from petrictl.scenario.script import DemoScript
from petrictl.scenario.video import VideoWriter
from petrictl.sim import recorder
from petrictl.sim.belief import Belief, Seen
from petrictl.sim.layout import yaw_of
from petrictl.sim.overlay import overlay
from petrictl.sim.person import FrameClock, Person
from petrictl.sim.robot import Robot, view_obstacles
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
        if sense not in SENSES:  # refused before a simulator is started
            raise ValueError(f"sense must be 'camera' or 'truth', not {sense!r}")
        self.scene = scene
        self.sense = sense
        self.seed = scene.seed if seed is None else int(seed)
        self.world = World(scene, gui=gui, seed=self.seed)
        #: How the robot senses this world, chosen once (:mod:`petrictl.run.sense`).
        self.sensing: Sense = make_sense(sense, self.world, scene)
        self.robot = Robot(self.world)
        self.person = Person(self.world)
        self.teach_dir = None if teach_dir is None else Path(teach_dir)
        self.video_every = max(1, int(video_every))
        self.lessons: list[str] = []
        #: The caption burned into the video's frames (the run's latest event, in words).
        self.caption: str | None = None
        self._previous: dict[str, ObjectState | None] | None = None
        #: Each object's last state a look named (the hysteresis prior of :meth:`_prior`).
        self._named: dict[str, ObjectState] = {}
        #: The last look's measurement for :meth:`belief` (computed only when asked), and
        #: each object's last seen (pose, sigma) while nothing touched it (kept by
        #: :meth:`remember_look`).
        self._look: tuple[Any, ...] | None = None
        self._seen_last: dict[str, tuple[Any, float]] = {}
        #: Where the robot last put each object (its skill's estimate): where to look for
        #: it when no look has seen it since.
        self._put: dict[str, np.ndarray] = {}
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

    # ----- the WorldInterface -------------------------------------------------------------
    def observe(self) -> dict[str, ObjectState | None]:
        """Let the world come to rest, then look (camera or truth) and abstract."""
        prior = self._prior()
        states = self.sensing.observe(prior, FrameClock(self.world, self._on_frame),
                                      SETTLE_SECONDS)
        self._look = self.sensing.measurement(prior, states)
        self._named = {**self._named, **{n: s for n, s in states.items() if s is not None}}
        self._previous = dict(states)
        for hand, looks in list(self._hands.items()):  # a covering hand stays n looks
            if looks <= 1:
                self.person.uncover(hand)
                self.sensing.forget()
                del self._hands[hand]
            else:
                self._hands[hand] = looks - 1
        return dict(states)

    def _prior(self) -> dict[str, ObjectState | None] | None:
        """The states the next look's abstraction applies its hysteresis from: each
        object's last look's state, or, where that look named none (unseen, undecided),
        the last state a look named (an object's state does not change by not being
        seen: the referee's truth chain keeps it so too). None before the first look."""
        if self._previous is None:
            return None
        return {n: s if s is not None else self._named.get(n)
                for n, s in self._previous.items()}

    def belief(self) -> LookBelief | None:
        """The last look's state distributions (:mod:`petrictl.learn.beliefstate`): in
        camera mode from the perceived poses and their uncertainty, an unseen object held
        at its last seen pose while nothing touched it (so what rests on it is supported);
        with ``sense="truth"`` certain. The objects whose seen centre moved since their
        last look, or that have no last seen pose (the robot moved them, the person
        acted: :meth:`intervene` forgets them all), are the look's detected motions.
        Reading it changes nothing: the last seen poses move on in :meth:`remember_look`."""
        if self._look is None:
            return None
        if len(self._look) == 1:
            return certain_look(self._look[0])
        obs, seen, previous = self._look
        poses = obs.poses()
        sigmas = _sigmas(seen)
        carried = {n: c for n, c in self._seen_last.items() if poses.get(n) is None}
        look = LookInput(poses, sigmas, dict(obs.angles), frozenset(obs.undecided), carried)
        # a seen object with no last seen pose (the robot moved it, the person acted, or
        # this is the first look) has no earlier look the world vouches for: its earlier
        # looks are void as for a motion seen (else a block the person moved kept its old
        # place in the mixture at the decay's weight)
        motion = frozenset(n for n, p in poses.items() if p is not None and
                           (n not in self._seen_last or
                            moved(self._seen_last[n][0], self._seen_last[n][1], p,
                                  sigmas.get(n, 0.0))))
        fresh = frozenset(getattr(self.sensing, "from_wrist", frozenset()))
        return LookBelief(look_distributions(look, self.scene, previous=previous), motion,
                          fresh)

    def look_from(self, objects: Sequence[str]) -> str | None:
        """Prepare the next look from a better viewpoint for ``objects`` (the ones a look
        was unsure of, or did not see): with a wrist camera (the scene's
        ``robot.wrist_camera``) and the camera sense, the arm turns the wrist camera to
        the first of them whose position is known (where a look last saw it, else where
        the last look saw what it rests on or under), takes a frame, and goes home; the
        next :meth:`observe` combines that frame with the scene camera's. Sealed: the
        arm reads its own joints only. Returns the camera (``wrist``), or None when there
        is none, no position to look at, or no view the arm reaches."""
        if self.scene.robot.wrist is None or not isinstance(self.sensing, CameraSense):
            return None
        point = self._look_point(objects)
        if point is None:
            return None
        clock = FrameClock(self.world, self._on_frame)
        obstacles = view_obstacles(self._believed_layout())
        with self.world.sealed():
            camera = self.robot.look_at(point, clock, obstacles=obstacles)
            if camera is None:
                return None
            self.sensing.wrist_look(camera)
            self.robot.go_home(self._on_frame)
        return "wrist"

    def _believed_layout(self) -> Belief:
        """Where the robot believes the objects are, for checking the arm's move to a view:
        the last look's poses, and an object it did not see where a look last saw it (a
        block hidden under the bar is still there for the arm to hit)."""
        belief = getattr(self.sensing, "belief", None)
        seen = dict(belief.seen) if belief is not None else {}
        for n, ((centre, quat), sigma) in self._seen_last.items():
            if seen.get(n) is None:
                seen[n] = Seen(tuple(float(v) for v in centre), yaw_of(quat), sigma,
                               tuple(float(v) for v in quat))
        return Belief(self.scene, seen)

    def _look_point(self, objects: Sequence[str]) -> np.ndarray | None:
        """Where to look for ``objects``: the first one's last seen centre; else the centre
        of a seen object the last look put on it or under it (a bar hiding it); else where
        the robot last put it."""
        for n in objects:
            if n in self._seen_last:
                return np.asarray(self._seen_last[n][0][0], float)
        states = self._previous or {}
        for n in objects:
            for other, st in states.items():
                if st is not None and n in (*st.on, *st.under) and other in self._seen_last:
                    return np.asarray(self._seen_last[other][0][0], float)
        return next((self._put[n] for n in objects if n in self._put), None)

    def remember_look(self) -> None:
        """Keep where the last look saw each object (pose, sigma) as its last seen pose,
        for the next look's :meth:`belief` (an object seen still, or seen to move). The
        loop calls it once after each look, after the look's belief was read."""
        if self._look is None or len(self._look) == 1:
            return
        obs, seen, _previous = self._look
        sigmas = _sigmas(seen)
        self._seen_last.update({n: (p, sigmas[n]) for n, p in obs.poses().items()
                                if p is not None})

    def seen_poses(self) -> dict[str, dict[str, list[float]] | None]:
        """Where the last look saw each object (camera: the perceived centre and yaw;
        ``sense="truth"``: the simulator's pose), in the run log's pose form; None for an
        object not seen. For the record (an MCAP log's transforms), never for acting."""
        return {n: None if seen is None else _pose(*seen)
                for n, seen in self.sensing.seen_poses().items()}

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

    def look(self) -> Belief:
        """A look with the camera now: where it sees the objects (any sense: a test or a
        benchmark may look in truth mode too)."""
        sensing = self.sensing
        return sensing.look() if isinstance(sensing, CameraSense) else \
            CameraSense(self.world, self.scene).look()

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
        """Pick and place the action's object onto its target (misplaced, slipping, missed,
        the wrong object, or skipped when a ``during`` perturbation says so,
        :class:`~petrictl.scenario.perturbation.ActionFault`); then the ``during`` moves of
        the person."""
        if action is not None:  # the video says what the robot is doing while it does it
            self.caption = action_caption(transition.id, action)
        if action is None or action.to is None:
            return ActionOutcome(False, f"transition {transition.id} has no action to perform")
        if action.object not in self.scene.object_names:
            return ActionOutcome(False, f"the scene has no object {action.object!r}")
        if action.to not in self.scene.regions:
            return ActionOutcome(False, f"the scene has no region {action.to!r}")
        attrs = dict(action.attrs)
        placement = Placement(at=action.to, on=tuple(action.on), inside=attrs.get("in"),
                              pose="lying" if attrs.get("pose") == "lying" else "upright")
        self._seen_last.pop(action.object, None)  # where it was is no longer known
        try:
            carry = carry_path_of(motion_model)
        except Exception:  # a bad stored model: move without it rather than not at all
            carry = None
        fault = ActionFault.of(perturbations)
        obj = self._faulty_object(action.object, placement, fault)
        res = None if fault.skip else self._pick_and_place(obj, placement, carry, fault)
        for p in perturbations:
            if p.kind == "move":
                self.intervene(p)
        landed = getattr(res, "landed", None)
        self._put[action.object] = _put_point(self.scene, action.object, placement, landed)
        out_of = self.sensing.leaving()
        reason = getattr(res, "reason", None)
        ok = fault.skip or bool(getattr(res, "ok", False))  # a skipped action says "done"
        if out_of:
            ok = False
            reason = (reason + "; " if reason else "") + \
                f"out of the workspace: {', '.join(out_of)}"
        return ActionOutcome(ok, reason, None if landed is None else
                             tuple(float(v) for v in landed))

    def _faulty_object(self, obj: str, placement: Placement, fault: ActionFault) -> str:
        """The object the skill takes: the action's, or with a ``wrong-object`` fault the
        one it names, else the object nearest the action's that is free to take (nothing
        on it, not one of the placement's supports); the action's own when none is."""
        if not fault.wrong_object:
            return obj
        if fault.instead is not None and fault.instead != obj:
            return fault.instead
        w = self.world  # the fault's choice, made by the simulator: not the robot's sense
        here = w.pose(obj)[0]
        free = [n for n in self.scene.object_names
                if n != obj and n not in placement.on and not w.resting_on(n)]
        return min(free, key=lambda n: float(np.linalg.norm(w.pose(n)[0] - here)),
                   default=obj)

    def _pick_and_place(self, obj: str, placement: Placement, carry: Any,
                        fault: ActionFault) -> Any:
        """The robot's skill, on what the sense gives it: in camera mode what the last look
        saw, with the world sealed (a read of ground truth by the skill raises); with
        ``sense="truth"`` the simulator's poses."""
        return self.robot.pick_and_place(obj, placement, carry_path=carry, fault=fault,
                                         on_frame=self._on_frame,
                                         sense=self.sensing.skill())

    def intervene(self, perturbation: Perturbation) -> None:
        """The person performs a ``move`` perturbation, one move after the other; knocks
        an object over (``knock``); or leaves a hand over one (``occlude``) for the
        robot's next ``looks`` looks."""
        self.sensing.forget()  # the person changes the world: look again
        self._seen_last.clear()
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
        self.sensing.forget()
        self._seen_last.clear()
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
        self._previous, self._named = None, {}
        return str(out)


def _sigmas(seen: Belief) -> dict[str, float]:
    """Each seen object's position sigma in a look's perceived poses."""
    return {n: s.sigma for n, s in seen.seen.items() if s is not None}


def _put_point(scene: Scene, obj: str, placement: Placement, landed: Any) -> np.ndarray:
    """Where the robot believes it put ``obj``: where its skill says it landed, else the
    placement's region centre at the object's half height above the table."""
    if landed is not None and len(landed) >= 3:
        return np.asarray(landed[:3], float)
    x, y = scene.regions[placement.at].center
    return np.array([x, y, scene.table_height + scene.object(obj).size[2] / 2])


def _pose(position: Sequence[float], rotation: Sequence[float]) -> dict[str, list[float]]:
    """A pose in the run log's form (rounded to a tenth of a millimetre / 1e-5)."""
    return {"position": [round(float(v), 5) for v in position],
            "rotation": [round(float(v), 5) for v in rotation]}
