"""`live` on a hierarchical net from its parts (analysis/hier.py, hier_liveness): where it
applies, the verdict equals the flattened net's; where not, it says why."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner
from hier_strategies import compositions
from hypothesis import HealthCheck, given, settings

from petrictl.analysis.hier import hier_liveness
from petrictl.analysis.properties import net_liveness
from petrictl.cli.main import cli
from petrictl.io import read_hier_net
from petrictl.io.hier import HierNet

NETS = Path(__file__).resolve().parents[2] / "nets"


def flat_verdict(h: HierNet) -> tuple:
    """(live, levels as judged, deadlocks, reversible, home markings) of the flattened net."""
    r = net_liveness(h.flat())
    d = r.detail
    levels = {**r.levels, **d.robot_levels}
    return r.live, levels, len(d.deadlocks), d.reversible, len(d.home_markings)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(compositions())
def test_compositional_liveness_equals_the_flattened_one(h: HierNet) -> None:
    comp, why = hier_liveness(h)
    if comp is None:
        assert why.startswith("flattened: ")
        return
    assert (comp.live, comp.levels, comp.deadlocks, comp.reversible, comp.home_markings) == \
        flat_verdict(h)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(compositions(mutate=False))
def test_a_cycle_or_a_failed_rule_falls_back_saying_why(h: HierNet) -> None:
    comp, why = hier_liveness(h)
    if comp is None:
        assert any(w in why for w in ("cycle", "single-entry", "no refined", "properly")), why


def test_the_twelve_block_task_is_judged_from_its_parts():
    h = read_hier_net(NETS / "hier12" / "net.yaml")
    comp, why = hier_liveness(h)
    assert comp is not None and why.startswith("compositional: "), why
    assert set(comp.levels.values()) == {"L1"} and len(comp.levels) == 11
    assert (comp.live, comp.levels, comp.deadlocks, comp.reversible, comp.home_markings) == \
        flat_verdict(h)


def test_live_says_which_way_it_judged():
    task = NETS / "hier12" / "net.yaml"
    r = CliRunner().invoke(cli, ["live", str(task), "--json"])
    data = json.loads(r.stdout)
    assert r.exit_code == 1 and data["method"] == "compositional" and not data["live"]
    assert data["hierarchy"].startswith("compositional: ")
    r = CliRunner().invoke(cli, ["live", str(task), "--from", "initial"])
    assert r.exit_code == 1 and "hierarchy: flattened: --from was given" in r.output
