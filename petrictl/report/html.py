"""A run's report: one self-contained HTML page (styles, script, pictures and data inline).

:func:`run_payload` gathers what the viewer needs (the events, one step per event, the
nets and trees as inline SVG, the facts); :func:`render_page` puts it into the page with
``viewer.css`` and ``viewer.js``. The same page serves the live viewer (``live=True``: no
events inline, they come as server-sent events). Everything is sorted and drawn
reproducibly, so the same log gives the same bytes.
"""

from __future__ import annotations

import base64
import html
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from petrictl.jsonable import json_default
from petrictl.report.model import RunView, run_facts
from petrictl.report.pictures import net_svg, tree_svg
from petrictl.run.levels import levels_in, sub_task_net

__all__ = ["asset", "event_for_page", "net_picture", "render_page", "run_payload",
           "tree_picture", "video_source"]

_HERE = Path(__file__).resolve().parent
#: The MIME types of the videos a page can show.
VIDEO_TYPES = {".webm": "video/webm", ".mp4": "video/mp4", ".ogv": "video/ogg"}


def asset(name: str) -> str:
    """The text of one of the viewer's files (``viewer.js``, ``viewer.css``)."""
    return (_HERE / name).read_text(encoding="utf-8")


def event_for_page(event: Mapping[str, Any]) -> dict[str, Any]:
    """An event as the page keeps it: without ``net_data`` (the page has the net drawn)."""
    return {k: v for k, v in event.items() if k != "net_data"}


def net_picture(view: RunView, k: int) -> str:
    """The inline SVG of the run's k-th net (0: the start; then each lesson's, its old
    nodes where the start's picture has them, so stepping over a lesson moves nothing)."""
    title = view.nets[k].name if k == 0 else f"{view.nets[k].name}, lesson {k}"
    return net_svg(view.nets[k], title, base=None if k == 0 else view.nets[0])


def tree_picture(view: RunView, index: int, cache: dict[tuple, str] | None = None) -> str:
    """The inline SVG of the tree of the run's ``index``-th plan (from its marking, the
    plan highlighted); ``cache`` shares equal trees."""
    seq = next(i for i, s in enumerate(view.steps) if s["tree"] == index)
    event, step = view.events[seq], view.steps[seq]
    key = (step["net"], json.dumps(event.get("from"), sort_keys=True),
           tuple(event.get("path") or ()))
    if cache is not None and key in cache:
        return cache[key]
    svg = tree_svg(view.nets[step["net"]], event.get("from") or {}, event.get("path") or (),
                   prefix=f"tree{index}-")
    if cache is not None:
        cache[key] = svg
    return svg


def run_payload(view: RunView, *, video: str | None = None) -> dict[str, Any]:
    """Everything the viewer shows of a run, as JSON-ready data; ``video`` is the video's
    ``src`` (a relative path or a data URL), or None."""
    cache: dict[tuple, str] = {}
    plans = sum(1 for s in view.steps if s["tree"] is not None)
    trees: list[str] = []  # each different tree once (a run that repeats a plan repeats it)
    tree_of: list[int] = []  # plan k -> its tree in ``trees``
    for k in range(plans):
        svg = tree_picture(view, k, cache)
        if svg not in trees:
            trees.append(svg)
        tree_of.append(trees.index(svg))
    return {"facts": run_facts(view), "events": [event_for_page(e) for e in view.events],
            "steps": view.steps, "nets": [net_picture(view, k) for k in range(len(view.nets))],
            "trees": trees, "tree_of": tree_of, "video": video, "live": False,
            "levels": level_pictures(view)}


def level_pictures(view: RunView) -> dict[str, str]:
    """A hierarchical net's run: the inline SVG of each sub-task its log names (the part of
    the start's flattened net inside it, :func:`petrictl.run.levels.sub_task_net`), which
    the viewer opens in place of the whole net; empty for a flat net's run."""
    out = {}
    for path in levels_in(view.events):
        sub = sub_task_net(view.nets[0], path)
        if sub.n_transitions:
            out[path] = net_svg(sub, f"sub-task {path}")
    return out


def video_source(video: str | os.PathLike[str], report: str | os.PathLike[str], *,
                 embed: bool) -> str:
    """The ``src`` of a video for a page written to ``report``: a data URL (``embed``) or
    the video's path relative to the page."""
    path = Path(video)
    if embed:
        kind = VIDEO_TYPES.get(path.suffix.lower(), "video/webm")
        return f"data:{kind};base64," + base64.b64encode(path.read_bytes()).decode("ascii")
    return Path(os.path.relpath(path.resolve(), Path(report).resolve().parent)).as_posix()


def _json_for_script(data: Any) -> str:
    """JSON safe inside a ``<script>`` element (no ``</`` to close it early)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=json_default)
    return text.replace("</", "<\\/").replace("<!--", "<\\!--")


def render_page(payload: Mapping[str, Any], title: str) -> str:
    """The page: the payload inline as JSON, the viewer's style and script inline."""
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title>",
        '<link rel="icon" href="data:,">',
        f"<style>\n{asset('viewer.css')}</style>",
        "</head><body>",
        '<div id="app"><noscript>This report needs JavaScript.</noscript></div>',
        f'<script type="application/json" id="petrictl-run">{_json_for_script(payload)}'
        f"</script>",
        f"<script>\n{asset('viewer.js')}</script>",
        "</body></html>",
        "",
    ])
