"""The layered camera (petrictl.sim.world.LayeredCamera) draws the frames of the whole world.

Each composite is compared with the one-piece TinyRenderer frame of the same world, pixel by
pixel (colour, depth and body ids), at rest, with a block carried by the person, with the arm
moved, and after the arm stood still long enough for its layer to be reused.
"""

from __future__ import annotations

import numpy as np
import pytest

from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim import world as world_mod
from petrictl.sim.person import Person
from petrictl.sim.robot import Robot
from petrictl.sim.world import World

pytestmark = pytest.mark.slow  # the simulator


def _both(world: World) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """(layered frame, one-piece frame) of ``world`` as it is now."""
    layered = world.render()
    world_mod.LAYERED_RENDER = False
    try:
        whole = world.render()
    finally:
        world_mod.LAYERED_RENDER = True
    return layered, whole


def _same(world: World) -> None:
    (rgb, depth, seg), (rgb1, depth1, seg1) = _both(world)
    # the arm's layer is reused while no joint moved more than ARM_STILL (5e-4 rad): the
    # arm may then be drawn up to half a millimetre off, which can change a few pixels on
    # its outline (and its depth by as much); everything else is the same frame
    differ = (rgb != rgb1).any(axis=2) | (seg != seg1) | (np.abs(depth - depth1) > 1e-3)
    arm = (seg == world.robot) | (seg1 == world.robot)
    assert not (differ & ~arm).any()
    assert differ.sum() <= 20


@pytest.mark.parametrize("scene_file", ["nets/blocks3/scene.yaml", "nets/blocks4/scene.yaml"])
def test_layered_frames_equal_whole_frames(scene_file: str) -> None:
    scene = load_scene(scene_file)
    with World(scene, seed=3, arm_visuals=True) as world:
        _same(world)  # at rest, after reset
        name = scene.object_names[-1]
        seen = []
        person = Person(world)
        region = next(r for r in scene.regions if r != scene.object(name).start.at)
        person.move(name, Placement(at=region),
                    on_frame=lambda k: seen.append(k) if k % 20 == 0 and _same(world) is None
                    else None)
        assert seen  # frames were compared while the block was carried
        _same(world)
        robot = Robot(world)
        res = robot.pick_and_place(scene.object_names[0], Placement(at=region))
        assert res is not None
        _same(world)  # the arm moved: its layer is drawn again


def test_the_arm_layer_is_drawn_again_when_the_arm_moves() -> None:
    scene = load_scene("nets/blocks3/scene.yaml")
    with World(scene, seed=3, arm_visuals=True) as world:
        world.render()
        q = world.joint_positions()
        world.p.resetJointState(world.robot, 0, float(q[0]) + 0.3)
        (_rgb, depth, _seg), (_rgb1, depth1, _seg1) = _both(world)
        assert np.array_equal(depth, depth1)  # drawn again: exactly the one-piece frame
        world.p.resetJointState(world.robot, 0, float(q[0]))
        _same(world)


def test_each_world_draws_its_arm_afresh() -> None:
    # the layers are shared by the worlds of a process (a campaign worker's episodes), but
    # what a world's frames show must not depend on the worlds before it
    scene = load_scene("nets/blocks3/scene.yaml")
    with World(scene, seed=3, arm_visuals=True) as first:
        first.render()
        layers = world_mod.LayeredCamera.for_scene(first._pb, scene)
        drawn = layers.arm_draws
        first.render()
        assert layers.arm_draws == drawn  # the same world, the arm still: reused
    with World(scene, seed=3, arm_visuals=True) as second:
        second.render()
        assert layers.arm_draws == drawn + 1


