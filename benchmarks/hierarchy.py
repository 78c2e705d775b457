"""Checking and planning a composed task from its parts against its flat net (issue 28).

**The twelve-block task** (``nets/hier12``): the flat net learned from one demonstration of
the whole task (``nets/hier12/flat.yaml``, ``learn`` without ``--subtask``) against the
composed one (``nets/hier12/net.yaml``: three sub-tasks learned on their own, recognised
in the same demonstration): their sizes, the check (``task_soundness`` of the flat net
against ``hier_soundness`` of the hierarchy, a fresh cache each time) and the plan from the
initial marking (the flat planner against the plan by level, :mod:`petrictl.run.levels`:
the top net's plan and each sub-task's when it is entered, summed).

**A generated family**: sub-task i moves two blocks a_i, b_i from the side to the centre (in
either order) and then stacks a_i on b_i: five reachable markings. k sub-tasks (k = 2, 4,
8) are composed with :func:`petrictl.io.compose.compose`

- in **parallel** (disjoint blocks): the flattened net's reachable markings are the
  product of the parts' (5^k), while the compositional check explores each part once
  (5 markings each, plus the top net's components): the factor grows exponentially in k;
- in **sequence** (one pair of blocks passed from sub-task to sub-task: each moves them
  on to the next region): the flattened net grows linearly in k, as does the sum of the
  parts, so the factor stays near 1 (the check of many tiny parts costs overhead).

The family's sub-tasks are alike but for their blocks, so the composed check explores
each structure once (the part cache's key is the structure); the column ``each part s``
checks every part anyway (a cache that never hits), which is what sub-tasks that differ
would cost. Each check runs ``--repeat`` times (a fresh cache each time) and the fastest
wall time counts. Prints one line per (mode, k) and the factor's growth from k to 2k.

Run: ``python benchmarks/hierarchy.py --results benchmarks/results/hierarchy.txt``
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import tempfile
import time
from pathlib import Path

import _results  # benchmarks/_results.py, beside this script

from petrictl.analysis.hier import hier_soundness
from petrictl.analysis.soundness import task_soundness
from petrictl.io import read_hier_net, read_net
from petrictl.io.compose import Part, compose
from petrictl.io.hier import HierNet, write_hier
from petrictl.net import Net
from petrictl.plan import plan
from petrictl.run.levels import LevelPlanner
from petrictl.run.loop import default_planner

H12 = Path(__file__).resolve().parents[1] / "nets" / "hier12"


class _Forgetful(dict):
    """A part cache that never hits: every part is checked, alike or not."""

    def __contains__(self, key: object) -> bool:
        return False


def _state(obj: str, at: str, on: list[str] | None = None,
           under: list[str] | None = None) -> dict:
    return {"object": obj, "at": at, "on": on or [], "under": under or []}


def stack_task(i: int, a: str, b: str, src: str, dst: str) -> dict:
    """Sub-task i: a and b from ``src`` to ``dst`` (either order), then a onto b."""
    places = {
        f"{a}_{src}": {"state": _state(a, src)}, f"{b}_{src}": {"state": _state(b, src)},
        f"{a}_{dst}": {"state": _state(a, dst)}, f"{b}_{dst}": {"state": _state(b, dst)},
        f"{a}_on": {"state": _state(a, dst, on=[b])},
        f"{b}_under": {"state": _state(b, dst, under=[a])}}
    transitions = {
        "move_a": {"in": [f"{a}_{src}"], "out": [f"{a}_{dst}"]},
        "move_b": {"in": [f"{b}_{src}"], "out": [f"{b}_{dst}"]},
        "stack": {"in": [f"{a}_{dst}", f"{b}_{dst}"], "out": [f"{a}_on", f"{b}_under"]}}
    return {"petrictl": 1, "name": f"stack{i}", "places": places, "transitions": transitions,
            "markings": {"initial": [f"{a}_{src}", f"{b}_{src}"],
                         "goal": [f"{a}_on", f"{b}_under"]}}


def pass_task(i: int) -> dict:
    """Sub-task i of the sequence: unstack a from b in region Ri, move both to R(i+1),
    either order, and stack again."""
    here, there = f"R{i}", f"R{i + 1}"
    places = {
        "a_on": {"state": _state("a", here, on=["b"])},
        "b_under": {"state": _state("b", here, under=["a"])},
        "a_off": {"state": _state("a", here + "x")}, "b_free": {"state": _state("b", here)},
        "a_there": {"state": _state("a", there + "x")}, "b_there": {"state": _state("b", there)},
        "a_on2": {"state": _state("a", there, on=["b"])},
        "b_under2": {"state": _state("b", there, under=["a"])}}
    transitions = {
        "unstack": {"in": ["a_on", "b_under"], "out": ["a_off", "b_free"]},
        "move_a": {"in": ["a_off"], "out": ["a_there"]},
        "move_b": {"in": ["b_free"], "out": ["b_there"]},
        "stack": {"in": ["a_there", "b_there"], "out": ["a_on2", "b_under2"]}}
    return {"petrictl": 1, "name": f"pass{i}", "places": places, "transitions": transitions,
            "markings": {"initial": ["a_on", "b_under"], "goal": ["a_on2", "b_under2"]}}


def family(mode: str, k: int, where: Path) -> Path:
    """Write k sub-task files and their composition; the composed file's path."""
    parts = []
    for i in range(k):
        data = (stack_task(i, f"a{i}", f"b{i}", "L", "C") if mode == "parallel"
                else pass_task(i))
        path = where / f"{mode}{k}-{i}.yaml"
        path.write_text(json.dumps(data))
        parts.append(Part(read_hier_net(path), str(path)))
    h = compose(mode, parts, name=f"{mode}{k}", out_dir=where)
    out = where / f"{mode}{k}.yaml"
    write_hier(h, out)
    return out


