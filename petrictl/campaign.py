"""Fault campaigns: many episodes with random faults, a simulated teacher, rounds of learning.

:func:`run_campaign` runs ``rounds`` rounds; round r runs its episodes in parallel (a local
process pool under ``spawn``, one PyBullet DIRECT client per process, or Ray tasks) against
the current net, then merges the round's lessons (:func:`merge_lesson`: identical lessons
give one subnet, each passes the recovery check against the net before it, a lesson that
conflicts with an earlier one is kept out and reported) and round r+1 uses the merged net.

Each episode's seed comes from ``(seed, round, episode)`` alone, and its faults from that
seed, so the same campaign seed gives the same episodes and the same per-episode results
whatever the engine and the number of workers. The directory (docs/formats.md, "Campaign
directories")::

    DIR/episodes.jsonl           one whole fsynced line per finished episode (append-only)
    DIR/episodes/NNNN/           perturb.yaml (replayable), run.jsonl, lessons/, net.yaml,
                                 video.mp4 (with ``record``), run.mcap (``log_format``)
    DIR/net.yaml                 the final net, its merges in net.yaml.history.jsonl
    DIR/summary.json             the campaign's facts, per-round curve, per-fault outcomes
    DIR/curve.png|svg, faults.png|svg, lessons.png|svg

``resume`` keeps every whole line of ``episodes.jsonl`` (a torn last line is cut off) and
runs only the episodes missing; the merges are recomputed from the lesson nets on disk, so
the result is that of an uninterrupted campaign.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import shutil
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from petrictl.analysis.soundness import recovery_check
from petrictl.errors import InputError
from petrictl.fsutil import atomic_write, fsync_dir
from petrictl.io import read_net, write_net
from petrictl.io.yamlio import data_to_net, net_to_data
from petrictl.learn.history import commit, history_paths, net_bytes
from petrictl.net import Net
from petrictl.run.loop import Limits
from petrictl.run.mcaplog import require_libraries, write_mcap
from petrictl.run.session import (
    RECORD_EVERY,
    SessionConfig,
    make_session_world,
    resolve_world,
    run_session,
)
from petrictl.run.teacher import TeachPolicy, parse_teach, teacher
from petrictl.scenario.faults import draw_faults, load_faults
from petrictl.scenario.perturbation import perturbations_from_data
from petrictl.scenario.scene import Scene, load_scene

#: The default world (PyBullet), and the same world filming each episode (``record``).
SIM_WORLD = "petrictl.run.session:sim_world"

__all__ = ["CampaignConfig", "CampaignResult", "episode_seed", "merge_lesson",
           "plan_episodes", "run_campaign", "run_episode"]


@dataclass
class CampaignConfig:
    """What a campaign runs: net and scene files, fault model file, sizes, seed, teacher."""

    net: str
    scene: str
    faults: str
    out: str
    episodes: int = 40
    rounds: int = 4
    workers: int = 1
    engine: str = "local"
    address: str | None = None
    seed: int = 0
    teach: str = "always"
    resume: bool = False
    sense: str = "camera"
    learn_from: str = "video"
    limits: Limits = field(default_factory=lambda: CampaignConfig.default_limits())
    world_factory: str = SIM_WORLD
    record: bool = False
    generalise: bool = True
    @staticmethod
    def default_limits() -> Limits:
        """A campaign episode's bounds (the belief's confidence is the run's default)."""
        return Limits(max_actions=12, attempts_per_error=2, max_lessons=2, wall_time=300.0)

    #: ``mcap``: each episode's run is also written as ``run.mcap`` (docs/formats.md, "MCAP
    #: run logs"); the JSON-lines ``run.jsonl`` stays, as reports and ``--resume`` read it.
    log_format: str = "jsonl"


@dataclass
class CampaignResult:
    """The campaign's summary (``summary.json``), its episodes, and whether it was cut short."""

    summary: dict[str, Any]
    episodes: list[dict[str, Any]]
    interrupted: bool = False


def episode_seed(seed: int, rnd: int, episode: int) -> int:
    """The run seed of episode ``episode`` of round ``rnd`` (depends on nothing else)."""
    return int(np.random.SeedSequence([seed, rnd, episode]).generate_state(1)[0] % (2**31))