def test_the_blocks_layer_is_reused_while_the_blocks_rest() -> None:
    # a resting block creeps by about 1e-6 m a frame: its layer is drawn again once it has
    # moved BLOCKS_STILL, at once when it is moved, and always for the robot's own looks
    scene = load_scene("nets/blocks3/scene.yaml")
    with World(scene, seed=3, arm_visuals=True) as world:
        layers = world_mod.LayeredCamera.for_scene(world._pb, scene)
        world.step(240)  # red on green still creeps ~1e-5 m a frame just after the set-up
        first = world.render()
        drawn = layers.blocks_draws
        world.step(8)
        again = world.render()
        assert layers.blocks_draws == drawn  # at rest: the last frame again
        assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
        again[0][:] = 0  # a copy: what the caller does with it changes no later frame
        assert np.array_equal(world.render()[0], first[0])
        world.fresh_frame()
        world.render()
        assert layers.blocks_draws == drawn + 1  # a look: drawn at the exact poses
        body = world.object_id("blue")
        pos, orn = world.p.getBasePositionAndOrientation(body)
        world.p.resetBasePositionAndOrientation(body, [pos[0] + 0.01, pos[1], pos[2]], orn)
        (rgb, _depth, seg), (rgb1, _depth1, seg1) = _both(world)
        assert layers.blocks_draws == drawn + 2  # moved: drawn again
        assert np.array_equal(seg, seg1) and np.array_equal(rgb, rgb1)


def test_the_arm_back_at_a_pose_drawn_before_is_not_drawn_again() -> None:
    # the arm rests at home after every skill: its home image is kept (ARM_IMAGES of them)
    scene = load_scene("nets/blocks3/scene.yaml")
    with World(scene, seed=3, arm_visuals=True) as world:
        layers = world_mod.LayeredCamera.for_scene(world._pb, scene)
        home = world.render()
        drawn = layers.arm_draws
        q0 = world.p.getJointState(world.robot, 0)[0]
        world.p.resetJointState(world.robot, 0, q0 + 0.3)
        away = world.render()
        assert layers.arm_draws == drawn + 1
        assert not np.array_equal(away[0], home[0])
        world.p.resetJointState(world.robot, 0, q0)
        back = world.render()
        assert layers.arm_draws == drawn + 1  # the kept drawing of the arm at home
        assert all(np.array_equal(a, b) for a, b in zip(home, back, strict=True))
        _same(world)  # and it is the one-piece frame


def test_a_world_without_the_arm_meshes_draws_the_same_whole_frames() -> None:
    # a headless world loads no arm meshes (its frames come from the layers); drawn in one
    # piece (here: a body the layers do not know is in it) the arm comes from the layers
    scene = load_scene("nets/blocks3/scene.yaml")
    frames = []
    for visuals in (True, None):
        with World(scene, seed=3, arm_visuals=visuals) as world:
            assert world.arm_visuals is bool(visuals)
            q = world.joint_positions()
            world.p.resetJointState(world.robot, 0, float(q[0]) + 0.4)
            vis = world.p.createVisualShape(world._pb.GEOM_BOX, halfExtents=[0.03] * 3,
                                            rgbaColor=[0.9, 0.8, 0.1, 1])
            world.p.createMultiBody(baseMass=0, baseCollisionShapeIndex=-1,
                                    baseVisualShapeIndex=vis, basePosition=[0.45, 0.1, 0.2])
            frames.append(world.render())
    (rgb, depth, seg), (rgb1, depth1, seg1) = frames
    assert (seg == seg1).all() and (rgb == rgb1).all()
    assert np.allclose(depth, depth1, atol=1e-6)
    assert (seg == 1).sum() > 500  # the arm (body 1) is in the frame


def test_a_hand_over_a_block_is_drawn_with_the_layers() -> None:
    # the occlusion fault's hand is a prop: its frames stay layered, and it hides the block
    scene = load_scene("nets/blocks3/scene.yaml")
    with World(scene, seed=3) as world:
        layers = world_mod.LayeredCamera.for_scene(world._pb, scene)
        person = Person(world)
        seen = (world.render()[2] == world.object_id("blue")).sum()
        hand = person.cover("blue")
        drawn = layers.frames
        covered = (world.render()[2] == world.object_id("blue")).sum()
        assert layers.frames == drawn + 1 and covered < seen / 10
        person.uncover(hand)
        assert (world.render()[2] == world.object_id("blue")).sum() == seen
