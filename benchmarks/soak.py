"""Soak test of the executor, judged honestly: many runs in the simulated world with random
perturbations, every observation of every run checked against the simulator's ground truth.

Each episode draws, from the seed, up to three perturbations of the task: the person moves a
random block to a random region (before the run or after a random action), the robot puts its
block down offset and turned (a misplacement), or a grasp slips. The robot runs with the camera
(clean, or ``--noise realistic``: a consumer RGB-D camera's noise, light and lost depth) and
``--on-unknown stop``. Each episode runs in a process of its own, so a crash is caught and a
run that never ends is stopped (``--hang-after``) and counted, and ``--workers`` run side by side.

Every look the robot takes is judged against the ground truth abstracted the same way
(:meth:`SimWorld.truth`): *right*, *false known* (the camera gave a known marking that is not
the true one — the robot believes a wrong state), *unseen* (the camera could not decide a state
the truth knows: safe, but it costs a stop) or *unknown* (both unknown). The comparison is
strict: a block turned past the abstraction's threshold is a different state, whether or not
the camera can see the turn (those are counted apart, "of which a turn only").

With a belief (``--confidence``, the run's default; 0: the camera's verdict alone) a look is
judged by what the robot decided on: its belief's likeliest marking where that reached the
confidence, else the camera's verdict. Each look also keeps its likeliest markings with their
probabilities and whether each is the truth (``benchmarks/belief.py`` bins them), and the
looks taken again are counted with their outcome (the belief sure afterwards, and right).

The end of a run is judged the same way, by the referee's own truth chain: the ground truth
abstracted with the referee's last truth as the hysteresis prior, never the robot's camera
states (which would lean the truth toward what the camera saw near a region edge, a contact
or the turn threshold). ``--episode K`` runs only episode K of the seed (the same world and
perturbations as in the whole soak), to replay one. An episode ends in exactly one of:

* ``goal``: the robot said "goal reached" and the ground truth holds the goal;
* ``wrong-goal``: the robot said "goal reached" and the ground truth does not hold it (the
  soak fails: exit 1, as for a false-known look, a crash or a hang);
* ``stopped-right``: "needs help" on a genuinely unknown state (the truth finds exactly the
  objects the camera named in states the net does not know);
* ``stopped-wrong``: "needs help" otherwise (the truth was a known marking, or other objects);
* ``gave-up``: any other verdict (a budget, the attempts at an error used up);
* ``crash``: an exception; ``hang``: stopped after ``--hang-after`` seconds.

An episode "leads only to known states" when the ground truth was a known marking at every
look: the acceptance rate is the share of those that reach the goal. A *knock* is an object
other than the one carried that the robot's skill moved by more than 2 cm or 10 degrees: the
poses are taken just before and just after the skill itself, so the person's moves in the same
step (before or after it) are neither blamed on the robot nor hide a knock of the robot; each
object knocked counts once per action. A *touch*, counted beside, is any contact during the
skill of the arm, or of the carried block, with an object other than the carried one, the
supports it is put on, and what it already touched. Usage::

    python benchmarks/soak.py --episodes 50 --seed 1 --workers 2
    python benchmarks/soak.py --episodes 5 --json
    python benchmarks/soak.py --seed 5 --episode 7 --noise realistic
    python benchmarks/soak.py --episodes 200 --noise realistic --workers 2
    python benchmarks/soak.py --learned /tmp/learned/net.yaml --episodes 20
    python benchmarks/soak.py --episodes 20 --seed 1 --workers 2 \\
        --results benchmarks/results/soak-20.txt
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import tempfile
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))  # _results, also when loaded from a test

from _results import add_option, recorded  # noqa: E402

from petrictl.fsutil import atomic_write  # noqa: E402
from petrictl.io import read_net  # noqa: E402
from petrictl.net import Action, Net, ObjectState, Transition  # noqa: E402
from petrictl.run.log import RunLog, library_versions  # noqa: E402
from petrictl.run.loop import (  # noqa: E402
    DEFAULT_CONFIDENCE,
    ActionOutcome,
    Limits,
    Observation,
    execute,
    observe_marking,
)
from petrictl.run.referee import classify  # noqa: E402
from petrictl.scenario.perturbation import Perturbation, perturbations_from_data  # noqa: E402
from petrictl.scenario.scene import load_scene, with_noise  # noqa: E402
from petrictl.scenario.script import DemoScript  # noqa: E402

NET = ROOT / "nets" / "blocks3" / "net.yaml"
SCENE = ROOT / "nets" / "blocks3" / "scene.yaml"
OUTCOMES = ("goal", "wrong-goal", "stopped-right", "stopped-wrong", "gave-up", "crash", "hang")
KNOCK_METRES = 0.02
KNOCK_DEGREES = 10.0


def draw_perturbations(rng: np.random.Generator, objects: Sequence[str],
                       regions: Sequence[str]) -> list[dict[str, Any]]:
    """Up to three random perturbations of the blocks task (see the module text)."""
    out: list[dict[str, Any]] = []
    for _ in range(int(rng.integers(0, 4))):
        kind = rng.choice(["move", "move", "misplace", "slip"])
        action = int(rng.integers(1, 4))
        if kind == "move":
            move = {"object": str(rng.choice(objects)), "to": str(rng.choice(regions))}
            when = "before" if rng.random() < 0.2 else "after"
            entry: dict[str, Any] = {"when": when, "move": [move]}
            if when == "after":
                entry["action"] = action
        elif kind == "misplace":
            entry = {"when": "during", "action": action,
                     "misplace": {"offset": [round(float(rng.uniform(-0.03, 0.03)), 3),
                                             round(float(rng.uniform(-0.03, 0.03)), 3)],
                                  "yaw": round(float(rng.uniform(0.0, 25.0)), 1)}}
        else:
            entry = {"when": "during", "action": action, "slip": True}
        out.append(entry)
    return out


def without_pose(obs: Observation, net: Net) -> Observation:
    """``obs`` with every ``pose`` quality dropped: what is left when a turn is not seen."""
    return observe_marking(net, {o: None if s is None else replace(s, attrs=())
                                 for o, s in obs.states.items()})


def judge_look(net: Net, seen: Observation, truth: Observation) -> str:
    """One look judged against the truth: right, false-known, false-known-turn, unseen, unknown.

    ``false-known-turn`` is a false known marking that differs from the truth only by a
    block's turn (the ``pose`` quality); it is a false known marking all the same.
    """
    if seen.marking is None:
        return "unseen" if truth.marking is not None else "unknown"
    if truth.marking is not None and np.array_equal(seen.marking, truth.marking):
        return "right"
    plain = without_pose(truth, net)
    if plain.marking is not None and np.array_equal(seen.marking, plain.marking):
        return "false-known-turn"
    return "false-known"


def _moved(before: tuple[np.ndarray, np.ndarray], after: tuple[np.ndarray, np.ndarray]) -> bool:
    """True when a body moved more than the knock thresholds between two poses."""
    if float(np.linalg.norm(after[0] - before[0])) > KNOCK_METRES:
        return True
    dot = min(1.0, abs(float(np.dot(before[1], after[1]))))
    return float(np.degrees(2.0 * np.arccos(dot))) > KNOCK_DEGREES


class JudgedWorld:
    """The simulated world, with a referee beside the robot: every look is also taken on the
    ground truth and judged, and every action is checked for knocks into other objects.

    The robot's loop sees only what the inner world gives it; the truth is read after the
    camera's look, from the same resting world, and never reaches the loop.
    """

    def __init__(self, inner: Any, net: Net) -> None:
        self.inner, self.net = inner, net
        self.looks: list[dict[str, Any]] = []
        self.actions = 0
        self.knocks: list[dict[str, Any]] = []
        self.touches: list[dict[str, Any]] = []
        self._truth_prev: Mapping[str, ObjectState | None] | None = None
        self._skill_effect: dict[str, Any] | None = None
        robot = inner.robot
        robot.pick_and_place = self._measured(robot.pick_and_place)

    def _measured(self, skill: Any) -> Any:
        """The robot's skill, with what it did to the other objects recorded: which it moved
        (poses just before and after the skill) and which it touched (contacts every step)."""

        def measured(obj: str, placement: Any, **kwargs: Any) -> Any:
            w = self.inner.world
            ids = {w.object_id(n): n for n in w.object_names if n != obj}
            with w.referee():  # the skill runs sealed: the referee may read the truth
                spared = set(w.contacts(obj)) | set(placement.on)  # touching, put on
                before = w.poses()
            block, touched = w.object_id(obj), set()

            def hook() -> None:
                for body, skip in ((w.robot, ()), (block, spared)):
                    for c in w.p.getContactPoints(bodyA=body):
                        name = ids.get(c[2])
                        if name is not None and name not in skip:
                            touched.add(name)

            remove = w.add_step_hook(hook)
            try:
                return skill(obj, placement, **kwargs)
            finally:
                remove()
                with w.referee():
                    after = w.poses()
                self._skill_effect = {
                    "knocked": [o for o in before if o != obj and _moved(before[o], after[o])],
                    "touched": sorted(touched)}

        return measured

    def observe(self) -> dict[str, ObjectState | None]:
        states = self.inner.observe()
        truth_states = self.inner.truth(previous=self._truth_prev)
        self._truth_prev = truth_states
        seen, truth = observe_marking(self.net, states), observe_marking(self.net, truth_states)
        self.looks.append({"verdict": judge_look(self.net, seen, truth),
                           "truth_known": truth.marking is not None,
                           "seen": sorted(seen.places.values()),
                           "truth": sorted(truth.places.values()),
                           "truth_unknown": sorted(truth.unknown)})
        return states

    def belief(self) -> Any:
        """The robot's own belief of its last look (the inner world's)."""
        return self.inner.belief()

    def remember_look(self) -> None:
        """The inner world keeps where its last look saw each object (the loop calls it
        once a look): without it the robot's belief would see no motion and hold no
        hidden block where it was last seen, unlike a run's."""
        self.inner.remember_look()

    def wait(self, seconds: float) -> None:
        self.inner.wait(seconds)

    def look_from(self, objects: Sequence[str]) -> str | None:
        """The inner world's look from a better viewpoint (the wrist camera)."""
        return self.inner.look_from(objects)

    def final_truth(self) -> Observation:
        """The truth at the end of the run, by the referee's own chain: the simulator's
        poses abstracted with the referee's last truth as the hysteresis prior, never the
        robot's camera states (which would lean the truth toward what the camera saw near
        a region edge, a contact or the turn threshold)."""
        return observe_marking(self.net, self.inner.truth(previous=self._truth_prev))

    def perform(self, transition: Transition, action: Action | None,
                motion_model: Mapping[str, Any] | None, *,
                perturbations: Sequence[Perturbation] = ()) -> ActionOutcome:
        self._skill_effect = None
        outcome = self.inner.perform(transition, action, motion_model,
                                     perturbations=perturbations)
        self.actions += 1
        effect = self._skill_effect or {"knocked": [], "touched": []}
        faults = sorted({p.kind for p in perturbations if p.kind != "move"})
        if effect["knocked"]:
            self.knocks.append({"transition": transition.id, "objects": effect["knocked"],
                                "faults": faults})
        if effect["touched"]:
            self.touches.append({"transition": transition.id, "objects": effect["touched"],
                                 "faults": faults})
        return outcome

    def teach(self, script: DemoScript) -> Any:
        return self.inner.teach(script)

    def intervene(self, perturbation: Perturbation) -> None:
        self.inner.intervene(perturbation)


