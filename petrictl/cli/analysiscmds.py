"""Commands ``reach``, ``bound`` and ``live``: the state-space analysis of a net.

Each parses its arguments, calls one library function of :mod:`petrictl.analysis` and
renders the result. Exit codes: 0 the property holds, 1 it is violated (or the net is
unbounded where a finite graph was asked for), 3 a budget cut the answer short.
"""

from __future__ import annotations

import click

from petrictl.analysis.graphio import graph_format, write_graph
from petrictl.analysis.hier import HierLiveness, hier_liveness
from petrictl.analysis.properties import boundedness, net_liveness
from petrictl.analysis.reach import UnboundedNet, reachability
from petrictl.analysis.statespace import prefer_small_pages
from petrictl.cli.common import (
    budget_options,
    emit_json,
    end_progress,
    exit_with,
    exploration_progress,
    json_option,
    load_net,
    marking_arg,
    max_memory_option,
)
from petrictl.deadline import after_start, left
from petrictl.errors import EXIT_BUDGET, EXIT_VIOLATED, BudgetExceeded
from petrictl.io import read_hier_net
from petrictl.net import Net, format_marking

__all__ = ["bound", "live", "reach"]

_net_arg = click.argument("net_path", metavar="NET")
_from_opt = click.option("--from", "from_", metavar="M", default=None,
                         help="Start marking (p1,p2=2 or a stored name; default: initial).")


def _engine_setup() -> None:
    """Process-wide tuning for a command that runs the engine (see prefer_small_pages)."""
    prefer_small_pages()


def _explored(what: str, cut: str | None, states: int, edges: int | None = None) -> str:
    """The exit-3 message: which budget stopped ``what`` and how much it had explored."""
    e = f" and {edges:,} edges" if edges is not None else ""
    return f"{what} stopped by --{cut}: explored {states:,} markings{e}; no answer"


@click.command()
@_net_arg
@_from_opt
@click.option("-o", "--output", metavar="FILE", default=None,
              help="Write the graph: .json, .graphml, .dot, or a picture .svg/.png "
                   "(pictures up to 500 markings).")
@click.option("--symbolic", is_flag=True,
              help="Decision diagrams instead of explicit search: exact counts for nets "
                   "far too large to enumerate (needs a structural bound on every place; "
                   "no graph is written).")
@budget_options
@max_memory_option
@json_option
def reach(net_path: str, from_: str | None, output: str | None, symbolic: bool,
          max_states: int | None, timeout: float | None, max_memory: int | None,
          as_json: bool) -> None:
    """Build the reachability graph of NET and print its figures.

    Prints the number of reachable markings and edges, the most tokens in one place and in
    one marking, and the deadlocks (with a firing sequence to the first). An unbounded net
    has no finite graph: it stops with exit 1 naming the places that grow and a witness.
    A budget stops it with exit 3, saying what was explored.

    \b
    Examples:
      petrictl reach nets/blocks3/net.yaml
      petrictl reach nets/blocks3/net.yaml -o graph.svg
      petrictl reach model.pnml --json --max-states 1000000 --timeout 60
      petrictl reach Kanban-PT-00050.pnml --symbolic --timeout 120
    """
    _engine_setup()
    if symbolic:
        if output is not None:
            raise click.UsageError("--symbolic builds no graph to write (-o)")
        _reach_symbolic(net_path, from_, timeout, as_json)
        return
    if output is not None:
        graph_format(output)  # refuse an unknown format before exploring
    deadline = after_start(timeout)  # the timeout covers start-up and loading the net too
    net = load_net(net_path, deadline)
    timeout = left(deadline, timeout)
    m0 = marking_arg(net, from_)
    try:
        r = reachability(net, m0, max_states=max_states, timeout=timeout,
                         max_memory=max_memory, progress=exploration_progress(),
                         keep_edges=output is not None)  # only a drawing needs the edges
    except UnboundedNet as exc:
        end_progress()
        if as_json:
            emit_json(exc.report.to_dict())
        raise
    end_progress()
    ss = r.space
    if output is not None:
        write_graph(ss, output)
    if as_json:
        emit_json(r.to_dict())
    else:
        state = "complete" if ss.complete else f"INCOMPLETE: stopped by --{ss.cut}"
        click.echo(f"{net.name}: {ss.n_states():,} reachable markings, {ss.n_edges():,} edges "
                   f"({state}, {ss.seconds:.2f} s)")
        click.echo(f"  max tokens in one place: {r.max_tokens_in_place}; in one marking: "
                   f"{r.max_tokens_per_marking}")
        if r.deadlocks:
            first = format_marking(net, ss.marking(int(r.deadlock_states[0])), named=True)
            click.echo(f"  deadlocks: {r.deadlocks:,}; first {first}"
                       f" after {' '.join(r.deadlock_witness or []) or '(no firing)'}")
        else:
            click.echo("  deadlocks: none" + ("" if ss.complete else " found so far"))
        if output is not None:
            click.echo(f"  graph written to {output}")
    if not ss.complete:
        raise BudgetExceeded(_explored("reach", ss.cut, ss.n_states(), ss.n_edges()),
                             explored=ss.n_states())


