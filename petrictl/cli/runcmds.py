"""Commands that act in the simulated world: ``run`` (the executor) and ``demo`` (the paper).

Both print a step-by-step account on stderr and, with ``--json``, data on stdout; the
library (:mod:`petrictl.run.loop`, :mod:`petrictl.demo`) does the work and prints nothing.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from petrictl.cli.common import emit_json, json_option, load_net
from petrictl.errors import EXIT_BUDGET, EXIT_VIOLATED, InputError, PetrictlError

__all__ = ["Narrator", "ask_handler", "check_output", "demo", "make_world", "run",
           "save_net"]


#: ``run --record`` keeps every third camera frame (10 fps for the usual 30 fps camera):
#: rendering is most of a filmed run's time, and only the frames kept are rendered.
RECORD_EVERY = 3


def make_world(scene: Any, **kwargs: Any) -> Any:
    """The world a run acts in (a seam for tests: they hand in a fake here)."""
    from petrictl.run.simworld import SimWorld

    return SimWorld(scene, **kwargs)


class Narrator:
    """Turns the loop's events into a readable account on stderr, one line per step."""

    def __init__(self, net: Any, echo: Callable[[str], None] | None = None):
        self.net = net
        self.echo = echo or (lambda text: click.echo(text, err=True))

    def _marking(self, marking: dict[str, int] | None, name: str | None) -> str:
        """``mu3 (p1,p2,p6)`` when the marking has a name, else ``p1,p2,p6``."""
        if marking is None:
            return "unknown"
        text = ",".join(p if n == 1 else f"{p}={n}" for p, n in marking.items()) or "{}"
        return f"{name} ({text})" if name and name not in ("initial",) else text

    def __call__(self, event: dict[str, Any]) -> None:
        kind = event.get("event")
        say = self.echo
        if kind == "start":
            say(f"run: net {event['net']}, goal {self._marking(event['goal'], None)}, "
                f"seed {event.get('seed')}")
        elif kind == "perturbation":
            say(f"  perturbation: {event['description']}")
        elif kind == "observation":
            text = self._marking(event["marking"], event.get("marking_name"))
            if event["unknown"]:
                parts = [f"{o} in no clear state" if s is None else _state_text(s)
                         for o, s in event["unknown"].items()]
                text = "unknown: " + "; ".join(parts)
            say(f"observe #{event['step']}: {text}")
        elif kind == "error":
            if event["kind"] == "known":
                say(f"  error after {event['after'] or 'the start'}: observed "
                    f"{event['observed']}, expected {event['expected']} -> a known error")
            else:
                say(f"  error after {event['after'] or 'the start'}: "
                    f"{event.get('description') or event['observed']} -> unknown")
        elif kind == "plan":
            path = " ".join(event["path"]) or "(nothing to do)"
            say(f"  plan ({event['reason']}): {path}")
        elif kind == "action":
            status = "ok" if event["ok"] else f"failed: {event['reason']}"
            name = self.net.transition(event["transition"]).label \
                if event["transition"] in self.net.transition_index else event["transition"]
            say(f"act {event['index']}: {event['transition']} ({name}) -> {status}")
        elif kind == "ask":
            say(f"  asked: {event['question']} -> {event['answer']}")
        elif kind == "teach":
            say(f"  the person demonstrates {event['script']}, recorded in {event['recording']}")
        elif kind == "learned":
            verdict = "passes the recovery check" if event["sound"] else \
                f"refused: {'; '.join(event['violations'])}"
            what = event.get("error_kind")
            what = f" ({what} error)" if what in ("disturbance", "mixed") else ""
            say(f"  learned: places {', '.join(event['added_places']) or '-'}, transitions "
                f"{', '.join(event['added_transitions']) or '-'}{what}; {verdict}")
        elif kind == "verdict":
            for text in event.get("unused_perturbations") or ():
                say(f"  never applied (its moment did not come): {text}")
            say(f"verdict: {event['verdict']} — {event['reason']} "
                f"({len(event['actions'])} action(s), {event['seconds']:.1f} s)")


def _state_text(state: dict[str, Any]) -> str:
    """An object state from a log event, in words (``green at CR on red pose=turned``)."""
    from petrictl.net import ObjectState

    return ObjectState.from_dict(state).describe()


