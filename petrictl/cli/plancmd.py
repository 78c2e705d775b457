"""The ``plan`` command: the actions that lead from one marking to another."""

from __future__ import annotations

from typing import Any

import click
import numpy as np

from petrictl.analysis.tree import reachability_tree, tree_format, write_tree
from petrictl.cli.common import (
    budget_options,
    emit_json,
    json_option,
    load_net,
    marking_arg,
    max_memory_option,
)
from petrictl.deadline import after_start, left
from petrictl.errors import BudgetExceeded, InputError, NoPath
from petrictl.net import Net, format_marking, parse_marking
from petrictl.plan import PlanResult
from petrictl.plan import plan as make_plan

__all__ = ["plan"]


def _label(net: Net, m: np.ndarray) -> str:
    """``mu2  p3,p4,p5``: the stored name (if any) and the marked places."""
    name = net.marking_name(m)
    text = format_marking(net, m)
    return f"{name}  {text}" if name else text


def _write_tree(net: Net, source: np.ndarray, out: str, paths: list[list[str]]) -> None:
    """Draw the reachability tree from ``source`` with ``paths`` highlighted into ``out``."""
    write_tree(reachability_tree(net, source, highlight=paths), out)
    click.echo(f"wrote {out}", err=True)


@click.command()
@click.argument("net", type=click.Path())
@click.option("--from", "source", metavar="M", default=None,
              help="Start marking: p1,p2=2 or a stored name (default: initial).")
@click.option("--to", "target", metavar="M", default=None,
              help="Exact target marking (default: the stored goal).")
@click.option("--cover", metavar="M", default=None,
              help="Partial target: at least these tokens in these places, e.g. Pout1=4.")
@click.option("--all", "all_paths", is_flag=True,
              help="List every shortest (or cheapest) path, in transition order.")
@click.option("--by", type=click.Choice(["count", "cost"]), default="count", show_default=True,
              help="Fewest actions, or cheapest by transition cost.")
@budget_options
@max_memory_option
@click.option("--tree", "tree_out", metavar="OUT", default=None,
              help="Also draw the reachability tree from the start marking, with the plan "
                   "highlighted: .txt, .dot, .svg or .png.")
@json_option
def plan(net: str, source: str | None, target: str | None, cover: str | None,
         all_paths: bool, by: str, max_states: int | None, timeout: float | None,
         max_memory: int | None, tree_out: str | None, as_json: bool) -> None:
    """Plan the actions that take NET from one marking to a target marking.

    Searches on the fly, breadth-first (fewest actions) or by cost, firing only action
    and recovery transitions, never outcomes. This is the robot's replanning after a
    known error: plan from the observed marking to the goal.

    Exit codes: 0 a plan (possibly empty: already at the target); 1 no plan exists;
    2 bad input (a marking naming unknown places, both --to and --cover, no goal);
    3 a budget was hit.

    \b
    Examples:
      petrictl plan nets/blocks3/net.yaml --all
      petrictl plan nets/blocks3/net.yaml --from mu3
      petrictl plan nets/blocks3/net.yaml --from mu5 --to mu1
      petrictl plan nets/blocks3/net.yaml --all --tree /tmp/tree.svg
      petrictl plan tests/data/Kanban-PT-02000.pnml --cover Pout1=4 --json
    """
    if target is not None and cover is not None:
        raise InputError("give either --to or --cover, not both")
    if tree_out is not None:
        tree_format(tree_out)
    deadline = after_start(timeout)  # the timeout covers start-up and loading the net too
    n = load_net(net, deadline)
    timeout = left(deadline, timeout)
    src = marking_arg(n, source)
    tgt = None if target is None else parse_marking(n, target)
    cov = None if cover is None else parse_marking(n, cover)
    if tgt is None and cov is None and n.goal is None:
        raise InputError(f"net {n.name!r} stores no goal marking; give --to or --cover",
                         source=net)
    goal = cov if cov is not None else (tgt if tgt is not None else n.goal)
    head: dict[str, Any] = {"from": n.marking_dict(src), "to": n.marking_dict(goal),
                            "match": "cover" if cov is not None else "exact"}
    try:
        result = make_plan(n, src, tgt, cover=cov, all_paths=all_paths, by=by,
                           max_states=max_states, timeout=timeout, max_memory=max_memory)
    except (NoPath, BudgetExceeded) as exc:
        if as_json:
            key = "reason" if isinstance(exc, NoPath) else "budget"
            emit_json({**head, "paths": [], "explored": getattr(exc, "explored", None),
                       key: str(exc)})
        if tree_out is not None:
            _write_tree(n, src, tree_out, [])
        raise
    if tree_out is not None:
        _write_tree(n, src, tree_out, result.paths)
    if as_json:
        emit_json({**head, **result.to_dict()})
        return
    _print_plan(n, src, goal, head["match"], result)


def _print_plan(n: Net, src: np.ndarray, goal: np.ndarray, match: str,
                result: PlanResult) -> None:
    """The readable form: each path step by step, with the marking after each action."""
    what = "at least " if match == "cover" else ""
    click.echo(f"from {_label(n, src)}")
    click.echo(f"to   {what}{_label(n, goal) if match == 'exact' else format_marking(n, goal)}")
    if result.paths == [[]]:
        click.echo("already there: the empty plan, nothing to do")
        click.echo(f"explored {_markings(result.explored)}")
        return
    count = len(result.paths)
    kind = "cheapest" if result.by == "cost" else "shortest"
    more = "" if result.complete else " (the first ones; more exist)"
    cost = f", cost {result.cost:g}" if result.by == "cost" else ""
    if count > 1 or not result.complete:
        click.echo(f"{count} {kind} paths of {_actions(result.length)}{cost}{more}")
    width = max(len(t) for t in n.transition_ids)
    names = {t.id: (t.action.describe() if t.action else t.label) for t in n.transitions}
    name_w = min(40, max(len(names[t]) for p in result.paths for t in p))
    for k, path in enumerate(result.paths, start=1):
        title = f"path {k}: " if count > 1 else "plan: "
        click.echo(f"{title}{' '.join(path)}"
                   + (f"  ({_actions(result.length)}{cost})" if count == 1 else ""))
        click.echo(f"  {'':>3} {'':<{width}}  {'':<{name_w}}    {_label(n, src)}")
        m = src
        for step, tid in enumerate(path, start=1):
            m = n.fire(m, tid, step=step)
            click.echo(f"  {step:>2}. {tid:<{width}}  {names[tid]:<{name_w}} -> {_label(n, m)}")
    click.echo(f"explored {_markings(result.explored)} ({result.method})")


def _markings(k: int) -> str:
    """``1 marking`` / ``k markings``."""
    return f"{k} marking" if k == 1 else f"{k} markings"


def _actions(k: int) -> str:
    """``1 action`` / ``k actions``."""
    return f"{k} action" if k == 1 else f"{k} actions"
