"""Planning: the firing sequences that lead from one marking to a target marking.

This is the robot's planner (Chang & Kulić, section V case a, and VI-A): given the marking
the world is in and the goal, which actions get there. The search runs on the fly: it
expands markings layer by layer from the source and stops at the first layer that holds a
target, so it never builds the whole reachability graph unless the target is unreachable.

Only *choosable* transitions (``action`` and ``recovery``) are fired; ``outcome``
transitions are results the world may produce, never choices of the robot.

Two engines share one breadth-first semantics, so they give identical answers:

* a plain-Python search over tuples, fastest for the paper's nets (replanning on the
  blocks net takes tens of microseconds);
* a NumPy search per BFS layer that packs markings into 64-bit integer keys (several
  words when one is not enough) and dedupes them with a sort and ``np.searchsorted``
  against the sorted keys seen so far; the search switches to it as soon as a layer grows
  past :data:`NUMPY_LAYER` markings.

Layer order is discovery order (parent position, then transition order), which makes the
first path found the lexicographically smallest shortest path in transition order; for the
paper's net from ``mu1`` that is ``t1 t2 t3``, and ``all_paths`` adds ``t2 t1 t3``.

``by="cost"`` is Dijkstra over :attr:`Transition.cost`, guided (A*) by a consistent
per-place lower bound; when every choosable transition costs the same it is the
breadth-first search itself. Otherwise the breadth-first search runs first, to the
shallowest target, so that an unreachable target is refuted at NumPy speed; ``explored``
then counts the markings both searches expanded.

>>> from petrictl.io import read_net
>>> net = read_net("nets/blocks3/net.yaml")
>>> plan(net, net.marking("mu1"), all_paths=True).paths
[['t1', 't2', 't3'], ['t2', 't1', 't3']]
>>> plan(net, net.marking("mu3")).paths
[['t1', 't3']]
"""

from __future__ import annotations

import heapq
import math
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from petrictl.errors import BudgetExceeded, InputError, NoPath
from petrictl.net import Arcs, Net
from petrictl.search import Budget, Packing, flat, mb, unflat, unique_first

__all__ = ["DEFAULT_MAX_PATHS", "NUMPY_LAYER", "PlanResult", "Target", "make_target", "plan"]

#: A BFS layer larger than this moves the search from plain Python to NumPy.
NUMPY_LAYER = 192

#: ``all_paths`` lists at most this many paths unless told otherwise (``complete`` says
#: whether the list is whole).
DEFAULT_MAX_PATHS = 1000

_TIME_CHECK = 1 << 17  # plain-Python transition tests between clock reads


