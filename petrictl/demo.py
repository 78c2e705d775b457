"""The paper's experiments end to end (Chang & Kulić, section VI), in the simulated world.

:func:`run_demo` records the two demonstrations (red first, blue first), learns the task
net from their videos, and runs the robot in every case of the paper, each a run of
:func:`petrictl.run.session.run_session` in a fresh :class:`~petrictl.run.simworld.SimWorld`:

1. ``no-error``: t1 t2 t3;
2. ``vi-a-mu1`` … ``vi-a-mu5``: just after t1 the person changes the outcome to mu1, mu3,
   mu4, mu5; the robot replans t1 t2 t3, t1 t3, t3, and nothing;
3. ``vi-a-start-mu2``: the run starts in mu2: t2 t3;
4. ``vi-a-t2-t3``: known errors after t2 (blue back to L: mu2) and after t3 (green back
   to R: mu4) in one run: t2 t3, then t3;
5. ``vi-b-teach``: green is put down misaligned (resting on red only, turned): an unknown
   state; the correction is taught (``fix-green``), the net extended and checked;
   ``vi-b-again``: the same misalignment on the extended net is recovered with the learned
   recovery transition, without teaching.

Everything goes into one directory: ``recordings/``, ``net.yaml`` (learned, with the
paper's marking names mu1..mu5 added), ``net-extended.yaml``, ``net.svg``,
``net-extended.svg``, ``tree-<case>.svg`` (the reachability tree from the start, every
plan of the run highlighted from the marking it was made from), ``perturb/<case>.yaml``
(so each case can be re-run with ``petrictl run``), ``runs/<case>.jsonl`` run logs and
``runs/<case>.mp4`` videos (VI-B, captioned). Recordings already in the directory are
reused when they were made from the same scene and script (said so; ``fresh`` starts
over).
"""

from __future__ import annotations

import json
import shutil
import textwrap
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from petrictl.analysis.tree import reachability_tree, write_tree
from petrictl.errors import InputError
from petrictl.fsutil import atomic_write
from petrictl.io import write_net
from petrictl.learn.induction import learn_net
from petrictl.net import Net, format_marking
from petrictl.render.net import draw_net
from petrictl.run.loop import DEFAULT_CONFIDENCE, Limits
from petrictl.run.session import SIM_WORLD, SessionConfig, SessionResult, run_session
from petrictl.run.words import run_story
from petrictl.scenario.perturbation import PerturbationPlan, perturbations_from_data
from petrictl.scenario.recording import META_NAME, read_meta
from petrictl.scenario.scene import Scene, load_scene, scene_to_data, with_noise
from petrictl.scenario.script import load_script
from petrictl.sim.provenance import with_scene
from petrictl.sim.recorder import record

__all__ = ["CASES", "CaseResult", "DemoCase", "DemoReport", "demo_files", "paper_markings",
           "run_demo"]

_ROOT = Path(__file__).resolve().parent
#: The demo's run videos keep every third simulated frame (10 fps for a 30 fps camera):
#: rendering is most of a filmed run's time.
VIDEO_EVERY = 3


def demo_files() -> dict[str, Path]:
    """The scene and demonstration scripts: the repository's ``nets/blocks3`` when this is a
    source checkout, else the copies shipped in ``petrictl/data/blocks3``."""
    repo = _ROOT.parent / "nets" / "blocks3"
    base = repo if (repo / "scene.yaml").is_file() else _ROOT / "data" / "blocks3"
    demos = base / "demos" if (base / "demos").is_dir() else base
    return {"scene": base / "scene.yaml", "red-first": demos / "red-first.yaml",
            "blue-first": demos / "blue-first.yaml", "fix-green": demos / "fix-green.yaml"}


@dataclass(frozen=True)
class DemoCase:
    """One experiment: its perturbations and what the paper says the robot does."""

    name: str
    title: str
    perturbations: tuple[dict[str, Any], ...]
    paper_plans: tuple[tuple[str, ...], ...]
    paper_actions: tuple[str, ...]
    teach: bool = False
    extended: bool = False
    video: bool = False


_MISALIGN = {"when": "during", "action": "t3", "misplace": {"offset": [0.0, -0.06], "yaw": 15}}

