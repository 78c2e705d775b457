"""The simulated person: smooth lifted moves, seeded variation, gentle stable placements."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.errors import InputError
from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim.person import FrameClock, Person, min_jerk, steps_per_frame, upright
from petrictl.sim.world import World, yaw_of

SCENE = "nets/blocks3/scene.yaml"


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


@settings(max_examples=100, deadline=None)
@given(st.floats(min_value=0.0, max_value=1.0), st.floats(min_value=0.0, max_value=1.0))
def test_min_jerk_is_a_monotone_smooth_step(a, b):
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0
    lo, hi = sorted((a, b))
    assert min_jerk(lo) <= min_jerk(hi) + 1e-12
    # the reference closed form and its zero end velocities
    assert min_jerk(a) == pytest.approx(10 * a**3 - 15 * a**4 + 6 * a**5, abs=1e-12)
    eps = 1e-6
    assert (min_jerk(eps) - min_jerk(0.0)) / eps < 1e-9
    assert (min_jerk(1.0) - min_jerk(1.0 - eps)) / eps < 1e-9


@pytest.mark.slow  # the simulator
def test_plan_is_smooth_lifted_and_ends_above_the_target(scene):
    with World(scene, seed=1) as w:
        times, pos, quats, target = Person(w).plan("red", Placement("CR"))
        start = w.pose("red")[0]
        dt = scene.time_step
        assert np.allclose(pos[0], start, atol=1e-9)
        assert np.allclose(pos[-1], target, atol=1e-9)
        assert len(times) == len(pos) == len(quats)
        vel = np.diff(pos, axis=0) / dt
        acc = np.diff(vel, axis=0) / dt
        assert np.linalg.norm(vel[0]) < 1e-3 and np.linalg.norm(vel[-1]) < 1e-3
        assert np.abs(acc).max() < 5.0  # m/s², no jumps anywhere along the path
        # it rises clear of the others before it travels
        top = max(w.top_z(n) for n in ("green", "blue"))
        assert pos[:, 2].max() > top + 0.05
        assert 1.0 < times[-1] < 3.5


@pytest.mark.slow  # the simulator
def test_seeded_variation(scene):
    def path(seed):
        with World(scene, seed=seed) as w:
            return Person(w).plan("blue", Placement("CL"))[1]

    a, b, c = path(5), path(5), path(6)
    assert np.array_equal(a, b)
    assert a.shape != c.shape or not np.allclose(a, c)


@pytest.mark.slow  # the simulator
def test_move_puts_the_block_down_at_the_target(scene):
    with World(scene) as w:
        person = Person(w)
        frames: list[int] = []
        hands: list[object] = []

        def on_frame(k):
            frames.append(k)
            hands.append(None if person.hand is None else person.hand.copy())

        steps0 = w.steps
        result = person.move("red", Placement("CR"), on_frame=on_frame)
        assert result.settled
        assert frames == list(range(result.frames))
        assert any(h is not None for h in hands) and hands[-1] is None
        assert person.hand is None
        red = w.pose("red")[0]
        assert math.dist(red[:2], scene.regions["CR"].center) < 0.01
        assert red[2] == pytest.approx(0.025, abs=1e-3)
        assert w.contacts("red") == ["table"]
        assert w.steps - steps0 == result.frames * steps_per_frame(w)  # whole frames only


@pytest.mark.slow  # the simulator
def test_the_task_stacks_stay_and_a_turned_green_rests_on_red_only(scene):
    with World(scene, seed=2) as w:
        person = Person(w)
        person.move("red", Placement("CR"))
        person.move("blue", Placement("CL"))
        person.move("green", Placement("CR", on=("red",), yaw=15.0))
        w.step(480)
        green, q = w.pose("green")
        assert w.contacts("green") == ["red"]
        assert math.degrees(yaw_of(q)) == pytest.approx(15.0, abs=1.5)
        assert "green" not in w.contacts("blue")
        result = person.move("green", Placement("C", on=("blue", "red")))
        assert result.settled
        w.step(480)  # 2 s later the bridge still stands
        green, q = w.pose("green")
        assert sorted(w.contacts("green")) == ["blue", "red"]
        assert math.dist(green[:2], scene.regions["C"].center) < 0.01
        assert abs(math.degrees(yaw_of(q))) < 2.0
        assert green[2] == pytest.approx(0.07, abs=2e-3)


@pytest.mark.slow  # the simulator
def test_frame_clock_counts_whole_frames(scene):
    with World(scene) as w:
        seen: list[int] = []
        clock = FrameClock(w, seen.append)
        before = w.steps
        clock.wait(0.5)
        assert seen == list(range(15))
        spf = round(1.0 / (scene.camera.fps * scene.time_step))  # 4 at 120 Hz, 30 fps
        assert w.steps - before == 15 * steps_per_frame(w) == 15 * spf
        assert clock.settle(1.0)


@pytest.mark.slow  # the simulator
def test_unknown_object(scene):
    with World(scene) as w, pytest.raises(InputError, match="no object 'yellow'"):
        Person(w).move("yellow", Placement("C"))


@pytest.mark.slow  # the simulator
def test_a_lying_bar_is_lifted_clear_before_it_is_turned_flat(scene):
    """A teacher's lesson of campaign s11 (blocks3, episode 40): the green bar lay on its
    side beside red (as then), and the person laid it flat at CL. Turned while it still rose from
    the table, the bar's rolling section swept red 1.1 cm and 20 degrees; lifted clear
    first and rolled onto its base by the least rotation (its Z-Y-X yaw, undefined on its
    side, said 178.5 degrees: the turn to it swung the whole bar round), it leaves red
    where it stood."""
    with World(scene, seed=3) as w:
        w.p.resetBasePositionAndOrientation(w.object_id("red"), [0.5002, -0.06, 0.025],
                                            [0, 0, -0.0009, 1])
        w.settle(240)
        # green as it rested then: on its side, a Z-Y-X yaw of 178.5 degrees (gimbal lock)
        w.p.resetBasePositionAndOrientation(w.object_id("green"), [0.4467, -0.005, 0.025],
                                            [0.001275, -0.707215, 0.001281, 0.706996])
        red = w.pose("red")
        _times, pos, quats, _target = Person(w).plan("green", Placement("CL"))
        # the turn starts only once the bar is as high as it is carried
        start_turn = next(i for i, q in enumerate(quats)
                          if abs(float(np.dot(q, quats[0]))) < 1 - 1e-6)
        assert pos[start_turn, 2] > pos[:, 2].max() - 0.005
        assert abs(quats[start_turn + 60][2]) < 0.2  # rolled, not swung round about z
        Person(w).move("green", Placement("CL"))
        assert math.dist(w.pose("red")[0][:2], red[0][:2]) < 0.002
        assert abs(math.degrees(yaw_of(w.pose("red")[1]) - yaw_of(red[1]))) < 1.0


@settings(max_examples=200, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-math.pi / 2, math.pi / 2),
       st.floats(-math.pi, math.pi))
def test_upright_stands_any_pose_up_by_the_least_rotation(roll, pitch, yaw):
    import pybullet as pb

    q = np.array(pb.getQuaternionFromEuler([roll, pitch, yaw]))
    u = upright(q)
    rot = np.array(pb.getMatrixFromQuaternion(u.tolist())).reshape(3, 3)
    assert rot[2, 2] == pytest.approx(1.0, abs=1e-6)  # its own z axis up
    tilt = math.acos(max(-1.0, min(1.0, np.array(
        pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)[2, 2])))
    turn = 2 * math.acos(min(1.0, abs(float(np.dot(u, q)))))
    assert turn == pytest.approx(tilt, abs=1e-5)  # no more turning than the tilt