def judge_beliefs(looks: list[dict[str, Any]], events: Sequence[Mapping[str, Any]],
                  confidence: float) -> None:
    """Each look judged by what the robot decided on: where its belief's likeliest marking
    reached ``confidence``, that marking (else the camera's verdict, judged already); each
    look also keeps its top markings with their probabilities and whether each is the
    truth (for benchmarks/belief.py), and whether it was a look again."""
    observed = [e for e in events if e.get("event") == "observation"]
    for look, e in zip(looks, observed, strict=False):
        belief = e.get("belief")
        look["again"] = bool(e.get("again"))
        if not belief:
            continue
        truth = look["truth"] if look["truth_known"] else None
        look["belief"] = [{"places": sorted(m["marking"]), "p": m["p"],
                           "right": sorted(m["marking"]) == truth} for m in belief["markings"]]
        top = belief["markings"][0] if belief["markings"] else None
        look["sure"] = bool(top and top["p"] >= confidence)
        if look["sure"] and sorted(top["marking"]) != look["seen"]:
            look["verdict"] = "right" if sorted(top["marking"]) == truth else "false-known"


def episode(k: int, seed: int, out: Path, sense: str, net_path: Path,
            noise: str = "clean", confidence: float = DEFAULT_CONFIDENCE) -> dict[str, Any]:
    """One run in a fresh simulated world (its camera's noise profile ``noise``, the
    robot acting at belief ``confidence``); returns its outcome, looks, knocks and
    seconds."""
    from petrictl.run.simworld import SimWorld  # pybullet: only in the episode's process

    net, scene = read_net(net_path), with_noise(load_scene(SCENE), noise)
    rng = np.random.default_rng([seed, k])
    items = draw_perturbations(rng, scene.object_names, tuple(scene.regions))
    log = RunLog(out / f"episode-{k:03d}.jsonl")
    events: list[dict[str, Any]] = []

    def listen(event: dict[str, Any]) -> None:
        events.append(event)
        log(event)

    row: dict[str, Any] = {"episode": k, "perturbations": items, "looks": [], "knocks": [],
                           "touches": [], "actions_performed": 0}
    t0 = time.monotonic()
    try:
        plan = perturbations_from_data({"perturbations": items})
        with SimWorld(scene, sense=sense, seed=seed * 1000 + k) as sim:
            world = JudgedWorld(sim, net)
            try:
                result = execute(net, world, perturbations=plan, on_unknown=None,
                                 limits=Limits(max_actions=15, attempts_per_error=2,
                                               wall_time=120, confidence=confidence),
                                 listener=listen,
                                 start={"seed": seed * 1000 + k, "versions": library_versions(),
                                        "options": {"soak": True, "sense": sense, "noise": noise,
                                             "confidence": confidence,
                                                    "perturbations": items}})
                truth = world.final_truth()
            finally:
                judge_beliefs(world.looks, events, confidence)
                row.update(looks=world.looks, knocks=world.knocks, touches=world.touches,
                           actions_performed=world.actions)
        log.flush()
        outcome, reason = classify(result, truth)
        row.update(outcome=outcome, verdict=result.verdict, reason=reason,
                   actions=result.actions, unused_perturbations=result.unused_perturbations)
    except Exception as exc:  # a crash is counted, explained, and the soak goes on
        row.update(outcome="crash", verdict="crash", reason=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc())
    row["seconds"] = round(time.monotonic() - t0, 3)
    row["log"] = str(log.path)
    return row