#: The paper's cases (plans name the transitions of the learned net; "R" is the learned
#: recovery transition, filled in after VI-B teaching).
CASES: tuple[DemoCase, ...] = (
    DemoCase("no-error", "no error", (), (("t1", "t2", "t3"),), ("t1", "t2", "t3")),
    DemoCase("vi-a-mu1", "VI-A: after t1 the outcome is mu1",
             ({"when": "after", "action": "t1",
               "move": [{"object": "red", "to": "R", "on": ["green"]}]},),
             (("t1", "t2", "t3"), ("t1", "t2", "t3")), ("t1", "t1", "t2", "t3")),
    DemoCase("vi-a-mu3", "VI-A: after t1 the outcome is mu3",
             ({"when": "after", "action": "t1",
               "move": [{"object": "red", "to": "R", "on": ["green"]},
                        {"object": "blue", "to": "CL"}]},),
             (("t1", "t2", "t3"), ("t1", "t3")), ("t1", "t1", "t3")),
    DemoCase("vi-a-mu4", "VI-A: after t1 the outcome is mu4",
             ({"when": "after", "action": "t1", "move": [{"object": "blue", "to": "CL"}]},),
             (("t1", "t2", "t3"), ("t3",)), ("t1", "t3")),
    DemoCase("vi-a-mu5", "VI-A: after t1 the outcome is mu5",
             ({"when": "after", "action": "t1",
               "move": [{"object": "blue", "to": "CL"},
                        {"object": "green", "to": "C", "on": ["blue", "red"]}]},),
             (("t1", "t2", "t3"),), ("t1",)),
    DemoCase("vi-a-start-mu2", "VI-A: the run starts in mu2",
             ({"when": "before", "move": [{"object": "red", "to": "CR"}]},),
             (("t2", "t3"),), ("t2", "t3")),
    DemoCase("vi-a-t2-t3", "VI-A: known errors after t2 and after t3",
             ({"when": "after", "action": "t2", "move": [{"object": "blue", "to": "L"}]},
              {"when": "after", "action": "t3", "move": [{"object": "green", "to": "R"}]}),
             (("t1", "t2", "t3"), ("t2", "t3"), ("t3",)), ("t1", "t2", "t2", "t3", "t3")),
    DemoCase("vi-b-teach", "VI-B: green misaligned, the correction taught", (_MISALIGN,),
             (("t1", "t2", "t3"),), ("t1", "t2", "t3"), teach=True, video=True),
    DemoCase("vi-b-again", "VI-B: green misaligned again, recovered alone", (_MISALIGN,),
             (("t1", "t2", "t3"), ("R",)), ("t1", "t2", "t3", "R"), extended=True, video=True),
)


def paper_markings(net: Net) -> Net:
    """The learned net with the paper's marking names (Table III): mu1 = initial,
    mu2 = after t1, mu3 = after t2, mu4 = after t1 t2, mu5 = goal."""
    m1 = net.initial
    named = {"mu1": m1, "mu2": net.fire(m1, "t1"), "mu3": net.fire(m1, "t2"),
             "mu4": net.fire(net.fire(m1, "t1"), "t2")}
    if net.goal is not None:
        named["mu5"] = net.goal
    b = net.to_builder()
    for name, vec in named.items():
        b.set_marking(name, net.marking_dict(vec))
    return b.build()


