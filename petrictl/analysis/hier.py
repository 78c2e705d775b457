"""Task soundness of a hierarchical net from its parts, where composition results apply.

A hierarchy (:class:`petrictl.io.hier.HierNet`) is a net some of whose transitions are
refined by sub-nets. Its flattened net is sound when the parts are, under conditions:

- **Refinement** (van der Aalst, 1998/2000: refining a transition of a sound workflow net
  by a sound, safe workflow net keeps the whole sound): each level's own net (its refined
  transitions as plain transitions) is sound and safe; a net used as a sub-net is also
  *properly completing* (every reachable marking that covers its goal is its goal, no
  token left behind), its entry places have no input arcs and its exit places no output
  arcs inside it. Fusing the entry places with the refined transition's input places is
  not atomic when there are several (a task net's interface is one place per object), so
  a refined transition with several input places must be their only consumer and none
  of them may be in the parent's goal: then no other transition can take the tokens a
  started sub-net still waits for.
- **Parallel product**: a net whose parts share no place (connected components) is sound
  when each component is (with the goal split accordingly): the reachable markings are
  the product of the components'. A top net composed in parallel is checked component by
  component, so k independent sub-tasks cost k small checks, not a product of k.

Each part is checked once, cached by a hash of its structure (:func:`structure_hash`: its
places' tokens, its transitions' kinds and arcs, in their order; ids, names, object states
and actions left out, since no verdict depends on them), so a sub-net used twice, by two
tasks, or for other objects (the same stacking sub-task for another pair of blocks) is
explored once. A part of at most :data:`SMALL_PART` reachable markings is explored by a
plain breadth-first search over tuples (:func:`small_verdict`), which decides the same
rules without the exploration engine's set-up (some milliseconds a net, more than a small
part's whole check); a larger or unsafe part goes to :func:`task_soundness`. With a
``cache_dir`` (``check --part-cache``: :func:`default_cache_dir`) the verdicts are also
kept on disk, one small JSON file per part named by its hash and stamped with petrictl's
version; a file that does not read back as such a verdict is ignored and rewritten. The rules give
*sound* only; where a part is not sound, not safe or a condition fails, the flattened net
is checked (its witnesses are the flattened net's), and the report says why
(``flattened: ...``). Cyclic nets (no goal) are always checked flattened.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from petrictl import __version__
from petrictl.analysis.soundness import SoundnessReport, task_soundness
from petrictl.analysis.statespace import StateSpace
from petrictl.fsutil import atomic_write
from petrictl.io.hier import HierNet, Refinement
from petrictl.net import Net, NetBuilder

__all__ = ["SMALL_PART", "HierLiveness", "PartVerdict", "default_cache_dir", "hier_liveness",
           "hier_soundness", "small_verdict", "split_components", "structure_hash"]

#: A part with at most this many reachable markings is checked by :func:`small_verdict`.
SMALL_PART = 2048


@dataclass(frozen=True)
class PartVerdict:
    """One part's verdict: sound, safe (every reachable marking at most 1 per place) and
    properly completing; ``states`` explored; ``hash`` its content hash."""

    name: str
    hash: str
    sound: bool
    safe: bool
    proper: bool
    states: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        """The JSON form listed under ``parts`` in ``check --json``."""
        return {"name": self.name, "hash": self.hash[:16], "sound": self.sound,
                "safe": self.safe, "proper": self.proper, "states": self.states,
                "seconds": round(self.seconds, 6)}


@dataclass
class _Ctx:
    """The budgets handed to every part's check, the cache and what was checked."""

    max_states: int | None
    timeout: float | None
    cache: dict[str, PartVerdict]
    cache_dir: Path | None = None
    checked: list[PartVerdict] = field(default_factory=list)
    hits: int = 0
    product: bool = False


class _NotApplicable(Exception):
    """A composition rule does not apply; the message says which and why."""