def _child(conn: Any, *args: Any) -> None:
    """Entry of an episode's process: run it and send the row back."""
    try:
        conn.send(episode(*args))
    finally:
        conn.close()


def run_all(args: argparse.Namespace, out: Path) -> list[dict[str, Any]]:
    """Run the episodes, ``args.workers`` processes at a time; a process that outlives
    ``args.hang_after`` seconds is stopped and its episode counted as a hang."""
    ctx = mp.get_context("spawn")
    todo = list(args.only) if args.only else list(range(args.episodes))
    running, rows = {}, []
    while todo or running:
        while todo and len(running) < args.workers:
            k = todo.pop(0)
            parent, child = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(child, k, args.seed, out, args.sense,
                                                    Path(args.learned or NET), args.noise,
                                                    args.confidence),
                               daemon=True)
            proc.start()
            child.close()
            running[k] = (proc, parent, time.monotonic())
        for k, (proc, conn, t0) in list(running.items()):
            row = _collect(k, proc, conn, t0, args.hang_after)
            if row is not None:
                del running[k]
                rows.append(row)
                print(f"episode {k:3d}: {row['outcome']:13s} {row['seconds']:6.1f} s  "
                      f"{row.get('verdict')}: {row.get('reason')}", file=sys.stderr)
        time.sleep(0.05)
    return sorted(rows, key=lambda r: r["episode"])


