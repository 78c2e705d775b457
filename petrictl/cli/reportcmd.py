"""``petrictl report``: a run log or a campaign directory as one self-contained HTML page."""

from __future__ import annotations

from pathlib import Path

import click

from petrictl.cli.common import emit_json, json_option
from petrictl.report import write_run_report
from petrictl.report.campaign import is_suite, write_campaign_report, write_suite_report

__all__ = ["report"]


@click.command()
@click.argument("source", type=click.Path(exists=True))
@click.option("-o", "--out", "out", default=None, type=click.Path(dir_okay=False),
              help="The page to write (default: RUN.html beside the log; for a campaign, "
                   "DIR/index.html).")
@click.option("--net", "net_file", default=None, type=click.Path(dir_okay=False),
              help="The run's net, for a log written before logs carried it.")
@click.option("--video", "video", type=click.Choice(["embed", "link", "none"]),
              default="embed", show_default=True,
              help="The run's video (its --record file, re-encoded as WebM): inside the "
                   "page, beside it as OUT.webm, or left out.")
@click.option("--video-file", default=None, type=click.Path(dir_okay=False),
              help="The video, when the log's --record path does not find it.")
@json_option
def report(source: str, out: str | None, net_file: str | None, video: str,
           video_file: str | None, as_json: bool) -> None:
    """Write an HTML viewer of the run log SOURCE, or of the campaign directory SOURCE.

    A run's page shows the net with the marking of the selected event (tokens, the fired
    transition, the lesson's subnet), a timeline to click or step with the arrow keys,
    the plan and the reachability tree at each replanning, each lesson's recovery check,
    the run's facts and its video kept in step with the timeline. A campaign's page
    (docs/formats.md, "Campaign directories") shows the learning curve, the outcomes per
    round and per failure mode and a link to each episode's page, written beside its run
    log; a directory of campaigns (one per task, as benchmarks/suite.py writes) gets the
    outcomes per task and mode, each task's goal-alone curve and its page. The pages are
    self-contained (no network) and the same input gives the same bytes. Exit 2 for a
    file that is not a whole run log (truncated, or another file).

    A log from 'petrictl run --log RUN.jsonl' or RUN.mcap (add --record VIDEO for the
    video).

    \b
    Examples:
      petrictl report /tmp/run.jsonl -o /tmp/run.html
      petrictl report /tmp/demo/runs/vi-b-teach.jsonl --video link
      petrictl report /tmp/campaign
    """
    if Path(source).is_dir() and is_suite(source):
        done = write_suite_report(source, out, video=video)
    elif Path(source).is_dir():
        done = write_campaign_report(source, out, video=video)
    else:
        target = out or str(Path(source).with_suffix(".html"))
        done = write_run_report(source, target, net_file=net_file, video=video,
                                video_file=video_file)
    click.echo(f"wrote {done.path} ({done.size / 1024:.0f} KiB, {done.events} events)",
               err=True)
    if as_json:
        emit_json({"path": done.path, "bytes": done.size, "events": done.events,
                   "video": done.video})
