"""Stand a lying cup up: the one skill that turns an object over, for a cup that toppled.

A top grasp puts a lying cup down lying (:class:`petrictl.sim.robot.Robot` takes it across
its middle, the fingers closing across its diameter, its axis along the hand). To stand it
up the hand turns it:

1. take it as that grasp does (approach, descend, grasp, lift; the fingers and a look check
   it), and carry it to a free spot on the table (the *stage*: where it lies when it lies
   on the table, else the nearest free spot of a region), the hand turned so that the
   cup's axis points away from the robot;
2. turn the hand a quarter turn about its closing axis, high above everything (the volume
   the turn sweeps is checked free first): the cup's axis is now vertical and the hand
   points sideways, away from the robot;
3. lower it sideways until the cup's base is a little above the table (:data:`DROPS`: higher
   when the hand's body must pass over a low neighbour), let go, draw the open hand back
   off the cup's sides and up over its top, and go home; the lowering and the retreat are
   checked against the other objects and the table in :mod:`petrictl.sim.motion`
   (:func:`held_sideways`), the arm's links on the shadow arm;
4. look (or read the truth): the cup must be upright on the stage.

:meth:`Robot.pick_and_place` runs it first when a lying cup is to be put down upright, and
then takes the cup, now standing, to its placement with the ordinary top grasp: a cup
stood up in a tray is stood up beside it and put in (the sideways hand does not fit
between a tray's walls). Camera mode reads no truth (the world is sealed); the cup in the
hand is where the grasp's geometry puts it, as for the top grasp.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np

from petrictl.scenario.perturbation import NO_FAULT
from petrictl.scenario.scene import Placement
from petrictl.sim.layout import FREE_MARGIN, Layout, quat_mul, rects_overlap
from petrictl.sim.motion import Box, HandShape, collisions, held_sideways, turn_sweep
from petrictl.sim.person import min_jerk
from petrictl.sim.robot import (
    FINGER_OPEN,
    FINGER_THICKNESS,
    FINGER_WIDTH,
    FINGERTIP_ABOVE,
    HAND_ABOVE,
    HAND_HALF,
    IK_EVERY,
    LOWER_MARGIN,
    MAX_TILT,
    PLACE_TOLERANCE,
    Robot,
    SkillResult,
    Unreachable,
    _Move,
    _turn_xy,
    _wrap,
)
from petrictl.sim.sense import SkillSense

__all__ = ["DROPS", "StandUp", "needs_standing"]

#: What a hand turning about the grasp frame can sweep round it (m): the hand's body, its
#: far corner from the grasp frame.
TURN_REACH = 0.16
#: How far the hand draws back after letting go (m: the open fingers leave the cup's
#: sides), and then rises (m: the fingers pass over the cup's top).
RETREAT = 0.012
RISE = 0.10
#: Approach directions tried, turned from straight away from the robot (degrees): across
#: the robot's reach first (the Panda turns its hand sideways about a radial axis with its
#: wrist; pointing it straight out low over the table needs joint 6 past its limit).
APPROACHES = (90.0, -90.0, 70.0, -70.0, 110.0, -110.0, 50.0, -50.0, 135.0, -135.0, 0.0)
#: How long the quarter turn of the hand takes (s).
TURN_SECONDS = 1.2
#: Heights (m) of the cup's base over the table when it is let go, lowest first: a higher
#: one lets the hand's body pass over a low neighbour behind the cup.
DROPS = (0.008, 0.02, 0.03)
#: Spacing (m) of the grid of table spots where a cup may be stood up, how far from the
#: robot's base (m) a spot may be (the turn needs the arm's middle reach), and how many
#: spots are tried.
GRID = 0.04
REACH = (0.42, 0.68)
MAX_SPOTS = 6
#: A stood cup seen further than this from its stage (m) is reported.
STAND_TOLERANCE = 2 * PLACE_TOLERANCE
_HAND = HandShape(FINGERTIP_ABOVE, FINGER_THICKNESS, FINGER_WIDTH, HAND_ABOVE,
                  (float(HAND_HALF[0]), float(HAND_HALF[1])))


def needs_standing(robot: Robot, view: Layout, obj: str, placement: Placement) -> bool:
    """Whether ``obj`` is a round object lying on its side (as ``view`` has it) that
    ``placement`` wants upright: then the stand-up runs before the move."""
    if placement.pose != "upright" or obj not in view.object_names or \
            not view.scene.object(obj).round or view.scene.object(obj).container or \
            not view.located(obj):
        return False
    vhalf, _axes, tilt = robot._geometry(view, obj)
    return abs(vhalf - view.half_extents(obj)[2]) > 1e-6 and tilt <= MAX_TILT


def _turned(q: np.ndarray, angle: float) -> np.ndarray:
    """The hand orientation ``q`` (x, y, z, w) turned by ``angle`` about its own y axis
    (the fingers' closing axis)."""
    return quat_mul(q, np.array([0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2)]))