def _collect(k: int, proc: Any, conn: Any, t0: float, hang_after: float
             ) -> dict[str, Any] | None:
    """The finished episode's row, a hang or crash row, or None while it still runs."""
    elapsed = time.monotonic() - t0
    if conn.poll():
        try:
            row = conn.recv()
        except EOFError:
            row = None
        proc.join(5)
        if row is not None:
            return row
    elif proc.is_alive() and elapsed <= hang_after:
        return None
    if proc.is_alive():
        proc.kill()
        proc.join(5)
        return {"episode": k, "outcome": "hang", "verdict": "hang", "looks": [], "knocks": [],
                "actions_performed": 0, "seconds": round(elapsed, 3),
                "reason": f"still running after {hang_after:g} s; stopped"}
    return {"episode": k, "outcome": "crash", "verdict": "crash", "looks": [], "knocks": [],
            "actions_performed": 0, "seconds": round(elapsed, 3),
            "reason": f"the episode's process ended with code {proc.exitcode} and no result"}


def summarise(rows: Sequence[dict[str, Any]], args: argparse.Namespace,
              wall: float) -> dict[str, Any]:
    """The figures of the soak: outcomes, looks, knocks, rates and speed."""
    counts = {o: sum(r["outcome"] == o for r in rows) for o in OUTCOMES}
    looks = [look for r in rows for look in r["looks"]]
    judged = {v: sum(look["verdict"] == v for look in looks)
              for v in ("right", "false-known", "false-known-turn", "unseen", "unknown")}
    known_only = [r for r in rows if r["looks"] and r["outcome"] not in ("crash", "hang")
                  and all(look["truth_known"] for look in r["looks"])]
    reached = sum(r["outcome"] == "goal" for r in known_only)
    actions = sum(r["actions_performed"] for r in rows)
    knocks = sum(len(k["objects"]) for r in rows for k in r["knocks"])
    clean = sum(len(k["objects"]) for r in rows for k in r["knocks"] if not k.get("faults"))
    touches = sum(len(t["objects"]) for r in rows for t in r.get("touches", []))
    again = [look for look in looks if look.get("again")]
    return {"episodes": len(rows), "seed": args.seed, "sense": args.sense, "noise": args.noise,
            "net": str(args.learned or NET.relative_to(ROOT)), "workers": args.workers,
            "outcomes": counts, "looks": {"total": len(looks), **judged},
            "false_known_episodes": sum(any(look["verdict"].startswith("false-known")
                                            for look in r["looks"]) for r in rows),
            "known_only": {"episodes": len(known_only), "goal": reached,
                           "rate": round(reached / len(known_only), 3) if known_only else None},
            "actions": actions, "knocks": knocks, "knocks_without_fault": clean,
            "knocks_per_100_actions": round(100 * knocks / actions, 2) if actions else None,
            "touches": touches, "confidence": args.confidence,
            "looks_again": {"total": len(again),
                            "sure": sum(bool(look.get("sure")) for look in again),
                            "sure_right": sum(bool(look.get("sure")) and
                                              look["verdict"] == "right" for look in again)},
            "touches_per_100_actions": round(100 * touches / actions, 2) if actions else None,
            "wall_seconds": round(wall, 1),
            "episodes_per_second": round(len(rows) / wall, 4) if wall > 0 else None}