def best(fn, repeat: int) -> tuple[float, object]:
    """The fastest wall time of ``repeat`` calls and the last result."""
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def plan_by_level(h: HierNet, flat: Net, lp: LevelPlanner | None = None) -> int:
    """Plan the whole run of ``h`` by level as the loop does (the top net's plan, then each
    sub-task's plan when it is entered, a marking at a time); the actions planned. A new
    planner (``lp`` None) builds each level's net first, as a run's first plan does."""
    lp = LevelPlanner(h, default_planner, flat) if lp is None else lp
    m, path, actions = flat.initial, list(lp.plan(flat, flat.initial, flat.goal).path), 0
    while path:
        step = path.pop(0)
        if step in lp.placeholders:
            path[:0] = lp.expand(flat, m, step).path
            continue
        m, actions = flat.fire(m, step), actions + 1
    return actions


def hier12(repeat: int) -> None:
    """The twelve-block task, flat (learned from one demonstration) against composed."""
    flat = read_net(H12 / "flat.yaml")
    h = read_hier_net(H12 / "net.yaml")
    parts = [h.net, *(sub.net for _, sub in h.parts())]
    flattened = h.flat()
    print("hier12: the flat net learned from one demonstration against the composed one")
    print(f"  flat net:     {flat.n_places} places, {flat.n_transitions} transitions")
    print(f"  composed net: {len(parts)} nets ({h.net.n_places} places and "
          f"{h.net.n_transitions} transitions at the top; "
          f"{sum(n.n_places for n in parts)} places and "
          f"{sum(n.n_transitions for n in parts)} transitions in all); flattened "
          f"{flattened.n_places} places, {flattened.n_transitions} transitions")
    t_flat, fr = best(lambda: task_soundness(flat), repeat)
    t_comp, cr = best(lambda: hier_soundness(h, cache={}), repeat)
    assert fr.sound and cr.sound and cr.details["compositional"]
    print(f"  check: flat {t_flat:.4f} s ({fr.states} markings), composed {t_comp:.4f} s "
          f"({cr.states} markings in {len(cr.details['parts'])} parts checked): "
          f"{t_flat / t_comp:.2f}x")
    t_pf, pf = best(lambda: plan(flat, flat.initial, cover=flat.goal), repeat)
    t_pl, n = best(lambda: plan_by_level(h, flattened), repeat)
    warm = LevelPlanner(h, default_planner, flattened)
    plan_by_level(h, flattened, warm)
    t_pw, _ = best(lambda: plan_by_level(h, flattened, warm), repeat)
    print(f"  plan from the start: flat {t_pf:.4f} s ({len(pf.paths[0])} actions, "
          f"{pf.explored} markings explored); by level (the top and each sub-task when "
          f"entered, {n} actions) {t_pl:.4f} s with the level nets built first, "
          f"{t_pw:.4f} s once built: {t_pf / t_pl:.2f}x and {t_pf / t_pw:.2f}x")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ks", default="2,4,8", help="numbers of sub-tasks (default 2,4,8)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per check (fastest kept)")
    _results.add_option(parser)
    args = parser.parse_args()
    ks = [int(k) for k in args.ks.split(",")]
    with _results.recorded(args.results), tempfile.TemporaryDirectory() as tmp:
        hier12(args.repeat)
        print()
        print("the generated family (parts: the parts checked, the others alike and cached)")
        print(f"{'mode':<9} {'k':>2} {'flat markings':>13} {'flat s':>9} "
              f"{'parts':>5} {'part markings':>13} {'composed s':>10} {'factor':>8} "
              f"{'each part s':>11} {'factor':>8}")
        for mode in ("parallel", "sequence"):
            factors = {}
            for k in ks:
                h = read_hier_net(family(mode, k, Path(tmp)))
                flat_net = h.flat()
                t_flat, flat = best(lambda n=flat_net: task_soundness(n), args.repeat)
                t_comp, comp = best(lambda h=h: hier_soundness(h, cache={}), args.repeat)
                t_each, each = best(lambda h=h: hier_soundness(h, cache=_Forgetful()),
                                    args.repeat)
                assert flat.sound and comp.sound and comp.details["compositional"]
                assert each.sound and each.details["compositional"]
                factors[k] = (t_flat / t_comp, t_flat / t_each)
                print(f"{mode:<9} {k:>2} {flat.states:>13,} {t_flat:>9.4f} "
                      f"{len(comp.details['parts']):>5} {comp.states:>13,} {t_comp:>10.4f} "
                      f"{factors[k][0]:>7.2f}x {t_each:>11.4f} {factors[k][1]:>7.2f}x")
            for col, what in ((0, "composed"), (1, "each part checked")):
                growth = ", ".join(f"k {a}->{b}: x{factors[b][col] / factors[a][col]:.2f}"
                                   for a, b in itertools.pairwise(ks))
                print(f"{mode}: the factor ({what}) grows {growth}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