@dataclass
class CaseResult:
    """One case's run, compared with the paper."""

    case: DemoCase
    observed: list[str]
    plans: list[list[str]]
    actions: list[str]
    taught: bool
    reached_goal: bool
    verdict: str
    reason: str
    seconds: float
    expected_plans: list[list[str]]
    expected_actions: list[str]
    files: dict[str, str] = field(default_factory=dict)

    #: True when an error left the world at the goal (the paper's mu5: no new plan needed).
    done_early: bool = False
    #: The case's perturbations that never applied (then it did not meet its error).
    unused: list[str] = field(default_factory=list)
    #: The run in words (:func:`petrictl.run.words.run_story`): the person, what the robot saw,
    #: what it did and why.
    story: list[str] = field(default_factory=list)

    @property
    def matches_paper(self) -> bool:
        """Goal reached with the paper's plans and actions, taught exactly when it says,
        and every perturbation of the case applied."""
        return (self.reached_goal and self.plans == self.expected_plans
                and self.actions == self.expected_actions and self.taught == self.case.teach
                and not self.unused)

    def to_dict(self) -> dict[str, Any]:
        """The case's entry in the demo's ``--json``."""
        return {"case": self.case.name, "title": self.case.title, "observed": self.observed,
                "plans": self.plans, "actions": self.actions, "taught": self.taught,
                "reached_goal": self.reached_goal, "verdict": self.verdict,
                "reason": self.reason, "paper_plans": self.expected_plans,
                "done_early": self.done_early, "unused_perturbations": list(self.unused),
                "matches_paper": self.matches_paper, "seconds": round(self.seconds, 2),
                "files": self.files, "story": list(self.story)}


@dataclass
class DemoReport:
    """Everything the demo did; :meth:`table` is the paper-like summary."""

    out_dir: str
    cases: list[CaseResult]
    seconds: float
    learned_net: dict[str, Any]
    stages: dict[str, float]

    @property
    def ok(self) -> bool:
        """True when every case ran as in the paper (the demo's exit 0)."""
        return bool(self.cases) and all(c.matches_paper for c in self.cases)

    def table(self) -> list[str]:
        """The paper-like table: case, observed markings, plans, outcome; then a total."""
        rows = [("case", "observed", "plans", "outcome")]
        for c in self.cases:
            plans = " | ".join(" ".join(p) or "-" for p in c.plans)
            if c.done_early:
                plans += " | (nothing left to do)"
            outcome = c.verdict + (", taught" if c.taught else "")
            if c.unused:
                outcome += "  (NOT the paper's case: never applied: " + "; ".join(c.unused) + ")"
            elif not c.matches_paper:
                outcome += "  (NOT the paper's: expected " + " | ".join(
                    " ".join(p) for p in c.expected_plans) + ")"
            rows.append((c.case.name, " ".join(c.observed) or "-", plans, outcome))
        widths = [max(len(r[i]) for r in rows) for i in range(3)]
        lines = ["  ".join(r[i].ljust(widths[i]) for i in range(3)) + "  " + r[3]
                 for r in rows]
        lines.insert(1, "-" * max(len(x) for x in lines))
        lines.append(f"{sum(c.matches_paper for c in self.cases)}/{len(self.cases)} cases as in "
                     f"the paper; {self.seconds:.1f} s in all")
        lines.extend(textwrap.wrap(TABLE_LEGEND, 96))
        return lines

    def open_first(self) -> list[tuple[str, str]]:
        """The files to look at first, ``(path, what it shows)``, those that exist."""
        out = Path(self.out_dir)
        wanted = [(out / "report.txt", "this table"),
                  (out / "net.svg", "the net learned from the two demonstrations"),
                  (out / "runs" / "vi-b-teach.mp4", "the video of the correction taught"),
                  (out / "runs" / "vi-b-again.mp4", "the video of the recovery learned"),
                  (out / "net-extended.svg", "the net with the learned recovery"),
                  (out / "tree-vi-a-mu3.svg", "a replanning: the paper's Figure 5 tree"),
                  (out / "runs" / "vi-a-mu3.jsonl", "one run's log, event by event")]
        return [(str(p), why) for p, why in wanted if p.is_file()]

    def to_dict(self) -> dict[str, Any]:
        """The demo's ``--json``: every case, the learned net, seconds per stage."""
        return {"out_dir": self.out_dir, "ok": self.ok,
                "cases": [c.to_dict() for c in self.cases], "net": self.learned_net,
                "stages": {k: round(v, 2) for k, v in self.stages.items()},
                "seconds": round(self.seconds, 2), "legend": TABLE_LEGEND,
                "open_first": [{"file": f, "shows": why} for f, why in self.open_first()]}


#: What the table's columns say (printed under it), one ``column: meaning`` per column.
TABLE_LEGEND = ("case: the paper's experiment; observed: the marking the robot saw at each "
                "error; plans: the plan made at the start, then each new plan after an error, "
                "separated by '|' (the learned recovery by its transition id); outcome: the "
                "run's verdict, 'taught' when a person showed the correction")