def render(summary: dict[str, Any], rows: Sequence[dict[str, Any]], out: Path) -> str:
    """The soak's figures as text, one fact a line."""
    c, looks, ko = summary["outcomes"], summary["looks"], summary["known_only"]
    n = max(1, summary["episodes"])
    rate = "n/a" if ko["rate"] is None else f"{100 * ko['rate']:.0f}%"
    lines = [
        f"episodes {summary['episodes']} (net {summary['net']}, sense {summary['sense']}, "
        f"noise {summary['noise']}, seed {summary['seed']}, {summary['workers']} worker(s))",
        f"goal reached (ground truth holds it): {c['goal']} ({100 * c['goal'] / n:.0f}%)",
        f"  of the {ko['episodes']} episodes that led only to known states: {ko['goal']} "
        f"reached the goal ({rate})",
        f"correctly stopped for help (a genuinely unknown state): {c['stopped-right']}",
        f"wrongly stopped for help: {c['stopped-wrong']}",
        f"gave up (a budget or the attempts at an error): {c['gave-up']}",
        f"said goal reached but the truth is not the goal: {c['wrong-goal']}",
        f"false-known observations: {looks['false-known'] + looks['false-known-turn']} of "
        f"{looks['total']} looks (of which a turn only: {looks['false-known-turn']}), in "
        f"{summary['false_known_episodes']} episode(s)",
        f"undecided looks where the truth was known: {looks['unseen']}",
        f"looks again: {summary['looks_again']['total']}, after which the belief was sure "
        f"(>= {summary['confidence']:g}): {summary['looks_again']['sure']}, of them right: "
        f"{summary['looks_again']['sure_right']}",
        f"crashes: {c['crash']}, hangs: {c['hang']}",
        f"knocks into non-carried objects: {summary['knocks_per_100_actions']} per 100 actions "
        f"({summary['knocks']} in {summary['actions']} actions, "
        f"{summary['knocks_without_fault']} in actions without a deliberate slip or "
        f"misplacement)",
        f"touches of non-carried objects (arm or carried block, not its supports): "
        f"{summary['touches_per_100_actions']} per 100 actions",
        f"{summary['episodes_per_second']} episodes/s ({summary['wall_seconds']} s wall); "
        f"logs in {out}",
    ]
    for r in rows:
        if r["outcome"] not in ("goal", "stopped-right"):
            lines.append(f"  episode {r['episode']} {r['outcome']}: {r['reason']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the soak and print its figures; exit 0 when it :func:`passed` (no look believed
    a wrong state, no false "goal reached", nothing crashed or hung), else 1."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1, help="Episodes run side by side.")
    ap.add_argument("--episode", dest="only", type=int, action="append", default=[],
                    metavar="K", help="Run only episode K of the seed (the same world and "
                                      "perturbations as in the full soak); repeatable.")
    ap.add_argument("--sense", choices=["camera", "truth"], default="camera")
    ap.add_argument("--noise", choices=["clean", "realistic"], default="clean",
                    help="The camera's noise profile (docs/formats.md, 'Camera noise').")
    ap.add_argument("--confidence", type=float, default=DEFAULT_CONFIDENCE,
                    help="The belief the robot needs to act on a marking (0: the camera's "
                         "verdict alone, as before the belief).")
    ap.add_argument("--learned", default=None,
                    help="Run this net (e.g. one learned from video) instead of blocks3's.")
    ap.add_argument("--hang-after", type=float, default=300.0,
                    help="Seconds after which an episode counts as a hang and is stopped.")
    ap.add_argument("--out", default=None, help="Directory for the run logs.")
    ap.add_argument("--json", action="store_true", help="Print the summary and rows as JSON.")
    add_option(ap)
    args = ap.parse_args(argv)
    with recorded(args.results, None if argv is None else ["benchmarks/soak.py", *argv]):
        return _soak(args)


def _soak(args: argparse.Namespace) -> int:
    """Run the episodes, write ``soak.json``, print the figures; the exit code of main."""
    out = Path(args.out or tempfile.mkdtemp(prefix="petrictl-soak-"))
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    rows = run_all(args, out)
    summary = summarise(rows, args, time.monotonic() - t0)
    atomic_write(out / "soak.json", json.dumps({"summary": summary, "episodes": rows},
                                               indent=2) + "\n")
    print(json.dumps({"summary": summary, "episodes": rows}, indent=2) if args.json
          else render(summary, rows, out))
    return 0 if passed(summary) else 1


def passed(summary: Mapping[str, Any]) -> bool:
    """The soak's pass rule: no look believed a wrong state, no "goal reached" that the
    ground truth denies, nothing crashed or hung."""
    c = summary["outcomes"]
    bad = summary["looks"]["false-known"] + summary["looks"]["false-known-turn"]
    return bad == 0 and c["wrong-goal"] + c["crash"] + c["hang"] == 0


if __name__ == "__main__":
    raise SystemExit(main())
