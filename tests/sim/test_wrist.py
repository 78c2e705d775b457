"""The wrist camera's pose follows from the arm's joints (forward kinematics composed with
the mount), and the hand pose for a chosen view is that composition undone."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from petrictl.errors import FormatError
from petrictl.scenario.scene import NOISE_PROFILES, Camera, parse_scene, with_noise
from petrictl.sim.wrist import (
    LOOK_DISTANCE,
    MOUNT_BACK,
    MOUNT_SIDE,
    hand_for_camera,
    look_poses,
    quat_matrix,
    wrist_camera,
)

SPEC = Camera(eye=(0.0, 0.0, 0.3), target=(0.0, 0.0, 0.0), fov=58, width=240, height=180,
              near=0.03, far=1.5)
HOME = (0.0, -0.6, 0.0, -2.4, 0.0, 1.9, 0.785)


def _fk(q):
    """The grasp frame's pose at joints ``q``: forward kinematics on the shadow arm."""
    from petrictl.sim.robot import _shadow_arm
    from petrictl.sim.world import ARM_JOINTS, EE_LINK

    client, body = _shadow_arm("franka_panda/panda.urdf", (0.0, 0.0, 0.0))
    for j, v in zip(ARM_JOINTS, q, strict=True):
        client.resetJointState(body, j, float(v))
    ls = client.getLinkState(body, EE_LINK, computeForwardKinematics=True)
    return np.array(ls[4]), np.array(ls[5])


def test_the_camera_sits_on_the_mount_and_looks_along_the_fingers():
    pos, quat = np.array([0.4, 0.1, 0.3]), (1.0, 0.0, 0.0, 0.0)  # hand pointing down
    cam = wrist_camera(SPEC, pos, quat)
    r = quat_matrix(quat)
    np.testing.assert_allclose(cam.eye, pos + r @ [MOUNT_SIDE, 0.0, -MOUNT_BACK], atol=1e-12)
    np.testing.assert_allclose(np.subtract(cam.target, cam.eye), [0, 0, -LOOK_DISTANCE],
                               atol=1e-12)
    assert cam.fov == SPEC.fov and cam.width == SPEC.width and cam.noise == SPEC.noise


@pytest.mark.slow  # forward kinematics in a PyBullet client
def test_at_home_the_wrist_camera_looks_down_at_the_table_in_front():
    cam = wrist_camera(SPEC, *_fk(HOME))
    d = np.subtract(cam.target, cam.eye)
    assert d[2] < -0.9 * LOOK_DISTANCE  # nearly straight down
    assert 0.3 < cam.eye[0] < 0.6 and abs(cam.eye[1]) < 0.1 and cam.eye[2] > 0.3


@pytest.mark.slow  # forward kinematics in a PyBullet client
def test_turning_the_base_joint_turns_the_camera_about_the_base():
    theta = 0.4
    a = wrist_camera(SPEC, *_fk(HOME))
    b = wrist_camera(SPEC, *_fk((HOME[0] + theta, *HOME[1:])))
    c, s = math.cos(theta), math.sin(theta)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(b.eye, rz @ np.array(a.eye), atol=1e-6)
    np.testing.assert_allclose(b.target, rz @ np.array(a.target), atol=1e-6)


@pytest.mark.slow  # forward kinematics in a PyBullet client
def test_the_camera_moves_with_the_wrist_joint_but_not_with_nothing():
    a = wrist_camera(SPEC, *_fk(HOME))
    assert wrist_camera(SPEC, *_fk(HOME)) == a  # the pose is a function of the joints
    b = wrist_camera(SPEC, *_fk((*HOME[:6], HOME[6] + 0.5)))
    assert np.linalg.norm(np.subtract(b.eye, a.eye)) > 0.02  # off the wrist's axis


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.1, 0.5),
       st.floats(0.3, 0.7), st.floats(-0.3, 0.3))