def _same_recording(out: Path, scene: Scene, script_file: Path) -> bool:
    """True when ``out`` holds a whole recording made from this scene (its camera's noise
    included) and script text."""
    meta_path = out / META_NAME
    if not meta_path.is_file():
        return False
    try:
        meta = read_meta(meta_path)
    except InputError:
        return False  # not a whole recording of ours: record it again
    return (meta.get("scene") == json.loads(json.dumps(scene_to_data(scene)))
            and meta.get("script") == load_script(script_file).to_dict())


def _observed(result: SessionResult) -> list[str]:
    """What the robot saw at each error of a run (marking names where it has them)."""
    return [str(e["observed"]) for e in result.errors]


@dataclass(frozen=True)
class _Setting:
    """What every case of one demo shares: where it writes, the scene, the scripts, the
    seed and the options of the command."""

    out: Path
    files: Mapping[str, Path]
    scene: Scene
    seed: int
    sense: str
    videos: bool
    learn_from: str
    say: Callable[[str], None]
    world_factory: str = SIM_WORLD
    confidence: float = DEFAULT_CONFIDENCE


def run_demo(out_dir: str | Path, *, sense: str = "camera", videos: bool = True,
             seed: int | None = None, cases: Sequence[str] | None = None,
             learn_from: str = "video", noise: str | None = None,
             progress: Callable[[str], None] | None = None,
             on_case: Callable[[CaseResult, int, int], None] | None = None,
             fresh: bool = False, world_factory: str = SIM_WORLD,
             confidence: float = DEFAULT_CONFIDENCE) -> DemoReport:
    """Run the paper's experiments; returns the report (and writes the files, see above).

    ``cases`` restricts the run to the named cases (``vi-b-again`` needs ``vi-b-teach``);
    ``learn_from`` is what the task net and the VI-B lesson are learned from (``video``, as
    in the paper, or the recordings' ``trace`` of poses). ``progress`` gets a line per
    stage, ``on_case(result, done, total)`` each case as it finishes. ``noise`` names the
    camera's noise profile (``realistic``: a consumer RGB-D camera, in the demonstrations'
    videos and in every look; None keeps the scene's own). ``fresh`` first
    removes what an earlier demo left in ``out_dir`` (its recordings, lessons, runs), so
    nothing is reused. ``world_factory`` is the world the cases run in (``module:factory``,
    :mod:`petrictl.run.session`); the demonstrations are recorded in the simulator.
    ``confidence`` is the belief the robot needs to act (``petrictl run --confidence``).
    """
    say = progress or (lambda _text: None)
    t_start = time.monotonic()
    stages: dict[str, float] = {}
    out = Path(out_dir)
    _prepare_dir(out, fresh, say)
    files = demo_files()
    scene = with_noise(load_scene(files["scene"]), noise)
    setting = _Setting(out, files, scene, scene.seed if seed is None else seed, sense,
                       videos, learn_from, say, world_factory, confidence)
    selected = [c for c in CASES if cases is None or c.name in cases]
    unknown = set(cases or ()) - {c.name for c in CASES}
    if unknown:
        raise InputError(f"unknown demo case(s) {', '.join(sorted(unknown))} "
                         f"(cases: {', '.join(c.name for c in CASES)})")

    # 1. the demonstrations
    t = time.monotonic()
    recs = _demonstrations(out, files, scene, setting.seed, say)
    stages["record"] = time.monotonic() - t

    # 2. the net, learned from the videos
    t = time.monotonic()
    say("demo: learning the task net from the two videos")
    net = with_scene(paper_markings(learn_net(recs, scene, source=learn_from,
                                              name="blocks3-learned")), files["scene"])
    write_net(net, out / "net.yaml")
    draw_net(net, out / "net.svg", title="learned from red-first and blue-first")
    stages["learn"] = time.monotonic() - t

    # 3. the runs
    results = _run_cases(setting, net, selected, stages, on_case)
    summary = {"places": net.n_places, "transitions": net.n_transitions,
               "initial": format_marking(net, net.initial),
               "goal": None if net.goal is None else format_marking(net, net.goal),
               "file": str(out / "net.yaml")}
    report = DemoReport(str(out), results, time.monotonic() - t_start, summary, stages)
    atomic_write(out / "report.txt", "\n".join(report.table()) + "\n")
    atomic_write(out / "report.json", json.dumps(report.to_dict(), indent=2) + "\n")
    return report


