"""The carry's collision checks and planner as plain geometry (no simulator): against a plain
reference (rectangle corners and edges), on random walls between a carry's two ends."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from petrictl.sim.motion import (
    MARGIN,
    Box,
    HandShape,
    Held,
    carry_yaws,
    collisions,
    held_geometry,
    plan_carry,
    rects_overlap_many,
)

HAND = HandShape(0.004, 0.02, 0.04, 0.04, (0.105, 0.035))


def corners(c, h, yaw):
    u = np.array([math.cos(yaw), math.sin(yaw)])
    v = np.array([-math.sin(yaw), math.cos(yaw)])
    return [np.asarray(c, float) + sx * h[0] * u + sy * h[1] * v
            for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]


def _cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def clip_area(p, q) -> float:
    """Area of the intersection of two convex polygons (counter-clockwise), by clipping
    ``p`` with each edge of ``q`` (Sutherland-Hodgman)."""
    out = list(p)
    for i in range(len(q)):
        a, b = q[i], q[(i + 1) % len(q)]
        pts, out = out, []
        for j in range(len(pts)):
            c, d = pts[j], pts[(j + 1) % len(pts)]
            cin, din = _cross(b - a, c - a) >= 0, _cross(b - a, d - a) >= 0
            if cin:
                out.append(c)
            den = _cross(b - a, d - c)
            if cin != din and den != 0.0:  # 0: c or d on the edge's line, by rounding
                t = _cross(b - a, a - c) / den
                out.append(c + t * (d - c))
        if not out:
            return 0.0
    return 0.5 * abs(sum(_cross(out[k], out[(k + 1) % len(out)]) for k in range(len(out))))


def plain_overlap(c1, h1, y1, c2, h2, y2, grow: float = 0.0, min_area: float = 1e-9) -> bool:
    """Two rectangles overlap when their intersection has an area over ``min_area`` (m²)."""
    g1, g2 = (h1[0] + grow, h1[1] + grow), (h2[0] + grow, h2[1] + grow)
    return clip_area(corners(c1, g1, y1), corners(c2, g2, y2)) > min_area


def plain_hits(path, yaws, held: Held, obstacles, table_z, margin=0.0, step=0.002):
    """Any touch along the path, sampled every 2 mm, by the plain reference (obstacles
    grown by ``margin``, the table raised by it)."""
    grown = [Box(o.centre, (o.half[0] + margin, o.half[1] + margin, o.half[2] + margin),
                 o.yaw, o.name) for o in obstacles]
    for i in range(1, len(path)):
        k = max(1, math.ceil(np.linalg.norm(path[i] - path[i - 1]) / step))
        for t in np.arange(0, k + 1) / k:
            pos = path[i - 1] + (path[i] - path[i - 1]) * t
            yaw = yaws[i - 1] + (yaws[i] - yaws[i - 1]) * t
            for b in held.at(pos, yaw):
                if b.centre[2] - b.half[2] < table_z + margin:
                    return True
                for ob in grown:
                    if b.centre[2] - b.half[2] >= ob.top or \
                            b.centre[2] + b.half[2] <= ob.centre[2] - ob.half[2]:
                        continue
                    if math.dist(b.centre[:2], ob.centre[:2]) > \
                            math.hypot(*b.half[:2]) + math.hypot(*ob.half[:2]):
                        continue  # too far apart to touch
                    if plain_overlap(b.centre[:2], b.half, b.yaw, ob.centre[:2], ob.half,
                                     ob.yaw, grow=-1e-6):
                        return True
    return False


coord = st.floats(-0.2, 0.2)
half = st.floats(0.005, 0.1)
angle = st.floats(-math.pi, math.pi)


@settings(max_examples=300, deadline=None)
@given(c1=st.tuples(coord, coord), h1=st.tuples(half, half), y1=angle,
       c2=st.tuples(coord, coord), h2=st.tuples(half, half), y2=angle)
@example(c1=(0.05313858599011531, 0.039190972472279186), h1=(0.006, 0.0625),
         y1=2.9014522827397826, c2=(0.006, 0.05313858599011531),
         h2=(0.006, 0.05313858599011531), y2=-2.556640625)  # overlap 4 µm deep, 4e-11 m²
def test_rectangle_overlap_agrees_with_corners_and_edges(c1, h1, y1, c2, h2, y2):
    got = bool(rects_overlap_many(np.array([c1]), h1, np.array([y1]), c2, h2, y2)[0])
    if plain_overlap(c1, h1, y1, c2, h2, y2):
        assert got
    # apart by more than a micrometre: not even a sliver of area when grown by one
    if not plain_overlap(c1, h1, y1, c2, h2, y2, grow=1e-6, min_area=1e-15):
        assert not got


def _held(yaw: float) -> Held:
    return held_geometry(HAND, (0.0, 0.0, -0.005), (0.025, 0.025, 0.025), yaw, 0.025)


def test_the_held_geometry_is_the_block_the_fingers_and_the_hand():
    held = _held(0.0)
    assert [b.name for b in held.boxes] == ["block", "finger", "finger", "hand"]
    block, f1, f2, body = held.boxes
    assert sorted([f1.centre[1], f2.centre[1]]) == pytest.approx([-0.035, 0.035])
    assert body.half[:2] == (0.035, 0.105)  # long along the closing axis (the hand's y)
    assert block.half == (0.025, 0.025, 0.025)
    assert held.below == pytest.approx(0.03)  # the block's bottom
    assert body.centre[2] - body.half[2] == pytest.approx(0.04)
    # turned by the hand: at yaw 90 deg the fingers sit on the world's x axis
    moved = held.at((1.0, 0.0, 0.5), math.pi / 2)
    assert np.allclose(sorted(b.centre[0] for b in moved[1:3]), [0.965, 1.035])


def test_a_line_through_a_box_and_into_the_table_is_found():
    held = _held(0.0)
    wall = Box((0.3, 0.0, 0.05), (0.02, 0.2, 0.05), 0.0, "wall")
    line = np.linspace([0.0, 0.0, 0.09], [0.6, 0.0, 0.09], 31)
    hit, names = collisions(line, np.zeros(31), held, [wall], table_z=0.0, margin=0.0)
    assert names == {"wall"}
    xs = line[hit, 0]
    assert xs.min() > 0.2 and xs.max() < 0.4  # only where the block passes the wall
    high = line + np.array([0.0, 0.0, 0.1])
    assert not collisions(high, np.zeros(31), held, [wall], table_z=0.0)[0].any()
    low = line - np.array([0.0, 0.0, 0.07])
    assert collisions(low, np.zeros(31), held, [], table_z=0.0)[1] == {"table"}
    # between two samples: a 4 cm jump over a 1 cm wall is still caught
    thin = Box((0.3, 0.0, 0.05), (0.005, 0.2, 0.05), 0.0, "thin")
    two = np.array([[0.26, 0.0, 0.09], [0.34, 0.0, 0.09]])
    hit, _ = collisions(two, np.zeros(2), held, [thin], table_z=0.0, margin=0.0)
    assert hit.tolist() == [False, True]


walls = st.builds(lambda x, y, hx, hy, h, yaw: Box((x, y, h / 2), (hx, hy, h / 2), yaw, "w"),
                  st.floats(0.15, 0.45), st.floats(-0.1, 0.1), st.floats(0.01, 0.06),
                  st.floats(0.01, 0.15), st.floats(0.02, 0.25), angle)


@settings(max_examples=25, deadline=None)
@given(obstacles=st.lists(walls, min_size=0, max_size=3), dip=st.floats(0.0, 0.15),
       turn=st.floats(-1.5, 1.5), ceiling=st.sampled_from([0.2, 0.3, 0.6]))
def test_a_returned_carry_never_touches_an_obstacle_or_the_table(obstacles, dip, turn,
                                                                 ceiling):
    a, b = np.array([0.0, 0.0, 0.16]), np.array([0.6, 0.0, 0.16])
    s = np.linspace(0.0, 1.0, 60)[:, None]
    path = a + (b - a) * s
    path[:, 2] -= dip * np.sin(np.pi * s[:, 0])  # a carry that sweeps low in the middle
    held = _held(0.3)
    # the ends are clear (as a lift and an above-place are)
    obstacles = [o for o in obstacles if min(abs(o.centre[0] - a[0]),
                                             abs(o.centre[0] - b[0])) > 0.14]
    plan = plan_carry(path, 0.0, turn, held, obstacles, table_z=0.0, ceiling=ceiling,
                      seconds=0.3)
    unplanned = plain_hits(path, carry_yaws(60, 0.0, turn), held, obstacles, 0.0, MARGIN)
    if plan.how == "free":
        assert not unplanned
        assert np.array_equal(plan.path, path)  # returned unchanged
    if not plan.ok:
        assert plan.how == "none" and plan.reason
        return
    got = plan.path
    assert np.allclose(got[0], a) and np.allclose(got[-1], b)
    assert not plain_hits(got, carry_yaws(len(got), 0.0, turn), held, obstacles, 0.0)
    assert got[:, 2].max() <= max(ceiling, 0.16) + 1e-9
    if plan.how == "raised":  # the shape is kept: only raised, and only where needed
        assert unplanned
        assert np.array_equal(got[:, :2], path[:, :2]) and np.all(got[:, 2] >= path[:, 2])


def test_a_wall_too_tall_to_pass_over_is_gone_round():
    held = _held(0.0)
    wall = Box((0.3, 0.0, 0.15), (0.02, 0.1, 0.15), 0.0, "wall")
    line = np.linspace([0.0, 0.0, 0.2], [0.6, 0.0, 0.2], 80)
    plan = plan_carry(line, 0.0, 1.0, held, [wall], table_z=0.0, ceiling=0.3)
    assert plan.how == "planned", plan.reason
    assert np.abs(plan.path[:, 1]).max() > 0.1  # round the end of the wall
    assert not plain_hits(plan.path, carry_yaws(len(plan.path), 0.0, 1.0), held, [wall], 0.0)
    across = Box((0.3, 0.0, 0.15), (0.02, 0.6, 0.15), 0.0, "barrier")  # the whole way
    none = plan_carry(line, 0.0, 1.0, held, [across], table_z=0.0, ceiling=0.3, seconds=0.2)
    assert not none.ok and none.how == "none" and none.path is None
    assert none.reason == "no collision-free carry past barrier: the planner found no way " \
        "round in 0.2 s"
    start = plan_carry(line, 0.0, 1.0, held, [Box((0.0, 0.0, 0.1), (0.1, 0.1, 0.1), 0.0, "b")],
                       table_z=0.0, ceiling=0.3)
    assert start.reason == "the carry's start touches b"


def test_the_sideways_hand_is_behind_the_cup_and_as_wide_as_the_hand() -> None:
    """The stand-up's hand pointing sideways (along +x here): its body lies behind the cup
    and is long across the approach, so a block behind the cup to one side is touched and
    one in front of it is not; with the cup let go, only the hand is checked."""
    from petrictl.sim.motion import held_sideways

    cup = (0.022, 0.022, 0.035)
    held = held_sideways(HAND, (0.002, 0.0, 0.0), cup, 0.022)
    assert [b.name for b in held.boxes] == ["block", "finger", "finger", "hand"]
    assert held.below == pytest.approx(0.035)  # the cup, upright; the body 3.5 cm
    behind = Box((-0.09, 0.08, 0.0), (0.02, 0.02, 0.02), 0.0, "behind")
    front = Box((0.09, 0.08, 0.0), (0.02, 0.02, 0.02), 0.0, "front")
    at = np.array([[0.0, 0.0, 0.02]])
    assert collisions(at, np.zeros(1), held, [behind], margin=0.003)[1] == {"behind"}
    assert not collisions(at, np.zeros(1), held, [front], margin=0.003)[0].any()
    # the same block behind, with the hand turned to point the other way, is in front
    assert not collisions(at, np.full(1, math.pi), held, [behind], margin=0.003)[0].any()
    empty = held_sideways(HAND, None, cup, 0.032)
    assert [b.name for b in empty.boxes] == ["finger", "finger", "hand"]
    # high enough, the hand's body passes over a low neighbour behind the cup
    assert not collisions(np.array([[0.0, 0.0, 0.08]]), np.zeros(1), empty, [behind],
                          margin=0.003)[0].any()


def test_a_turn_sweeps_a_box_round_the_hand() -> None:
    from petrictl.sim.motion import turn_sweep

    sweep = turn_sweep(0.16, 0.057)
    assert sweep.below == pytest.approx(0.057) and sweep.above == pytest.approx(0.16)
    near = Box((0.12, 0.0, 0.02), (0.02, 0.02, 0.02), 0.0, "near")
    assert collisions(np.array([[0.0, 0.0, 0.07]]), np.zeros(1), sweep, [near],
                      margin=0.0)[0].any()
    assert not collisions(np.array([[0.0, 0.0, 0.10]]), np.zeros(1), sweep, [near],
                          margin=0.0)[0].any()
