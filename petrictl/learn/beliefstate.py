"""A belief over object states: how sure the robot is of each object's state, and of the marking.

(Not :mod:`petrictl.sim.belief`, which holds the *poses* one look gave and which the skills
act on; this module holds *probabilities of symbolic states*, which the run loop decides on.)

**One look** (:func:`look_distributions`). A look measures each seen object's pose with an
uncertainty; the *pose model* (:class:`PoseModel`) says how: the centre is Gaussian around
the measured one with the object's position sigma (one standard deviation, from the camera
model of :func:`petrictl.run.simworld.position_sigma`; the height with ``depth_factor``
times it: perception snaps a box's bottom onto the table or its support, within
:data:`~petrictl.learn.perception.SNAP`, so heights, and the contacts they decide, are
known much better than the horizontal position, and a stack's heights err together), the
yaw about the vertical Gaussian with the depth estimate's standard error
(:attr:`FrameObservation.angles`, else :attr:`PoseModel.yaw_se_deg`), the tilt Gaussian
around the measured tilt with its standard error (else :attr:`PoseModel.tilt_se_deg`). The
look's state distribution is that of :func:`~petrictl.learn.abstraction.abstract_states`
applied to :attr:`PoseModel.samples` joint draws of the poses (the same rules, with the
same hysteresis prior, as the camera's verdict; a fixed seed, so a run is reproducible).
A pose the depth estimate left undecided keeps only :attr:`PoseModel.undecided_trust` of
its mass, the rest goes to "some other state"; :attr:`PoseModel.model_error` of every seen
object's mass goes there too (what the model does not know: a misread colour, a wrong
fit). An object the look did not see is *unseen* — except when a seen object rests on
where it was last seen (:attr:`LookInput.carried`): then the support is physically there,
and the share of draws in which something rests on it is its state's (the hidden-block
case: red under the bar).

**On the net** (:class:`ObjectBelief`): per object, the probability of each place of the
net that holds its state, of "some other state" (a state no place has, or no state: not
at rest) and of "unseen"; they sum to 1.

**Over looks** (:func:`combine`, :class:`BeliefTracker`). An object's belief is the
mixture of its looks since it was last touched (the robot acted on it, or a look saw it
move, or saw something it rests on or carries move: :attr:`LookBelief.moved`), each
weighted by the share of it that was seen and by :data:`DECAY` per look of age; a look from
a better viewpoint (:attr:`LookBelief.fresh`, the wrist camera's) replaces the earlier looks
of the objects it saw. A block
seen at rest therefore stays where it was while it is unseen; and since a mixture never
gives a state more than the most any look gave it, combining looks never makes the robot
surer of a state than one look was.

**Markings** (:class:`MarkingBelief`): the objects are taken as independent: a marking's
probability is the product of its objects' place probabilities; :meth:`MarkingBelief.top`
lists the ``k`` most probable ones, :meth:`MarkingBelief.covers` the probability that the
marking covers a goal.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.learn.abstraction import abstract_states, quat_to_matrix
from petrictl.learn.depthpose import quat_from_matrix
from petrictl.net import Net, ObjectState
from petrictl.scenario.scene import Scene

__all__ = [
    "DECAY",
    "MAX_LOOKS",
    "BeliefTracker",
    "LookBelief",
    "LookInput",
    "MarkingBelief",
    "ObjectBelief",
    "PoseModel",
    "StateDist",
    "certain_look",
    "combine",
    "look_distributions",
    "moved",
    "on_net",
]

#: Weight of a look relative to the next one: the newest counts most (a look again comes
#: after a settle, so an earlier look may have caught the world still moving).
DECAY = 0.25
#: Looks per object kept for the mixture.
MAX_LOOKS = 4
#: A seen centre that moved more than this many combined sigmas (and at least
#: :data:`MOVE_FLOOR` m) since the last look is a detected motion.
MOVE_SIGMAS = 4.0
MOVE_FLOOR = 0.01

#: One look's distribution for one object: state (None: seen but in no state, not at
#: rest) -> probability; what is missing to 1 is "unseen".
StateDist = dict[ObjectState | None, float]
Pose = tuple[Sequence[float], Sequence[float]]


@dataclass(frozen=True)
class PoseModel:
    """How a measured pose is uncertain (the parameters of :func:`look_distributions`).

    The standard errors are defaults for what a look does not measure itself: a per-object
    estimate (the depth pose's ``angles``) replaces them.
    """

    samples: int = 64
    yaw_se_deg: float = 1.0
    tilt_se_deg: float = 0.5
    depth_factor: float = 0.25
    undecided_trust: float = 0.5
    model_error: float = 0.01
    seed: int = 0


@dataclass(frozen=True)
class LookInput:
    """What one look measured, in plain data.

    ``poses``: each seen object's (centre, quaternion xyzw), None when not seen;
    ``sigmas``: its position sigma (m); ``angles``: per upright object with a depth
    estimate (tilt, tilt se, yaw se) in degrees; ``undecided``: objects whose depth pose
    was undecided; ``carried``: unseen objects' last seen (pose, sigma), for physical
    consistency.
    """

    poses: Mapping[str, Pose | None]
    sigmas: Mapping[str, float] = field(default_factory=dict)
    angles: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    undecided: frozenset[str] = frozenset()
    carried: Mapping[str, tuple[Pose, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class LookBelief:
    """One look's state distribution per object, the objects it saw move, and those it saw
    from a better viewpoint (``fresh``: a wrist camera's look at them, close and from the
    side, whose view replaces what the scene camera could and could not see of them)."""

    objects: Mapping[str, StateDist]
    moved: frozenset[str] = frozenset()
    fresh: frozenset[str] = frozenset()


def _rot_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` radians about unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]], float)
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _draw(pose: Pose, sigma: float, angles: tuple[float, float, float] | None,
          model: PoseModel, rng: np.random.Generator) -> Pose:
    """One draw of a pose from the pose model."""
    centre = np.asarray(pose[0], float) + rng.normal(0.0, 1.0, 3) * \
        np.array([sigma, sigma, sigma * model.depth_factor])
    rot = quat_to_matrix(pose[1])
    if angles is not None:  # upright: the measured tilt, about a random horizontal axis
        tilt, tilt_se, yaw_se = angles
        t = math.radians(tilt + rng.normal(0.0, tilt_se)) if tilt_se > 0 else 0.0
        dyaw = math.radians(rng.normal(0.0, yaw_se if math.isfinite(yaw_se) else 45.0))
    else:
        t = math.radians(rng.normal(0.0, model.tilt_se_deg))
        dyaw = math.radians(rng.normal(0.0, model.yaw_se_deg))
    phi = rng.uniform(0.0, 2 * math.pi)
    tilt_rot = _rot_axis(np.array([math.cos(phi), math.sin(phi), 0.0]), t)
    rot = _rot_axis(np.array([0.0, 0.0, 1.0]), dyaw) @ tilt_rot @ rot
    return centre, quat_from_matrix(rot)


def look_distributions(look: LookInput, scene: Scene, *,
                       previous: Mapping[str, ObjectState | None] | None = None,
                       model: PoseModel | None = None) -> dict[str, StateDist]:
    """Each scene object's state distribution for one look (the module docstring's rules)."""
    model = model or PoseModel()
    rng = np.random.default_rng(model.seed)
    base: dict[str, tuple[Pose, float]] = {
        n: (p, float(look.sigmas.get(n, 0.005))) for n, p in look.poses.items() if p is not None}
    carried = {n: c for n, c in look.carried.items() if n not in base}
    counts: dict[str, dict[ObjectState | None, int]] = {n: {} for n in scene.object_names}
    held = dict.fromkeys(carried, 0)  # draws in which something seen rests on it
    for _ in range(max(1, model.samples)):
        drawn = {n: _draw(p, s, look.angles.get(n), model, rng)
                 for n, (p, s) in {**base, **carried}.items()}
        states = abstract_states(drawn, scene, previous=previous)
        for n in base:
            counts[n][states.get(n)] = counts[n].get(states.get(n), 0) + 1
        for n in carried:
            st = states.get(n)
            if st is not None and any(o in base for o in st.under):
                held[n] += 1
                counts[n][st] = counts[n].get(st, 0) + 1
    total = max(1, model.samples)
    out: dict[str, StateDist] = {}
    for n in scene.object_names:
        dist: StateDist = {s: c / total for s, c in counts[n].items()}
        if n in base:
            keep = (1.0 - model.model_error) * \
                (model.undecided_trust if n in look.undecided else 1.0)
            dist = {s: p * keep for s, p in dist.items()}
            dist[None] = dist.get(None, 0.0) + 1.0 - keep
        out[n] = dist  # carried: the share of draws it held something up; else unseen
    return out


def certain_look(states: Mapping[str, ObjectState | None]) -> LookBelief:
    """The belief of a look that says nothing of its uncertainty (a world without poses):
    each state certain, an object in no state unseen."""
    return LookBelief({o: {} if s is None else {s: 1.0} for o, s in states.items()})


def moved(before: Pose | None, sigma_before: float, after: Pose | None,
          sigma_after: float) -> bool:
    """Whether a seen centre moved beyond its noise between two looks."""
    if before is None or after is None:
        return False
    d = float(np.linalg.norm(np.asarray(after[0], float) - np.asarray(before[0], float)))
    return d > max(MOVE_FLOOR, MOVE_SIGMAS * math.hypot(sigma_before, sigma_after))


# ----- on the net -----------------------------------------------------------------------
@dataclass(frozen=True)
class ObjectBelief:
    """One object's belief on a net: place id -> probability, "some other state", unseen."""

    places: Mapping[str, float]
    other: float = 0.0
    unseen: float = 0.0

    def top(self) -> tuple[str | None, float]:
        """The most probable place and its probability ((None, 0) when none has any)."""
        if not self.places:
            return None, 0.0
        pid = max(sorted(self.places), key=lambda k: self.places[k])
        return pid, float(self.places[pid])

    def total(self) -> float:
        """The sum of the probabilities (1 up to rounding)."""
        return float(sum(self.places.values())) + self.other + self.unseen


