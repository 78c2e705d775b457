"""How the robot senses is chosen once, as an object built with the world
(:mod:`petrictl.run.sense`), and nothing else tests the ``sense`` string."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from petrictl.run.sense import CameraSense, TruthSense, make_sense
from petrictl.scenario.scene import Placement, load_scene
from petrictl.sim.sense import TRUTH, CameraSkillSense

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("module", ["petrictl/run/simworld.py", "petrictl/sim/robot.py"])
def test_no_module_tests_the_sense_string_again(module):
    text = (ROOT / module).read_text()
    assert not re.search(r"""sense\s*[!=]=\s*["']""", text)
    assert "self.look" not in text and "self._belief" not in text  # the sense holds them


def test_an_unknown_sense_is_refused_before_a_simulator_starts():
    from petrictl.run.simworld import SimWorld

    with pytest.raises(ValueError, match="sense must be"):
        SimWorld(load_scene(ROOT / "nets/blocks3/scene.yaml"), sense="sonar")
    with pytest.raises(ValueError, match="sense must be"):
        make_sense("sonar", None, None)  # type: ignore[arg-type]


@pytest.mark.slow
def test_the_sense_is_built_once_with_the_world_and_gives_the_skill_its_view():
    from petrictl.run.simworld import SimWorld

    scene = load_scene(ROOT / "nets/blocks3/scene.yaml")
    with SimWorld(scene, sense="truth") as sim:
        assert isinstance(sim.sensing, TruthSense)
        assert sim.sensing.skill() is TRUTH
        assert sim.observe()["red"].at == "R"
        assert sim.seen_poses()["red"] is not None
    with SimWorld(scene, sense="camera") as sim:
        assert isinstance(sim.sensing, CameraSense)
        states = sim.observe()
        assert states["red"].at == "R"
        belief = sim.sensing.belief
        assert belief is not None and belief.located("red")
        skill = sim.sensing.skill()  # the skill takes the last look, once
        assert isinstance(skill, CameraSkillSense) and skill.belief is belief
        assert sim.sensing.belief is None
        with skill.acting(sim.world):
            assert sim.world.is_sealed
        # the skill runs sealed whoever calls it: the sense seals it
        res = sim.robot.pick_and_place("blue", Placement("CL"), sense=skill)
        assert res.ok, res.reason