def _reach_symbolic(net_path: str, from_: str | None, timeout: float | None,
                    as_json: bool) -> None:
    """``reach --symbolic``: the figures from the decision diagram of the reachable set."""
    from petrictl.analysis.symbolic import reach_symbolic

    deadline = after_start(timeout)
    net = load_net(net_path, deadline)
    m0 = marking_arg(net, from_)
    space = reach_symbolic(net, m0, timeout=left(deadline, timeout))
    r = space.report()
    if as_json:
        emit_json(r)
        return
    click.echo(f"{net.name}: {r['states']:,} reachable markings, {r['edges']:,} edges "
               f"(complete, decision diagrams, {r['seconds']:.2f} s)")
    click.echo(f"  max tokens in one place: {r['max_tokens_in_place']}; in one marking: "
               f"{r['max_tokens_per_marking']}")
    if r["deadlock"]:
        click.echo(f"  deadlocks: {r['deadlocks']:,}; one is {r['deadlock_marking']}"
                   f" after {' '.join(r['deadlock_witness']) or '(no firing)'}")
    else:
        click.echo("  deadlocks: none")


@click.command()
@_net_arg
@_from_opt
@budget_options
@max_memory_option
@json_option
def bound(net_path: str, from_: str | None, max_states: int | None,
          timeout: float | None, max_memory: int | None, as_json: bool) -> None:
    """Per-place bounds of NET: k-bounded, safe, or unbounded (ω) with a witness.

    Exit 0 when the net is bounded, 1 when it is unbounded (the ω places come from the
    Karp–Miller coverability graph, and the witness is a firing sequence from the initial
    marking whose tail can be repeated to add tokens), 3 when a budget cut it short.
    With --json, "witnesses" gives per place a firing sequence that reaches its bound
    (bounded net) or, for each ω place, one that pumps it, replayed in the real net.

    \b
    Examples:
      petrictl bound nets/blocks3/net.yaml
      petrictl bound model.pnml --json
    """
    _engine_setup()
    deadline = after_start(timeout)  # the timeout covers start-up and loading the net too
    net = load_net(net_path, deadline)
    timeout = left(deadline, timeout)
    m0 = marking_arg(net, from_)
    r = boundedness(net, m0, max_states=max_states, timeout=timeout,
                    max_memory=max_memory, progress=exploration_progress())
    end_progress()
    if as_json:
        emit_json({"bounded": r.bounded, "bound": r.bound, "safe": r.safe,
                   "places": r.places, "witness": r.witness, "pump_from": r.pump_from,
                   "growing": r.growing,
                   "witnesses": {p: {"witness": seq, "pump_from": r.pumps.get(p),
                                     "tokens": r.places[p]}
                                 for p, seq in r.witnesses.items()},
                   "max_tokens_per_marking": r.max_tokens_per_marking, "method": r.method,
                   "complete": r.complete, "cut": r.cut, "states": r.states,
                   "seconds": round(r.seconds, 4)})
    else:
        if r.bounded is True:
            kind = "safe (1-bounded)" if r.safe else f"{r.bound}-bounded"
            click.echo(f"{net.name}: bounded, {kind}; at most {r.max_tokens_per_marking} "
                       f"tokens in one marking ({r.states:,} markings; {r.method})")
        elif r.bounded is False:
            click.echo(f"{net.name}: UNBOUNDED: {', '.join(r.growing)} can grow without bound "
                       f"({r.method})")
            for p in r.growing:
                if p in r.witnesses:
                    seq, k = r.witnesses[p], r.pumps[p]
                    click.echo(f"  witness for {p}: from M0 fire {' '.join(seq[:k]) or '(nothing)'}"
                               f", then repeat {' '.join(seq[k:])} (each round adds tokens)")
                else:
                    click.echo(f"  witness for {p}: none found within the search budget")
        else:
            click.echo(f"{net.name}: boundedness unknown (stopped by --{r.cut} after "
                       f"{r.states:,} markings)")
        width = max((len(p) for p in net.place_ids), default=0)
        for p, b in r.places.items():
            click.echo(f"  {p:<{width}}  {'ω' if b == 'omega' else b}")
    if r.bounded is None:
        raise BudgetExceeded(_explored("bound", r.cut, r.states), explored=r.states)
    if r.bounded is False:
        exit_with(EXIT_VIOLATED)