def _place_of_state(net: Net) -> dict[ObjectState, str]:
    by_state: dict[ObjectState, str] = {}
    for p in net.places:
        if p.state is not None:
            by_state.setdefault(p.state, p.id)
    return by_state


def on_net(net: Net, look: Mapping[str, StateDist],
           objects: Iterable[str]) -> dict[str, ObjectBelief]:
    """A look's distributions mapped onto the net's places (the rest: other, unseen)."""
    by_state = _place_of_state(net)
    out: dict[str, ObjectBelief] = {}
    for obj in objects:
        dist = look.get(obj, {})
        places: dict[str, float] = {}
        other = 0.0
        for state, p in dist.items():
            pid = None if state is None else by_state.get(state)
            if pid is None:
                other += p
            else:
                places[pid] = places.get(pid, 0.0) + p
        unseen = 1.0 - (sum(places.values()) + other)
        out[obj] = ObjectBelief(places, other, unseen if unseen > 1e-9 else 0.0)
    return out


def combine(looks: Sequence[ObjectBelief], decay: float = DECAY) -> ObjectBelief:
    """The mixture of one object's looks, oldest first: each weighted by its seen share and
    by ``decay`` per look of age; all unseen: the newest."""
    if not looks:
        return ObjectBelief({}, 0.0, 1.0)
    n = len(looks)
    weights = [(1.0 - b.unseen) * decay ** (n - 1 - i) for i, b in enumerate(looks)]
    z = sum(weights)
    if z <= 1e-12:
        return looks[-1]
    places: dict[str, float] = {}
    other = unseen = 0.0
    for w, b in zip(weights, looks, strict=True):
        for pid, p in b.places.items():
            places[pid] = places.get(pid, 0.0) + w * p / z
        other += w * b.other / z
        unseen += w * b.unseen / z
    return ObjectBelief(places, other, unseen)