def _space_facts(net: Net, goal: np.ndarray, out: dict[str, bool]) -> Callable[[StateSpace],
                                                                                   None]:
    """A hook for :func:`task_soundness`: safety and proper completion from its graph."""
    def hook(ss: StateSpace) -> None:
        marks = ss.markings[: ss.n_states()]
        out["safe"] = bool(marks.max(initial=0) <= 1)
        covers = np.all(marks >= goal[None, :], axis=1)
        out["proper"] = bool(np.all(marks[covers] == goal[None, :]))
    return hook


def structure_hash(net: Net) -> str:
    """The key a part's verdict is cached by: its places' initial and goal tokens and its
    transitions' kinds, outcome links and weighted arcs by position, without ids, names,
    states or actions (soundness, safety and proper completion do not depend on them)."""
    index = net.transition_index
    rows = [[net.n_places, net.initial.tolist(),
             None if net.goal is None else net.goal.tolist()]]
    for ti, t in enumerate(net.transitions):
        rows.append([t.kind, None if t.outcome_of is None else index.get(t.outcome_of),
                     sorted(net.pre_arcs.row_dict(ti).items()),
                     sorted(net.post_arcs.row_dict(ti).items())])
    return hashlib.sha256(json.dumps(rows, separators=(",", ":")).encode()).hexdigest()


def small_verdict(net: Net, limit: int = SMALL_PART) -> tuple[bool, bool, int] | None:
    """(sound, proper, markings) of a safe part with at most ``limit`` reachable markings,
    by a breadth-first search over tuples: the four rules of :func:`task_soundness`
    (bounded; from every reachable marking one covering the goal is reachable along
    choosable transitions; every transition fires somewhere; every deadlock covers the
    goal) and proper completion. None when the part is larger, unsafe or has no goal (the
    engine decides it then)."""
    if net.goal is None:
        return None
    arcs = [(tuple(net.pre_arcs.row_dict(i).items()), tuple(net.post_arcs.row_dict(i).items()),
             t.choosable) for i, t in enumerate(net.transitions)]
    start = tuple(int(x) for x in net.initial)
    if max(start, default=0) > 1:
        return None
    seen, order, back = {start: 0}, [start], [[] for _ in range(1)]
    fired, deadlocks = set(), []
    for m in order:
        here, moved = seen[m], False
        for ti, (pre, post, choosable) in enumerate(arcs):
            if any(m[p] < w for p, w in pre):
                continue
            nxt = list(m)
            for p, w in pre:
                nxt[p] -= w
            for p, w in post:
                nxt[p] += w
            key = tuple(nxt)
            if max(key, default=0) > 1:
                return None
            if key not in seen:
                if len(order) >= limit:
                    return None
                seen[key] = len(order)
                order.append(key)
                back.append([])
            moved = True
            fired.add(ti)
            if choosable:
                back[seen[key]].append(here)
        if not moved:
            deadlocks.append(m)
    goal = tuple(int(x) for x in net.goal)
    covering = [i for i, m in enumerate(order) if all(a >= g for a, g in zip(m, goal, strict=True))]
    reach, todo = set(covering), list(covering)
    while todo:
        for j in back[todo.pop()]:
            if j not in reach:
                reach.add(j)
                todo.append(j)
    sound = (len(reach) == len(order) and len(fired) == len(arcs)
             and all(all(a >= g for a, g in zip(m, goal, strict=True)) for m in deadlocks))
    proper = all(order[i] == goal for i in covering)
    return sound, proper, len(order)


def _check_part(net: Net, key: str, ctx: _Ctx) -> PartVerdict:
    """Check one part: the small search where it applies, else the engine."""
    t0 = time.monotonic()
    small = small_verdict(net)
    if small is not None:
        sound, proper, states = small
        return PartVerdict(net.name, key, sound, True, proper, states, time.monotonic() - t0)
    facts = {"safe": False, "proper": False}
    report = task_soundness(net, max_states=ctx.max_states, timeout=ctx.timeout,
                            on_space=_space_facts(net, net.goal, facts))
    return PartVerdict(net.name, key, report.sound, facts["safe"], facts["proper"],
                       report.states, time.monotonic() - t0)