def _run_cases(setting: _Setting, net: Net, selected: Sequence[DemoCase],
               stages: dict[str, float],
               on_case: Callable[[CaseResult, int, int], None] | None) -> list[CaseResult]:
    """Run the cases in order; a teaching case's extended net is what the ``extended``
    cases run (they are not run when it learned nothing)."""
    extended: Net | None = None
    recovery: str | None = None
    results: list[CaseResult] = []
    for case in selected:
        t = time.monotonic()
        if case.extended and extended is None:
            results.append(CaseResult(
                case=case, observed=[], plans=[], actions=[], taught=False,
                reached_goal=False, verdict="not run",
                reason="it needs the net extended by vi-b-teach, which learned nothing",
                seconds=0.0, expected_plans=[list(p) for p in case.paper_plans],
                expected_actions=list(case.paper_actions)))
            continue
        result, case_files = _run_case(setting, case, extended if case.extended else net)
        if case.teach and result.learned:
            extended = result.net
            recovery = result.learned[-1].get("recovery")
            write_net(extended, setting.out / "net-extended.yaml")
            draw_net(extended, setting.out / "net-extended.svg", base=net,
                     title="extended by the VI-B lesson")  # net.svg's nodes kept in place
            case_files["net"] = str(setting.out / "net-extended.yaml")
        case_files["tree"] = _run_tree(result.net, result.events,
                                       setting.out / f"tree-{case.name}.svg")
        results.append(_case_result(case, result, case_files, recovery,
                                    time.monotonic() - t))
        stages[case.name] = time.monotonic() - t
        if on_case is not None:
            on_case(results[-1], len(results), len(selected))
    return results


def _run_case(setting: _Setting, case: DemoCase, run_net: Net
              ) -> tuple[SessionResult, dict[str, str]]:
    """One case's run (:func:`petrictl.run.session.run_session`): its perturbation file
    written first (so ``petrictl run`` can replay it), its log, its video when filmed.
    Returns the result and the case's files."""
    out, say = setting.out, setting.say
    data = {"perturbations": list(case.perturbations)}
    perturb_file = out / "perturb" / f"{case.name}.yaml"
    atomic_write(perturb_file, f"# {case.title}\n" + yaml.safe_dump(
        data, sort_keys=False, default_flow_style=None))
    plan: PerturbationPlan = perturbations_from_data(data, str(perturb_file))
    log = out / "runs" / f"{case.name}.jsonl"
    video = out / "runs" / f"{case.name}.mp4" if (setting.videos and case.video) else None
    if video is not None:
        video.unlink(missing_ok=True)
    script = load_script(setting.files["fix-green"]) if case.teach else None
    say(f"demo: case {case.name}: {case.title}")
    teach_dir = out / "recordings" / f"{case.name}-lesson"
    _say_earlier_lessons(teach_dir, case, say)
    result = run_session(SessionConfig(
        net=run_net, scene=setting.scene, perturbations=plan, seed=setting.seed,
        sense=setting.sense, learn_from=setting.learn_from,
        on_unknown=(lambda s, script=script: script) if script else None,
        limits=Limits(max_actions=12, attempts_per_error=2, wall_time=600.0,
                      confidence=setting.confidence),
        log=log, teach_dir=teach_dir, video=video, video_every=VIDEO_EVERY,
        scene_file=str(setting.files["scene"]), perturb_file=str(perturb_file),
        teach_file=str(setting.files["fix-green"]) if script else None,
        options={"case": case.name}, world_factory=setting.world_factory,
        generalise=False))  # the paper's net: exactly what was shown
    case_files = {"log": str(log), "perturb": str(perturb_file)}
    if video is not None:
        case_files["video"] = str(video)
    return result, case_files


