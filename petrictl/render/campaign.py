"""A fault campaign's pictures: the learning curve, outcomes per fault kind and per failure
mode, lessons per round.

Drawn from the campaign's summary (plain data: ``per_round`` rows with a count per outcome
and ``merged``, ``by_fault`` counts per outcome, ``by_mode`` shares per outcome) with
matplotlib, each as PNG and SVG with
reproducible bytes (no date in the SVG).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["draw_campaign_pictures"]


def draw_campaign_pictures(out: Path, summary: Mapping[str, Any],
                           outcomes: Mapping[str, str]) -> list[str]:
    """``curve``, ``faults``, ``modes`` (when the summary has ``by_mode``) and ``lessons``
    (PNG and SVG) in ``out`` from ``summary``;
    ``outcomes`` maps each outcome drawn to its colour, in the order of the legend.
    Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rounds = [r for r in summary["per_round"] if r["episodes"]]
    xs = [r["round"] for r in rounds]
    figs = {"curve": _curve(plt, rounds, xs, outcomes),
            "faults": _by_fault(plt, summary["by_fault"], outcomes)}
    if summary.get("by_mode"):
        figs["modes"] = _by_mode(plt, summary["by_mode"], outcomes)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.bar(xs, [r["merged"] for r in rounds], color="#4a9eda")
    ax.set(xlabel="round", ylabel="lessons merged", title="lessons learned per round")
    ax.set_xticks(xs)
    figs["lessons"] = fig
    written = []
    for name, fig in figs.items():
        fig.tight_layout()
        for ext in ("png", "svg"):
            target = out / f"{name}.{ext}"
            tmp = target.with_name(f".{target.name}.tmp")
            fig.savefig(tmp, format=ext, dpi=100, metadata={"Date": None} if ext == "svg"
                        else None)
            os.replace(tmp, target)
            written.append(str(target))
        plt.close(fig)
    return written


def _curve(plt: Any, rounds: Sequence[Mapping[str, Any]], xs: Sequence[int],
           outcomes: Mapping[str, str]) -> Any:
    """The share of each outcome per round."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for k, colour in outcomes.items():
        ax.plot(xs, [r.get(k, 0) / r["episodes"] for r in rounds], marker="o", label=k,
                color=colour)
    ax.set(xlabel="round", ylabel="share of episodes", ylim=(-0.02, 1.02),
           title="learning curve")
    ax.set_xticks(xs)
    ax.legend(fontsize=8)
    return fig


def _by_fault(plt: Any, by_fault: Mapping[str, Mapping[str, int]],
              outcomes: Mapping[str, str]) -> Any:
    """The outcomes of the episodes with each fault kind, stacked."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    kinds = list(by_fault)
    bottom = np.zeros(len(kinds))
    for k, colour in outcomes.items():
        vals = np.array([by_fault[f].get(k, 0) for f in kinds], dtype=float)
        ax.bar(kinds, vals, bottom=bottom, label=k, color=colour)
        bottom += vals
    ax.set(ylabel="episodes", title="outcomes per fault kind")
    ax.legend(fontsize=8)
    return fig


def _by_mode(plt: Any, by_mode: Sequence[Mapping[str, Any]],
             outcomes: Mapping[str, str]) -> Any:
    """The share of each outcome among the episodes of each failure mode, stacked."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    modes = [str(r["mode"]) for r in by_mode]
    bottom = np.zeros(len(modes))
    for k, colour in outcomes.items():
        vals = np.array([float(r.get(k, 0.0)) for r in by_mode])
        ax.bar(modes, vals, bottom=bottom, label=k, color=colour)
        bottom += vals
    ax.set(ylabel="share of the mode's episodes", ylim=(0, 1.02),
           title="outcomes per failure mode")
    ax.legend(fontsize=8)
    return fig
