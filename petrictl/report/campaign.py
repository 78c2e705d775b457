"""Pages over many runs: a campaign's learning curve and outcomes, a suite's, the demo's index.

A campaign directory (docs/formats.md, "Campaign directories") holds ``summary.json`` (an
object: the campaign's facts), ``episodes.jsonl`` (one line per episode: an
:class:`~petrictl.campaign.record.Episode`, whose required keys are :data:`EPISODE_KEYS`)
and each episode's run log (its ``log`` key, relative to the directory).
:func:`write_campaign_report` writes ``index.html`` with the learning curve (per round: the
share of episodes that reached the goal, that reached it alone, that a person helped), the
outcomes per round, the outcomes per failure mode of the episodes' faults, and one row per
episode linking to that episode's own report, written beside its log. A directory of
campaign directories (a suite: one campaign per task, as ``benchmarks/suite.py`` writes)
gets :func:`write_suite_report`'s page: the table per task and failure mode, the
goal-alone curve of every task, a link to each task's page. Static HTML and inline SVG.
"""

from __future__ import annotations

import html
import json
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from petrictl.campaign.record import EPISODE_KEYS, Episode
from petrictl.campaign.summary import MODE_COLUMNS, mode_table
from petrictl.errors import FormatError, InputError
from petrictl.fsutil import atomic_write, read_bytes_capped
from petrictl.jsonable import json_lines
from petrictl.report import ReportResult, write_run_report
from petrictl.report.html import asset

__all__ = ["EPISODE_KEYS", "curve", "index_page", "is_suite", "read_campaign",
           "write_campaign_report", "write_demo_reports", "write_suite_report"]


def _read_json(path: Path) -> Any:
    try:
        return json.loads(read_bytes_capped(path).decode("utf-8", errors="replace"))
    except FileNotFoundError:
        raise InputError("a campaign directory needs this file", source=str(path)) from None
    except json.JSONDecodeError as exc:
        raise FormatError(f"not JSON: {exc.msg}", source=str(path), line=exc.lineno) from None


def read_campaign(directory: str | os.PathLike[str]) -> tuple[dict[str, Any], list[Episode]]:
    """``(summary, episodes)`` of a campaign directory (of any version so far);
    FormatError naming the file and line of a bad episode (not an object, a key missing,
    a log that is not there)."""
    base = Path(directory)
    summary = _read_json(base / "summary.json")
    if not isinstance(summary, dict):
        raise FormatError("the summary must be a JSON object", source=str(base / "summary.json"))
    path = base / "episodes.jsonl"
    if not path.is_file():
        raise InputError("a campaign directory needs this file", source=str(path))
    episodes = []
    for n, line in json_lines(path, "an episode"):
        ep = Episode.from_dict(line, source=str(path), line=n)
        # the first campaigns kept the logs as episodes/rR-eE.jsonl and did not say so
        ep.log = ep.log or f"episodes/r{ep.round}-e{ep.episode}.jsonl"
        if not (base / ep.log).is_file():
            raise FormatError(f"episode's run log {ep.log} is not there", source=str(path),
                              line=n)
        episodes.append(ep)
    if not episodes:
        raise FormatError("no episodes", source=str(path))
    return summary, episodes


def curve(episodes: Sequence[Episode]) -> list[dict[str, Any]]:
    """Per round, in order: episodes, share reaching the goal (as the robot said), share
    reaching it alone (the truth agreeing, where judged), share helped, mean actions,
    lessons learned up to and including the round, and the count of each verdict."""
    rounds: dict[Any, list[Episode]] = {}
    for ep in episodes:
        rounds.setdefault(ep.round, []).append(ep)
    out, lessons = [], 0
    for r in sorted(rounds, key=lambda x: (str(type(x)), x)):
        eps = rounds[r]
        lessons += sum(int(e.lessons) for e in eps)
        out.append({"round": r, "episodes": len(eps),
                    "goal": sum(bool(e.reached_goal) for e in eps) / len(eps),
                    "alone": sum(e.outcome == "alone" for e in eps) / len(eps),
                    "helped": sum(bool(e.helped) for e in eps) / len(eps),
                    "actions": sum(float(e.actions) for e in eps) / len(eps),
                    "lessons": lessons,
                    "verdicts": dict(sorted(Counter(str(e.verdict) for e in eps).items()))})
    return out


