"""Commands ``query`` (a property in the query language) and ``mcc`` (the Model Checking
Contest's examinations, printing the contest's answer lines).

Exit codes: 0 the property holds (``mcc``: every answer given), 1 it does not hold,
2 bad input, 3 a budget cut the answer short (``mcc``: some answer is CANNOT_COMPUTE).
"""

from __future__ import annotations

from pathlib import Path

import click

from petrictl.analysis.formula import parse_query
from petrictl.analysis.mcc import EXAMINATIONS, examine, open_instance
from petrictl.analysis.query import Answer, check
from petrictl.analysis.statespace import Unbounded, prefer_small_pages
from petrictl.cli.common import (
    budget_options,
    emit_json,
    exit_with,
    json_option,
    load_net,
    marking_arg,
    max_memory_option,
)
from petrictl.deadline import after_start
from petrictl.deadline import left as seconds_left
from petrictl.errors import EXIT_VIOLATED, BudgetExceeded, InputError
from petrictl.net import marking_text
from petrictl.run.tracecheck import check_log, episode_logs, parse_trace_formula

__all__ = ["mcc", "query"]


@click.command()
@click.argument("net_path", metavar="NET", required=False)
@click.argument("formula", metavar="QUERY", required=False)
@click.option("--log", "log", metavar="RUN", default=None,
              type=click.Path(exists=True),
              help="Check the LTL formula QUERY (then the only argument) on a run log "
                   "RUN.jsonl, or on every episode of a campaign directory, with "
                   "finite-trace semantics (docs/query.md, 'Runs as traces').")
@click.option("--from", "from_", metavar="M", default=None,
              help="Start marking (p1,p2=2 or a stored name; default: initial).")
@click.option("--por", is_flag=True,
              help="Partial-order reduction (stubborn sets) for 'EF deadlock' and "
                   "'AG !deadlock': far fewer markings on nets of independent parts.")
@budget_options
@max_memory_option
@json_option
def query(net_path: str | None, formula: str | None, log: str | None, from_: str | None,
          por: bool, max_states: int | None, timeout: float | None, max_memory: int | None,
          as_json: bool) -> None:
    """Answer QUERY on NET: EF phi (some reachable marking satisfies phi), AG phi (every
    one does), AG EF phi (phi stays reachable from everywhere), or any CTL or LTL
    formula: 'A G (p1 -> F p7)', 'E [p1 U p4]', 'AG (p3 -> AF p6)'.

    phi is built from places and transitions (ids or names): cardinalities like
    'p1 + p2 >= 2' or '2*p3 < p4', a bare place (it holds a token), is-fireable(t3),
    deadlock, a stored marking's name (the marking equals it), true/false, and
    ! & | -> with parentheses (docs/query.md). The answer comes with a witness (EF holds)
    or a counterexample (AG fails): the shortest firing sequence to it. EF and AG stop
    at the first such marking; CTL and LTL explore the whole graph (LTL, when
    --max-states or --max-memory cuts it, searches the product on the fly instead,
    stopping at the first counterexample), and an LTL answer's witness or
    counterexample is a lasso: a firing sequence, then a cycle repeated (or a deadlock,
    which stays). Paths are the contest's maximal paths (docs/query.md,
    "Semantics"). With --log, QUERY is an LTL formula over a run's events, checked with
    finite-trace semantics. Exit 0 holds, 1 does not hold, 3 budget hit.

    \b
    Examples:
      petrictl query nets/blocks3/net.yaml 'AG EF goal'
      petrictl query nets/blocks3/net.yaml 'EF (p1 & p7)'
      petrictl query model.pnml 'AG (p7 <= 1)' --timeout 60
      petrictl query model.pnml 'EF deadlock' --json
      petrictl query model.pnml 'AG !deadlock' --por
      petrictl query nets/blocks3/net.yaml 'A G (p4 -> F p7)'
      petrictl query --log RUN.jsonl 'G (unknown -> F (ask | lesson))'
    """
    if log is not None:
        _query_log(log, net_path if formula is None else None, formula, as_json)
        return
    if net_path is None or formula is None:
        raise click.UsageError("give NET and QUERY (or --log RUN QUERY)")
    prefer_small_pages()
    deadline = after_start(timeout)  # the timeout covers start-up and loading too
    net = load_net(net_path, deadline)
    q = parse_query(net, formula)
    m0 = marking_arg(net, from_)
    left = seconds_left(deadline, timeout)
    try:
        a = check(net, q, m0, max_states=max_states, timeout=left, max_memory=max_memory,
                  reduce=por)
    except Unbounded as u:
        raise BudgetExceeded(f"no answer: the net is unbounded ({', '.join(u.places)} grow) "
                             f"and the search found no witness first") from None
    if as_json:
        emit_json(a.to_dict())
    else:
        verdict = "holds" if a.holds else "does not hold"
        how = ("proved by the state equation, nothing explored" if a.method == "state equation"
               else f"{a.states:,} markings explored")
        click.echo(f"{formula}: {verdict} ({how})")
        if a.witness is not None:
            _echo_witness(a)
    if not a.holds:
        exit_with(EXIT_VIOLATED)