#: What ``live`` says of a hierarchical net read from another marking (--from).
_LIVE_FLAT = "flattened: --from was given"


def _render_hier_live(net: Net, r: HierLiveness, as_json: bool) -> None:
    """The verdict of ``live`` from a hierarchy's parts (:func:`hier_liveness`)."""
    if as_json:
        emit_json({"live": False, "transitions": r.levels, "graph_levels": r.levels,
                   "kinds": {t.id: t.kind for t in net.transitions}, "uncontrollable": [],
                   "deadlocks": 1, "deadlock_marking": r.goal, "reversible": False,
                   "home_markings": 1, "home_marking_examples": [r.goal],
                   "method": "compositional", "complete": True, "cut": None,
                   "parts": r.parts, "states": r.states, "hierarchy": r.reason,
                   "seconds": round(r.seconds, 4)})
        return
    click.echo(f"{net.name}: hierarchy: {r.reason}")
    click.echo(f"{net.name}: NOT live (compositional: {r.parts} parts, {r.states:,} markings "
               f"in the parts)")
    width = max((len(t) for t in net.transition_ids), default=0)
    for t in net.transition_ids:
        click.echo(f"  {t:<{width}}  L1   never again once the goal is reached")
    goal = format_marking(net, net.goal, named=True)
    click.echo(f"  deadlocks: 1; the goal {goal}")
    click.echo("  reversible: no")
    click.echo(f"  home markings: 1 (the goal {goal})")


@click.command()
@_net_arg
@_from_opt
@budget_options
@max_memory_option
@json_option
def live(net_path: str, from_: str | None, max_states: int | None,
         timeout: float | None, max_memory: int | None, as_json: bool) -> None:
    """Liveness of NET: each transition's level L0–L4, deadlocks, reversibility, home markings.

    Murata's levels: L0 dead, L1 fires at least once, L2 fires k times for any k, L3
    fires infinitely often in some run, L4 live (can fire again from every reachable
    marking). On the finite graph of a bounded net L2 and L3 coincide (the transition lies
    on a cycle) and are shown as L3. Home markings are those reachable from every
    reachable marking; reversible means the start marking is one of them. Exit 0 when
    every transition is L4, 1 when not (with a firing sequence to a marking from which the
    transition never fires again), 3 when the answer is unknown: a budget was hit, or the
    net is unbounded, where only dead transitions (L0) are decided, by coverability.

    In a task net the world's transitions (kinds outcome and disturbance) are
    uncontrollable: they are listed apart and not judged, and an action is L4 only if
    the robot alone (actions and recoveries) can fire it again from every reachable
    marking; one that needs the world's help is L3, with the witness. --json adds
    kinds, uncontrollable and graph_levels (Murata's levels on the whole graph).
    A hierarchical NET is judged from its parts where that applies (it is sound from its
    parts, each completing properly, and its flattened net has no cycle and no world
    transition: then every transition
    is L1, the goal the one deadlock and home marking), else on its flattened net; the
    "hierarchy:" line says which and why.

    \b
    Examples:
      petrictl live nets/blocks3/net.yaml
      petrictl live model.pnml --json --timeout 60
    """
    _engine_setup()
    deadline = after_start(timeout)  # the timeout covers start-up and loading the net too
    h = read_hier_net(net_path, deadline=deadline)
    net = h.flat()
    why = _LIVE_FLAT
    if h.hierarchical and from_ is None:
        comp, why = hier_liveness(h, max_states=max_states, timeout=left(deadline, timeout))
        if comp is not None:
            _render_hier_live(net, comp, as_json)
            exit_with(EXIT_VIOLATED)
    if h.hierarchical and not as_json:
        click.echo(f"{net.name}: hierarchy: {why}")
    timeout = left(deadline, timeout)
    m0 = marking_arg(net, from_)
    r = net_liveness(net, m0, max_states=max_states, timeout=timeout,
                     max_memory=max_memory, progress=exploration_progress())
    end_progress()
    d = r.detail
    if as_json:
        out: dict = {"live": r.live, "transitions": _judged_levels(r),
                     "graph_levels": r.levels, "kinds": {t.id: t.kind for t in net.transitions},
                     "uncontrollable": [t.id for t in net.transitions if not t.choosable]}
        if d is not None:
            ss = r.space
            assert ss is not None
            dl = d.deadlocks
            out.update({
                "deadlocks": len(dl), "deadlock_witness": d.deadlock_witness,
                "deadlock_marking": net.marking_dict(ss.marking(int(dl[0]))) if len(dl)
                else None,
                "reversible": d.reversible, "home_markings": len(d.home_markings),
                "home_marking_examples": [net.marking_dict(ss.marking(int(i)))
                                          for i in d.home_markings[:5]],
                "not_live_witness": {**d.not_live_witness, **d.robot_witness},
                "fire_witness": d.fire_witness,
                "states": ss.n_states(), "edges": ss.n_edges(),
                "components": d.n_components, "terminal_components": d.n_terminal})
        else:
            out.update({"deadlocks": None, "deadlock_witness": None, "reversible": None,
                        "home_markings": None})
        if r.unbounded is not None:
            out["unbounded"] = {"growing": r.growing, "witness": r.unbounded.witness,
                                "pump_from": r.unbounded.pump_from,
                                "witness_grows": r.unbounded.places}
            out["fireable"] = r.fireable
        out.update({"method": r.method, "complete": r.complete, "cut": r.cut,
                    "seconds": round(r.seconds, 4)})
        if h.hierarchical:
            out["hierarchy"] = why
        emit_json(out)
    else:
        _render_live(net, r)
    if r.live is None:
        if r.unbounded is not None and r.complete:
            click.echo("live: unknown: the net is unbounded and no transition is dead; "
                       "levels above L0 are not decided on unbounded nets", err=True)
            exit_with(EXIT_BUDGET)
        raise BudgetExceeded(_explored("live", r.cut, r.states), explored=r.states)
    if r.live is False:
        exit_with(EXIT_VIOLATED)


