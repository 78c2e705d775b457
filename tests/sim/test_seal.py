"""The seal is an allow-list: a sealed world lets through the robot's own motion and
proprioception and refuses every other call, and the skills hold no raw PyBullet module to
go around it with."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from petrictl.scenario.scene import load_scene
from petrictl.sim.world import FINGER_JOINTS, TruthRead, World, WorldError

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def world():
    with World(load_scene(ROOT / "nets/blocks3/scene.yaml")) as w:
        yield w


def _truth_reads(w: World) -> dict[str, object]:
    red = w.object_id("red")
    pos = [float(v) for v in w.pose("red")[0]]
    return {
        "rayTest": lambda: w.p.rayTest([pos[0], pos[1], 1.0], [pos[0], pos[1], 0.0]),
        "rayTestBatch": lambda: w.p.rayTestBatch([[pos[0], pos[1], 1.0]],
                                                 [[pos[0], pos[1], 0.0]]),
        "getContactPoints": lambda: w.p.getContactPoints(bodyA=red),
        "getClosestPoints": lambda: w.p.getClosestPoints(red, w.object_id("green"), 0.1),
        "getAABB": lambda: w.p.getAABB(red),
        "getBasePositionAndOrientation": lambda: w.p.getBasePositionAndOrientation(red),
        "getNumBodies": lambda: w.p.getNumBodies(),
        "getBodyInfo": lambda: w.p.getBodyInfo(red),
        "getDynamicsInfo": lambda: w.p.getDynamicsInfo(red, -1),
        "resetBasePositionAndOrientation":
            lambda: w.p.resetBasePositionAndOrientation(red, pos, [0, 0, 0, 1]),
        # another body's links and joints are the simulator's, not proprioception
        "getLinkState of a block": lambda: w.p.getLinkState(red, 0),
        "getNumJoints of a block": lambda: w.p.getNumJoints(red),
    }


@pytest.mark.slow
@pytest.mark.parametrize("call", [
    "rayTest", "rayTestBatch", "getContactPoints", "getClosestPoints", "getAABB",
    "getBasePositionAndOrientation", "getNumBodies", "getBodyInfo", "getDynamicsInfo",
    "resetBasePositionAndOrientation", "getLinkState of a block", "getNumJoints of a block"])
def test_a_sealed_world_refuses_every_call_not_on_its_allow_list(world, call):
    read = _truth_reads(world)[call]
    read()  # unsealed, every call is allowed
    with world.sealed(), pytest.raises(TruthRead):
        read()


@pytest.mark.slow
def test_a_sealed_world_allows_the_arms_own_joints_stepping_and_its_camera(world):
    p, arm = world.p, world.robot
    with world.sealed():
        assert len(p.getJointState(arm, 0)) == 4
        assert len(p.getJointStates(arm, list(FINGER_JOINTS))) == 2
        assert len(p.getLinkState(arm, 11, computeForwardKinematics=True)[4]) == 3
        assert p.getNumJoints(arm) > 9
        p.setJointMotorControl2(arm, 0, p.POSITION_CONTROL, targetPosition=0.0, force=1.0)
        assert len(p.getMatrixFromQuaternion([0, 0, 0, 1])) == 9
        world.step(2)
        rgb, _depth, _seg = world.render()  # the world's own sensor reads what it must
        assert rgb.shape[2] == 3
        with world.referee():  # a judge may read the truth inside the seal
            assert world.pose("red")[0].shape == (3,)


@pytest.mark.slow
def test_the_world_client_never_calls_another_physics_client(world):
    with pytest.raises(WorldError, match="calls physics client"):
        world.p.getNumBodies(physicsClientId=world.p.cid + 1)


def _pybullet_uses(path: Path) -> list[str]:
    """The places in a module that import PyBullet or reach a raw client module."""
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.split(".")[0] == "pybullet"]
        elif isinstance(node, ast.ImportFrom):
            if (node.module or "").split(".")[0] == "pybullet":
                out.append(node.module or "")
            out += [a.name for a in node.names if a.name == "import_pybullet"]
        elif isinstance(node, ast.Attribute) and node.attr == "_pb":
            out.append(f"line {node.lineno}: ._pb")
        elif isinstance(node, ast.Name) and node.id in ("import_pybullet", "sys"):
            out.append(f"line {node.lineno}: {node.id}")
    return out


@pytest.mark.parametrize("module", ["petrictl/sim/robot.py", "petrictl/sim/motion.py",
                                    "petrictl/sim/sense.py", "petrictl/sim/belief.py",
                                    "petrictl/sim/layout.py", "petrictl/sim/standup.py",
                                    "petrictl/sim/wrist.py"])
def test_the_skills_hold_no_raw_pybullet_module(module):
    """By construction: the skills call the world only through its guarded client and
    their IK arm through a private one, so no call can go around the seal."""
    assert _pybullet_uses(ROOT / module) == []


@pytest.mark.slow
def test_a_call_fetched_before_the_seal_is_refused_when_made_inside_it(world):
    ray = world.p.rayTest  # fetched unsealed ...
    with world.sealed(), pytest.raises(TruthRead):
        ray([0.5, 0.0, 1.0], [0.5, 0.0, 0.0])  # ... made sealed


@pytest.mark.slow
def test_the_wrist_look_reads_the_arms_joints_only_and_sees_under_the_bar():
    """Turning the wrist camera to a point and taking its frame runs sealed (the arm's
    joints place the camera; no object pose is read), and its frame, perceived with that
    pose, locates a block the bar rests on."""
    import dataclasses

    from petrictl.learn.perception import observe_frame
    from petrictl.scenario.scene import Placement
    from petrictl.sim.person import FrameClock
    from petrictl.sim.robot import Robot

    with World(load_scene(ROOT / "nets/blocks3/scene.yaml")) as w:
        for name, at in (("red", Placement(at="CR")), ("blue", Placement(at="CL")),
                         ("green", Placement(at="C", on=("blue", "red")))):
            w.place_object(name, at)
        w.settle()
        robot = Robot(w)
        with w.sealed():
            camera = robot.look_at((0.5, -0.06, 0.025), FrameClock(w))
            assert camera is not None
            rgb, depth, _seg = w.render_view(camera)
            with pytest.raises(TruthRead):
                w.pose("red")
        seen = observe_frame(rgb, dataclasses.replace(w.scene, camera=camera), depth=depth)
        states = seen.states(dataclasses.replace(w.scene, camera=camera))
        assert states["red"] is not None and states["red"].at == "CR"
        assert states["red"].under == ("green",)