def test_the_hand_for_a_view_puts_the_camera_there(ex, ey, ez, tx, ty):
    eye, target = np.array([ex, ey, ez]), np.array([tx, ty, 0.02])
    pos, quat = hand_for_camera(eye, target)
    cam = wrist_camera(SPEC, pos, quat)
    np.testing.assert_allclose(cam.eye, eye, atol=1e-9)
    d = np.subtract(cam.target, cam.eye)
    np.testing.assert_allclose(d / np.linalg.norm(d), (target - eye) / np.linalg.norm(target - eye),
                               atol=1e-9)
    assert cam.up[2] >= 0.0  # the image upright


def test_the_views_are_around_the_point_from_the_robots_side_first():
    views = list(look_poses((0.5, -0.06, 0.025), (0.0, 0.0, 0.0)))
    eye, point = views[0]
    assert np.linalg.norm(eye - point) == pytest.approx(LOOK_DISTANCE)
    assert eye[0] < point[0] and eye[2] > point[2]  # between the robot and the point, above


def test_the_scene_gives_the_robot_a_wrist_camera_with_its_own_noise():
    text = """
objects: {red: {colour: red, size: [0.05, 0.05, 0.05], start: {at: L}}}
regions: {L: {center: [0.5, 0.2], radius: 0.1}}
robot: {wrist_camera: {fov: 50, width: 160, height: 120}}
"""
    scene = parse_scene(text, "s.yaml")
    assert scene.robot.wrist is not None and scene.robot.wrist.width == 160
    assert scene.robot.wrist.noise.clean
    noisy = with_noise(scene, "realistic")
    assert noisy.robot.wrist.noise == NOISE_PROFILES["wrist"]
    assert noisy.camera.noise == NOISE_PROFILES["realistic"]
    assert parse_scene(text.replace("robot: {wrist_camera: {fov: 50, width: 160, height: 120}}",
                                    ""), "s.yaml").robot.wrist is None


def test_a_bad_wrist_camera_names_the_file_and_line():
    text = """objects: {red: {colour: red, size: [0.05, 0.05, 0.05], start: {at: L}}}
regions: {L: {center: [0.5, 0.2], radius: 0.1}}
robot:
  wrist_camera: {fov: 500}
"""
    with pytest.raises(FormatError) as exc:
        parse_scene(text, "s.yaml")
    assert "s.yaml" in str(exc.value) and ":4" in str(exc.value)
    with pytest.raises(FormatError, match="eye"):
        parse_scene(text.replace("{fov: 500}", "{eye: [0, 0, 1]}"), "s.yaml")


@pytest.mark.slow  # the arm in a PyBullet world
def test_the_look_takes_another_view_when_the_arm_would_hit_an_object():
    """The move to a view is checked against where the objects are believed to be: a view
    whose joint-space move sweeps the arm into one is passed over for the next; with every
    view blocked there is no look, and the arm does not move."""
    from petrictl.scenario.scene import load_scene
    from petrictl.sim.motion import Box
    from petrictl.sim.person import FrameClock
    from petrictl.sim.robot import Robot
    from petrictl.sim.world import World

    point = (0.5, -0.06, 0.025)
    with World(load_scene("nets/blocks3/scene.yaml")) as w:
        robot = Robot(w)
        home = robot.joint_positions()
        first = robot.look_at(point, FrameClock(w))  # the first view the arm reaches
        assert first is not None
        hand, q_first = robot.hand_pose()[0], robot.joint_positions()
        robot.go_home()
        # an object believed where the hand would be for that view
        block = Box(tuple(float(v) for v in hand), (0.03, 0.03, 0.03), 0.0, "block")
        assert robot.joint_move_touches(home, q_first, [block])
        other = robot.look_at(point, FrameClock(w), obstacles=[block])
        assert other is not None
        assert np.linalg.norm(np.subtract(other.eye, first.eye)) > 0.05  # another view
        assert not robot.joint_move_touches(home, robot.joint_positions(), [block])
        robot.go_home()
        roof = Box((0.3, 0.0, 0.5), (1.0, 1.0, 0.3), 0.0, "roof")  # over everything
        before = robot.joint_positions()
        assert robot.look_at(point, FrameClock(w), obstacles=[roof]) is None
        np.testing.assert_allclose(robot.joint_positions(), before, atol=1e-6)