#: The learning curve's size (px) and margins: left for the share axis, below for rounds.
_CURVE_W, _CURVE_H, _CURVE_LEFT, _CURVE_BOTTOM, _CURVE_TOP = 720, 340, 70, 76, 16
#: The curves of a campaign drawn, with their colours and legend names.
_CURVES = (("goal", "#116329", "goal reached"), ("alone", "#4a9eda", "goal alone"),
           ("helped", "#cf222e", "a person helped"))
#: The colours of a suite's tasks, in turn.
_TASK_COLOURS = ("#116329", "#4a9eda", "#cf222e", "#8250df", "#d29922", "#1b7c83",
                 "#6e7781", "#bf3989")


def _curve_svg(points: Sequence[Mapping[str, Any]]) -> str:
    """A campaign's learning curve as inline SVG: per round, the share of episodes that
    reached the goal, reached it alone, and that a person helped."""
    rounds = [p["round"] for p in points]
    series = [(key, colour, name, [p[key] for p in points]) for key, colour, name in _CURVES]
    return _lines_svg("learning-curve", rounds, series)


def _lines_svg(ident: str, rounds: Sequence[Any],
               series: Sequence[tuple[str, str, str, Sequence[float | None]]]) -> str:
    """Inline SVG of shares per round, large enough to read: the rounds on the x axis
    (named), the share on the y axis (named, ticks every 25%), one line per series
    ``(key, colour, legend name, share per round or None)`` and a legend."""
    w, h, left, bottom, top = _CURVE_W, _CURVE_H, _CURVE_LEFT, _CURVE_BOTTOM, _CURVE_TOP
    plot_w, plot_h = w - left - 20, h - top - bottom
    n = len(rounds)

    def x_of(i: int) -> float:
        return left + plot_w * (i / (n - 1) if n > 1 else 0.5)

    def y_of(share: float) -> float:
        return top + plot_h * (1 - share)

    parts = [f'<svg id="{ident}" class="curve" xmlns="http://www.w3.org/2000/svg" '
             f'width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-size="13">',
             f'<rect x="{left}" y="{top}" width="{plot_w}" height="{plot_h}" fill="none" '
             f'stroke="#999"/>']
    for tick in (0, 0.25, 0.5, 0.75, 1.0):
        y = y_of(tick)
        parts.append(f'<line x1="{left - 4}" y1="{y:.1f}" x2="{left + plot_w}" y2="{y:.1f}" '
                     f'stroke="#e5e5e5"/><text x="{left - 8}" y="{y + 4:.1f}" '
                     f'text-anchor="end">{tick:.0%}</text>')
    for key, colour, _, values in series:
        at = [(i, v) for i, v in enumerate(values) if v is not None]
        line = " ".join(f"{x_of(i):.1f},{y_of(v):.1f}" for i, v in at)
        parts.append(f'<polyline class="curve-{html.escape(key)}" points="{line}" '
                     f'fill="none" stroke="{colour}" stroke-width="2.5"/>')
        parts += [f'<circle cx="{x_of(i):.1f}" cy="{y_of(v):.1f}" r="4" fill="{colour}" '
                  f'data-round="{html.escape(str(rounds[i]))}" '
                  f'data-{html.escape(key)}="{v:.3f}"/>' for i, v in at]
    parts += [f'<text x="{x_of(i):.1f}" y="{top + plot_h + 18}" text-anchor="middle">'
              f'{html.escape(str(r))}</text>' for i, r in enumerate(rounds)]
    parts.append(f'<text class="axis-x" x="{left + plot_w / 2}" y="{h - 34}" '
                 f'text-anchor="middle">round</text>')
    parts.append(f'<text class="axis-y" transform="translate(18 {top + plot_h / 2}) '
                 f'rotate(-90)" text-anchor="middle">share of episodes</text>')
    step = plot_w / max(len(series), 1)
    for k, (_, colour, name, _) in enumerate(series):
        x = left + 12 + step * k
        parts.append(f'<g class="legend"><rect x="{x:.1f}" y="{h - 16}" width="14" '
                     f'height="4" fill="{colour}"/><text x="{x + 20:.1f}" y="{h - 10}">'
                     f'{html.escape(name)}</text></g>')
    parts.append("</svg>")
    return "\n".join(parts)


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], cls: str = "campaign",
           ident: str | None = None) -> str:
    """An HTML table; the cells are HTML already (escape text before)."""
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    at = f' id="{html.escape(ident)}"' if ident else ""
    return f'<table class="{cls}"{at}><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def _text(value: Any) -> str:
    """A fact's value as words: a list or object of plain values inline (``a 1, b 2``)."""
    if isinstance(value, dict):
        return ", ".join(f"{k} {_text(v)}" for k, v in value.items()) or "-"
    if isinstance(value, list):
        return ", ".join(_text(v) for v in value) or "-"
    return "-" if value is None else str(value)


