"""How ``petrictl demo`` shows itself: each case's story as it finishes, a progress bar on a
terminal, and at the end the table and the files to open first.

The stories and the table go to stdout (stderr with ``--json``, so stdout stays one JSON
document); stage lines and the bar go to stderr. The bar is drawn only when stderr is a
terminal, on one line that each message clears first, so logs and pipes get plain lines.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

import click

__all__ = ["DemoView"]

BAR_WIDTH = 24


class DemoView:
    """Callbacks for :func:`petrictl.demo.run_demo` that print as the demo goes."""

    def __init__(self, total: int, *, as_json: bool, tty: bool,
                 err: TextIO | None = None):
        self.total = total
        self.done = 0
        self.as_json = as_json
        self.tty = tty
        self.err = err or sys.stderr
        self.label = "starting"
        self.t0 = time.monotonic()
        self._drawn = False

    # ----- the bar ------------------------------------------------------------------------
    def _clear(self) -> None:
        if self._drawn:
            self.err.write("\r\033[K")
            self.err.flush()
            self._drawn = False

    def _draw(self) -> None:
        if not self.tty:
            return
        filled = BAR_WIDTH * self.done // max(1, self.total)
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        seconds = int(time.monotonic() - self.t0)
        self.err.write(f"\r[{bar}] {self.done}/{self.total} cases  {seconds // 60}:"
                       f"{seconds % 60:02d}  {self.label}"[:200])
        self.err.flush()
        self._drawn = True

    def _out(self, text: str, *, err: bool) -> None:
        self._clear()
        click.echo(text, err=err)
        self._draw()

    # ----- callbacks ------------------------------------------------------------------------
    def stage(self, text: str) -> None:
        """A stage line from the demo (recording, learning, a case starting)."""
        self.label = text.removeprefix("demo: ")
        self._out(text, err=True)

    def case(self, result: Any, done: int, total: int) -> None:
        """A case has finished: its headline and its story."""
        self.done, self.total = done, total
        self.label = "next case" if done < total else "writing the report"
        verdict = result.verdict + (", as in the paper" if result.matches_paper
                                    else ", NOT as in the paper")
        lines = [f"[{done}/{total}] {result.case.name} — {result.case.title}: {verdict} "
                 f"({result.seconds:.1f} s)"]
        lines += [f"    {line}" for line in result.story]
        self._out("\n".join(lines), err=self.as_json)

    def finish(self, report: Any) -> None:
        """The table, then the files to open first."""
        self._clear()
        for line in report.table():
            click.echo(line, err=self.as_json)
        first = report.open_first()
        if first:
            click.echo("open first:", err=self.as_json)
            width = max(len(f) for f, _ in first)
            for path, why in first:
                click.echo(f"  {path.ljust(width)}  {why}", err=self.as_json)