def ask_handler(default: str | None, scene: Any) -> Callable[[Any], Any]:
    """``--on-unknown ask``: ask on the terminal whether to learn, then which demonstration.

    The questions are read from stdin. When it ends (no terminal, a closed pipe) the
    answer is "no": the run ends "needs help" with the unknown state described, instead of
    waiting or aborting without a verdict.
    """
    from petrictl.scenario.script import load_script

    def ask(situation: Any) -> Any:
        if not _stdin_open():
            click.echo(f"{situation.question()} [y/N]\npetrictl: no stdin to read an answer "
                       f"from: not learning", err=True)
            return None
        try:
            if not click.confirm(situation.question(), default=False, err=True):
                return None
            for _ in range(3):  # bounded: three tries at naming a readable script
                path = click.prompt("Which demonstration shall the person perform "
                                    "(a script file)", default=default, err=True)
                try:
                    script = load_script(path)
                    script.check(scene)
                    return script
                except PetrictlError as exc:
                    click.echo(f"petrictl: {exc}", err=True)
        except click.Abort:  # end of input: nobody there to answer
            click.echo("\npetrictl: no answer (end of input): not learning", err=True)
        return None

    return ask


def check_output(path: str | None, what: str) -> None:
    """Refuse an output file that cannot be written before the robot starts (InputError).

    A run that has learned a correction must not end in a path that cannot be written,
    so ``--save`` and ``--log`` are checked first: the directory exists and is writable.
    """
    if path is None:
        return
    import os

    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"cannot write {what}: directory {str(directory)!r} does not exist",
                         source=path)
    if not os.access(directory, os.W_OK):
        raise InputError(f"cannot write {what}: directory {str(directory)!r} is not writable",
                         source=path)


def _stdin_open() -> bool:
    """True when there is a stdin to read from (a program started with it closed has none)."""
    stdin = sys.stdin
    return stdin is not None and not getattr(stdin, "closed", False)


def _interactive() -> bool:
    """True when stdin is a terminal: the default ``--on-unknown`` is then ``ask``."""
    try:
        return _stdin_open() and sys.stdin.isatty()
    except (AttributeError, ValueError, OSError):  # a replaced or broken stdin
        return False


def _live_viewer(port: int) -> Any:
    """Start ``--live``'s viewer and print its address (stderr)."""
    from petrictl.report.live import LiveViewer

    viewer = LiveViewer(port)
    click.echo(f"live viewer: {viewer.url} (port {viewer.port}, 127.0.0.1 only)", err=True)
    return viewer


def write_report(log: Any, out: str, video: str | None) -> None:
    """``--report``: the viewer of the run just done (its own events) written to ``out``."""
    from petrictl.report import write_view_report
    from petrictl.report.model import view_of

    view = view_of(log.events, str(log.path or "the run"))
    done = write_view_report(view, out, video_file=video,
                             title=f"petrictl run report: {Path(out).stem}")
    click.echo(f"wrote the report {done.path} ({done.size / 1024:.0f} KiB)", err=True)


def save_net(net_path: str, result: Any, out: str,
             goal: dict[str, int] | None = None) -> None:
    """Write the run's final net to ``out``: each learned extension through
    :func:`petrictl.learn.recovery.apply_extension` (atomic, with its record in
    ``OUT.history.jsonl``), or the net as it was when nothing was learned.

    ``goal`` (``{place: tokens}``) is the goal the run checked its lessons against (its
    ``--goal``); the check that guards the write uses the same one, so a lesson the run
    accepted is not refused at the door.
    """
    from petrictl.io import write_net

    raws = [e.raw for e in result.extensions if getattr(e, "raw", None) is not None]
    written = False
    if raws:
        from petrictl.learn.recovery import apply_extension

        for ext in raws:
            options = None if goal is None else {"goal": ext.net.vector(goal)}
            done = apply_extension(out if written else net_path, ext, out=out,
                                   check_options=options)
            written = written or done.written
    if not written:  # nothing learned, or every lesson was already in the net
        write_net(result.net, out)


@click.command()
@click.argument("net", type=click.Path(dir_okay=False))
@click.option("--scene", "scene_path", default=None, type=click.Path(dir_okay=False),
              help="The scene file (objects, regions, camera, robot). Default: the scene "
                   "the net was learned in, which the net remembers (path and checksum).")