def _verdict(net: Net, ctx: _Ctx) -> PartVerdict:
    """The cached verdict of one part (a net with a goal), checked when not cached."""
    key = structure_hash(net)
    if key not in ctx.cache and ctx.cache_dir is not None:
        stored = _load(ctx.cache_dir, key)
        if stored is not None:
            ctx.cache[key] = stored
    if key in ctx.cache:
        ctx.hits += 1
        return ctx.cache[key]
    verdict = _check_part(net, key, ctx)
    ctx.cache[key] = verdict
    ctx.checked.append(verdict)
    if ctx.cache_dir is not None:
        _store(ctx.cache_dir, verdict)
    return verdict


def default_cache_dir() -> Path:
    """Where ``check --part-cache`` keeps part verdicts: ``$XDG_CACHE_HOME/petrictl/parts``
    (default ``~/.cache/petrictl/parts``)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "petrictl" / "parts"


def _load(where: Path, key: str) -> PartVerdict | None:
    """A verdict stored for ``key`` by this version of petrictl, or None."""
    with contextlib.suppress(OSError, ValueError, TypeError, KeyError):
        data = json.loads((where / f"{key}.json").read_text(encoding="utf-8"))
        if data.pop("petrictl") == __version__ and data["hash"] == key:
            fields = {k: data[k] for k in ("name", "hash", "sound", "safe", "proper",
                                           "states", "seconds")}
            if all(isinstance(fields[k], bool) for k in ("sound", "safe", "proper")):
                return PartVerdict(**fields)
    return None


def _store(where: Path, v: PartVerdict) -> None:
    """Keep ``v`` on disk, atomically; a cache that cannot be written is no error."""
    data = {"petrictl": __version__, "name": v.name, "hash": v.hash, "sound": v.sound,
            "safe": v.safe, "proper": v.proper, "states": v.states, "seconds": v.seconds}
    with contextlib.suppress(OSError):
        where.mkdir(parents=True, exist_ok=True)
        atomic_write(where / f"{v.hash}.json", json.dumps(data))


def split_components(net: Net) -> list[Net]:
    """The connected components of ``net`` (places and transitions joined by arcs), each a
    net with its share of the markings; one component: ``[net]``."""
    parent = list(range(net.n_places))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for t in net.transition_ids:
        ps = [net.place_index[p] for p in (*net.preset(t), *net.postset(t))]
        for p in ps[1:]:
            parent[find(p)] = find(ps[0])
    groups: dict[int, list[int]] = {}
    for i in range(net.n_places):
        groups.setdefault(find(i), []).append(i)
    if len(groups) <= 1:
        return [net]
    return [_component(net, k, idx) for k, idx in enumerate(groups.values(), start=1)]


def _component(net: Net, k: int, idx: list[int]) -> Net:
    """The sub-net on places ``idx`` and the transitions touching them."""
    keep = {net.places[i].id for i in idx}
    b = NetBuilder(f"{net.name}#{k}")
    for i in idx:
        p = net.places[i]
        b.add_place(p.id, name=p.name, state=p.state)
    mine = [t for t in net.transitions
            if (set(net.preset(t.id)) | set(net.postset(t.id))) & keep]
    ids = {t.id for t in mine}
    for t in mine:
        arcs_in, arcs_out = net.preset(t.id), net.postset(t.id)
        b.add_transition(t.id, name=t.name, kind=t.kind, action=t.action,
                         outcome_of=t.outcome_of if t.outcome_of in ids else None)
        for p, w in arcs_in.items():
            b.add_arc(p, t.id, w)
        for p, w in arcs_out.items():
            b.add_arc(t.id, p, w)
    for name in ("initial", "goal"):
        vec = net.markings.get(name)
        if vec is not None:
            b.set_marking(name, {p: n for p, n in net.marking_dict(vec).items() if p in keep})
    return b.build()


def _level(h: HierNet, ctx: _Ctx, as_sub: bool, where: str) -> None:
    """Check one level and, recursively, its refinements; _NotApplicable when a rule does
    not apply or a part is not sound (the caller then checks the flattened net)."""
    net = h.net
    if net.goal is None or not any(net.goal):
        raise _NotApplicable(f"{where} has no goal (cyclic nets are checked flattened)")
    if any(not net.preset(t) and not net.postset(t) for t in net.transition_ids):
        raise _NotApplicable(f"{where} has a transition without arcs")
    comps = split_components(net)
    ctx.product = ctx.product or len(comps) > 1
    for comp in comps:
        v = _verdict(comp, ctx)
        if not v.sound:
            raise _NotApplicable(f"part {comp.name} of {where} is not sound")
        if not v.safe:
            raise _NotApplicable(f"part {comp.name} of {where} is not safe")
        if as_sub and not v.proper:
            raise _NotApplicable(f"sub-net {where} does not complete properly (tokens "
                                 f"are left beside its exit)")
    if as_sub:
        _interface_ok(net, where)
    for tid, r in h.refinements.items():
        _seam_ok(net, r, where)
        _level(r.sub, ctx, True, f"{r.sub.net.name!r} (refining {where}:{tid})")


def _interface_ok(net: Net, where: str) -> None:
    """A sub-net's entry places have no input arcs, its exit places no output arcs."""
    entry = net.marking_dict(net.initial)
    exits = net.marking_dict(net.goal)
    if set(entry) & set(exits):
        raise _NotApplicable(f"sub-net {where} has a place that is both entry and exit")
    for t in net.transition_ids:
        if set(net.postset(t)) & set(entry):
            raise _NotApplicable(f"sub-net {where} puts a token back on an entry place "
                                 f"({t})")
        if set(net.preset(t)) & set(exits):
            raise _NotApplicable(f"sub-net {where} takes a token from an exit place ({t})")


