"""The symbolic engine against the explicit one, the contest's counts and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import SHARED_MCC
from hypothesis import HealthCheck, assume, given, settings

from petrictl.analysis.mcc import examine_all, open_instance
from petrictl.analysis.statespace import Unbounded, explore
from petrictl.analysis.symbolic import NoBound, reach_symbolic
from petrictl.cli.main import cli
from petrictl.io import read_net
from petrictl.net import NetBuilder
from tests.nets_strategies import nets

ROOT = Path(__file__).resolve().parents[2]
KANBAN = ROOT / "tests" / "data" / "Kanban-PT-02000.pnml"
MCC = SHARED_MCC
#: Small contest models (a few seconds at most each) with their oracle's state count.
SMALL_MCC = ["Angiogenesis-PT-01", "DrinkVendingMachine-PT-02", "Eratosthenes-PT-020",
             "NQueens-PT-05", "Philosophers-PT-000005", "ResAllocation-PT-R005C002",
             "RobotManipulation-PT-00001", "TokenRing-PT-005", "FMS-PT-00002",
             "SieveSingleMsgMbox-PT-d0m04", "QuasiCertifProtocol-PT-02"]


def kanban(n: int):
    net = read_net(KANBAN)
    m = net.initial.copy()
    m[m == 2000] = n
    return net.with_marking("initial", m)


def _walk(net, path: list[str]) -> np.ndarray:
    m = net.initial.copy()
    for t in path:
        m = net.fire(m, t)
    return m


@given(nets(annotations=False, max_places=4, max_transitions=4))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_symbolic_equals_explicit_on_random_bounded_nets(net):
    try:
        ss = explore(net, max_states=3000)
    except Unbounded:
        assume(False)
    assume(ss.complete)
    m = ss.markings.astype(np.int64)
    try:
        sym = reach_symbolic(net)
    except NoBound:  # bounded from M0 but not structurally: give the true maxima
        sym = reach_symbolic(net, bounds=m.max(axis=0))
    assert sym.n_states() == ss.n_states()
    assert sym.n_edges() == ss.n_edges()
    assert [int(v) for v in sym.place_maxima()] == m.max(axis=0).tolist()
    assert sym.max_tokens_per_marking() == int(m.sum(axis=1).max())
    assert sym.has_deadlock() == (len(ss.deadlocks()) > 0)
    assert sorted(sym.stable_places()) == np.flatnonzero(m.min(0) == m.max(0)).tolist()
    if sym.has_deadlock():
        end = _walk(net, sym.path_to(sym.deadlocks()))
        assert ss.index_of(end) in set(ss.deadlocks().tolist())


@pytest.mark.parametrize("n,states", [(1, 160), (5, 2_546_432), (10, 1_005_927_208)])
def test_kanban_counts_are_the_contests(n, states):
    sym = reach_symbolic(kanban(n))
    assert sym.n_states() == states
    assert sym.max_tokens_in_place() == n and sym.max_tokens_per_marking() == 4 * n
    assert not sym.has_deadlock()


def test_kanban_5_edges_are_the_contests():
    assert reach_symbolic(kanban(5)).n_edges() == 24_460_016


def _oracle_states(name: str) -> int:
    for line in (MCC / "oracle" / f"{name}-SS.out").read_text().splitlines():
        if line.startswith("STATE_SPACE STATES"):
            return int(line.split()[2])
    raise AssertionError(name)


@pytest.mark.skipif(not MCC.exists(), reason="the shared contest models are not here")
@pytest.mark.parametrize("name", SMALL_MCC)
def test_small_contest_models_agree_with_explicit_and_oracle(name):
    net = open_instance(MCC / "models" / f"{name}.tgz").net
    ss = explore(net)
    sym = reach_symbolic(net, timeout=60)
    assert sym.n_states() == ss.n_states() == _oracle_states(name)
    assert sym.n_edges() == ss.n_edges()
    assert sym.max_tokens_in_place() == int(ss.markings.max())


def test_portfolio_names_decision_diagrams_when_explicit_is_cut(tmp_path, monkeypatch):
    path = tmp_path / "k3.pnml"
    from petrictl.analysis import portfolio
    from petrictl.io import write_net

    write_net(kanban(3), path)
    # the exploration is cut after ten markings, as a budget would cut a larger net
    monkeypatch.setattr(portfolio, "explore",
                        lambda net, **kw: explore(net, **{**kw, "max_states": 10}))
    got = examine_all(open_instance(path), ["StateSpace", "ReachabilityDeadlock", "OneSafe"],
                      timeout=120)
    assert got["StateSpace"].lines[0] == "STATE_SPACE STATES 58400 TECHNIQUES DECISION_DIAGRAMS"
    assert got["StateSpace"].lines[1].startswith("STATE_SPACE TRANSITIONS 446400 ")
    assert got["ReachabilityDeadlock"].lines == [
        "FORMULA ReachabilityDeadlock FALSE TECHNIQUES DECISION_DIAGRAMS"]
    assert got["OneSafe"].lines[0].startswith("FORMULA OneSafe FALSE ")  # M0 holds 3


def test_the_decision_diagrams_keep_to_max_memory():
    from petrictl.errors import BudgetExceeded

    with pytest.raises(BudgetExceeded, match="max-memory"):
        reach_symbolic(kanban(3), max_memory=1024)


def test_cli_reach_symbolic_json_and_deadlock_witness():
    r = CliRunner().invoke(cli, ["reach", "nets/blocks3/net.yaml", "--symbolic", "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    assert (data["states"], data["edges"], data["deadlocks"]) == (5, 5, 1)
    net = read_net(ROOT / "nets" / "blocks3" / "net.yaml")
    end = _walk(net, data["deadlock_witness"])
    assert net.marking_dict(end) == data["deadlock_marking"]


def test_cli_reach_symbolic_refuses_a_graph_file_and_an_unbounded_net(tmp_path):
    r = CliRunner().invoke(cli, ["reach", str(KANBAN), "--symbolic", "-o", "g.svg"])
    assert r.exit_code == 2
    b = NetBuilder("grow")
    b.add_place("p", tokens=1)
    b.add_transition("t")
    b.add_arc("p", "t")
    b.add_arc("t", "p", 2)
    from petrictl.io import write_net

    write_net(b.build(), tmp_path / "grow.pnml")
    r = CliRunner().invoke(cli, ["reach", str(tmp_path / "grow.pnml"), "--symbolic"])
    assert r.exit_code == 2 and "no bound proven for p" in r.output
    assert "Traceback" not in r.output


def test_cli_reach_symbolic_timeout_exits_3(tmp_path):
    path = tmp_path / "k50.pnml"
    from petrictl.io import write_net

    write_net(kanban(50), path)
    r = CliRunner().invoke(cli, ["reach", str(path), "--symbolic", "--timeout", "2"])
    assert r.exit_code == 3, r.output


def test_portfolio_without_symbolic_leaves_a_cut_state_space_open(tmp_path, monkeypatch):
    from petrictl.analysis import portfolio
    from petrictl.io import write_net

    path = tmp_path / "k3.pnml"
    write_net(kanban(3), path)
    monkeypatch.setattr(portfolio, "USE_SYMBOLIC", False)
    got = examine_all(open_instance(path), ["StateSpace"], timeout=20, max_memory=1)
    assert "DECISION_DIAGRAMS" not in " ".join(got["StateSpace"].lines)
    assert got["StateSpace"].lines == ["STATE_SPACE CANNOT_COMPUTE"]


def test_figures_past_the_deadline_raise_budget_exceeded():
    import time

    from petrictl.errors import BudgetExceeded

    space = reach_symbolic(kanban(3))
    assert space.n_states() == 58400  # counting the set is cheap and never cut
    space.deadline = time.perf_counter()  # what the portfolio's timeout leaves: nothing
    for figure in (space.n_edges, space.place_maxima, space.stable_places):
        with pytest.raises(BudgetExceeded):
            figure()


def test_a_reduced_nets_token_figures_map_back_as_the_explicit_ones_do() -> None:
    """The decision diagrams' StateSpace token figures on a reduced net (a place standing
    for two original ones, a constant place removed) equal the explicit engine's: once they
    missed the weights and the constant tokens and said 11 where the contest says 19."""
    import time

    from petrictl.analysis.portfolio import Board, _exact, _symbolic_answers

    b = NetBuilder("weighted")
    for p, m0 in (("a", 2), ("b", 0)):
        b.add_place(p, tokens=m0)
    b.add_transition("t")
    b.add_arc("a", "t")
    b.add_arc("t", "b")
    net = b.build()
    keys = [("StateSpace", k) for k in ("MAX_TOKEN_IN_PLACE", "MAX_TOKEN_PER_MARKING")]

    def board() -> Board:
        return Board(net, list(keys), {}, time.perf_counter(), None,
                     weights=np.array([1, 3]), const_max=4, const_sum=5)

    sym, ex = board(), board()
    _symbolic_answers(sym, reach_symbolic(net))
    _exact(ex, explore(net))
    assert {k: v.value for k, v in sym.done.items()} == {k: v.value for k, v in ex.done.items()}
    assert sym.done[keys[1]].value == 2 * 3 + 5 and sym.done[keys[0]].value == 4