def _check_every(comp: _Compiled) -> int:
    """Markings expanded in plain Python between clock reads: fewer on nets with many
    transitions (each expansion tests them all), so the timeout holds on large nets."""
    return max(1, _TIME_CHECK // max(1, len(comp.py)))


# ----- targets ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Target:
    """What a plan must reach: an exact marking, or "at least" these tokens (a cover).

    ``tokens`` is a vector over the places; with ``exact`` a marking must equal it,
    otherwise it must hold at least ``tokens[p]`` in every place ``p``.
    """

    tokens: tuple[int, ...]
    exact: bool

    def satisfied_by(self, m: Sequence[int]) -> bool:
        """True when marking ``m`` reaches the target."""
        if self.exact:
            return tuple(int(x) for x in m) == self.tokens
        return all(int(x) >= y for x, y in zip(m, self.tokens, strict=True))

    @property
    def vector(self) -> np.ndarray:
        """``tokens`` as a NumPy vector."""
        return np.array(self.tokens, dtype=np.int64)


def _vector(net: Net, m: Any, what: str) -> np.ndarray:
    """A marking vector from a vector or ``{place: tokens}``; InputError when malformed."""
    if isinstance(m, Mapping):
        return net.vector(m)
    try:
        arr = np.asarray(m, dtype=np.int64)
    except (TypeError, ValueError):
        raise InputError(f"{what} is not a marking vector") from None
    if arr.shape != (net.n_places,):
        raise InputError(f"{what} has {arr.size} entries; net {net.name!r} has "
                         f"{net.n_places} places")
    if np.any(arr < 0):
        raise InputError(f"{what} has negative tokens")
    return arr


def make_target(net: Net, target: Any = None, cover: Any = None) -> Target:
    """The :class:`Target` for ``target`` (exact) or ``cover`` (at least), else the goal.

    ``cover`` may be ``{place: tokens}``, a vector, or a pair ``(vector, mask)`` where only
    the masked places count. Giving both, or neither when the net stores no ``goal``, is an
    InputError.
    """
    if target is not None and cover is not None:
        raise InputError("give either an exact target or a cover, not both")
    if cover is not None:
        pair = isinstance(cover, tuple) and len(cover) == 2
        if pair and not isinstance(cover[0], int | np.integer):
            vec = _vector(net, cover[0], "cover")
            mask = np.asarray(cover[1], dtype=bool)
            if mask.shape != vec.shape:
                raise InputError("cover mask does not match the places of the net")
            vec = np.where(mask, vec, 0)
        else:
            vec = _vector(net, cover, "cover")
        return Target(tuple(int(x) for x in vec), exact=False)
    if target is None:
        if net.goal is None:
            raise InputError(f"net {net.name!r} stores no goal marking; give a target "
                             f"(--to) or a cover (--cover)")
        target = net.goal
    vec = _vector(net, target, "target")
    return Target(tuple(int(x) for x in vec), exact=True)


# ----- result ----------------------------------------------------------------------------
@dataclass(frozen=True)
class PlanResult:
    """A plan: the paths (lists of transition ids) from ``source`` to the target.

    ``paths`` is ``[[]]`` when the source already reaches the target. ``explored`` counts
    the markings expanded. ``complete`` is False only when ``all_paths`` stopped at
    ``max_paths`` with more paths left. ``cost`` is the summed transition cost of each
    path (equal for all of them); ``method`` names the search that decided it.
    """

    source: np.ndarray
    target: Target
    paths: list[list[str]]
    explored: int
    complete: bool = True
    by: str = "count"
    method: str = "bfs"
    cost: float = 0.0
    seen: int = 0

    @property
    def path(self) -> list[str]:
        """The first (chosen) path."""
        return self.paths[0]

    def to_dict(self) -> dict[str, Any]:
        """The JSON form of the plan (``plan --json`` adds the markings by name)."""
        return {"paths": self.paths, "explored": self.explored, "length": self.length,
                "cost": self.cost, "by": self.by, "complete": self.complete,
                "method": self.method}

    @property
    def length(self) -> int:
        """Number of actions in each path."""
        return len(self.paths[0])


# ----- compiled net (cached per net object) --------------------------------------------
@dataclass
class _Compiled:
    """The choosable transitions of a net, as tuples (plain engine) and sparse rows
    (NumPy engine): memory by arcs, never a dense ``|T| x |P|`` matrix."""

    ids: list[str]              # ids of choosable transitions, in net order
    py: list[tuple[tuple[tuple[int, int], ...], tuple[tuple[int, int], ...]]]
    pre_arcs: Arcs              # (Tc, P) sparse
    inc_arcs: Arcs              # (Tc, P) sparse
    costs: list[float]
    produces: np.ndarray        # (P,) bool: some choosable transition adds tokens
    consumes: np.ndarray        # (P,) bool: some choosable transition removes tokens


_CACHE: weakref.WeakKeyDictionary[Net, _Compiled] = weakref.WeakKeyDictionary()


def _compile(net: Net) -> _Compiled:
    """The choosable part of ``net`` in the forms both engines use (cached)."""
    hit = _CACHE.get(net)
    if hit is not None:
        return hit
    ch = np.flatnonzero(net.choosable)
    pre = net.pre_arcs.select(ch)
    inc = net.inc_arcs.select(ch)
    py = []
    for j in range(len(ch)):
        need = tuple((int(i), int(w)) for i, w in zip(*pre.row(j), strict=True))
        delta = tuple((int(i), int(w)) for i, w in zip(*inc.row(j), strict=True))
        py.append((need, delta))
    produces = np.zeros(net.n_places, dtype=bool)
    produces[inc.index[inc.weight > 0]] = True
    consumes = np.zeros(net.n_places, dtype=bool)
    consumes[inc.index[inc.weight < 0]] = True
    comp = _Compiled(
        ids=[net.transitions[i].id for i in ch], py=py, pre_arcs=pre, inc_arcs=inc,
        costs=[float(net.transitions[i].cost) for i in ch],
        produces=produces, consumes=consumes)
    _CACHE[net] = comp
    return comp


# ----- breadth-first search ------------------------------------------------------------
@dataclass
class _Layer:
    """One BFS layer: for each new marking, its first parent and the transition from it."""

    parent: Any          # index in the previous layer of each node's first parent
    trans: Any           # choosable index of the transition from that parent
    edges: Any = None    # (parents, transitions, children) of every shortest edge, or None


def _before_layer(budget: Budget, explored: int, size: int) -> None:
    """BudgetExceeded when expanding ``size`` more markings would pass a budget."""
    if budget.over_states(explored + size):
        raise BudgetExceeded(
            f"state budget hit: expanding the next {size} markings would pass "
            f"--max-states {budget.max_states} (explored {explored} markings, no plan yet)",
            explored=explored)
    _clock(budget, explored)


def _clock(budget: Budget, explored: int, used: int = 0) -> None:
    """BudgetExceeded when the deadline has passed, or ``used`` bytes pass the memory
    budget."""
    if budget.out_of_time():
        raise BudgetExceeded(
            f"time budget hit: --timeout {budget.timeout:g} s passed after exploring "
            f"{explored} markings, no plan yet", explored=explored)
    if budget.over_memory(used):
        raise BudgetExceeded(
            f"memory budget hit: --max-memory {mb(budget.max_memory or 0)} passed after "
            f"exploring {explored} markings, no plan yet", explored=explored)


def _bfs(comp: _Compiled, src: tuple[int, ...], tgt: Target, all_paths: bool,
         budget: Budget) -> tuple[list[_Layer], list[int], int, int]:
    """Layered BFS; returns the layers, the target nodes of the last one, explored, seen."""
    layers: list[_Layer] = [_Layer(parent=[], trans=[])]
    frontier: list[tuple[int, ...]] = [src]
    visited: set[tuple[int, ...]] = {src}
    explored = 0
    want = tgt.tokens
    need_idx = [(i, v) for i, v in enumerate(want) if v > 0]
    py = comp.py
    # ---- plain Python while the layers are small
    per_marking = 8 * len(src) + 120  # a tuple of ints in a set, roughly
    every = _check_every(comp)
    while frontier and len(frontier) <= NUMPY_LAYER:
        _before_layer(budget, explored, len(frontier))
        _clock(budget, explored, per_marking * len(visited))
        new: dict[tuple[int, ...], int] = {}
        parents: list[int] = []
        trans: list[int] = []
        edges: list[tuple[int, int, int]] | None = [] if all_paths else None
        for pi, m in enumerate(frontier):
            for j, (need, delta) in enumerate(py):
                ok = True
                for i, w in need:
                    if m[i] < w:
                        ok = False
                        break
                if not ok:
                    continue
                s = list(m)
                for i, d in delta:
                    s[i] += d
                st = tuple(s)
                if st in visited:
                    continue
                k = new.get(st)
                if k is None:
                    k = new[st] = len(parents)
                    parents.append(pi)
                    trans.append(j)
                if edges is not None:
                    edges.append((pi, j, k))
            if pi % every == every - 1:
                _clock(budget, explored + pi)
        explored += len(frontier)
        frontier = list(new)
        visited.update(frontier)
        layers.append(_Layer(parent=parents, trans=trans, edges=edges))
        if tgt.exact:
            hits = [k for k, m in enumerate(frontier) if m == want]
        else:
            hits = [k for k, m in enumerate(frontier) if all(m[i] >= v for i, v in need_idx)]
        if hits:
            return layers, hits, explored, len(visited)
    if not frontier:
        return layers, [], explored, len(visited)
    # ---- NumPy per layer from here on
    vis_rows = np.array(list(visited), dtype=np.int64)
    front_rows = np.array(frontier, dtype=np.int64)
    packer = Packing.for_max(vis_rows.max(axis=0))
    vis = np.sort(flat(packer.pack(vis_rows.T), hashed=False))
    fkeys = packer.pack(front_rows.T)
    del vis_rows, visited, frontier
    return _bfs_numpy(comp, tgt, all_paths, budget, layers, packer, vis, fkeys, front_rows,
                      explored)


def _enabled(comp: _Compiled, frows: np.ndarray,
             cap: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Which choosable transitions each marking row enables, and whether a successor would
    outgrow the key fields ``cap``: then the per-place maxima the fields must hold.

    Only the arcs that could overflow given the rows' per-place maxima are looked at one
    by one (few, on a net with thousands of transitions)."""
    enabled = comp.pre_arcs.all_le_rows(frows)
    inc = comp.inc_arcs
    pos = inc.weight > 0
    t_k, p_k, w_k = inc.rows()[pos], inc.index[pos], inc.weight[pos]
    cmax = frows.max(axis=0) if frows.shape[0] else np.zeros(frows.shape[1], np.int64)
    overflow = None
    for k in np.flatnonzero(cmax[p_k] + w_k > cap[p_k]):
        en = enabled[:, t_k[k]]
        if not en.any():
            continue
        p = int(p_k[k])
        top = int(frows[en, p].max()) + int(w_k[k])
        if top > cap[p]:
            overflow = cmax.copy() if overflow is None else overflow
            overflow[p] = max(int(overflow[p]), top)
    return enabled, overflow


def _bfs_numpy(comp: _Compiled, tgt: Target, all_paths: bool, budget: Budget,
               layers: list[_Layer], packer: Packing, vis: np.ndarray, fkeys: np.ndarray,
               frows: np.ndarray, explored: int) -> tuple[list[_Layer], list[int], int, int]:
    """The BFS continued layer by layer on NumPy arrays of packed keys (``(k, n)``, one
    column per marking; ``vis`` the sorted flat keys of every marking seen)."""
    want = tgt.vector
    need_cols = np.flatnonzero(want > 0)
    deltas = packer.deltas(comp.inc_arcs)
    while fkeys.shape[1]:
        n = fkeys.shape[1]
        _before_layer(budget, explored, n)
        _clock(budget, explored, vis.nbytes + fkeys.nbytes + frows.nbytes)
        # which transitions each marking enables; widen the key fields if a successor
        # would not fit in them
        while True:
            enabled, overflow = _enabled(comp, frows, packer.maxval_i)
            if overflow is None:
                break
            old = packer
            packer = old.widened(np.maximum(overflow, old.maxval_i))
            vis = np.sort(flat(packer.pack(old.unpack(unflat(vis, old.k), np.int64)),
                               hashed=False))
            fkeys = packer.pack(frows.T)
            deltas = packer.deltas(comp.inc_arcs)
        explored += n
        # successors in discovery order (parent, then transition): C order of `enabled`
        par, tr = np.nonzero(enabled)
        if not par.size:
            break
        keys = fkeys[:, par] + deltas[:, tr]
        uniq, first, _order, _starts, inv = unique_first(flat(keys, hashed=False), all_paths)
        if vis.size:
            at = np.searchsorted(vis, uniq)  # sorted queries: fast
            fresh = vis[np.minimum(at, vis.size - 1)] != uniq
            fresh |= at >= vis.size
        else:
            fresh = np.ones(uniq.size, dtype=bool)
        fresh_u = np.flatnonzero(fresh)
        if not fresh_u.size:
            break
        order = np.argsort(first[fresh_u], kind="stable")
        take = first[fresh_u][order]
        layers.append(_Layer(parent=par[take].astype(np.int32),
                             trans=tr[take].astype(np.int32),
                             edges=_layer_edges(par, tr, inv, uniq.size, fresh_u[order])
                             if all_paths else None))
        uniq = uniq[fresh_u]
        vis = np.insert(vis, np.searchsorted(vis, uniq), uniq)
        fkeys = keys[:, take]
        frows = _unpack_checked(packer, fkeys, budget, explored)
        hits = np.flatnonzero(_hits(frows, want, need_cols, tgt.exact))
        if hits.size:
            return layers, [int(h) for h in hits], explored, int(vis.size)
    return layers, [], explored, int(vis.size)


#: Cells (markings x places) unpacked between two looks at the clock.
UNPACK_CELLS = 1 << 22


def _unpack_checked(packer: Packing, fkeys: np.ndarray, budget: Budget,
                    explored: int) -> np.ndarray:
    """The markings (rows) of packed keys, unpacked a slice at a time with the clock
    checked between slices: one wide layer of a net with thousands of places can take
    seconds to unpack, and ``--timeout`` must hold inside it."""
    n = fkeys.shape[1]
    step = max(1, UNPACK_CELLS // max(1, len(packer.bits)))
    if n <= step:
        return packer.unpack(fkeys, np.int64).T
    parts = []
    for a in range(0, n, step):
        _clock(budget, explored)
        parts.append(packer.unpack(fkeys[:, a:a + step], np.int64).T)
    return np.concatenate(parts, axis=0)


def _layer_edges(par: np.ndarray, tr: np.ndarray, inv: np.ndarray, n_uniq: int,
                 fresh_in_order: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every edge of a layer into a new marking: (parents, transitions, children), with
    children numbered in discovery order (int32: half the memory)."""
    rank = np.full(n_uniq, -1, dtype=np.int64)
    rank[fresh_in_order] = np.arange(fresh_in_order.size)
    child = rank[inv.ravel()]
    keep = child >= 0
    return (par[keep].astype(np.int32), tr[keep].astype(np.int32),
            child[keep].astype(np.int32))


def _hits(frows: np.ndarray, want: np.ndarray, need_cols: np.ndarray,
          exact: bool) -> np.ndarray:
    """Which marking rows reach the target (equal to it, or covering it)."""
    if exact:
        return np.all(frows == want, axis=1)
    if need_cols.size:
        return np.all(frows[:, need_cols] >= want[need_cols], axis=1)
    return np.ones(frows.shape[0], dtype=bool)


def _first_path(layers: list[_Layer], node: int) -> list[int]:
    """Choosable indices along the first-parent chain to ``node`` in the last layer."""
    out: list[int] = []
    for layer in reversed(layers[1:]):
        out.append(int(layer.trans[node]))
        node = int(layer.parent[node])
    out.reverse()
    return out


def _all_bfs_paths(layers: list[_Layer], hits: list[int],
                   max_paths: int) -> tuple[list[list[int]], bool]:
    """Every shortest path to the hit nodes, in transition order, at most ``max_paths``."""
    depth = len(layers) - 1
    # keep only edges into nodes that lie on a shortest path to a hit, layer by layer back
    adj: list[dict[int, list[tuple[int, int]]]] = [{} for _ in range(depth)]
    live = set(hits)
    for k in range(depth, 0, -1):
        edges = layers[k].edges
        if isinstance(edges, list):  # plain-Python layer: (parent, t, child) triples
            triples: Any = [e for e in edges if e[2] in live]
        else:  # NumPy layer: three arrays
            ep, et, ec = edges
            mask = np.isin(ec, np.fromiter(live, dtype=np.int64, count=len(live)))
            triples = zip(ep[mask].tolist(), et[mask].tolist(), ec[mask].tolist(), strict=True)
        nxt: set[int] = set()
        for p, t, c in triples:
            adj[k - 1].setdefault(p, []).append((t, c))
            nxt.add(p)
        live = nxt
    for level in adj:
        for succ in level.values():
            succ.sort()
    if not depth:
        return [[]], True
    return _walk((0, 0), lambda n: [(t, (n[0] + 1, c)) for t, c in adj[n[0]].get(n[1], ())],
                 lambda n: n[0] == depth, max_paths, simple=False)


def _walk(root: Any, children: Any, is_goal: Any, limit: int,
          simple: bool) -> tuple[list[list[int]], bool]:
    """Paths from ``root`` to goal nodes, depth first with children in the given order
    (so in lexicographic order of their labels), at most ``limit``; iterative, so long
    plans cannot overflow the stack. ``simple`` skips nodes already on the path.

    Returns the paths and whether they are all of them.
    """
    if is_goal(root):
        return [[]], True
    paths: list[list[int]] = []
    seq: list[int] = []
    nodes = [root]
    on_path = {root}
    stack = [iter(children(root))]
    while stack:
        nxt = next(stack[-1], None)
        if nxt is None:
            stack.pop()
            on_path.discard(nodes.pop())
            if seq:
                seq.pop()
            continue
        t, child = nxt
        if simple and child in on_path:
            continue  # a zero-cost cycle: keep paths simple
        if is_goal(child):
            paths.append([*seq, t])
            if len(paths) > limit:
                break
            continue
        seq.append(t)
        nodes.append(child)
        on_path.add(child)
        stack.append(iter(children(child)))
    return paths[:limit], len(paths) <= limit


# ----- cheapest paths ------------------------------------------------------------------
def _heuristic(comp: _Compiled, tgt: Target) -> Any:
    """A consistent lower bound on the cost to the target, for A*.

    For each place, the tokens still missing (and, for an exact target, the tokens too
    many) times the cheapest cost per token of a transition that changes the place in the
    right direction; the bound is the largest of these. A place that no transition can
    fix makes the bound infinite, which prunes the marking.
    """
    want = tgt.tokens
    inc = comp.inc_arcs
    t_of, costs = inc.rows(), np.asarray(comp.costs, dtype=float)
    up_rate = np.full(len(want), math.inf)
    down_rate = np.full(len(want), math.inf)
    for j, p, w in zip(t_of.tolist(), inc.index.tolist(), inc.weight.tolist(), strict=True):
        if w > 0:
            up_rate[p] = min(up_rate[p], costs[j] / float(w))
        else:
            down_rate[p] = min(down_rate[p], costs[j] / float(-w))
    up = [(p, v, float(up_rate[p])) for p, v in enumerate(want) if v > 0]
    down = ([(p, v, float(down_rate[p])) for p, v in enumerate(want)] if tgt.exact else [])

    def h(m: tuple[int, ...]) -> float:
        """The lower bound for marking ``m``."""
        best = 0.0
        for p, v, r in up:
            gap = v - m[p]
            if gap > 0:
                best = max(best, gap * r)
        for p, v, r in down:
            gap = m[p] - v
            if gap > 0:
                best = max(best, gap * r)
        return best

    return h


def _dijkstra(comp: _Compiled, src: tuple[int, ...], tgt: Target, all_paths: bool,
              max_paths: int, budget: Budget) -> tuple[list[list[int]], bool, int, int, float,
                                                        str]:
    """Cheapest paths by transition cost (A* unless every path is wanted).

    Returns the paths, a flag, explored, seen, the cost and the method. With paths the
    flag says whether the list is whole (``max_paths``); without, whether every reachable
    marking was explored (False when the lower bound pruned some).
    """
    every = _check_every(comp)
    h = None if all_paths else _heuristic(comp, tgt)
    dist: dict[tuple[int, ...], float] = {src: 0.0}
    preds: dict[tuple[int, ...], list[tuple[int, tuple[int, ...]]]] = {src: []}
    done: set[tuple[int, ...]] = set()
    h0 = h(src) if h else 0.0
    if math.isinf(h0):
        return [], True, 0, 1, math.inf, "astar"
    method = "dijkstra" if h is None else "astar"
    pruned = False
    heap: list[tuple[float, float, int, tuple[int, ...]]] = [(h0, 0.0, 0, src)]
    counter = 1
    explored = 0
    best = math.inf
    goals: list[tuple[int, ...]] = []
    eps = 1e-9
    while heap:
        _f, g, _, m = heapq.heappop(heap)
        if m in done or g > dist.get(m, math.inf) + eps:
            continue
        if g > best + eps * max(1.0, best):
            break
        if tgt.satisfied_by(m):
            if not goals:
                best = g
            goals.append(m)
            done.add(m)
            if not all_paths:
                break
            continue
        if budget.max_states is not None and explored >= budget.max_states:
            raise BudgetExceeded(
                f"state budget hit: explored {explored} markings (--max-states "
                f"{budget.max_states}), no plan yet", explored=explored)
        if explored % every == 0:
            _clock(budget, explored)
        done.add(m)
        explored += 1
        for j, (need, delta) in enumerate(comp.py):
            if any(m[i] < w for i, w in need):
                continue
            s = list(m)
            for i, d in delta:
                s[i] += d
            st = tuple(s)
            ng = g + comp.costs[j]
            old = dist.get(st, math.inf)
            tol = eps * max(1.0, abs(ng))
            if ng < old - tol:
                hs = h(st) if h else 0.0
                if math.isinf(hs):
                    pruned = True  # this marking can never reach the target
                    continue
                dist[st] = ng
                preds[st] = [(j, m)]
                heapq.heappush(heap, (ng + hs, ng, counter, st))
                counter += 1
            elif all_paths and abs(ng - old) <= tol and st not in done:
                preds[st].append((j, m))
    if not goals:
        return [], not pruned, explored, len(dist), math.inf, method
    if not all_paths:
        out: list[int] = []
        m = goals[0]
        while m != src:
            j, m = preds[m][0]
            out.append(j)
        out.reverse()
        return [out], True, explored, len(dist), best, method
    paths, finished = _tight_paths(preds, goals, src, max_paths)
    return paths, finished, explored, len(dist), best, method


def _tight_paths(preds: dict[tuple[int, ...], list[tuple[int, tuple[int, ...]]]],
                 goals: list[tuple[int, ...]], src: tuple[int, ...],
                 max_paths: int) -> tuple[list[list[int]], bool]:
    """All cheapest paths: a forward walk over the tight edges (``preds``, every
    predecessor on a cheapest path) from ``src`` to the goals, in transition order."""
    succ: dict[tuple[int, ...], list[tuple[int, tuple[int, ...]]]] = {}
    useful = set(goals)
    todo = list(goals)
    while todo:
        m = todo.pop()
        for j, p in preds.get(m, ()):
            succ.setdefault(p, []).append((j, m))
            if p not in useful:
                useful.add(p)
                todo.append(p)
    for lst in succ.values():
        lst.sort()
    goal_set = set(goals)
    paths, finished = _walk(src, lambda m: succ.get(m, ()), goal_set.__contains__, max_paths,
                            simple=True)
    paths.sort()
    return paths, finished


# ----- the entry point -----------------------------------------------------------------
def _no_path(why: str, explored: int) -> NoPath:
    """The NoPath error for an unreachable target, carrying how much was explored."""
    exc = NoPath(f"target unreachable from this marking: {why}")
    exc.explored = explored  # type: ignore[attr-defined]
    return exc


def _all_of(explored: int) -> str:
    """How much an exhaustive search explored, in words."""
    if explored == 1:
        return "explored the only reachable marking"
    return f"explored all {explored} reachable markings"


def _static_block(net: Net, comp: _Compiled, src: np.ndarray, tgt: Target) -> str | None:
    """A reason the target is plainly unreachable without search, or None."""
    want = tgt.vector
    short = np.flatnonzero((src < want) & ~comp.produces)
    if short.size:
        p = net.places[int(short[0])].id
        return (f"place {p} needs {int(want[short[0]])} token(s), has {int(src[short[0]])}, "
                f"and no action or recovery puts tokens into it "
                f"(decided before searching: explored 0 markings)")
    if tgt.exact:
        extra = np.flatnonzero((src > want) & ~comp.consumes)
        if extra.size:
            p = net.places[int(extra[0])].id
            return (f"place {p} must hold {int(want[extra[0]])} token(s), has "
                    f"{int(src[extra[0]])}, and no action or recovery takes tokens from it "
                    f"(decided before searching: explored 0 markings)")
    return None


def plan(net: Net, source: Any, target: Any = None, *, cover: Any = None,
         all_paths: bool = False, by: str = "count", max_states: int | None = None,
         timeout: float | None = None, max_paths: int = DEFAULT_MAX_PATHS,
         max_memory: int | None = None) -> PlanResult:
    """Find the firing sequence(s) of choosable transitions from ``source`` to a target.

    Parameters
    ----------
    net:
        The net; only its ``action`` and ``recovery`` transitions are fired.
    source:
        The start marking: a vector over the places or ``{place: tokens}``.
    target:
        An exact target marking (vector or dict). Default: the net's ``goal``.
    cover:
        Instead of ``target``, a partial target: ``{place: tokens}``, a vector, or
        ``(vector, mask)``; a marking reaches it when it holds at least those tokens.
    all_paths:
        List every shortest (``by="count"``) or cheapest (``by="cost"``) path, in
        transition order, up to ``max_paths``; otherwise only the first.
    by:
        ``"count"`` fewest actions (breadth-first) or ``"cost"`` cheapest by
        :attr:`Transition.cost` (A*/Dijkstra).
    max_states, timeout, max_memory:
        Budgets: markings to expand, seconds, bytes the search's arrays may take.
        Hitting one raises BudgetExceeded (so does NumPy running out of memory).

    Returns
    -------
    PlanResult
        ``paths == [[]]`` when ``source`` already reaches the target.

    Raises
    ------
    NoPath
        The target is unreachable (the message says how much was explored; the exception
        carries ``explored``).
    BudgetExceeded
        A budget ran out first.
    InputError
        Malformed markings, both ``target`` and ``cover``, or no target and no goal.
    """
    if by not in ("count", "cost"):
        raise InputError(f"unknown plan order {by!r} (use 'count' or 'cost')")
    if max_paths < 1:
        raise InputError("max_paths must be at least 1")
    src_vec = _vector(net, source, "source")
    tgt = make_target(net, target, cover)
    budget = Budget.checked(max_states, timeout, max_memory)
    comp = _compile(net)
    src = tuple(int(x) for x in src_vec)

    if tgt.satisfied_by(src):
        return _result(comp, src_vec, tgt, by, [[]], 0, True, "none", 1)
    blocked = _static_block(net, comp, src_vec, tgt)
    if blocked:
        raise _no_path(blocked, 0)
    uniform = len(set(comp.costs)) <= 1 and (not comp.costs or comp.costs[0] > 0)
    try:
        if by == "count" or uniform:
            found = _plan_by_count(comp, src, tgt, all_paths, max_paths, budget)
        else:
            found = _plan_by_cost(comp, src, tgt, all_paths, max_paths, budget)
    except MemoryError:
        raise BudgetExceeded("memory budget hit: the machine ran out of memory before a "
                             "plan was found") from None
    return _result(comp, src_vec, tgt, by, *found)


def _result(comp: _Compiled, src_vec: np.ndarray, tgt: Target, by: str,
            paths: list[list[int]], explored: int, complete: bool, method: str,
            seen: int) -> PlanResult:
    """The PlanResult with transition ids for the choosable indices of ``paths``."""
    named = [[comp.ids[j] for j in p] for p in paths]
    cost = float(sum(comp.costs[j] for j in paths[0]))
    return PlanResult(source=src_vec, target=tgt, paths=named, explored=explored,
                      complete=complete, by=by, method=method, cost=cost, seen=seen)


def _plan_by_count(comp: _Compiled, src: tuple[int, ...], tgt: Target, all_paths: bool,
                   max_paths: int, budget: Budget
                   ) -> tuple[list[list[int]], int, bool, str, int]:
    """Shortest paths by breadth-first search: (paths, explored, complete, method, seen)."""
    layers, hits, explored, seen = _bfs(comp, src, tgt, all_paths, budget)
    method = "bfs" if len(layers) <= 1 or isinstance(layers[-1].parent, list) \
        else "bfs+numpy"
    if not hits:
        raise _no_path(_all_of(explored), explored)
    if all_paths:
        paths, complete = _all_bfs_paths(layers, hits, max_paths)
    else:
        paths, complete = [_first_path(layers, hits[0])], True
    return paths, explored, complete, method, seen


def _plan_by_cost(comp: _Compiled, src: tuple[int, ...], tgt: Target, all_paths: bool,
                  max_paths: int, budget: Budget
                  ) -> tuple[list[list[int]], int, bool, str, int]:
    """Cheapest paths: reachability first with the vectorised breadth-first search (an
    unreachable target is then refuted at NumPy speed instead of by a marking-at-a-time
    cost search), then A*/Dijkstra."""
    _layers, hits, first_explored, _seen = _bfs(comp, src, tgt, False, budget)
    if not hits:
        raise _no_path(_all_of(first_explored), first_explored)
    del _layers
    paths, complete, explored, seen, _best, method = _dijkstra(comp, src, tgt, all_paths,
                                                              max_paths, budget)
    explored += first_explored
    if not paths:
        if not complete:  # the search skipped markings the lower bound ruled out
            why = (f"explored {explored} markings; the lower bound rules out every other "
                   f"successor")
        else:
            why = _all_of(explored)
        raise _no_path(why, explored)
    return paths, explored, complete, method, seen