def plan_episodes(total: int, rounds: int) -> list[int]:
    """Episodes per round: ``total`` split as evenly as it goes, earlier rounds first."""
    return [total // rounds + (1 if r < total % rounds else 0) for r in range(rounds)]


# ----- one episode (runs in a worker) ------------------------------------------------
_CACHE: dict[str, Any] = {}


def _scene(path: str) -> Any:
    """The scene of ``path``, loaded once per worker process."""
    if path not in _CACHE:

        _CACHE[path] = load_scene(path)
    return _CACHE[path]




def run_episode(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one episode from its task (plain data, picklable) and return its line for
    ``episodes.jsonl``. The worker writes the episode's files under ``task['dir']``."""

    t0, cpu0 = time.monotonic(), time.process_time()
    edir = Path(task["dir"])
    shutil.rmtree(edir / "lessons", ignore_errors=True)
    net = data_to_net(task["net_data"])
    plan = perturbations_from_data({"perturbations": task["perturbations"]})
    factory, options = task["world_factory"], {"campaign_round": task["round"],
                                               "campaign_episode": task["episode"]}
    # another world has no camera to film; the PyBullet one films as `run --record` does
    video = edir / "video.mp4" if task.get("record") and factory == SIM_WORLD else None
    config = SessionConfig(
        net=net, scene=_scene(task["scene"]), perturbations=plan, seed=task["seed"],
        sense=task["sense"], learn_from=task["learn_from"],
        on_unknown=teacher(TeachPolicy(**task["teach"]), task["episode"]),
        limits=Limits(**task["limits"]), log=edir / "run.jsonl", teach_dir=edir / "lessons",
        world_factory=factory, options=options, video=video, video_every=RECORD_EVERY,
        generalise=task["generalise"], mode=f"teacher {task['teach']['mode']}",
        scene_file=task["scene"], perturb_file=str(edir / "perturb.yaml"))
    result = run_session(config)
    mcap = None
    if task.get("log_format") == "mcap":
        write_mcap(edir / "run.mcap", result.events, video=video)
        mcap = f"{task['rel']}/run.mcap"
    lesson_net = None
    if result.learned:
        write_net(result.net, edir / "net.yaml")
        lesson_net = f"{task['rel']}/net.yaml"
    return {"round": task["round"], "episode": task["episode"], "index": task["index"],
            "seed": task["seed"], "faults": task["descriptions"],
            "fault_kinds": task["kinds"], "verdict": result.verdict,
            "reached_goal": result.reached_goal, "helped": bool(result.learned),
            "actions": len(result.actions), "transitions": list(result.actions),
            "lessons": len(result.learned), "reason": result.reason,
            "budget": result.budget, "lesson_net": lesson_net,
            **looks_again(result.events, config.limits.confidence),
            "log": f"{task['rel']}/run.jsonl", "perturb": f"{task['rel']}/perturb.yaml",
            **({"video": f"{task['rel']}/video.mp4"} if video is not None else {}),
            **({"mcap": mcap} if mcap is not None else {}),
            "seconds": round(time.monotonic() - t0, 3),
            "cpu_seconds": round(time.process_time() - cpu0, 3)}


def looks_again(events: Sequence[Mapping[str, Any]], confidence: float) -> dict[str, int]:
    """How many looks the run took again (for the belief or an unseen object), and after
    how many of them the belief's likeliest marking reached ``confidence``."""
    again = [e for e in events if e.get("event") == "observation" and e.get("again")]
    sure = sum(bool(e.get("belief") and e["belief"]["markings"]
                    and e["belief"]["markings"][0]["p"] >= confidence) for e in again)
    return {"looks_again": len(again), "looks_again_sure": sure}


def _episode_safe(task: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`run_episode`, with a crash turned into a ``crashed`` line (never lost)."""
    try:
        return run_episode(task)
    except Exception as exc:  # a crash is the episode's outcome, said, not the campaign's end
        log = Path(task["dir"]) / "run.jsonl"
        if not log.is_file():  # the campaign directory's contract: every line has its log
            atomic_write(log, json.dumps({"event": "verdict", "reached_goal": False,
                                          "verdict": "crashed",
                                          "reason": f"{type(exc).__name__}: {exc}"}) + "\n")
        return {"round": task["round"], "episode": task["episode"], "index": task["index"],
                "seed": task["seed"], "faults": task["descriptions"],
                "fault_kinds": task["kinds"], "verdict": "crashed", "reached_goal": False,
                "helped": False, "actions": 0, "transitions": [], "lessons": 0,
                "reason": f"{type(exc).__name__}: {exc}", "budget": None, "lesson_net": None,
                "log": f"{task['rel']}/run.jsonl", "perturb": f"{task['rel']}/perturb.yaml",
                "seconds": 0.0, "cpu_seconds": 0.0}


# ----- merging lessons ---------------------------------------------------------------
def _signature(net: Net, tid: str) -> tuple[Any, ...]:
    """A transition by what it does, independent of ids: kind, action, the states it takes
    and gives (so the same lesson learned in two episodes has one signature)."""
    t = net.transition(tid)

    def states(arcs: Mapping[str, int]) -> tuple[Any, ...]:
        return tuple(sorted((json.dumps(net.place(p).state.to_dict(), sort_keys=True), w)
                            for p, w in arcs.items()))

    action = None if t.action is None else json.dumps(t.action.to_dict(), sort_keys=True)
    return (t.kind, action, t.outcome_of, states(net.preset(tid)), states(net.postset(tid)))


def _fresh(prefix: str, taken: set[str]) -> str:
    """The first id ``prefix``N not in ``taken`` (and reserves it)."""
    n = 1
    while f"{prefix}{n}" in taken:
        n += 1
    taken.add(f"{prefix}{n}")
    return f"{prefix}{n}"


def merge_lesson(current: Net, base: Net, lesson: Net) -> tuple[Net, str, str]:
    """Merge what ``lesson`` (an episode's final net, grown from ``base``) added into
    ``current``: ``(net, status, detail)`` with status ``merged``, ``duplicate`` (every
    transition is in ``current`` already), ``conflict`` (a learned recovery takes the
    same states as a recovery of ``current`` but gives others) or ``refused`` (the recovery check
    fails); the net is ``current`` unless merged."""

    new = [t.id for t in lesson.transitions if t.id not in base.transition_ids]
    have = {_signature(current, t.id): t.id for t in current.transitions}
    todo = [t for t in new if _signature(lesson, t) not in have]
    if not todo:
        return current, "duplicate", "the same lesson is in the net already"
    # two recoveries from the same states to different ones: which one to plan with?
    by_input = {s[3]: (tid, s[4]) for s, tid in have.items() if s[0] == "recovery"}
    for tid in todo:
        sig = _signature(lesson, tid)
        clash = by_input.get(sig[3]) if sig[0] == "recovery" else None
        if clash is not None and clash[1] != sig[4]:
            return current, "conflict", (f"{tid} takes the states of {clash[0]} but gives "
                                         f"others")
    merged = _graft(current, lesson, todo)
    goal = None if current.goal is None else merged.vector(current.marking_dict(current.goal))
    report = recovery_check(merged, current, goal=goal)
    if not report.sound:
        return current, "refused", "; ".join(f"{v.rule}: {v.message}"
                                             for v in report.violations)
    return merged, "merged", f"added {len(todo)} transition(s)"


def _graft(current: Net, lesson: Net, tids: Sequence[str]) -> Net:
    """``current`` with the lesson's transitions ``tids`` and the places they need (by
    state), under fresh ids."""
    b = current.to_builder()
    taken = set(current.place_ids) | set(current.transition_ids)
    by_state = {p.state: p.id for p in current.places if p.state is not None}
    ids: dict[str, str] = {}

    def place(pid: str) -> str:
        st = lesson.place(pid).state
        if st not in by_state:
            by_state[st] = _fresh("p", taken)
            b.add_place(by_state[st], name=lesson.place(pid).name, state=st)
        return by_state[st]

    for tid in tids:
        t = lesson.transition(tid)
        ids[tid] = _fresh("t", taken)
        b.add_transition(ids[tid], name=t.name, kind=t.kind, action=t.action,
                         outcome_of=ids.get(t.outcome_of, t.outcome_of), cost=t.cost,
                         motion=t.motion_model)
        for p, w in lesson.preset(tid).items():
            b.add_arc(place(p), ids[tid], w)
        for p, w in lesson.postset(tid).items():
            b.add_arc(ids[tid], place(p), w)
    return b.build()


# ----- the directory -----------------------------------------------------------------
def _read_lines(path: Path) -> list[dict[str, Any]]:
    """The whole lines of ``episodes.jsonl``; a torn last line (a crash mid-write) is cut
    off the file, so appending goes on after the last whole line."""
    if not path.is_file():
        return []
    data = path.read_bytes()
    keep = data[:data.rfind(b"\n") + 1]
    if len(keep) != len(data):
        with open(path, "r+b") as f:
            f.truncate(len(keep))
            os.fsync(f.fileno())
    out = []
    for line in keep.decode("utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a line cut by a crash and then overwritten cannot be trusted
    return out


def _append_line(path: Path, record: Mapping[str, Any]) -> None:
    """Append one whole line and fsync it: a finished episode is never lost."""
    data = (json.dumps(record, sort_keys=True) + "\n").encode("utf-8")
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)


def _tasks(config: CampaignConfig, rnd: int, count: int, first: int, net: Net,
           model: Any, regions: Sequence[str], policy: Any) -> list[dict[str, Any]]:
    """The round's episode tasks (plain data), each with its perturbation file written."""

    out = []
    for e in range(1, count + 1):
        seed = episode_seed(config.seed, rnd, e)
        entries, kinds = draw_faults(model, np.random.default_rng(seed), net, regions)
        index = first + e
        rel = f"episodes/{index:04d}"
        edir = Path(config.out) / rel
        edir.mkdir(parents=True, exist_ok=True)
        header = (f"# campaign round {rnd}, episode {e}: replay with\n# petrictl run NET "
                  f"--scene {config.scene} --perturb {rel}/perturb.yaml --seed {seed}\n"
                  f"# (NET: the net of round {rnd}, rounds/r{rnd}.yaml)\n")
        atomic_write(edir / "perturb.yaml", header + yaml.safe_dump(
            {"perturbations": entries}, sort_keys=False, default_flow_style=None))
        plan = perturbations_from_data({"perturbations": entries})
        out.append({"round": rnd, "episode": e, "index": index, "seed": seed, "rel": rel,
                    "dir": str(edir), "net_data": net_to_data(net), "scene": config.scene,
                    "perturbations": entries, "kinds": kinds,
                    "descriptions": [p.describe() for p in plan.items],
                    "sense": config.sense, "learn_from": config.learn_from,
                    "teach": {"mode": policy.mode, "budget": policy.budget},
                    "limits": asdict(config.limits), "world_factory": config.world_factory,
                    "record": config.record, "generalise": config.generalise,
                    "log_format": config.log_format})
    return out


# ----- engines -----------------------------------------------------------------------
def _local(tasks: Sequence[Mapping[str, Any]], workers: int) -> Iterator[dict[str, Any]]:
    """The episodes' lines as they finish, on a spawn process pool (in this process for
    one worker)."""
    if workers <= 1:
        for task in tasks:
            yield _episode_safe(task)
        return
    pool = _POOL.get("pool")
    if pool is None:  # one pool for all rounds: its workers keep their simulator clients
        pool = _POOL["pool"] = ProcessPoolExecutor(
            max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_ignore_sigint)
    try:
        futures = [pool.submit(_episode_safe, t) for t in tasks]
        for fut in as_completed(futures):
            yield fut.result()
    except BaseException:  # Ctrl-C (or the consumer stopped): end the workers now
        _POOL.pop("pool", None)
        workers_now = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in workers_now:
            proc.terminate()
        raise


#: The campaign's local process pool, made by the first round that needs one.
_POOL: dict[str, ProcessPoolExecutor] = {}


def _pool_shutdown() -> None:
    """End the local pool's workers once the campaign is over."""
    pool = _POOL.pop("pool", None)
    if pool is not None:
        pool.shutdown(wait=True)


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the campaign, which ends them and writes the summary."""

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _ray(tasks: Sequence[Mapping[str, Any]], workers: int, address: str | None
         ) -> Iterator[dict[str, Any]]:
    """The episodes' lines as they finish, as Ray tasks (local Ray, or ``address``)."""
    if not address:  # a Ray of our own: none of the control plane's telemetry, which on a
        for key, value in _QUIET_RAY.items():  # small machine takes CPU from the episodes
            os.environ.setdefault(key, value)  # (read when ray is imported; yours win)
    try:
        import ray
    except ImportError:
        raise InputError("--engine ray needs Ray: pip install 'petrictl[ray]'") from None
    if not ray.is_initialized():
        _RAY["started"] = True
        # the workers import what this process imports (a world factory of the tests)
        env = {"env_vars": {"PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}}
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=max(1, workers), log_to_driver=False, include_dashboard=False,
                     runtime_env=env)
    remote = ray.remote(num_cpus=1)(_episode_safe)
    pending = [remote.remote(dict(t)) for t in tasks]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield ray.get(done[0])


#: Ray settings for a local Ray the campaign starts: no task events, metrics or event
#: statistics (the dashboard is off too), which nobody reads during a campaign.
_QUIET_RAY = {"RAY_task_events_report_interval_ms": "0", "RAY_enable_metrics_collection": "0",
              "RAY_event_stats": "0", "RAY_USAGE_STATS_ENABLED": "0"}

#: Whether this process started Ray (then the campaign shuts it down at its end).
_RAY: dict[str, bool] = {"started": False}


def _ray_shutdown() -> None:
    """Shut down the Ray this process started, once the campaign is over."""
    if _RAY["started"]:
        import ray

        ray.shutdown()
        _RAY["started"] = False


def _engine(config: CampaignConfig, tasks: Sequence[Mapping[str, Any]]
            ) -> Iterator[dict[str, Any]]:
    if config.engine == "ray":
        return _ray(tasks, config.workers, config.address)
    return _local(tasks, config.workers)


# ----- the campaign ------------------------------------------------------------------
#: Settings that must match when a campaign is resumed (the others may change).
_FIXED = ("net", "scene", "faults", "episodes", "rounds", "seed", "teach", "sense",
          "learn_from", "world_factory", "generalise")


def _settings(config: CampaignConfig) -> dict[str, Any]:
    return {k: getattr(config, k) for k in _FIXED} | {"limits": asdict(config.limits)}


def _open_dir(config: CampaignConfig) -> list[dict[str, Any]]:
    """Make (or, with ``resume``, reopen) the directory; the lines already finished."""
    out = Path(config.out)
    settings_path = out / "campaign.json"
    if settings_path.is_file() and not config.resume:
        raise InputError("the directory holds a campaign already: --resume continues it, "
                         "or give another -o", source=str(out))
    try:
        (out / "rounds").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the directory: {exc.strerror or exc}",
                         source=str(out)) from None
    if settings_path.is_file():
        old = json.loads(settings_path.read_text(encoding="utf-8"))
        changed = sorted(k for k, v in _settings(config).items() if old.get(k) != v)
        if changed:
            raise InputError(f"--resume with other settings than the campaign's "
                             f"({', '.join(changed)})", source=str(settings_path))
    else:
        atomic_write(settings_path, json.dumps(_settings(config), indent=2) + "\n")
    return _read_lines(out / "episodes.jsonl")


def _merge_round(net: Net, lines: Sequence[Mapping[str, Any]], out: Path
                 ) -> tuple[Net, list[dict[str, Any]], list[tuple[Net, dict[str, Any]]]]:
    """Merge the round's lessons into ``net`` in episode order: the merged net, the merge
    records, and each merge's net with its record (the history commits every one)."""
    base, records, grafts = net, [], []
    for line in sorted(lines, key=lambda x: x["episode"]):
        if not line.get("lesson_net"):
            continue
        lesson = read_net(out / line["lesson_net"])
        net, status, detail = merge_lesson(net, base, lesson)
        records.append({"round": line["round"], "episode": line["episode"],
                        "status": status, "detail": detail})
        if status == "merged":
            grafts.append((net, records[-1]))
    return net, records, grafts


def _write_final(out: Path, base_file: str, base: Net, nets: Sequence[tuple[Net, dict]]
                 ) -> None:
    """``DIR/net.yaml``: the base net, then each merge committed with its history record."""

    path = out / "net.yaml"
    jsonl, store = history_paths(path)
    for p in (path, jsonl):
        p.unlink(missing_ok=True)
    shutil.rmtree(store, ignore_errors=True)
    write_net(base, path)
    for net, record in nets:
        commit(path, net_bytes(net, ".yaml"), {
            "source": f"campaign round {record['round']}, episode {record['episode']}",
            "detail": record["detail"], "base": base_file})


def _check_world(config: CampaignConfig, net: Net, scene: Scene) -> None:
    """Refuse a ``--world`` that cannot be loaded, or whose world does not speak the
    protocol, before any episode (InputError, exit 2; an episode would only crash). An
    outside world is made once for the check, not entered; the built-in PyBullet world is
    known to speak it and is not started for nothing."""
    spec = config.world_factory
    if spec == SIM_WORLD:
        return
    make_session_world(SessionConfig(net=net, scene=scene, sense=config.sense,
                                     learn_from=config.learn_from, world_factory=spec,
                                     generalise=config.generalise))


def run_campaign(config: CampaignConfig,
                 progress: Callable[[int, int, Mapping[str, Any]], None] | None = None
                 ) -> CampaignResult:
    """Run (or resume) the campaign of ``config``; returns its summary and episodes.

    ``progress(done, total, line)`` is called as each episode finishes. Ctrl-C ends the
    campaign with a summary of what finished (``interrupted``); finished episodes are on
    disk and ``resume`` goes on from them.
    """

    t0 = time.monotonic()
    # a registered world's name becomes its MODULE:FACTORY: what the workers import, and
    # what the campaign's settings record (so --resume compares like with like)
    config = replace(config, world_factory=resolve_world(config.world_factory))
    if config.log_format == "mcap":
        require_libraries()
    if config.episodes < 1 or config.rounds < 1 or config.rounds > config.episodes:
        raise InputError("a campaign needs episodes >= rounds >= 1")
    base = read_net(config.net)
    model, scene = load_faults(config.faults), load_scene(config.scene)
    _check_world(config, base, scene)
    policy = parse_teach(config.teach)
    out = Path(config.out)
    done = {(x["round"], x["episode"]): x for x in _open_dir(config)}
    sizes = plan_episodes(config.episodes, config.rounds)
    net, merges, grafts, first, interrupted = base, [], [], 0, False
    try:
        for rnd, count in enumerate(sizes, start=1):
            write_net(net, out / "rounds" / f"r{rnd}.yaml")
            tasks = [t for t in _tasks(config, rnd, count, first, net, model,
                                       list(scene.regions), policy)
                     if (rnd, t["episode"]) not in done]
            lines = _engine(config, tasks)
            try:
                for line in lines:
                    _append_line(out / "episodes.jsonl", line)
                    done[(rnd, line["episode"])] = line
                    if progress is not None:
                        progress(len(done), config.episodes, line)
            finally:
                lines.close()
            net, records, merged = _merge_round(
                net, [x for x in done.values() if x["round"] == rnd], out)
            merges += records
            grafts += merged
            first += count
    except KeyboardInterrupt:
        interrupted = True
        # the file is the record: a Ctrl-C between appending a line and noting it must
        # not leave a finished episode out of the summary
        done = {(x["round"], x["episode"]): x for x in _read_lines(out / "episodes.jsonl")}
    finally:
        _pool_shutdown()
        _ray_shutdown()
    fsync_dir(out)
    _write_final(out, config.net, base, grafts)
    episodes = sorted(done.values(), key=lambda x: (x["round"], x["episode"]))
    summary = summarize(config, episodes, merges, net)
    summary["run"] = {"engine": config.engine, "workers": config.workers,
                      "seconds": round(time.monotonic() - t0, 2), "interrupted": interrupted}
    atomic_write(out / "summary.json", json.dumps(summary, indent=2, sort_keys=True) + "\n")
    if episodes:
        draw_pictures(out, summary)
    return CampaignResult(summary, episodes, interrupted)


def _outcome(line: Mapping[str, Any]) -> str:
    """alone, after teaching, needs help or failed."""
    if line["reached_goal"]:
        return "after teaching" if line["helped"] else "alone"
    return "needs help" if line["verdict"] == "needs help" else "failed"


OUTCOMES = ("alone", "after teaching", "needs help", "failed")


def summarize(config: CampaignConfig, episodes: Sequence[Mapping[str, Any]],
              merges: Sequence[Mapping[str, Any]], net: Net) -> dict[str, Any]:
    """``summary.json`` without its ``run`` part: nothing in it depends on the engine,
    the worker count or an interruption that was resumed."""
    per_round = []
    for rnd in range(1, config.rounds + 1):
        eps = [e for e in episodes if e["round"] == rnd]
        counts = Counter(_outcome(e) for e in eps)
        per_round.append({"round": rnd, "episodes": len(eps),
                          **{k: counts.get(k, 0) for k in OUTCOMES},
                          "alone_rate": round(counts.get("alone", 0) / len(eps), 4)
                          if eps else None,
                          "merged": sum(m["status"] == "merged" for m in merges
                                        if m["round"] == rnd)})
    by_fault: dict[str, Counter] = {}
    for e in episodes:
        for kind in sorted(set(e.get("fault_kinds") or ["none"])):
            by_fault.setdefault(kind, Counter())[_outcome(e)] += 1
    return {"name": Path(config.out).name, "net": config.net, "scene": config.scene,
            "faults": config.faults, "seed": config.seed, "teach": config.teach,
            "episodes": config.episodes, "rounds": config.rounds,
            "finished": len(episodes), "per_round": per_round,
            "by_fault": {k: dict(sorted(v.items())) for k, v in sorted(by_fault.items())},
            "verdicts": dict(sorted(Counter(e["verdict"] for e in episodes).items())),
            "looks_again": {"total": sum(e.get("looks_again", 0) for e in episodes),
                            "sure": sum(e.get("looks_again_sure", 0) for e in episodes)},
            "merges": list(merges), "final_net": "net.yaml",
            "places": net.n_places, "transitions": net.n_transitions}


def draw_pictures(out: Path, summary: Mapping[str, Any]) -> list[str]:
    """The learning curve, outcomes per fault kind and lessons per round, PNG and SVG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"alone": "#116329", "after teaching": "#4a9eda", "needs help": "#d29922",
               "failed": "#cf222e"}
    rounds = [r for r in summary["per_round"] if r["episodes"]]
    written = []
    figs = {}
    fig, ax = plt.subplots(figsize=(6, 3.6))
    xs = [r["round"] for r in rounds]
    for k in OUTCOMES:
        ax.plot(xs, [r[k] / r["episodes"] for r in rounds], marker="o", label=k,
                color=colours[k])
    ax.set(xlabel="round", ylabel="share of episodes", ylim=(-0.02, 1.02),
           title="learning curve")
    ax.set_xticks(xs)
    ax.legend(fontsize=8)
    figs["curve"] = fig
    fig, ax = plt.subplots(figsize=(6, 3.6))
    kinds = list(summary["by_fault"])
    bottom = np.zeros(len(kinds))
    for k in OUTCOMES:
        vals = np.array([summary["by_fault"][f].get(k, 0) for f in kinds], dtype=float)
        ax.bar(kinds, vals, bottom=bottom, label=k, color=colours[k])
        bottom += vals
    ax.set(ylabel="episodes", title="outcomes per fault kind")
    ax.legend(fontsize=8)
    figs["faults"] = fig
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.bar(xs, [r["merged"] for r in rounds], color="#4a9eda")
    ax.set(xlabel="round", ylabel="lessons merged", title="lessons learned per round")
    ax.set_xticks(xs)
    figs["lessons"] = fig
    for name, fig in figs.items():
        fig.tight_layout()
        for ext in ("png", "svg"):
            target = out / f"{name}.{ext}"
            tmp = target.with_name(f".{target.name}.tmp")
            fig.savefig(tmp, format=ext, dpi=100, metadata={"Date": None} if ext == "svg"
                        else None)
            os.replace(tmp, target)
            written.append(str(target))
        plt.close(fig)
    return written
