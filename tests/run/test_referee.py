"""The referee judges a stop for help by the truth at the look the robot stopped on, not by
the world the person's correction left behind (a lesson refused after it was shown)."""

from __future__ import annotations

from conftest import blocks3
from fakeworld import FakeLearner, FakeWorld

from petrictl.run.loop import NEEDS_HELP, execute
from petrictl.run.referee import Referee
from petrictl.run.teacher import correction_script
from petrictl.scenario.perturbation import perturbations_from_data


def _slip_then_refused(sound: bool | None, limits=None):
    """blocks3, the first action's grasp slips (the block in no region: unknown), the
    simulated teacher corrects it, the learner's check says ``sound``."""
    net = blocks3()
    world = FakeWorld(net)
    referee = Referee(world)
    plan = perturbations_from_data({"perturbations": [
        {"when": "during", "action": 1, "slip": True}]})
    result = execute(net, world, perturbations=plan, on_unknown=correction_script,
                     extender=FakeLearner(world, sound=sound), listener=referee,
                     limits=limits)
    return result, referee, world


def test_a_stop_after_a_refused_lesson_is_judged_at_the_look_that_asked():
    result, referee, world = _slip_then_refused(sound=False)
    assert result.verdict == NEEDS_HELP and "refused" in result.reason
    assert world.taught  # the person showed the correction: the world is known again
    assert referee.final is not None and all(s is not None and s.at
                                             for s in referee.final.values())
    outcome, why = referee.outcome(result)
    assert outcome == "stopped-right", why


def test_a_stop_on_a_state_the_truth_knows_is_still_wrong():
    """A camera that hides a block the truth sees: the stop for help is wrong."""
    net = blocks3()

    class Blind(FakeWorld):
        def observe(self):
            seen = dict(self.states())
            seen["blue"] = None
            return seen

    world = Blind(net)
    referee = Referee(world)
    result = execute(net, world, listener=referee)
    assert result.verdict == NEEDS_HELP
    assert referee.outcome(result)[0] == "stopped-wrong"


def test_a_campaign_episode_goes_on_after_a_lesson_it_could_not_learn():
    """The person's correction put the world right; the lesson was refused. A campaign's
    run goes on from there, reaches the goal, and says it was taught (nothing learned)."""
    from petrictl.campaign.run import CampaignConfig
    from petrictl.run.loop import GOAL_REACHED

    limits = CampaignConfig.default_limits()
    assert limits.go_on_unlearned
    result, referee, _world = _slip_then_refused(sound=False, limits=limits)
    assert result.verdict == GOAL_REACHED, result.reason
    assert result.taught and not result.learned
    assert "refused" in result.errors[0]["unlearned"]
    assert referee.outcome(result)[0] == "goal"
