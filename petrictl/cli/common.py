"""Options and helpers shared by the commands: loading nets, markings, JSON output."""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from typing import Any, NoReturn

import click
import numpy as np

from petrictl.cli.progress import StatusLine
from petrictl.io import read_net
from petrictl.jsonable import json_default
from petrictl.net import Net, parse_marking

__all__ = [
    "budget_options",
    "default_max_memory",
    "emit_json",
    "end_progress",
    "exit_with",
    "exploration_progress",
    "json_option",
    "load_net",
    "marking_arg",
    "max_memory_option",
    "progress_enabled",
    "world_option",
]

def exit_with(code: int) -> NoReturn:
    """End the command with ``code`` after its verdict has been printed.

    The one way a command sets a non-zero exit code for a verdict (1 does not hold, 3 budget,
    130 interrupted); errors are raised as :class:`~petrictl.errors.PetrictlError` instead,
    and the group turns those into one line and their own code.
    """
    raise click.exceptions.Exit(code)


json_option = click.option("--json", "as_json", is_flag=True,
                           help="Print machine-readable JSON on stdout.")


def budget_options(func: Callable) -> Callable:
    """``--max-states N`` and ``--timeout S``: stop with exit 3 when hit."""
    func = click.option("--timeout", type=click.FloatRange(min=0), default=None,
                        metavar="S", help="Give up after S seconds (exit 3).")(func)
    func = click.option("--max-states", type=click.IntRange(min=1), default=None,
                        metavar="N", help="Give up after N markings (exit 3).")(func)
    return func


def world_option(func: Callable) -> Callable:
    """``--world NAME|MODULE:FACTORY``: the world a run acts in (docs/worlds.md)."""
    return click.option(
        "--world", "world", default="sim", show_default=True, metavar="WORLD",
        help="The world to act in: sim (PyBullet), the NAME of a world an installed package "
             "registers (entry-point group petrictl.worlds), or MODULE:FACTORY, called "
             "with the run's SessionConfig and returning (world, learner) "
             "(docs/worlds.md).")(func)


def confidence_option(func: Callable) -> Callable:
    """``--confidence P``: the belief a marking needs before the robot acts on it."""
    from petrictl.run.loop import DEFAULT_CONFIDENCE  # the run layer, only when used

    return click.option(
        "--confidence", type=click.FloatRange(0.0, 1.0), default=DEFAULT_CONFIDENCE,
        show_default=True, metavar="P",
        help="Act on a marking only when the robot's belief in it is at least P, and say "
             "'goal reached' only when the goal's is; below it, look again (bounded) "
             "before the camera's verdict decides (docs/belief.md). 0: the camera's verdict "
             "alone, as before the belief.")(func)


def default_max_memory() -> int | None:
    """80% of the memory the machine has available now (Linux ``MemAvailable``), in bytes;
    None where that cannot be read."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(int(line.split()[1]) * 1024 * 0.8)
    except (OSError, ValueError, IndexError):
        return None
    return None


def _parse_memory(ctx: click.Context, param: click.Parameter, value: str | None) -> int | None:
    """``--max-memory`` text (``2G``, ``512M``, bytes) to bytes; the default when None."""
    if value is None:
        return default_max_memory()
    text = value.strip().upper().removesuffix("B")
    scale = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}.get(text[-1:], 1)
    try:
        n = float(text[:-1] if scale > 1 else text) * scale
    except ValueError:
        raise click.BadParameter(f"{value!r} is not a size like 2G or 512M") from None
    if n <= 0:
        raise click.BadParameter(f"{value!r} is not a positive size")
    return int(n)


max_memory_option = click.option(
    "--max-memory", metavar="SIZE", default=None, callback=_parse_memory,
    help="Give up (exit 3) before the state space takes more than SIZE (2G, 512M); "
         "default: 80% of the machine's available memory.")


def load_net(path: str, deadline: float | None = None) -> Net:
    """Read a net file; library errors propagate to the group's handler (exit 2; exit 3
    when ``deadline``, a :func:`time.monotonic` value, passes while it is read)."""
    return read_net(path, deadline=deadline)


def marking_arg(net: Net, text: str | None, default: str = "initial") -> np.ndarray:
    """A marking from option text, or the net's stored ``default`` marking."""
    if text is None:
        return net.initial if default == "initial" else net.marking(default)
    return parse_marking(net, text)


def emit_json(data: Any) -> None:
    """Print ``data`` as indented JSON on stdout."""
    click.echo(json.dumps(data, indent=2, default=json_default))


def progress_enabled() -> bool:
    """Progress reports go to stderr only when it is a terminal."""
    return sys.stderr.isatty()


def exploration_progress() -> Callable | None:
    """A progress reporter for stderr: every second on a terminal (a status line, see
    :mod:`petrictl.cli.progress`), else a line every 10 s once the run has lasted 10 s (so
    long runs in CI logs still show life)."""
    tty = progress_enabled()
    status = StatusLine(enabled=tty)
    t0 = time.perf_counter()
    last = [t0]

    def report(p: object) -> None:
        now = time.perf_counter()
        if not tty and (now - t0 < 10 or now - last[0] < 10):
            return
        last[0] = now
        line = (f"explored {p.states:,} markings, {p.edges:,} edges, level {p.level} "
                f"({p.rate:,.0f} markings/s)")
        if tty:
            status.show(line)
        else:
            click.echo(line, err=True)

    return report


def end_progress() -> None:
    """Clear the progress line on a terminal."""
    StatusLine.clear_all()
