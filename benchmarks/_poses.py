"""Boxes at random poses, rendered with the simulator's own camera and perceived: the pose
rows of ``python benchmarks/perception.py --poses`` (and the placements the property tests
of ``tests/learn/test_pose_uncertainty.py`` draw).

A *placement* is one box of a scene resting on the table in one of the pose kinds:

- ``upright``: on its base, its yaw within :data:`SQUARE` degrees of a table axis;
- ``turned``: on its base, its yaw :data:`TURNED` degrees off the table axes;
- ``lying``: on a side or an end (a random body axis up), at a random yaw;
- ``tilted``: on its base but leaning :data:`LEAN` degrees about a horizontal body axis,
  one edge on the table.

The angles keep clear of the abstraction's 8-degree thresholds by the estimate's decision
band (``Z`` standard errors): a box placed 8.5 degrees off is honestly undecided, and the
rows measure how often a clearly posed box is seen right. What the truth calls it comes
from the abstraction of the true pose (a cube on its side is a cube upright: its faces
are alike).

Run as part of a benchmark or a test from the ``benchmarks`` directory on ``sys.path``.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from petrictl.learn.abstraction import abstract_states, box_pose, yaw_deviation
from petrictl.learn.depthpose import quat_from_matrix, rotation_for
from petrictl.scenario.scene import Scene

KINDS = ("upright", "turned", "lying", "tilted")
#: Largest yaw deviation (degrees) of an upright placement.
SQUARE = 3.0
#: Yaw deviation range (degrees) of a turned placement.
TURNED = (15.0, 40.0)
#: Lean range (degrees) of a tilted placement.
LEAN = (15.0, 30.0)
#: The table area placements are drawn from (x, y ranges, m): in the camera's view.
AREA = ((0.42, 0.58), (-0.30, 0.30))


@dataclass(frozen=True)
class Placement:
    """One box at one pose: the object, the pose kind, its centre and quaternion."""

    name: str
    kind: str
    pos: np.ndarray
    quat: tuple[float, float, float, float]


def shape_of(scene: Scene, name: str) -> str:
    """A box's shape word: ``cube``, ``bar`` (one side 1.5 times another) or ``flat``."""
    size = sorted(scene.object(name).size)
    if size[2] >= 1.5 * size[0]:
        return "bar"
    return "cube" if size[2] - size[0] <= 0.1 * size[2] else "flat"


def _yaw(rng: np.random.Generator, kind: str) -> float:
    """A yaw (radians) for ``kind``: off the table axes as the kind says."""
    axis = 90.0 * int(rng.integers(0, 4))
    if kind == "upright":
        dev = rng.uniform(-SQUARE, SQUARE)
    elif kind == "turned":
        dev = float(rng.choice([-1.0, 1.0])) * rng.uniform(*TURNED)
    else:  # lying or tilted: either, so a cube on its side is upright or turned clearly
        return _yaw(rng, "upright" if rng.integers(0, 2) else "turned")
    return math.radians(axis + dev)