def _case_result(case: DemoCase, result: SessionResult, files: dict[str, str],
                 recovery: str | None, seconds: float) -> CaseResult:
    """The case's run compared with the paper (its ``R`` is the learned ``recovery``)."""

    def fill(seq: Sequence[str], rec: str = recovery or "R") -> list[str]:
        return [y for x in seq for y in (rec.split() if x == "R" else [x])]

    return CaseResult(
        case=case, observed=_observed(result), plans=result.plans,
        actions=result.actions, taught=result.taught, reached_goal=result.reached_goal,
        verdict=result.verdict, reason=result.reason, seconds=seconds,
        expected_plans=[fill(p) for p in case.paper_plans],
        expected_actions=fill(case.paper_actions), files=files,
        done_early=any(e.get("plan") == [] for e in result.errors),
        unused=list(result.unused_perturbations),
        story=run_story(result.events, result.net))


def _prepare_dir(out: Path, fresh: bool, say: Callable[[str], None]) -> None:
    """Clear an earlier demo's outputs when ``fresh``; make the demo's subdirectories."""
    if fresh:
        removed = clear_demo_dir(out)
        if removed:
            say(f"demo: --fresh: removed {', '.join(removed)} of an earlier demo in {out}")
    for sub in ("recordings", "runs", "perturb"):
        try:
            (out / sub).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the demo's directory {sub}/: "
                             f"{exc.strerror or exc}", source=str(out)) from None


def _demonstrations(out: Path, files: Mapping[str, Path], scene: Any, seed: int,
                    say: Callable[[str], None]) -> list[Path]:
    """The red-first and blue-first recordings: reused when already made from the same
    scene and script (said so), else recorded."""
    recs = []
    for k, name in enumerate(("red-first", "blue-first")):
        rec = out / "recordings" / name
        if _same_recording(rec, scene, files[name]):
            say(f"demo: reusing the recording {rec} (made earlier from the same scene and "
                f"script; --fresh records anew)")
        else:
            say(f"demo: recording the {name} demonstration into {rec}")
            record(scene, load_script(files[name]), rec, seed=seed + k)
        recs.append(rec)
    return recs


def _run_tree(net: Net, events: Sequence[Mapping[str, Any]], path: Path) -> str:
    """The whole run in one tree from the start (Figures 4, 5, 7): every plan it made,
    highlighted from the marking it was made from. Returns the picture's path."""
    plans = [(e["from"], e["path"]) for e in events if e.get("event") == "plan"]
    write_tree(reachability_tree(net, np.asarray(net.initial), plans=plans), path)
    return str(path)


#: What a demo writes into its directory, and only that is removed by ``--fresh``.
DEMO_OUTPUTS = ("recordings", "runs", "perturb", "net.yaml", "net.svg", "net-extended.yaml",
                "net-extended.svg", "net-extended.yaml.history.jsonl",
                "net-extended.yaml.history", "report.json", "report.txt")


def clear_demo_dir(out: Path) -> list[str]:
    """Remove an earlier demo's outputs from ``out`` (only the names a demo writes, and the
    ``tree-*.svg`` pictures); returns the names removed. Other files are left alone."""
    removed = []
    if not out.is_dir():
        return removed
    for name in (*DEMO_OUTPUTS, *sorted(p.name for p in out.glob("tree-*.svg"))):
        path = out / name
        folder = path.is_dir() and not path.is_symlink()
        if not folder and not (path.exists() or path.is_symlink()):
            continue
        try:
            shutil.rmtree(path) if folder else path.unlink()
        except OSError as exc:
            raise InputError(f"--fresh cannot remove {name}: {exc.strerror or exc}",
                             source=str(out)) from None
        removed.append(name + ("/" if folder else ""))
    return removed


def _say_earlier_lessons(teach_dir: Path, case: DemoCase, say: Callable[[str], None]) -> None:
    """Say when a teaching case's lesson directory holds lessons of earlier demos."""
    if not case.teach or not teach_dir.is_dir():
        return
    earlier = sorted(p.name for p in teach_dir.glob("lesson-*") if p.is_dir())
    if earlier:
        say(f"demo: {teach_dir} holds {len(earlier)} lesson(s) of earlier demos "
            f"({', '.join(earlier)}); this one goes beside them (--fresh starts over)")