@dataclass(frozen=True)
class MarkingBelief:
    """Per object its belief on the net; markings as products over objects."""

    net: Net
    objects: Mapping[str, ObjectBelief]

    def top(self, k: int = 3, per_object: int = 4) -> list[tuple[np.ndarray, float]]:
        """The ``k`` most probable markings with their probabilities, best first (from
        each object's ``per_object`` most probable places)."""
        options = [sorted(b.places.items(), key=lambda kv: (-kv[1], kv[0]))[:per_object]
                   for b in self.objects.values()]
        if any(not o for o in options):
            return []
        best: list[tuple[float, tuple[str, ...]]] = []
        for combo in _products(options):
            p = math.prod(q for _, q in combo)
            if p > 0:
                best.append((p, tuple(pid for pid, _ in combo)))
        out = []
        for p, pids in heapq.nlargest(k, best):
            m = np.zeros(self.net.n_places, dtype=np.int64)
            for pid in pids:
                m[self.net.place_index[pid]] += 1
            out.append((m, float(p)))
        return out

    def covers(self, goal: np.ndarray) -> float:
        """The probability that the marking covers ``goal`` (objects independent; an
        object whose goal asks two places, or two tokens, cannot)."""
        need: dict[str, str] = {}
        for pid, tokens in self.net.marking_dict(goal).items():
            st = self.net.place(pid).state
            obj = None if st is None else st.object
            if obj is None or tokens > 1 or obj in need:
                return 0.0
            need[obj] = pid
        return float(math.prod(self.objects[o].places.get(pid, 0.0) if o in self.objects
                               else 0.0 for o, pid in need.items()))

    def to_data(self, k: int = 3) -> dict[str, Any]:
        """The run log's form: the top markings (place -> tokens) with probabilities, and
        per object its most probable place, other and unseen."""
        return {"markings": [{"marking": self.net.marking_dict(m), "p": round(p, 4)}
                             for m, p in self.top(k)],
                "objects": {o: {"place": b.top()[0], "p": round(b.top()[1], 4),
                                "other": round(b.other, 4), "unseen": round(b.unseen, 4)}
                            for o, b in self.objects.items()}}