def _records_table(name: str, value: Any) -> str | None:
    """A table for a fact that is a list of objects (one row each: ``per_round``,
    ``merges``) or an object of objects (one row per key: ``by_fault``); None for
    another value."""
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        rows = list(value)
    elif isinstance(value, dict) and value and all(isinstance(v, dict) for v in value.values()):
        key = name.split("_")[-1]  # by_fault: one row per fault
        rows = [{key: k, **v} for k, v in value.items()]
    else:
        return None
    cols = list(dict.fromkeys(k for r in rows for k in r))
    cells = [[html.escape(_text(r.get(c))) for c in cols] for r in rows]
    return (f"<h2>{html.escape(name.replace('_', ' '))}</h2>" +
            _table([c.replace("_", " ") for c in cols], cells, ident=f"fact-{name}"))


def index_page(title: str, facts: Mapping[str, Any], sections: Sequence[str]) -> str:
    """A static page: a title, the facts (plain ones in a two-column table, each list or
    object of records in a table of its own, after ``sections``) and the given sections."""
    plain, tables = [], []
    for k, v in sorted(facts.items()):
        table = _records_table(str(k), v)
        if table is not None:
            tables.append(table)
        else:
            plain.append((html.escape(str(k).replace("_", " ")), html.escape(_text(v))))
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title>", '<link rel="icon" href="data:,">',
        f"<style>\n{asset('viewer.css')}</style>", '</head><body><div class="page">',
        f"<h1>{html.escape(title)}</h1>", _table(("fact", "value"), plain, ident="facts"),
        *sections, *tables, "</div></body></html>", ""])


def _mode_rows(table: Sequence[Mapping[str, Any]], task: str | None = None
               ) -> list[list[str]]:
    """The cells of a per-mode table (:func:`petrictl.campaign.summary.mode_table`), each
    row led by ``task`` when given."""
    return [([html.escape(task)] if task is not None else []) +
            [html.escape(str(r["mode"])), str(r["episodes"])] +
            [f"{100 * r[k]:.0f}%" for k in (*MODE_COLUMNS, "other")] for r in table]


#: The per-mode table's headings after the mode and its episodes.
_MODE_HEAD = (*MODE_COLUMNS, "other")


def _episode_rows(base: Path, target: Path, episodes: Sequence[Episode], video: str
                  ) -> list[list[str]]:
    """One row per episode (its report written beside its log, and linked)."""
    rows = []
    for ep in episodes:
        log = base / str(ep.log)
        page = log.with_suffix(".html")
        write_run_report(log, page, video=video)
        link = os.path.relpath(page.resolve(), target.resolve().parent)
        rows.append([html.escape(str(v)) for v in (ep.round, ep.episode, ep.seed)] + [
            html.escape(", ".join(map(str, ep.faults)) or "-"),
            html.escape(", ".join(ep.modes)), html.escape(str(ep.verdict)),
            html.escape(ep.outcome), "yes" if ep.helped else "no",
            html.escape(str(ep.actions)), html.escape(str(ep.lessons)),
            f"{float(ep.seconds):.1f}",
            f'<a class="episode" href="{html.escape(Path(link).as_posix())}">report</a>'])
    return rows


def write_campaign_report(directory: str | os.PathLike[str], out: str | None = None, *,
                          video: str = "embed") -> ReportResult:
    """Write each episode's report beside its log and the campaign's page to ``out``
    (default ``DIR/index.html``)."""
    base = Path(directory)
    summary, episodes = read_campaign(base)
    target = Path(out) if out is not None else base / "index.html"
    rows = _episode_rows(base, target, episodes, video)
    points = curve(episodes)
    verdicts = sorted({v for p in points for v in p["verdicts"]})
    outcome_rows = [[html.escape(str(p["round"])), str(p["episodes"]), f"{p['goal']:.0%}",
                     f"{p['alone']:.0%}", f"{p['helped']:.0%}", f"{p['actions']:.1f}",
                     str(p["lessons"])] +
                    [str(p["verdicts"].get(v, 0)) for v in verdicts] for p in points]
    task = str(summary.get("task") or summary.get("name") or base.name)
    sections = [
        "<h2>Learning curve</h2>", _curve_svg(points),
        "<h2>Outcomes per round</h2>",
        _table(("round", "episodes", "goal reached", "goal alone", "helped", "mean actions",
                "lessons so far", *verdicts), outcome_rows),
        f"<h2>Outcomes per failure mode: {html.escape(task)}</h2>",
        _table(("mode", "episodes", *_MODE_HEAD), _mode_rows(mode_table(episodes)),
               ident="per-mode"),
        "<h2>Episodes</h2>",
        _table(("round", "episode", "seed", "faults", "modes", "verdict", "outcome",
                "helped", "actions", "lessons", "seconds", "report"), rows)]
    facts = {k: v for k, v in summary.items() if k != "by_mode"}  # a section of its own
    text = index_page(f"petrictl campaign: {summary.get('name', base.name)}", facts, sections)
    atomic_write(target, text)
    return ReportResult(str(target), len(text.encode("utf-8")), len(episodes), None)