class StandUp(_Move):
    """One stand-up attempt (see the module): a :class:`_Move` whose placement is the
    stage, lying, with the turn, the sideways lowering and the retreat in place of the
    place phase."""

    def __init__(self, robot: Robot, obj: str, placement: Placement, *, view: Layout,
                 sense: SkillSense, on_frame: Callable[[int], None] | None) -> None:
        super().__init__(robot, obj, placement, view=view, sense=sense, carry_path=None,
                         fault=NO_FAULT, on_frame=on_frame)
        self.goal = placement

    def plan_phases(self) -> tuple[Callable[[], SkillResult | None], ...]:
        """The stage and the sideways plan before the arm moves."""
        return (self.refusals, self.stage, self.choose_yaw, self.sideways)

    def motion_phases(self) -> tuple[Callable[[], SkillResult | None], ...]:
        """Take it, carry it over the stage, turn it, put it down upright."""
        return (self.pick, self.carry, self.turn, self.put_upright)

    def cannot(self) -> str:
        return f"cannot stand {self.obj} up"

    def doing(self) -> str:
        return f"standing {self.obj} up"

    # ----- planning ---------------------------------------------------------------------
    def _stage_spots(self) -> list[np.ndarray]:
        """Where the cup may be stood up, best first: where it lies, when that is on the
        table and outside every container; then the free spots of the regions and of a
        grid over the table between them (:data:`GRID` apart), nearest the cup first. The
        sideways hand needs room behind the cup, which :meth:`sideways` checks."""
        v, obj = self.view, self.obj
        pos = v.pose(obj)[0]
        on_table = v.aabb(obj)[0][2] < v.scene.table_height + 0.01
        inside = any(obj in v.contents(c) for c in v.located_names()
                     if v.scene.object(c).container)
        first = [pos[:2].copy()] if on_table and not inside else []
        regions = list(v.scene.regions.values())
        lo = np.min([np.asarray(r.center) - r.radius for r in regions], axis=0)
        hi = np.max([np.asarray(r.center) + r.radius for r in regions], axis=0)
        grid = [np.array([x, y]) for x in np.arange(lo[0], hi[0] + 1e-9, GRID)
                for y in np.arange(lo[1], hi[1] + 1e-9, GRID)]
        base = np.asarray(v.scene.robot.base, float)[:2]
        free = [c for c in [np.asarray(r.center, float) for r in regions] + grid
                if self._free(c) and REACH[0] <= math.dist(c, base) <= REACH[1]]
        # the most room round it first (the sideways hand needs it), then nearest the cup
        free.sort(key=lambda c: (-round(self._room(c), 2), math.dist(c, pos[:2])))
        return (first + free)[:MAX_SPOTS]

    def _room(self, xy: np.ndarray) -> float:
        """How far (m) ``xy`` is from the nearest other object's footprint (its centre
        distance less its half diagonal)."""
        v = self.view
        return min((math.dist(xy, c) - math.hypot(*h) for c, h, _y in
                    (v.footprint(n) for n in v.located_names() if n != self.obj)),
                   default=1.0)

    def _free(self, xy: np.ndarray) -> bool:
        """Whether the cup standing at ``xy`` keeps :data:`FREE_MARGIN` from everything
        else on the table (a container's whole footprint included)."""
        v, r = self.view, float(self.view.half_extents(self.obj)[0])
        half = np.array([r, r]) + FREE_MARGIN
        return not any(rects_overlap(xy, half, 0.0, *v.footprint(n))
                       for n in v.located_names() if n != self.obj)

    def stage(self) -> SkillResult | None:
        """Choose the stage and an approach (checked in :meth:`sideways`); the grasp, the
        carry height and the down-hand target over the stage as :meth:`_Move.where`
        computes them for the cup put down there lying."""
        self.spots = self._stage_spots()
        if not self.spots:
            return self.result(False, f"{self.cannot()}: no free spot on the table")
        return self._at_spot(self.spots[0])

    def _at_spot(self, spot: np.ndarray) -> SkillResult | None:
        """:meth:`_Move.where` for the cup put down lying at ``spot`` (a region's offset)."""
        scene = self.view.scene
        region = min(scene.regions.values(), key=lambda r: math.dist(r.center, spot))
        off = (float(spot[0] - region.center[0]), float(spot[1] - region.center[1]))
        if off == (0.0, 0.0):
            off = (1e-6, 0.0)  # the spot itself, not the region's free-spot search
        self.placement = Placement(region.name, offset=off, pose="lying")
        return self.where()

    def sideways(self) -> SkillResult | None:
        """The first stage and approach whose sideways poses (above the stage turned, the
        lowering, the retreat) all solve and touch nothing, the turn's sweep free; sets the
        hand's yaw over the stage so the cup's axis points along the approach."""
        failure: str | None = None
        for k, spot in enumerate(self.spots):
            if k:  # the first spot's plan is the one stage() made
                refusal = self._at_spot(spot)
                if refusal is not None:
                    failure = failure or refusal.reason
                    continue
                refusal = self.choose_yaw()
                if refusal is not None:
                    failure = failure or refusal.reason
                    continue
            for turn in APPROACHES:
                for drop in DROPS:
                    why = self._try_approach(spot, math.radians(turn), drop)
                    if why is None:
                        return None
                    failure = failure or why
        return self.result(False, f"{self.cannot()}: no spot on the table leaves "
                           f"the sideways hand room to put it down upright (at the roomiest, "
                           f"{failure})", target=self.target)

    def _try_approach(self, spot: np.ndarray, turn: float, drop: float) -> str | None:
        """Plan the stand-up at ``spot`` with the hand pointing ``turn`` (rad) off straight
        away from the robot, the cup let go ``drop`` (m) over the table; None when it is
        clear (the plan is kept), else why not."""
        base = np.asarray(self.w.scene.robot.base, float)[:2]
        phi = math.atan2(spot[1] - base[1], spot[0] - base[0]) + turn
        # the hand's yaw over the stage: its x axis (the cup's axis) along the approach or
        # against it, the nearer to the grasp's; the turn about y then points it along
        psi = min((phi, _wrap(phi + math.pi)), key=lambda y: abs(_wrap(y - self.hand_yaw)))
        sign = 1.0 if abs(_wrap(psi - phi)) < 1e-6 else -1.0
        half = self.view.half_extents(self.obj)
        r, length = float(half[0]), float(half[2])
        # the cup's centre in the hand as the grasp takes it (the hand's own frame)
        down_q = self.robot.down(self.hand_yaw)
        rot0 = self._matrix(down_q)
        local = rot0.T @ (self.pos0 - self.grasp)
        final_q = _turned(self.robot.down(psi), sign * math.pi / 2)
        rot1 = self._matrix(final_q)
        u = np.array([math.cos(phi), math.sin(phi), 0.0])
        table = self.w.scene.table_height
        cup_at = np.array([spot[0], spot[1], table + length + drop])
        place = cup_at - rot1 @ local
        offset = self._in_frame(rot1 @ local, phi)
        obstacles = self._obstacles()
        cup_half = (r, r, length)
        down_line = np.linspace(place + np.array([0.0, 0.0, 0.12]), place, 30)
        back = np.linspace(place, place - RETREAT * u, 4)
        up = np.linspace(back[-1], back[-1] + np.array([0.0, 0.0, RISE]), 10)
        holding = held_sideways(_HAND, offset, cup_half, r)
        open_hand = held_sideways(_HAND, None, cup_half, self.preshape_width())
        hands = held_sideways(_HAND, None, cup_half, r)
        checks = (("the lowering", down_line, hands, table),
                  ("the lowering", down_line, holding, None),
                  ("the retreat", np.vstack([back, up]), open_hand, table))
        # the cheap check first: the hand where it lets go (the lowering's last pose and
        # the retreat's first), which in a crowded spot is where it touches; then the lines
        for what, line, held, tbl in [(w, ln[-1 if w == "the lowering" else 0][None], h, t)
                                      for w, ln, h, t in checks] + list(checks):
            hit, names = collisions(line, np.full(len(line), phi), held, obstacles,
                                    table_z=tbl, margin=LOWER_MARGIN)
            if hit.any():
                return f"{what} would touch {', '.join(sorted(names))}"
        # the turn happens over the stage, high enough that its sweep touches nothing
        turn_at = self._turn_height(spot, place, length + r, obstacles)
        sweep = turn_sweep(TURN_REACH, length + r)
        if collisions(np.array([turn_at]), np.zeros(1), sweep, obstacles)[0].any():
            return "no room to turn it over the stage"
        try:
            qs = self._solve_chain(turn_at, psi, sign, [place, back[-1], up[-1]], final_q)
        except Unreachable as exc:
            return str(exc)
        for a, b in itertools.pairwise(qs):  # the arm's links, not only the hand, on the way
            touched = self._joint_move_touches(a, b)
            if touched:
                return f"the arm would touch {', '.join(touched)}"
        self.place_hand_yaw, self.phi, self.sign = psi, phi, sign
        self.turn_at, self.side_place, self.final_q = turn_at, place, final_q
        self.stage_xy, self.back, self.up = spot, back[-1], up[-1]
        self.target = np.array([spot[0], spot[1], cup_at[2] - drop])
        return None

    def _solve_chain(self, turn_at: np.ndarray, psi: float, sign: float,
                     then: Sequence[np.ndarray], final_q: np.ndarray) -> list[tuple[float, ...]]:
        """Solve the turn on the shadow arm as :meth:`turn` will run it (the lift, the turn
        at every solved frame, each seeded by the last), then the sideways poses ``then``:
        the joints after the turn and at each of ``then`` (Unreachable when one fails)."""
        robot = self.robot
        q = robot.solve(self.lift, robot.down(self.hand_yaw), seed=robot.home).q
        q = robot.solve(turn_at, robot.down(psi), seed=q).q
        n = robot._frames(TURN_SECONDS)
        s = min_jerk(np.arange(1, n + 1) / n)
        for k in [*range(IK_EVERY - 1, n, IK_EVERY), n - 1]:
            q = robot.solve(turn_at, _turned(robot.down(psi), sign * float(s[k]) * math.pi / 2),
                            seed=q).q
        qs = [q]
        for pose in then:
            qs.append(robot.solve(pose, final_q, seed=qs[-1]).q)
        return qs

    def _turn_height(self, spot: np.ndarray, place: np.ndarray, below: float,
                     obstacles: Sequence[Box]) -> np.ndarray:
        """Where the hand turns: over the sideways place, at the carry's height or higher,
        so the cup's lower end and the hand clear what stands round it."""
        near = [ob.top for ob in obstacles
                if math.dist(ob.centre[:2], spot) < TURN_REACH + math.hypot(*ob.half[:2])]
        z = max([self.lift[2], place[2] + 0.12, self.w.scene.table_height + below + 0.02]
                + [top + below + 0.02 for top in near])
        return np.array([place[0], place[1], z])

    def preshape_width(self) -> float:
        """Half the gap between the fingers opened to let go (m)."""
        return min(FINGER_OPEN, min(h for _a, h in self.axes) + 0.01)

    def _matrix(self, q: Sequence[float]) -> np.ndarray:
        return np.array(self.w.p.getMatrixFromQuaternion([float(v) for v in q])).reshape(3, 3)

    @staticmethod
    def _in_frame(d: np.ndarray, phi: float) -> tuple[float, float, float]:
        """A world vector in the frame turned by ``phi`` about the vertical."""
        x, y = _turn_xy(d, -phi)
        return float(x), float(y), float(d[2])

    # ----- motion -----------------------------------------------------------------------
    def _follow(self, path: np.ndarray, orns: Sequence[np.ndarray],
                check: Callable[[], str | None] | None = None) -> str | None:
        """Follow hand poses (one per frame), solved every :data:`IK_EVERY`-th frame and
        the last, the frames between on the joint-space line; ``check()`` after each."""
        robot, n = self.robot, len(path)
        q, i = robot.joint_positions(), 0
        while i < n:
            j = min(i + IK_EVERY - 1, n - 1)
            q_next = np.array(robot.solve(path[j], orns[j], seed=q).q)
            for k in range(i, j + 1):
                robot._command(q + (q_next - q) * ((k - i + 1) / (j - i + 1)))
                self.clock.tick()
                reason = check() if check is not None else None
                if reason:
                    return reason
            q, i = q_next, j + 1
        return None

    def _line(self, a: np.ndarray, b: np.ndarray, seconds: float, orn: np.ndarray,
              check: Callable[[], str | None] | None = None) -> str | None:
        n = self.robot._frames(seconds)
        s = min_jerk(np.arange(1, n + 1) / n)[:, None]
        return self._follow(a + (b - a) * s, [orn] * n, check)

    def turn(self) -> SkillResult | None:
        """Rise over the stage to the turning height and turn the hand a quarter turn
        about its closing axis, the hold checked every frame."""
        robot = self.robot
        self.phases.append("turn")
        start = robot.hand_pose()[0]
        down = robot.down(self.place_hand_yaw)
        reason = self._line(start, self.turn_at, 0.5, down, self.held)
        if reason is None:
            n = robot._frames(TURN_SECONDS)
            s = min_jerk(np.arange(1, n + 1) / n)
            orns = [_turned(down, self.sign * float(t) * math.pi / 2) for t in s]
            reason = self._follow(np.repeat(self.turn_at[None, :], n, axis=0), orns, self.held)
        if reason is not None:
            robot._fingers(FINGER_OPEN)
            robot._home(self.clock)
            self._rest(2.0)
            return self.result(False, reason, target=self.target)
        return None

    def put_upright(self) -> SkillResult | None:
        """Lower the cup sideways onto the stage, let go, draw back, rise, go home."""
        robot, clock = self.robot, self.clock
        self.phases.append("lower")
        self._line(self.turn_at, self.side_place, 0.9, self.final_q)
        robot._converge(clock, self.side_place, 0.4)
        self.phases.append("release")
        robot._fingers(self.preshape_width())
        robot._wait_fingers(clock, 0.5)
        self.phases.append("retreat")
        self._line(self.side_place, self.back, 0.3, self.final_q)
        self._line(self.back, self.up, 0.6, self.final_q)
        robot._joints_to(clock, robot.home, 1.2)
        robot._joints_settle(clock, robot.home)
        self._rest(1.5)
        return None

    def verdict(self) -> SkillResult:
        """The cup upright, near the stage (a look, or the truth)."""
        view = self.sense.look() if self.camera else self.w
        if self.camera:
            self.after = view
        obj = self.obj
        if not view.located(obj):
            return self.result(False, f"{obj} is not seen where it was stood up", held=True,
                               target=self.target)
        at = view.pose(obj)[0]
        if self.camera:
            self.seen_at = at
        vhalf, _axes, tilt = self.robot._geometry(view, obj)
        if abs(vhalf - view.half_extents(obj)[2]) > 1e-6 or tilt > MAX_TILT:
            return self.result(False, f"{obj} did not stand up: it is seen "
                               f"{'lying' if tilt <= MAX_TILT else f'tilted {tilt:.0f} deg'}",
                               held=True, target=self.target)
        miss = math.dist(at[:2], self.stage_xy)
        if miss > STAND_TOLERANCE:
            return self.result(False, f"{obj} stood up {miss * 100:.1f} cm from where it "
                               f"was put", held=True, target=self.target)
        return self.result(True, None, held=True, target=self.target)