def _products(options: Sequence[Sequence[tuple[str, float]]]
              ) -> Iterable[tuple[tuple[str, float], ...]]:
    """The cartesian product of per-object options."""
    if not options:
        yield ()
        return
    for first in options[0]:
        for rest in _products(options[1:]):
            yield (first, *rest)


class BeliefTracker:
    """The run's belief, combined over looks: per object its looks since it was touched."""

    def __init__(self, objects: Sequence[str], decay: float = DECAY):
        self.objects = tuple(objects)
        self.decay = decay
        self.looks: dict[str, list[ObjectBelief]] = {o: [] for o in self.objects}
        self._last: dict[str, str | None] = {}

    def touch(self, objects: Iterable[str]) -> None:
        """Forget the looks of ``objects`` (the robot acted on them)."""
        for o in objects:
            if o in self.looks:
                self.looks[o] = []

    def forget(self) -> None:
        """Forget every look (the net changed: a lesson)."""
        self.touch(self.objects)
        self._last = {}

    def _touched_by(self, net: Net, beliefs: Mapping[str, ObjectBelief],
                    moved: frozenset[str]) -> set[str]:
        """The objects that a detected motion touches: those moved, and those resting on
        them or under them (in this look's likeliest states or the last look's): their
        state changed with it though their own pose did not."""
        out = set(moved)
        for o in self.objects:
            for pid in (beliefs[o].top()[0], self._last.get(o)):
                st = None if pid is None or pid not in net.place_index else net.place(pid).state
                if st is not None and moved & (set(st.on) | set(st.under)):
                    out.add(o)
        return out

    def update(self, net: Net, look: LookBelief) -> MarkingBelief:
        """Add one look (mapped onto ``net``); returns the combined belief."""
        beliefs = on_net(net, look.objects, self.objects)
        touched = self._touched_by(net, beliefs, look.moved) if look.moved else set()
        for o, b in beliefs.items():
            top = b.top()[0] if b.unseen < 1.0 else self._last.get(o)
            # a detected motion, a certain state that changed, or a better view of it: the
            # old looks are void
            if o in touched or o in look.fresh or \
                    (b.top()[1] >= 1.0 and top != self._last.get(o)):
                self.looks[o] = []
            self.looks[o] = [*self.looks[o], b][-MAX_LOOKS:]
            if b.unseen < 1.0:
                self._last[o] = top
        return MarkingBelief(net, {o: combine(self.looks[o], self.decay)
                                   for o in self.objects})