@click.option("--goal", default=None, metavar="M",
              help="The goal: a marking to cover (default: the net's 'goal').")
@click.option("--perturb", "perturb_path", default=None, type=click.Path(dir_okay=False),
              help="A perturbation file: what the person does before, during, after actions.")
@click.option("--on-unknown", type=click.Choice(["ask", "teach", "stop"]), default=None,
              help="On an unknown state: ask on the terminal, teach --teach DEMO, or stop "
                   "(exit 1). Default: teach with --teach, else ask on a terminal, else stop.")
@click.option("--teach", "teach_path", default=None, type=click.Path(dir_okay=False),
              help="The demonstration script the person performs to teach a correction.")
@click.option("--save", "save_path", default=None, type=click.Path(dir_okay=False),
              help="Write the net as it is at the end (extended by what was learned, with "
                   "its history) to OUT, .yaml or .pnml; the recordings of taught corrections "
                   "go to OUT.lessons/.")
@click.option("--sense", type=click.Choice(["camera", "truth"]), default="camera",
              show_default=True, help="Look with the camera, or at ground truth (debugging).")
@click.option("--learn-from", "learn_from", type=click.Choice(["video", "trace"]),
              default="video", show_default=True,
              help="What a taught correction is learned from: the recorded video, or its "
                   "trace of poses.")
@click.option("--log", "log_path", default=None, type=click.Path(dir_okay=False),
              help="Write a JSON-lines run log (schema: docs/formats.md, 'Run logs').")
@click.option("--record", "video_path", default=None, type=click.Path(dir_okay=False),
              help="Write the run's video (mp4) from the scene camera, 10 frames per "
                   "second, with captions (each action, error, plan, question, lesson and "
                   "the verdict) and the person's hand marked. Filming makes a run slower "
                   "(see docs/paper.md, 'Timings').")
@click.option("--gui", is_flag=True, help="Show the simulation in a window.")
@click.option("--seed", type=int, default=None, help="Random seed (default: the scene's).")
@click.option("--max-actions", type=click.IntRange(min=0), default=30, show_default=True,
              help="Give up after this many actions (exit 3).")
@click.option("--attempts", type=click.IntRange(min=0), default=3, show_default=True,
              help="Give up when the same error comes back more often than this (exit 3).")
@click.option("--timeout", type=click.FloatRange(min=0), default=600.0, show_default=True,
              metavar="S", help="Give up once S seconds of wall time have passed (checked "
                                "before each step; exit 3).")
@click.option("--report", "report_path", default=None, type=click.Path(dir_okay=False),
              help="Write the run's HTML viewer (see 'petrictl report') to FILE at the end.")
@click.option("--live", is_flag=True,
              help="Serve the viewer on 127.0.0.1 while the run goes on (the address is "
                   "printed); each event reaches the open pages as it happens.")
