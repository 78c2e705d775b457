"""The episode record: one line of a campaign's ``episodes.jsonl``, as one typed schema.

The campaign writes it (:func:`petrictl.campaign.episode.run_episode`), the summary and
``petrictl report`` read it. :meth:`Episode.from_dict` reads a line of any campaign so far:
the keys of :data:`EPISODE_KEYS` are required (a line without one is not an episode), the
others have defaults (a directory written before fault modes or the referee existed reads
as such), and keys this schema does not know (another feature's fields) are kept in
``extra`` and written back as they were.

:meth:`Episode.outcome` is the episode's outcome (:data:`OUTCOMES`): with the referee's
judgement (``judged``: the world's ground truth at the end, :mod:`petrictl.run.referee`)
a goal is a goal only when the truth holds it, and a stop for help is right or wrong; an
episode without one (an old directory, a world that cannot tell its truth) keeps the
robot's word: its goal counts, its stop is ``needs help``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from petrictl.errors import FormatError
from petrictl.scenario.faults import failure_mode

__all__ = ["EPISODE_KEYS", "MODE_NONE", "OUTCOMES", "Episode"]

#: The keys every line of ``episodes.jsonl`` has (since the first campaigns).
EPISODE_KEYS = ("round", "episode", "seed", "faults", "verdict", "reached_goal", "helped",
                "actions", "lessons", "seconds")

#: An episode's outcome: the goal reached (and true) without a lesson or after one, a stop
#: for help the truth confirms or denies, a stop no truth judged, "goal reached" said where
#: the truth denies it, any other end (a budget, the attempts used up, a crash).
OUTCOMES = ("alone", "after teaching", "stopped rightly", "stopped wrongly", "needs help",
            "false goal", "failed")

#: The failure mode of an episode drawn without faults.
MODE_NONE = "none"

#: The keys written only when they have a value (an unfilmed episode has no ``video``).
_OPTIONAL = ("video", "mcap")


@dataclass
class Episode:
    """One finished episode (a line of ``episodes.jsonl``).

    ``faults`` are the perturbations in words, ``fault_kinds`` their kinds and
    ``fault_modes`` their failure modes (:func:`petrictl.scenario.faults.failure_mode`);
    ``judged`` is the referee's outcome (``goal``, ``wrong-goal``, ``stopped-right``,
    ``stopped-wrong``, ``gave-up``; None: not judged) and ``truth`` its reason; the paths
    (``log``, ``perturb``, ``lesson_net``, ``video``, ``mcap``) are relative to the campaign
    directory.
    """

    round: int
    episode: int
    seed: int
    faults: list[str]
    verdict: str
    reached_goal: bool
    helped: bool
    actions: int
    lessons: int
    seconds: float
    index: int | None = None
    fault_kinds: list[str] = field(default_factory=list)
    fault_modes: list[str] = field(default_factory=list)
    transitions: list[str] = field(default_factory=list)
    reason: str = ""
    budget: str | None = None
    lesson_net: str | None = None
    log: str | None = None
    perturb: str | None = None
    video: str | None = None
    mcap: str | None = None
    cpu_seconds: float = 0.0
    judged: str | None = None
    truth: str | None = None
    #: Looks taken again (for the belief or an unseen object), and after how many of them
    #: the likeliest marking reached the run's confidence.
    looks_again: int = 0
    looks_again_sure: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | None = None,
                  line: int | None = None) -> Episode:
        """The episode of a line read from ``episodes.jsonl``; FormatError naming
        ``source`` and ``line`` when a required key is missing."""
        missing = [k for k in EPISODE_KEYS if k not in data]
        if missing:
            raise FormatError(f"episode lacks {', '.join(missing)}", source=source, line=line)
        names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
        known = {k: v for k, v in data.items() if k in names}
        extra = {k: v for k, v in data.items() if k not in names}
        if "fault_modes" not in data and known.get("fault_kinds"):
            known["fault_modes"] = [failure_mode(k) for k in known["fault_kinds"]]
        return cls(**known, extra=extra)

    def to_dict(self) -> dict[str, Any]:
        """The line as ``episodes.jsonl`` holds it (``extra`` folded back in)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
               if f.name != "extra"}
        for key in _OPTIONAL:
            if out[key] is None:
                del out[key]
        return {**self.extra, **out}

    @property
    def outcome(self) -> str:
        """The episode's outcome, one of :data:`OUTCOMES` (see the module text)."""
        if self.judged == "wrong-goal":
            return "false goal"
        if self.judged == "stopped-right":
            return "stopped rightly"
        if self.judged == "stopped-wrong":
            return "stopped wrongly"
        if self.reached_goal and self.judged in (None, "goal"):
            return "after teaching" if self.helped else "alone"
        if self.judged is None and self.verdict == "needs help":
            return "needs help"
        return "failed"

    @property
    def modes(self) -> list[str]:
        """The failure modes of the episode's faults, each once, sorted (``none``: an
        episode without faults)."""
        return sorted(set(self.fault_modes)) or [MODE_NONE]
