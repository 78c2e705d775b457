"""Fault campaigns: many episodes with random faults, a simulated teacher, rounds of learning.

The package, by job (docs/campaigns.md; the directory's format in docs/formats.md,
"Campaign directories"):

* :mod:`~petrictl.campaign.record`: the episode record, one typed schema (:class:`Episode`)
  shared with ``petrictl report``;
* :mod:`~petrictl.campaign.episode`: one episode's task, run and line (seeded from
  ``(seed, round, episode)`` alone; judged against the world's truth);
* :mod:`~petrictl.campaign.engines`: the local process pool and Ray, as context managers;
* :mod:`~petrictl.campaign.directory`: the campaign directory (append-only episode lines,
  settings, nets);
* :mod:`~petrictl.campaign.summary`: ``summary.json``, the outcomes per round, fault kind
  and failure mode;
* :mod:`~petrictl.campaign.run`: :func:`run_campaign`, the rounds and their merges
  (:func:`petrictl.learn.merge.merge_lesson`; the pictures are
  :mod:`petrictl.render.campaign`'s).
"""

from petrictl.campaign.episode import (
    episode_safe,
    episode_seed,
    episode_tasks,
    looks_again,
    run_episode,
)
from petrictl.campaign.record import EPISODE_KEYS, OUTCOMES, Episode
from petrictl.campaign.run import (
    CampaignConfig,
    CampaignResult,
    draw_pictures,
    plan_episodes,
    run_campaign,
)
from petrictl.campaign.summary import format_mode_table, mode_table, summarize
from petrictl.learn.merge import merge_lesson

#: The name the tests and older callers know :func:`episode_safe` by.
_episode_safe = episode_safe

__all__ = ["EPISODE_KEYS", "OUTCOMES", "CampaignConfig", "CampaignResult", "Episode",
           "draw_pictures", "episode_safe", "episode_seed", "episode_tasks",
           "format_mode_table", "looks_again", "merge_lesson", "mode_table", "plan_episodes",
           "run_campaign", "run_episode", "summarize"]