@click.option("--live-port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="The --live viewer's port on 127.0.0.1 (0: a free one).")
@json_option
def run(net: str, scene_path: str | None, goal: str | None, perturb_path: str | None,
        on_unknown: str | None, teach_path: str | None, save_path: str | None, sense: str,
        learn_from: str, log_path: str | None, video_path: str | None, gui: bool, seed: int | None,
        max_actions: int, attempts: int, timeout: float, report_path: str | None, live: bool,
        live_port: int, as_json: bool) -> None:
    """Perform the task NET with the simulated robot, checking the world after every action.

    The robot looks (camera by default) before the first action and after each one. A
    known but unexpected marking makes it replan; an unknown state is handled by
    --on-unknown: it asks "May I learn to correct it?", or learns from --teach DEMO
    without asking, or stops. A learned correction extends the net only after the
    five-rule recovery check, and only when its recording starts in the state the robot
    saw. Every run ends with a verdict (goal reached, needs help, gave up) and its reason;
    exit 0 when the goal is reached, 3 when a budget (--timeout, --max-actions, --attempts)
    ended it first, 1 when it ended otherwise without the goal.

    A net made by `petrictl learn` remembers its scene: --scene may then be left out (a
    scene file changed since learning is refused, naming both checksums).
    --report FILE writes the run's HTML viewer at the end; --live serves it on 127.0.0.1
    while the run goes on.

    \b
    Examples:
      petrictl run nets/blocks3/net.yaml --scene nets/blocks3/scene.yaml
      petrictl run /tmp/learned.yaml
      petrictl run nets/blocks3/net.yaml --scene nets/blocks3/scene.yaml \\
          --perturb nets/blocks3/perturb/vi-a-mu3.yaml --log /tmp/run.jsonl --json
      petrictl run nets/blocks3/net.yaml --scene nets/blocks3/scene.yaml \\
          --perturb nets/blocks3/perturb/vi-b.yaml --teach nets/blocks3/demos/fix-green.yaml \\
          --save /tmp/extended.yaml
      petrictl run nets/blocks3/net.yaml --scene nets/blocks3/scene.yaml --live \\
          --report /tmp/run.html
    """
    from petrictl.net import parse_marking
    from petrictl.run.log import RunLog, library_versions
    from petrictl.run.loop import Limits, execute, learning_extender, net_objects
    from petrictl.scenario.perturbation import PerturbationPlan, load_perturbations
    from petrictl.scenario.scene import load_scene
    from petrictl.scenario.script import load_script
    from petrictl.sim.captions import captioned
    from petrictl.sim.provenance import resolve_scene

    t0 = time.monotonic()
    check_output(save_path, "the net")
    if save_path is not None:
        from petrictl.io import READ_FORMATS, format_of

        if format_of(save_path) not in READ_FORMATS:
            kind = Path(save_path).suffix or "a file without extension"
            raise InputError(f"cannot save the net as {kind} (use .yaml or .pnml: the next "
                             f"run reads it)", source=save_path)
    check_output(log_path, "the run log")
    check_output(report_path, "the report")
    the_net = load_net(net)
    scene_path, note = resolve_scene(the_net, net, scene_path)
    if note is not None:
        click.echo(note, err=True)
    scene = load_scene(scene_path)
    try:
        objects = net_objects(the_net)
    except InputError as exc:  # name the file, not only the net
        raise InputError(exc.reason, source=net) from None
    missing = [o for o in objects if o not in scene.object_names]
    if missing:
        raise InputError(f"the scene has no object(s) {', '.join(missing)} of net "
                         f"{the_net.name!r}", source=scene_path)
    goal_vec = parse_marking(the_net, goal) if goal is not None else None
    plan = load_perturbations(perturb_path) if perturb_path else PerturbationPlan()
    plan.check(scene, the_net.transition_ids, source=perturb_path)
    script = None
    if teach_path is not None:
        script = load_script(teach_path)
        script.check(scene)
    mode = on_unknown or ("teach" if script is not None else
                          "ask" if _interactive() else "stop")
    if mode == "teach" and script is None:
        raise InputError("--on-unknown teach needs --teach DEMO (a demonstration script)")
    handler = None
    if mode == "teach":
        handler = lambda situation: script  # noqa: E731
    elif mode == "ask":
        handler = ask_handler(teach_path, scene)
    seed_used = scene.seed if seed is None else seed
    log = RunLog(log_path)
    narrator = Narrator(the_net)

    viewer = _live_viewer(live_port) if live else None
    filmed: dict[str, Any] = {}  # the world, once made: its frames are the video's clock

    def listener(event: dict[str, Any]) -> None:
        log.write(event)
        narrator(event)
        if viewer is not None:
            viewer(log.events[-1])

    if video_path is not None:
        from petrictl.run.log import video_stamped, video_time

        listener = video_stamped(listener, lambda: video_time(filmed.get("world")))

    options = {"sense": sense, "learn_from": learn_from, "on_unknown": mode,
               "teach": teach_path, "perturb": perturb_path,
               "scene": scene_path, "net_file": net, "max_actions": max_actions,
               "attempts": attempts, "timeout": timeout, "record": video_path, "gui": gui}
    # lessons (recordings of taught corrections) are kept beside the saved net or the log
    keep = save_path or log_path
    teach_dir = None if keep is None else Path(f"{keep}.lessons")
    # a video keeps every RECORD_EVERY-th frame, and only those are rendered
    with make_world(scene, sense=sense, seed=seed_used, gui=gui, video=video_path,
                    teach_dir=teach_dir, video_every=RECORD_EVERY) as world:
        filmed["world"] = world
        result = execute(
            the_net, world, goal=goal_vec, on_unknown=handler,
            extender=learning_extender(scene, source=learn_from), perturbations=plan,
            limits=Limits(max_actions=max_actions, attempts_per_error=attempts,
                          wall_time=timeout),
            listener=captioned(listener, world),
            start={"seed": seed_used, "versions": library_versions(), "options": options})
    log.flush()
    if viewer is not None:
        viewer.finish()
    if report_path is not None:
        write_report(log, report_path, video_path)
    if save_path is not None:
        save_net(net, result, save_path,
                 goal=None if goal_vec is None else the_net.marking_dict(goal_vec))
        click.echo(f"saved the net to {save_path}", err=True)
    data = result.to_json()
    data["seconds"] = round(time.monotonic() - t0, 3)
    if as_json:
        emit_json(data)
    if result.budget is not None:
        raise SystemExit(EXIT_BUDGET)
    if not result.reached_goal:
        raise SystemExit(EXIT_VIOLATED)


@click.command()
@click.option("--out", "out_dir", default="petrictl-demo", show_default=True,
              type=click.Path(file_okay=False),
              help="Directory for the recordings, nets, pictures, run logs and videos.")
@click.option("--sense", type=click.Choice(["camera", "truth"]), default="camera",
              show_default=True, help="How the robot looks during the runs.")
@click.option("--videos/--no-videos", default=True, show_default=True,
              help="Write a video of the VI-B runs.")
@click.option("--learn-from", "learn_from", type=click.Choice(["video", "trace"]),
              default="video", show_default=True,
              help="Learn the net and the VI-B lesson from the videos or the pose traces.")
@click.option("--seed", type=int, default=None, help="Random seed (default: the scene's).")
@click.option("--fresh", is_flag=True,
              help="Start over: remove what an earlier demo left in --out (recordings, "
                   "lessons, runs, nets, pictures) instead of reusing its recordings.")
@click.option("--report", "report_path", default=None, type=click.Path(dir_okay=False),
              help="Write an HTML index of the cases to FILE, and each case's viewer "
                   "beside its run log (runs/CASE.html).")
@json_option
def demo(out_dir: str, sense: str, videos: bool, learn_from: str, seed: int | None,
         fresh: bool, report_path: str | None, as_json: bool) -> None:
    """The paper's experiments end to end, in the simulated world.

    Records the red-first and blue-first demonstrations, learns the task net from them,
    then runs the robot in each of the paper's cases: no error; VI-A, the outcome of t1
    changed to mu1, mu3, mu4 and mu5; a start in mu2; known errors after t2 and after t3;
    VI-B, green put down misaligned: the correction is taught and learned, and a second
    run recovers on its own. Each case is told as it finishes: what the person did, what
    the robot saw (objects and places), what it did and why; a progress bar shows on a
    terminal. Then a table (case, observed, plans, outcome; '|' separates the plan made at
    the start from each new plan after an error) and the files to open first. Everything
    goes into --out: nets, pictures, run logs, videos. Recordings already there, made from
    the same scene and script, are reused (said so; --fresh starts over). Exit 0 when
    every case reaches the goal with the paper's plans, 1 when not.

    \b
    Examples:
      petrictl demo --out /tmp/demo
      petrictl demo --out /tmp/demo --fresh
      petrictl demo --out /tmp/demo --json
      petrictl demo --out /tmp/demo --report /tmp/demo/index.html
    """
    from petrictl.cli.common import progress_enabled
    from petrictl.cli.demoview import DemoView
    from petrictl.demo import CASES, run_demo

    if report_path is not None and Path(report_path).parent.resolve() != Path(out_dir).resolve():
        check_output(report_path, "the report")  # (--out itself the demo makes)

    view = DemoView(len(CASES), as_json=as_json, tty=progress_enabled())
    report = run_demo(Path(out_dir), sense=sense, videos=videos, seed=seed,
                      learn_from=learn_from, progress=view.stage, on_case=view.case,
                      fresh=fresh)
    view.finish(report)
    if report_path is not None:
        from petrictl.report.campaign import write_demo_reports

        done = write_demo_reports(report, report_path)
        click.echo(f"wrote the reports: {done.path} and one per case", err=True)
    if as_json:
        emit_json(report.to_json())
    if not report.ok:
        raise SystemExit(EXIT_VIOLATED)
