"""Robot skills: the Panda's checked pick-and-place, on the paper's task and its errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from petrictl.scenario.perturbation import ActionFault
from petrictl.scenario.scene import Placement, load_scene, parse_scene
from petrictl.sim.person import Person
from petrictl.sim.robot import Robot
from petrictl.sim.world import World, yaw_of

pytestmark = pytest.mark.slow  # every test here drives the simulated robot

SCENE = "nets/blocks3/scene.yaml"


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def _region(world, name):
    return world.scene.region_of(world.pose(name)[0][:2])


def test_the_task_red_blue_green(scene):
    with World(scene) as w:
        robot = Robot(w)
        frames: list[int] = []
        for obj, placement in (("red", Placement("CR")), ("blue", Placement("CL")),
                               ("green", Placement("C", on=("blue", "red")))):
            res = robot.pick_and_place(obj, placement, on_frame=frames.append)
            assert res.ok, res.reason
            assert res.held
            assert res.phases[-1] == "retreat"
            # well under 2 cm: CL, C and CR are 6 cm apart with 3 cm radius
            assert math.dist(res.landed[:2], res.target[:2]) < 0.005
            assert frames[-res.frames:] == list(range(res.frames))
        w.step(480)  # it stays
        assert _region(w, "red") == "CR" and _region(w, "blue") == "CL"
        assert _region(w, "green") == "C"
        assert sorted(w.contacts("green")) == ["blue", "red"]
        assert w.pose("green")[0][2] == pytest.approx(0.07, abs=2e-3)
        assert all(w.in_workspace(n) for n in w.object_names)
        # the arm went home, out of the camera's view of the blocks
        assert np.allclose(robot.joint_positions(), robot.home, atol=0.05)
        _rgb, _depth, seg = w.render()
        for name in ("red", "blue", "green"):
            lo, hi = w.aabb(name)
            corners = [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                       for z in (lo[2], hi[2])]
            uv = scene.camera.project(corners)
            u0, v0 = np.floor(uv.min(axis=0)).astype(int)
            u1, v1 = np.ceil(uv.max(axis=0)).astype(int)
            window = seg[max(v0, 0):v1 + 1, max(u0, 0):u1 + 1]
            assert not np.any(window == w.robot), name  # no part of the arm over a block
            assert (seg == w.object_id(name)).sum() > 20, name


def test_blue_first_order_works_too(scene):
    with World(scene) as w:
        robot = Robot(w)
        for obj, placement in (("blue", Placement("CL")), ("red", Placement("CR")),
                               ("green", Placement("C", on=("blue", "red")))):
            assert robot.pick_and_place(obj, placement).ok
        assert [_region(w, n) for n in ("red", "green", "blue")] == ["CR", "C", "CL"]


def test_a_misaligned_green_rests_on_red_only_and_can_be_set_right(scene):
    with World(scene) as w:
        robot = Robot(w)
        robot.pick_and_place("red", Placement("CR"))
        robot.pick_and_place("blue", Placement("CL"))
        res = robot.pick_and_place("green", Placement("C", on=("blue", "red")),
                                   fault=ActionFault(offset=(0.0, -0.06), yaw=15.0))
        assert res.ok, res.reason
        w.step(480)
        assert w.contacts("green") == ["red"]
        assert "green" not in w.contacts("blue")
        assert math.degrees(yaw_of(w.pose("green")[1])) == pytest.approx(15.0, abs=2.0)
        assert _region(w, "green") == "CR"
        # the correction of VI-B: green from resting on red only to C on both
        res = robot.pick_and_place("green", Placement("C", on=("blue", "red")))
        assert res.ok, res.reason
        w.step(480)
        assert sorted(w.contacts("green")) == ["blue", "red"]
        assert _region(w, "green") == "C"
        assert abs(math.degrees(yaw_of(w.pose("green")[1]))) < 2.0


def test_slip_drops_the_block(scene):
    with World(scene) as w:
        robot = Robot(w)
        frames: list[int] = []
        res = robot.pick_and_place("blue", Placement("CL"), fault=ActionFault(slip=True),
                                   on_frame=frames.append)
        assert not res.ok and not res.held
        assert frames == list(range(res.frames))  # filmed to the end, home and settled
        assert w.is_still()
        assert np.allclose(robot.joint_positions(), robot.home, atol=0.05)
        assert "slipped" in res.reason and "blue" in res.reason
        assert "lower" not in res.phases
        blue = w.pose("blue")[0]
        assert math.dist(blue[:2], scene.regions["CL"].center) > 0.05
        assert blue[2] < 0.06  # on the table, not in the hand
        assert robot.finger_opening() > 0.07


def test_an_unreachable_placement_fails_with_a_reason_before_moving(scene):
    far = parse_scene(Path(SCENE).read_text().replace(
        "  R:  {center: [0.50, -0.30], radius: 0.08}",
        "  R:  {center: [0.50, -0.30], radius: 0.08}\n"
        "  FAR: {center: [1.60, 0.0], radius: 0.05}"),
        source="far.yaml")
    assert "FAR" in far.regions
    with World(far) as w:
        robot = Robot(w)
        before = w.poses()
        q0 = robot.joint_positions()
        res = robot.pick_and_place("blue", Placement("FAR"))
        assert not res.ok
        assert "cannot move blue to FAR" in res.reason and "reach" in res.reason
        assert res.frames == 0 and res.steps == 0
        assert np.allclose(robot.joint_positions(), q0)
        assert np.allclose(w.pose("blue")[0], before["blue"][0])


def test_a_block_under_another_is_not_picked(scene):
    with World(scene) as w:
        res = Robot(w).pick_and_place("green", Placement("C"))
        assert not res.ok and res.reason == "cannot pick green: red rests on it"
        assert res.steps == 0


def test_ik_is_checked_by_forward_kinematics(scene):
    with World(scene) as w:
        robot = Robot(w)
        sol = robot.solve([0.5, 0.1, 0.2], robot.down(0.3))
        assert sol.pos_error < 1e-3 and sol.ang_error < 0.01
        q = np.array(sol.q)
        assert np.all(q >= robot.lower - 1e-3) and np.all(q <= robot.upper + 1e-3)
        from petrictl.sim.robot import Unreachable

        with pytest.raises(Unreachable, match="cannot reach"):
            robot.solve([1.5, 0.0, 0.1], robot.down(0.0))


def test_a_carry_path_shapes_the_carry(scene):
    def arch(start, goal, n):
        s = np.linspace(0.0, 1.0, n)[:, None]
        path = start + (goal - start) * s
        path[:, 2] += 0.25 * np.sin(np.pi * s[:, 0])
        return path

    heights = {}
    for name, path in (("plain", None), ("arch", arch)):
        with World(scene) as w:
            robot = Robot(w)
            zs: list[float] = []
            res = robot.pick_and_place("blue", Placement("CL"), carry_path=path,
                                       on_frame=lambda _k, w=w, zs=zs: zs.append(
                                           float(w.pose("blue")[0][2])))
            assert res.ok, res.reason
            assert math.dist(res.landed[:2], scene.regions["CL"].center) < 0.005
            heights[name] = max(zs)
    assert heights["arch"] > heights["plain"] + 0.1


def test_two_blocks_side_by_side_in_a_region_are_picked_without_touching(scene):
    with World(scene) as w:
        robot = Robot(w)
        Person(w).move("red", Placement("L"))  # blue is on L's centre: red goes beside it
        gap = math.dist(w.pose("red")[0][:2], w.pose("blue")[0][:2])
        assert 0.055 < gap < 0.08
        assert _region(w, "red") == _region(w, "blue") == "L"
        before = w.pose("red")[0]
        res = robot.pick_and_place("blue", Placement("CL"))
        assert res.ok, res.reason
        assert math.dist(w.pose("red")[0][:2], before[:2]) < 0.003  # the neighbour stayed
        w.p.resetBasePositionAndOrientation(w.object_id("blue"), [before[0] + 0.052,
                                                                  before[1], 0.025],
                                            [0, 0, 0, 1])
        w.p.resetBasePositionAndOrientation(w.object_id("green"), [before[0], before[1] + 0.052,
                                                                   0.02], [0, 0, 0, 1])
        w.settle(240)
        # blue touches one side and green another: the fingers take the free two sides
        res = robot.pick_and_place("red", Placement("CR"))
        assert res.ok, res.reason


def _bar_against_red(w) -> dict[str, np.ndarray]:
    """Green lies flat at (0.5, 0.18), red against its side 3 cm off its middle."""
    for name, pos in (("green", [0.5, 0.18, 0.02]), ("red", [0.556, 0.21, 0.025])):
        w.p.resetBasePositionAndOrientation(w.object_id(name), pos, [0, 0, 0, 1])
    w.settle(240)
    return {n: w.pose(n)[0] for n in ("green", "red")}


def test_a_bar_against_a_neighbour_is_taken_off_its_centre_and_put_down_on_target(scene):
    with World(scene) as w:
        robot = Robot(w)
        before = _bar_against_red(w)
        res = robot.pick_and_place("green", Placement("CL"))
        assert res.ok, res.reason
        # the place compensates the grasp's offset: the bar's centre lands on the target
        assert math.dist(res.landed[:2], res.target[:2]) < 0.005
        assert math.dist(w.pose("red")[0][:2], before["red"][:2]) < 0.003  # untouched


def test_taken_only_at_its_centre_the_same_bar_is_refused(scene, monkeypatch):
    monkeypatch.setattr("petrictl.sim.robot._grasp_shifts", lambda _half: [0.0])
    with World(scene) as w:
        _bar_against_red(w)
        res = Robot(w).pick_and_place("green", Placement("CL"))
        assert not res.ok and "without touching a neighbour" in res.reason


def test_boxed_in_block_and_tilted_block_are_refused_with_reasons(scene):
    with World(scene) as w:
        robot = Robot(w)
        red = w.pose("red")[0]
        w.p.resetBasePositionAndOrientation(w.object_id("red"), [0.5, 0.3, 0.025],
                                            [0, 0, 0, 1])
        for name, dxy in (("blue", (0.0, 0.055)), ("green", (0.0, -0.09))):
            w.p.resetBasePositionAndOrientation(
                w.object_id(name), [0.5 + dxy[0], 0.3 + dxy[1], w.half_extents(name)[2]],
                [0, 0, 0, 1])
        w.settle(240)
        # neighbours on both y sides (5 mm and 1.5 cm away); the x sides are free
        near = {n: w.pose(n)[0] for n in ("blue", "green")}
        res = robot.pick_and_place("red", Placement("CR"))
        assert res.ok, res.reason
        for n, p in near.items():
            assert math.dist(w.pose(n)[0][:2], p[:2]) < 0.003, n  # untouched
        # a neighbour on one side of each pair of faces: no way for the fingers
        w.p.resetBasePositionAndOrientation(w.object_id("red"), [0.5, 0.3, 0.025],
                                            [0, 0, 0, 1])
        w.p.resetBasePositionAndOrientation(w.object_id("blue"), [0.5, 0.356, 0.025],
                                            [0, 0, 0, 1])
        w.p.resetBasePositionAndOrientation(w.object_id("green"), [0.556, 0.3, 0.02],
                                            [0, 0, 0, 1])
        w.settle(240)
        res = robot.pick_and_place("red", Placement("CR"))
        assert not res.ok and "without touching a neighbour" in res.reason
        assert res.steps == 0
        w.p.resetBasePositionAndOrientation(w.object_id("red"), red.tolist(),
                                            w.p.getQuaternionFromEuler([0.6, 0.0, 0.0]))
        res = robot.pick_and_place("red", Placement("CR"))
        assert not res.ok and "tilted" in res.reason and res.steps == 0


def test_a_bar_lying_on_its_side_is_picked_across_its_narrow_side(scene):
    with World(scene) as w:
        robot = Robot(w)
        robot.pick_and_place("red", Placement("CR"))
        w.p.resetBasePositionAndOrientation(w.object_id("green"), [0.5, -0.3, 0.0251],
                                            w.p.getQuaternionFromEuler([0, math.pi / 2, 0.3]))
        w.settle(480)
        vhalf, axes, tilt = robot._geometry(w, "green")
        assert vhalf == pytest.approx(0.025) and tilt < 2
        assert sorted(round(h, 3) for _a, h in axes) == [0.02, 0.08]
        res = robot.pick_and_place("green", Placement("R"))
        assert res.ok, res.reason
        assert robot._geometry(w, "green")[2] < 5  # still on its side, not dropped on an edge


def test_supports_that_are_not_at_the_target_region_are_refused(scene):
    with World(scene) as w:
        robot = Robot(w)
        assert robot.pick_and_place("red", Placement("CR")).ok
        # blue is still at L: "green to C on blue and red" would bridge nothing
        res = robot.pick_and_place("green", Placement("C", on=("blue", "red")))
        assert not res.ok and res.steps == 0
        assert "supports are elsewhere" in res.reason and "blue at L" in res.reason
        assert _region(w, "green") == "R"


class _StillClock:
    """A clock that does not step the world: the commanded joints are all that is read."""

    def tick(self) -> None:
        pass


def test_a_cartesian_motion_solved_at_every_third_frame_stays_on_its_path(scene):
    """IK is solved at every IK_EVERY-th frame; the frames between are commanded on the
    joint-space line. The hand those joints put where it should be: within 1 mm of the
    path at every frame, on the fastest of the skill's lines (a carry's 0.3 m/s)."""
    from petrictl.sim.robot import EE_LINK, IK_EVERY, min_jerk

    assert IK_EVERY > 1
    with World(scene) as w:
        robot = Robot(w)
        commanded: list[np.ndarray] = []
        robot._command = lambda q: commanded.append(np.array(q, float))  # type: ignore
        a, b = np.array([0.50, 0.30, 0.15]), np.array([0.50, -0.06, 0.15])
        n = robot._frames(0.6 + float(np.linalg.norm(b - a)) / 0.3)
        path = a + (b - a) * min_jerk(np.arange(1, n + 1) / n)[:, None]
        robot.solve(a, robot.down(0.3))  # the shadow arm starts at the path's start
        start = np.array(robot.solve(a, robot.down(0.3)).q)
        for j, q in zip(robot._movable[:7], start, strict=True):
            w.p.resetJointState(robot.body, j, float(q))
        assert robot._cartesian(_StillClock(), path, 0.3, 0.3) is None
        sp, arm = robot._shadow_p, robot._shadow
        assert len(commanded) == n
        off = []
        for q, want in zip(commanded, path, strict=True):
            for j, v in zip(range(7), q, strict=True):
                sp.resetJointState(arm, j, float(v))
            got = sp.getLinkState(arm, EE_LINK, computeForwardKinematics=True)[4]
            off.append(float(np.linalg.norm(np.array(got) - want)))
        assert max(off) < 1e-3, max(off)


def test_a_small_cube_dropped_beside_a_larger_one_is_taken_off_its_centre():
    """Hanoi's repeating known error (campaign s11, round 3 episode 5): the small cube
    slipped and came to rest 1.7 cm beside the medium one at B. At its centre the fingers
    touch medium either way; one step off its centre (the pads still across its middle)
    they are clear, and the cube is put on medium without pushing it."""
    hanoi = load_scene("nets/suite/hanoi/scene.yaml")
    with World(hanoi) as w:
        for name, pos, yaw in (("large", [0.5018, 0.2005, 0.0325], 0.0),
                               ("medium", [0.4968, -0.001, 0.026], -1.91),
                               ("small", [0.5028, -0.0425, 0.02], -1.81)):
            w.p.resetBasePositionAndOrientation(
                w.object_id(name), pos, w.p.getQuaternionFromEuler([0, 0, math.radians(yaw)]))
        w.settle(240)
        medium = w.pose("medium")[0]
        res = Robot(w).pick_and_place("small", Placement("B", on=("medium",)))
        assert res.ok, res.reason
        assert math.dist(w.pose("medium")[0][:2], medium[:2]) < 0.003  # not pushed
        assert w.top_z("medium") < w.pose("small")[0][2] < w.top_z("medium") + 0.03
        assert math.dist(w.pose("small")[0][:2], medium[:2]) < 0.012