def _rotation(rng: np.random.Generator, kind: str) -> np.ndarray:
    """The rotation of a box placed in pose ``kind`` (columns: body axes in the world)."""
    yaw = _yaw(rng, kind)
    if kind in ("upright", "turned"):
        return rotation_for(2, yaw)
    if kind == "lying":
        return rotation_for(int(rng.integers(0, 2)), yaw)
    lean = math.radians(rng.uniform(*LEAN)) * float(rng.choice([-1.0, 1.0]))
    c, s = math.cos(lean), math.sin(lean)
    about = ([[1, 0, 0], [0, c, -s], [0, s, c]] if rng.integers(0, 2)
             else [[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return rotation_for(2, yaw) @ np.array(about, float)


def place(scene: Scene, name: str, kind: str, rng: np.random.Generator) -> Placement:
    """``name`` resting on the table at a random spot of :data:`AREA` in pose ``kind``
    (its lowest corner on the table)."""
    size = np.asarray(scene.object(name).size, float)
    rot = _rotation(rng, kind)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                        for sz in (-1, 1)]) * size / 2 @ rot.T
    x, y = rng.uniform(*AREA[0]), rng.uniform(*AREA[1])
    z = scene.table_height - float(corners[:, 2].min())
    return Placement(name, kind, np.array([x, y, z]), quat_from_matrix(rot))


def placements(scene: Scene, names: list[str], kind: str, n: int, seed: int
               ) -> Iterator[Placement]:
    """``n`` placements of pose ``kind``, the objects ``names`` in turn, from ``seed``."""
    rng = np.random.default_rng(seed)
    for i in range(n):
        yield place(scene, names[i % len(names)], kind, rng)


def truth_pose(scene: Scene, pl: Placement) -> str:
    """What the abstraction of the true pose calls it: upright, turned, lying or tilted."""
    st = abstract_states({pl.name: (pl.pos, pl.quat)}, scene)[pl.name]
    assert st is not None, pl  # resting on the table
    return dict(st.attrs).get("pose", "upright")


def truth_angles(scene: Scene, pl: Placement) -> tuple[float, float]:
    """The true tilt (degrees from vertical) and yaw deviation from the table axes
    (degrees, modulo the box's quarter turn)."""
    box = box_pose(pl.name, (pl.pos, pl.quat), scene)
    return box.tilt_deg, yaw_deviation(box.yaw_deg)


# ----- the benchmark's rows ---------------------------------------------------------------
SCENES = ("nets/blocks3/scene.yaml", "nets/blocks4/scene.yaml")
#: Where the boxes not in a frame wait: beyond the camera's far plane.
AWAY = ((5.0, 5.0, -3.0), (0.0, 0.0, 0.0, 1.0))


@dataclass
class Row:
    """The counts of one (shape, pose kind, noise) row."""

    frames: int = 0
    visible: int = 0
    within_cm: int = 0
    right: int = 0
    undecided: int = 0
    wrong: int = 0
    errors: list[float] | None = None
    #: (error / standard error) of the tilt and of the yaw, per measured frame.
    z_tilt: list[float] | None = None
    z_yaw: list[float] | None = None
    wrong_cases: list[str] | None = None
    #: Why the undecided ones were (the reason's words, its figures left out).
    reasons: Counter[str] | None = None

    def __post_init__(self) -> None:
        self.errors, self.z_tilt, self.z_yaw, self.wrong_cases = [], [], [], []
        self.reasons = Counter()


def _look(world, scene: Scene, pl: Placement) -> object:
    """Render ``pl`` alone with the world's camera and perceive the frame."""
    from petrictl.learn.perception import observe_frame

    for name in scene.object_names:
        pos, quat = (pl.pos, pl.quat) if name == pl.name else AWAY
        world.p.resetBasePositionAndOrientation(world.object_id(name), list(pos), list(quat))
    world.fresh_frame()
    rgb, depth, _seg = world.render()
    return observe_frame(rgb, scene, depth=depth)


def _wrap(deg: float, period: float) -> float:
    return (deg + period / 2) % period - period / 2


def score(scene: Scene, pl: Placement, obs, row: Row) -> None:
    """Add one perceived placement to ``row``."""
    row.frames += 1
    if not obs.visible.get(pl.name):
        return
    row.visible += 1
    truth = truth_pose(scene, pl)
    err = float(np.linalg.norm(np.asarray(obs.positions[pl.name]) - pl.pos))
    row.errors.append(err)
    row.within_cm += err <= 0.01
    states, undecided = obs.decide(scene)
    st = states[pl.name]
    if st is None:
        row.undecided += 1
        why = undecided.get(pl.name, "in no state (not at rest)")
        row.reasons[_words(why)] += 1
    elif dict(st.attrs).get("pose", "upright") == truth:
        row.right += 1
    else:
        row.wrong += 1
        row.wrong_cases.append(f"{pl.name} {truth} seen {dict(st.attrs).get('pose', 'upright')}"
                               f" at ({pl.pos[0]:.3f}, {pl.pos[1]:.3f})")
    reading = obs.readings.get(pl.name)
    if reading is None:
        return
    tilt, yaw_dev = truth_angles(scene, pl)
    if reading.tilt_deg is not None and reading.tilt_sigma:
        row.z_tilt.append((reading.tilt_deg - tilt) / reading.tilt_sigma)
    if truth in ("upright", "turned") and math.isfinite(reading.yaw_sigma):
        e = _wrap(math.degrees(reading.yaw) - yaw_dev, 90.0)
        row.z_yaw.append(e / reading.yaw_sigma)


def _words(reason: str) -> str:
    """An undecided reason without its figures, so that alike reasons count together."""
    words = re.sub(r"\d+(\.\d+)?( mm| cm| deg)?", "N", reason.replace("+-", "±"))
    return words.replace("its pose is undecided: ", "")


def _calibration(z: list[float]) -> str:
    if not z:
        return "-"
    a = np.abs(np.asarray(z))
    return f"{math.sqrt(float(np.mean(a ** 2))):.2f} ({np.mean(a <= 3.0):.1%} within 3)"


def _print_row(label: str, row: Row) -> None:
    v = max(1, row.visible)
    med = 1000 * float(np.median(row.errors)) if row.errors else float("nan")
    print(f"{label:<34} {row.visible:>4}/{row.frames:<4} {row.within_cm / v:>7.1%} "
          f"{med:>6.1f} {row.right / v:>7.1%} {row.undecided:>5} {row.wrong:>5}  "
          f"tilt z {_calibration(row.z_tilt)}; yaw z {_calibration(row.z_yaw)}")
    for why, count in row.reasons.most_common(3):
        print(f"    undecided {count}: {why}")
    for case in row.wrong_cases[:5]:
        print(f"    wrong: {case}")


def measure_poses(frames: int, seed: int) -> int:
    """Print the pose rows; 1 when a row misses the target (99 % right, none wrong)."""
    from petrictl.scenario.scene import load_scene, with_noise
    from petrictl.sim.world import World

    root = Path(__file__).resolve().parent.parent
    print(f"placements per row: {frames}; seeds: row k of the list below uses seed "
          f"{seed} + k; upright within {SQUARE:g} deg of a table axis, turned "
          f"{TURNED[0]:g}-{TURNED[1]:g} deg off, tilted {LEAN[0]:g}-{LEAN[1]:g} deg")
    print(f"{'shape pose noise (seed)':<34} {'visible':>9} {'<=1 cm':>7} {'median':>6} "
          f"{'right':>7} {'undec':>5} {'wrong':>5}  (error / standard error: RMS)")
    ok, k = True, 0
    totals = Row()
    for noise in ("clean", "realistic"):
        for path in SCENES:
            scene = with_noise(load_scene(root / path), noise)
            shapes = sorted({shape_of(scene, n) for n in scene.object_names})
            with World(scene, seed=seed) as world:
                for shape in shapes:
                    names = [n for n in scene.object_names if shape_of(scene, n) == shape]
                    for kind in KINDS:
                        row = Row()
                        for pl in placements(scene, names, kind, frames, seed + k):
                            score(scene, pl, _look(world, scene, pl), row)
                        _print_row(f"{scene.name} {shape} {kind} {noise} ({seed + k})", row)
                        _add(totals, row)
                        ok &= row.wrong == 0 and row.right >= 0.99 * row.visible
                        k += 1
    _print_row("all rows", totals)
    print("target (right >= 99 % of the visible object-frames, wrong 0): "
          + ("met" if ok else "NOT met"))
    return 0 if ok else 1


def _add(total: Row, row: Row) -> None:
    for f in ("frames", "visible", "within_cm", "right", "undecided", "wrong"):
        setattr(total, f, getattr(total, f) + getattr(row, f))
    total.errors += row.errors
    total.reasons += row.reasons
    total.z_tilt += row.z_tilt
    total.z_yaw += row.z_yaw