def is_suite(directory: str | os.PathLike[str]) -> bool:
    """True for a directory of campaign directories (no ``summary.json`` of its own, one
    in a subdirectory at least)."""
    base = Path(directory)
    return not (base / "summary.json").exists() and any(
        (d / "summary.json").is_file() for d in base.iterdir() if d.is_dir())


def write_suite_report(directory: str | os.PathLike[str], out: str | None = None, *,
                       video: str = "embed") -> ReportResult:
    """Write each task's campaign page (:func:`write_campaign_report`) and the suite's
    page to ``out`` (default ``DIR/index.html``): the outcomes per task and failure mode,
    the goal-alone share per round of every task, a link to each task's page."""
    base = Path(directory)
    target = Path(out) if out is not None else base / "index.html"
    tasks, mode_cells, links, events = [], [], [], 0
    for sub in sorted(d for d in base.iterdir() if (d / "summary.json").is_file()):
        done = write_campaign_report(sub, video=video)
        events += done.events
        summary, episodes = read_campaign(sub)
        name = str(summary.get("task") or sub.name)
        tasks.append((name, curve(episodes)))
        mode_cells += _mode_rows(mode_table(episodes), name)
        href = Path(os.path.relpath(Path(done.path).resolve(), target.resolve().parent))
        links.append([html.escape(name), str(len(episodes)),
                      f'<a class="task" href="{html.escape(href.as_posix())}">report</a>'])
    rounds = sorted({p["round"] for _, pts in tasks for p in pts})
    series = [(f"task{k}", _TASK_COLOURS[k % len(_TASK_COLOURS)], name,
               [next((p["alone"] for p in pts if p["round"] == r), None) for r in rounds])
              for k, (name, pts) in enumerate(tasks)]
    sections = [
        "<h2>Goal reached alone, per round and task</h2>",
        _lines_svg("task-curves", rounds, series),
        "<h2>Outcomes per task and failure mode</h2>",
        _table(("task", "mode", "episodes", *_MODE_HEAD), mode_cells, ident="per-task-mode"),
        "<h2>Tasks</h2>", _table(("task", "episodes", "report"), links)]
    text = index_page(f"petrictl suite: {base.name}", {"tasks": len(tasks)}, sections)
    atomic_write(target, text)
    return ReportResult(str(target), len(text.encode("utf-8")), events, None)


def write_demo_reports(demo: Any, out: str | os.PathLike[str], *,
                       video: str = "embed") -> ReportResult:
    """``demo --report OUT``: each case's report beside its run log (``runs/CASE.html``)
    and an index page at ``out`` with the paper's table and a link to each case."""
    target = Path(out)
    rows = []
    for case in demo.cases:
        log = case.files.get("log")
        link = "-"
        if log:
            page = Path(log).with_suffix(".html")
            write_run_report(log, page, video=video)
            href = Path(os.path.relpath(page.resolve(), target.resolve().parent)).as_posix()
            link = f'<a class="case" href="{html.escape(href)}">report</a>'
        rows.append([html.escape(case.case.name), html.escape(case.case.title),
                     html.escape(" | ".join(" ".join(p) or "-" for p in case.plans) or "-"),
                     html.escape(case.verdict + (", taught" if case.taught else "")),
                     "yes" if case.matches_paper else "NO", link])
    ok = sum(c.matches_paper for c in demo.cases)
    facts = {"cases as in the paper": f"{ok}/{len(demo.cases)}", "directory": demo.out_dir,
             "net": demo.learned_net.get("file")}
    text = index_page("petrictl demo: the paper's cases", facts, [
        "<h2>Cases</h2>", _table(("case", "what", "plans", "outcome", "as in the paper",
                                  "report"), rows)])
    atomic_write(target, text)
    return ReportResult(str(target), len(text.encode("utf-8")), len(demo.cases), None)
