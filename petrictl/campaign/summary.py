"""A campaign's summary: per round, per fault kind, per failure mode (``summary.json``).

Nothing in it depends on the engine, the worker count or an interruption that was resumed.
:func:`mode_table` is the table per task and failure mode that ``petrictl report`` and
``benchmarks/suite.py`` show: for each mode, the share of its episodes that reached the
goal alone, after teaching, stopped for help rightly, wrongly, and said goal falsely
(:data:`MODE_COLUMNS`); an episode with faults of two modes counts in both.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from petrictl.campaign.record import MODE_NONE, OUTCOMES, Episode
from petrictl.net import Net
from petrictl.scenario.faults import FAILURE_MODES

if TYPE_CHECKING:  # (run imports this module)
    from petrictl.campaign.run import CampaignConfig

__all__ = ["COLOURS", "MODE_COLUMNS", "format_mode_table", "mode_order", "mode_table",
           "per_round", "summarize"]

#: The outcomes of the per-mode table, in its order.
MODE_COLUMNS = ("alone", "after teaching", "stopped rightly", "stopped wrongly",
                "false goal")

#: Each outcome's colour in the pictures.
COLOURS = {"alone": "#116329", "after teaching": "#4a9eda", "stopped rightly": "#8250df",
           "stopped wrongly": "#d29922", "needs help": "#bf8700", "false goal": "#000000",
           "failed": "#cf222e"}


def _counts(episodes: Iterable[Episode]) -> dict[str, int]:
    counts = Counter(e.outcome for e in episodes)
    return {k: counts.get(k, 0) for k in OUTCOMES}


def per_round(episodes: Sequence[Episode], rounds: int,
              merges: Sequence[Mapping[str, Any]] = ()) -> list[dict[str, Any]]:
    """Per round: episodes, the count of each outcome, the share that reached the goal
    alone (``alone_rate``, None for a round without episodes) and the lessons merged."""
    out = []
    for rnd in range(1, rounds + 1):
        eps = [e for e in episodes if e.round == rnd]
        counts = _counts(eps)
        out.append({"round": rnd, "episodes": len(eps), **counts,
                    "alone_rate": round(counts["alone"] / len(eps), 4) if eps else None,
                    "merged": sum(m["status"] == "merged" for m in merges
                                  if m["round"] == rnd)})
    return out


def mode_order(modes: Iterable[str]) -> list[str]:
    """``modes`` in the order of :data:`FAILURE_MODES`, then the others sorted, ``none``
    last."""
    rank = {m: i for i, m in enumerate(FAILURE_MODES)}
    return sorted(set(modes), key=lambda m: (m == MODE_NONE, rank.get(m, len(rank)), m))


def mode_table(episodes: Sequence[Episode]) -> list[dict[str, Any]]:
    """One row per failure mode met: ``mode``, ``episodes`` and the share of each of
    :data:`MODE_COLUMNS` (and of ``other``: failed or unjudged stops)."""
    by_mode: dict[str, list[Episode]] = {}
    for e in episodes:
        for mode in e.modes:
            by_mode.setdefault(mode, []).append(e)
    rows = []
    for mode in mode_order(by_mode):
        eps = by_mode[mode]
        counts = _counts(eps)
        shares = {k: round(counts[k] / len(eps), 4) for k in MODE_COLUMNS}
        rows.append({"mode": mode, "episodes": len(eps), **shares,
                     "other": round(1 - sum(counts[k] for k in MODE_COLUMNS) / len(eps), 4)})
    return rows


def format_mode_table(tables: Mapping[str, Sequence[Mapping[str, Any]]]) -> list[str]:
    """The per-mode tables of several tasks (``{task: mode_table rows}``) as text lines."""
    head = ["task", "mode", "episodes", *MODE_COLUMNS, "other"]
    rows = [[task, r["mode"], str(r["episodes"]),
             *(f"{100 * r[k]:.0f}%" for k in (*MODE_COLUMNS, "other"))]
            for task, table in tables.items() for r in table]
    widths = [max(len(x) for x in col) for col in zip(head, *rows, strict=True)]
    return ["  ".join(c.rjust(w) if i > 1 else c.ljust(w)
                      for i, (c, w) in enumerate(zip(row, widths, strict=True))).rstrip()
            for row in (head, *rows)]


def summarize(config: CampaignConfig, episodes: Sequence[Episode],
              merges: Sequence[Mapping[str, Any]], net: Net) -> dict[str, Any]:
    """``summary.json`` without its ``run`` part, from the campaign's configuration and
    its finished episodes."""
    by_fault: dict[str, Counter] = {}
    for e in episodes:
        for kind in sorted(set(e.fault_kinds or ["none"])):
            by_fault.setdefault(kind, Counter())[e.outcome] += 1
    return {"name": Path(config.out).name, "task": config.task, "net": config.net,
            "scene": config.scene, "faults": config.faults, "seed": config.seed,
            "teach": config.teach, "episodes": config.episodes, "rounds": config.rounds,
            "finished": len(episodes), "per_round": per_round(episodes, config.rounds, merges),
            "by_fault": {k: dict(sorted(v.items())) for k, v in sorted(by_fault.items())},
            "by_mode": mode_table(episodes),
            "verdicts": dict(sorted(Counter(e.verdict for e in episodes).items())),
            "looks_again": {"total": sum(e.looks_again for e in episodes),
                            "sure": sum(e.looks_again_sure for e in episodes)},
            "merges": list(merges), "final_net": "net.yaml",
            "places": net.n_places, "transitions": net.n_transitions}