def _seam_ok(net: Net, r: Refinement, where: str) -> None:
    """Several input places of a refined transition: it is their only consumer, and none
    is in the parent's goal (a sub-net started on some of them cannot be robbed)."""
    pre = net.preset(r.transition)
    if len(pre) <= 1:
        return
    goal = net.marking_dict(net.goal) if net.goal is not None else {}
    for p in pre:
        others = [t for t in net.transition_ids if t != r.transition and p in net.preset(t)]
        if others:
            raise _NotApplicable(f"transition {r.transition} of {where} is not single-entry "
                                 f"and shares its input place {p} with {others[0]}")
        if p in goal:
            raise _NotApplicable(f"transition {r.transition} of {where} is not single-entry "
                                 f"and its input place {p} is in the goal")


def hier_soundness(h: HierNet, *, max_states: int | None = None,
                   timeout: float | None = None,
                   cache: dict[str, PartVerdict] | None = None,
                   cache_dir: str | os.PathLike[str] | None = None) -> SoundnessReport:
    """Task soundness of the flattened net of ``h``, from the parts where the composition
    rules apply (``report.details["compositional"]`` True, ``parts`` listed), else of the
    flattened net (``details["reason"]`` says why). ``cache`` maps content hashes to part
    verdicts and is filled (pass the same dict to reuse verdicts across calls);
    ``cache_dir`` keeps them on disk too."""
    t0 = time.monotonic()
    ctx = _Ctx(max_states, timeout, {} if cache is None else cache,
               None if cache_dir is None else Path(cache_dir))
    try:
        _level(h, ctx, False, f"net {h.net.name!r}")
    except _NotApplicable as exc:
        report = task_soundness(h.flat(), max_states=max_states, timeout=timeout)
        report.details.update({"compositional": False, "reason": f"flattened: {exc}"})
        return report
    n_parts = len(ctx.checked) + ctx.hits
    rules = dict.fromkeys(("bounded", "option_to_complete", "no_dead_transitions",
                           "no_deadlock_but_goal"), "ok")
    how = "refinement" + (" and parallel product" if ctx.product else "")
    report = SoundnessReport(
        net=h.net.name, method=f"compositional ({n_parts} parts: sound by {how})",
        goal=h.net.marking_dict(h.net.goal), rules=rules,  # the flattened net's goal too
        states=sum(v.states for v in ctx.checked), seconds=time.monotonic() - t0)
    report.details.update({
        "compositional": True,
        "reason": f"compositional: {n_parts} parts, sound by {how}"
                  + (f" ({ctx.hits} from the cache)" if ctx.hits else ""),
        "parts": [v.to_dict() for v in ctx.checked]})
    return report