def _query_log(log: str, text: str | None, extra: str | None, as_json: bool) -> None:
    """``query --log``: an LTL formula on one run log or on a campaign's episodes; exit 1
    when some log violates it, printing each such log."""
    if text is None or extra is not None:
        raise click.UsageError("with --log give only the formula: query --log RUN QUERY")
    f = parse_trace_formula(text)
    logs = episode_logs(log) if Path(log).is_dir() else [Path(log)]
    verdicts = [check_log(f, p) for p in logs]
    bad = [v for v in verdicts if not v.holds]
    if as_json:
        emit_json({"query": text, "logs": [v.to_dict() for v in verdicts],
                   "violated": len(bad)})
    else:
        for v in bad:
            where = "" if v.at_seq is None else f" at event {v.at_seq} ({v.at_event})"
            click.echo(f"{v.path}: does not hold{where}")
        if len(verdicts) == 1 and not bad:
            click.echo(f"{text}: holds on {log} ({verdicts[0].events} events)")
        elif len(verdicts) > 1:
            click.echo(f"{text}: {len(bad)} of {len(verdicts)} episodes violate it")
    if bad:
        exit_with(EXIT_VIOLATED)


def _echo_witness(a: Answer) -> None:
    """The witness or counterexample: a firing sequence, and for LTL the lasso's cycle
    (or the deadlock the path ends in)."""
    what = "witness" if a.holds else "counterexample"
    seq = ' '.join(a.witness or []) or '(no firing)'
    if a.cycle is None:
        click.echo(f"  {what}: {seq}")
        click.echo(f"  reaches: {marking_text(a.marking)}")
    elif not a.cycle:
        click.echo(f"  {what}: {seq}, then a deadlock (no transition is enabled; the "
                   f"marking stays forever)")
        click.echo(f"  deadlock: {marking_text(a.marking)}")
    else:
        click.echo(f"  {what}: {seq}, then the cycle {' '.join(a.cycle)} repeated forever")
        click.echo(f"  cycle from: {marking_text(a.marking)}")


@click.command()
@click.argument("instance", metavar="NET")
@click.option("--examination", "exam", required=True, metavar="NAME",
              help="StateSpace, ReachabilityDeadlock, Liveness, QuasiLiveness, OneSafe, "
                   "StableMarking, UpperBounds, ReachabilityCardinality, "
                   "ReachabilityFireability, CTLCardinality, CTLFireability, "
                   "LTLCardinality or LTLFireability.")
@click.option("--formulas", metavar="FILE.xml", default=None, type=click.Path(dir_okay=False),
              help="The contest's formula file (default: NAME.xml beside the model).")
@click.option("--timeout", type=click.FloatRange(min=0), default=None, metavar="S",
              help="Give up after S seconds: unanswered lines say CANNOT_COMPUTE (exit 3).")
@click.option("--reduce", "reduced", is_flag=True,
              help="Reduce the net structurally first (the rules the examination allows; "
                   "docs/query.md, \"Structural reductions\").")
@max_memory_option
@json_option
def mcc(instance: str, exam: str, formulas: str | None, timeout: float | None,
        reduced: bool, max_memory: int | None, as_json: bool) -> None:
    """Answer a Model Checking Contest examination on NET and print the contest's answer
    lines (STATE_SPACE STATES n ..., FORMULA id TRUE|FALSE ..., FORMULA id n ...).

    NET is a model.pnml, the instance directory holding it and its formula files, or
    the contest's .tgz of that directory. The answers come from a portfolio that shares
    --timeout: an explicit exploration, random walks, the state equation (LP and MILP)
    and a stubborn-set deadlock search; CTL and LTL formulas are simplified first
    (atoms the place bounds decide become constants), searched on the fly from the
    firing rule (an LTL counterexample ends the search; stubborn sets for LTL without
    X), then checked on the complete graph (fixpoints; a Buchi product). --reduce
    applies the structural reductions first. Each line names its TECHNIQUES. What the
    budget leaves open is printed as CANNOT_COMPUTE and the exit code is 3; otherwise 0.

    \b
    Examples:
      petrictl mcc Philosophers-PT-000005/ --examination ReachabilityDeadlock
      petrictl mcc Philosophers-PT-000005.tgz --examination UpperBounds --timeout 60
      petrictl mcc model.pnml --examination ReachabilityCardinality --formulas RC.xml
      petrictl mcc Philosophers-PT-000005.tgz --examination LTLFireability --timeout 60
    """
    if exam not in EXAMINATIONS:
        raise InputError(f"unknown examination {exam!r} (one of {', '.join(EXAMINATIONS)})")
    prefer_small_pages()
    deadline = after_start(timeout)  # the timeout covers start-up and loading too
    inst = open_instance(instance, deadline=deadline)
    data = None
    if formulas is not None:
        if not Path(formulas).is_file():
            raise InputError("no such file", source=formulas)
        data = Path(formulas).read_bytes()
    result = examine(inst, exam, formulas=data, timeout=seconds_left(deadline, timeout),
                     max_memory=max_memory, reduced=reduced)
    if as_json:
        emit_json({"instance": inst.name, "examination": exam, "lines": result.lines,
                   "complete": not result.budget_hit, "seconds": round(result.seconds, 3)})
    else:
        for line in result.lines:
            click.echo(line)
    if result.budget_hit:
        raise BudgetExceeded(f"{exam} on {inst.name}: some answers are CANNOT_COMPUTE "
                             f"(stopped by a budget)")