def _judged_levels(r: object) -> dict[str, str]:
    """Each transition's level as the verdict reads it: the robot's for choosable ones."""
    d = r.detail
    return {**r.levels, **d.robot_levels} if d is not None else dict(r.levels)


def _render_levels(net: Net, r: object) -> None:
    """One line per transition; in a task net the world's transitions come apart, last."""
    d = r.detail
    levels = _judged_levels(r)
    width = max((len(t) for t in net.transition_ids), default=0)
    world = [t for t in net.transitions if not t.choosable]
    groups = [("", [t.id for t in net.transitions])]
    if world:
        groups = [("  choosable (judged; an action is L4 only if the robot alone can fire it "
                   "again)",
                   [t.id for t in net.transitions if t.choosable]),
                  ("  uncontrollable (the world's outcomes and disturbances, not judged)",
                   [t.id for t in world])]
    pad = "    " if world else "  "
    for title, tids in groups:
        if title:
            click.echo(title)
        for t in tids:
            kind = net.transition(t).kind
            extra = "" if kind == "action" else f"   [{kind}]"
            seq = None if d is None else d.robot_witness.get(t, d.not_live_witness.get(t))
            if seq is not None and levels[t] != "L4":
                alone = " by the robot alone" if t in d.robot_witness else ""
                extra += f"   never again{alone} after {' '.join(seq) or '(no firing)'}"
            click.echo(f"{pad}{t:<{width}}  {levels[t]}{extra}")


def _render_live(net: Net, r: object) -> None:
    """Print the liveness verdict: levels with witnesses, deadlocks, reversibility, homes."""
    d = r.detail
    verdict = {True: "live", False: "NOT live", None: "liveness unknown"}[r.live]
    click.echo(f"{net.name}: {verdict} ({r.method})")
    if r.unbounded is not None:
        click.echo(f"  the net is unbounded ({', '.join(r.growing)} can grow): only dead "
                   "transitions (L0) are decided; 'unknown' ones can fire (at least L1)"
                   if r.complete else
                   f"  the net is unbounded (at least {', '.join(r.growing)} can grow); "
                   f"coverability stopped by --{r.cut}, so no level is decided")
    _render_levels(net, r)
    if d is None:
        return
    ss = r.space
    if len(d.deadlocks):
        first = format_marking(net, ss.marking(int(d.deadlocks[0])), named=True)
        click.echo(f"  deadlocks: {len(d.deadlocks):,}; first {first} "
                   f"after {' '.join(d.deadlock_witness) or '(no firing)'}")
    else:
        click.echo("  deadlocks: none")
    click.echo(f"  reversible: {'yes' if d.reversible else 'no'}")
    if len(d.home_markings):
        ex = format_marking(net, ss.marking(int(d.home_markings[0])), named=True)
        click.echo(f"  home markings: {len(d.home_markings):,} of {ss.n_states():,} "
                   f"(e.g. {ex})")
    else:
        click.echo(f"  home markings: none ({d.n_terminal} terminal components)")