# ----- liveness from the parts ----------------------------------------------------------
@dataclass(frozen=True)
class HierLiveness:
    """What ``live`` concludes of a hierarchy from its parts (see :func:`hier_liveness`).

    The flattened net is sound and has no cycle, so each transition fires (not L0) and
    fires at most once in a run (not L3): every one is L1 and the net is not live; the
    goal is its one deadlock and its one home marking, and the net is not reversible.
    """

    net: str
    levels: dict[str, str]
    goal: dict[str, int]
    reason: str
    parts: int
    states: int
    seconds: float
    live: bool = False
    deadlocks: int = 1
    home_markings: int = 1
    reversible: bool = False


def _acyclic(net: Net) -> bool:
    """True when the net's graph (places and transitions) has no directed cycle, so no
    reachable marking can come back and no transition fire twice on a path from itself."""
    succ: dict[str, list[str]] = {}
    for t in net.transition_ids:
        succ["t" + t] = ["p" + p for p in net.postset(t)]
        for p in net.preset(t):
            succ.setdefault("p" + p, []).append("t" + t)
    state: dict[str, int] = {}
    for root in succ:
        if state.get(root):
            continue
        stack = [(root, iter(succ.get(root, ())))]
        state[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return False
            elif not state.get(nxt):
                state[nxt] = 1
                stack.append((nxt, iter(succ.get(nxt, ()))))
    return True


def hier_liveness(h: HierNet, *, max_states: int | None = None,
                  timeout: float | None = None,
                  cache: dict[str, PartVerdict] | None = None
                  ) -> tuple[HierLiveness | None, str]:
    """Liveness of the flattened net of ``h`` from its parts, where that applies: the
    hierarchy is sound from its parts (:func:`hier_soundness`, compositional) and each part
    completes properly (a task net is done when its goal is covered, so a marking beyond
    the goal would be a second deadlock), the flattened net has no cycle and only the
    robot's transitions (actions, recoveries), and its goal enables none. Then the answer
    is :class:`HierLiveness` (every transition L1, not live, the goal the one deadlock and
    home marking). Otherwise (None, why): the caller reads the levels on the flattened net
    and says why."""
    t0 = time.monotonic()
    flat = h.flat()
    if not h.hierarchical:
        return None, "flattened: the net has no refined transition"
    world = [t.id for t in flat.transitions if not t.choosable]
    if world:
        return None, (f"flattened: {world[0]} is the world's ({flat.transition(world[0]).kind}"
                      f"): the robot-alone levels are read on the flattened net")
    if not _acyclic(flat):
        return None, ("flattened: the flattened net has a cycle (levels L1 and L3 are told "
                      "apart on its state space)")
    report = hier_soundness(h, max_states=max_states, timeout=timeout, cache=cache)
    if not report.details.get("compositional"):
        return None, str(report.details.get("reason", "flattened"))
    if flat.goal is None or flat.enabled(flat.goal):
        return None, "flattened: the goal enables a transition"
    if not all(p["proper"] for p in report.details.get("parts", [])):
        return None, ("flattened: a part does not complete properly (a marking beyond its "
                      "goal is a deadlock of its own)")
    parts = len(report.details.get("parts", []))
    reason = ("compositional: sound from the parts (" + report.details["reason"]
              .removeprefix("compositional: ") + ") and acyclic, so every transition is L1")
    return HierLiveness(net=flat.name, levels=dict.fromkeys(flat.transition_ids, "L1"),
                        goal=flat.marking_dict(flat.goal), reason=reason, parts=parts,
                        states=report.states, seconds=time.monotonic() - t0), reason
