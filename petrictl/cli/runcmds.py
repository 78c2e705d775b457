"""Commands that act in the simulated world: ``run`` (the executor) and ``demo`` (the paper).

Both print a step-by-step account on stdout (on stderr with ``--json``, so stdout holds
only the JSON document); messages (notes, files written), prompts and progress go to
stderr. The library
(:mod:`petrictl.run.loop`, :mod:`petrictl.demo`) does the work and prints nothing.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from petrictl.cli.common import (
    confidence_option,
    emit_json,
    exit_with,
    json_option,
    progress_enabled,
    world_option,
)
from petrictl.cli.demoview import DemoView
from petrictl.demo import CASES, run_demo
from petrictl.errors import EXIT_BUDGET, EXIT_VIOLATED, InputError, PetrictlError
from petrictl.report import write_view_report
from petrictl.report.campaign import write_demo_reports
from petrictl.report.live import LiveViewer
from petrictl.report.model import view_of
from petrictl.run.loop import Limits, UnknownSituation
from petrictl.run.mcaplog import is_mcap, require_libraries
from petrictl.run.session import (
    RECORD_EVERY,
    SIM_WORLD,
    SessionResult,
    check_output,
    check_save_path,
    config_from_files,
    load_factory,
    resolve_world,
    run_session,
)
from petrictl.run.words import Narrator
from petrictl.scenario.scene import Scene
from petrictl.scenario.script import DemoScript, load_script

__all__ = ["ask_handler", "check_output", "demo", "run"]


def ask_handler(default: str | None, scene: Scene
                ) -> Callable[[UnknownSituation], DemoScript | None]:
    """``--on-unknown ask``: ask on the terminal whether to learn, then which demonstration.

    The questions are read from stdin. When it ends (no terminal, a closed pipe) the
    answer is "no": the run ends "needs help" with the unknown state described, instead of
    waiting or aborting without a verdict.
    """
    def ask(situation: UnknownSituation) -> DemoScript | None:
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
    viewer = LiveViewer(port)
    click.echo(f"live viewer: {viewer.url} (port {viewer.port}, 127.0.0.1 only)", err=True)
    return viewer


def _world_factory(world: str, **sim_only: Any) -> str:
    """``--world``'s MODULE:FACTORY; InputError when an option only the PyBullet world has
    (``--record``, ``--gui``: its camera and window) is given with another world."""
    factory = resolve_world(world)
    given = [f"--{k}" for k, v in sim_only.items() if v]
    if factory != SIM_WORLD and given:
        raise InputError(f"{', '.join(given)} film or show the PyBullet world only, not "
                         f"--world {world}")
    return factory


def write_report(result: SessionResult, out: str, video: str | None) -> None:
    """``--report``: the viewer of the run just done (its own events) written to ``out``."""
    view = view_of(result.events, str(result.log or "the run"))
    done = write_view_report(view, out, video_file=video,
                             title=f"petrictl run report: {Path(out).stem}")
    click.echo(f"wrote the report {done.path} ({done.size / 1024:.0f} KiB)", err=True)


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
              show_default=True,
              help="camera: look with the camera, and the arm acts on the poses it saw "
                   "(ground truth is sealed off from the skills); truth: the simulator's "
                   "poses (debugging).")
@click.option("--noise", type=click.Choice(["clean", "realistic"]), default=None,
              help="The camera's noise profile, over the scene's own camera.noise "
                   "(docs/formats.md, 'Camera noise'): realistic is a consumer RGB-D camera.")
@click.option("--learn-from", "learn_from", type=click.Choice(["video", "trace"]),
              default="video", show_default=True,
              help="What a taught correction is learned from: the recorded video, or its "
                   "trace of poses.")
@click.option("--generalise/--exact", default=True, show_default=True,
              help="A taught correction also covers its error state's twin across the "
                   "turned threshold (--exact: only the state the robot saw; "
                   "docs/learning.md, 'Generalised lessons').")
@click.option("--log", "log_path", default=None, type=click.Path(dir_okay=False),
              help="Write the run log: JSON lines (schema: docs/formats.md, 'Run logs'), or "
                   "MCAP for a .mcap file (ROS 2 messages for Foxglove and Rerun, the "
                   "--record video's frames in it; 'MCAP run logs').")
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
@confidence_option
@world_option
@json_option
def run(net: str, scene_path: str | None, goal: str | None, perturb_path: str | None,
        on_unknown: str | None, teach_path: str | None, save_path: str | None, sense: str,
        noise: str | None, learn_from: str, generalise: bool, log_path: str | None,
        video_path: str | None, gui: bool, seed: int | None, max_actions: int, attempts: int,
        timeout: float, report_path: str | None, live: bool, live_port: int,
        confidence: float, world: str, as_json: bool) -> None:
    """Perform the task NET with the simulated robot, checking the world after every action.

    The robot looks (camera by default) before the first action and after each one. A
    known but unexpected marking makes it replan; an unknown state is handled by
    --on-unknown: it asks "May I learn to correct it?", or learns from --teach DEMO
    without asking, or stops. A learned correction extends the net only after the
    five-rule recovery check, and only when its recording starts in the state the robot
    saw. Every run ends with a verdict (goal reached, needs help, gave up) and its reason;
    exit 0 when the goal is reached, 3 when a budget (--timeout, --max-actions, --attempts)
    ended it first, 1 when it ended otherwise without the goal. The run is told step by
    step on stdout (with --json on stderr, and stdout holds the result as JSON).

    A net made by `petrictl learn` remembers its scene: --scene may then be left out (a
    scene file changed since learning is refused, naming both checksums).
    --report FILE writes the run's HTML viewer at the end; --live serves it on 127.0.0.1
    while the run goes on.

    A hierarchical NET (docs/hierarchy.md) is run by level: the plan is made over the top
    net and a sub-task's plan when it is entered; an error inside a sub-task is recovered
    inside it first, at the level above only when it has no plan of its own. Each step is
    told with its level ("in sub-task tower: ..."), and the log, --json and the viewer
    carry it.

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
      petrictl run nets/blocks3/net.yaml --scene nets/blocks3/scene.yaml --world gridworld
    """
    t0 = time.monotonic()
    factory = _world_factory(world, record=video_path, gui=gui)
    check_save_path(save_path)
    check_output(log_path, "the run log")
    if is_mcap(log_path):
        require_libraries()
    check_output(report_path, "the report")
    config = config_from_files(
        net, scene_file=scene_path, goal=goal, perturb_file=perturb_path,
        teach_file=teach_path, on_unknown=on_unknown, interactive=_interactive(),
        ask=ask_handler, save=save_path, log=log_path, noise=noise,
        say=lambda text: click.echo(text, err=True), sense=sense, learn_from=learn_from,
        seed=seed, gui=gui, video=video_path, video_every=RECORD_EVERY, generalise=generalise,
        world_factory=factory,
        limits=Limits(max_actions=max_actions, attempts_per_error=attempts, wall_time=timeout,
                      confidence=confidence),
        options={} if factory == SIM_WORLD else {"world": factory})
    viewer = _live_viewer(live_port) if live else None
    config.listeners = [Narrator(config.net, lambda text: click.echo(text, err=as_json)),
                        *([viewer] if viewer is not None else [])]
    result = run_session(config)
    if viewer is not None:
        viewer.finish()
    if report_path is not None:
        write_report(result, report_path, video_path)
    if save_path is not None:
        click.echo(f"saved the net to {save_path}", err=True)
    data = result.to_dict()
    data["seconds"] = round(time.monotonic() - t0, 3)
    if as_json:
        emit_json(data)
    if result.budget is not None:
        exit_with(EXIT_BUDGET)
    if not result.reached_goal:
        exit_with(EXIT_VIOLATED)


@click.command()
@click.option("--out", "out_dir", default="petrictl-demo", show_default=True,
              type=click.Path(file_okay=False),
              help="Directory for the recordings, nets, pictures, run logs and videos.")
@click.option("--sense", type=click.Choice(["camera", "truth"]), default="camera",
              show_default=True, help="How the robot looks during the runs.")
@click.option("--videos/--no-videos", default=True, show_default=True,
              help="Write a video of the VI-B runs.")
@click.option("--noise", type=click.Choice(["clean", "realistic"]), default=None,
              help="The camera's noise profile, over the scene's own camera.noise "
                   "(docs/formats.md, 'Camera noise'): realistic is a consumer RGB-D camera.")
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
@confidence_option
@world_option
@json_option
def demo(out_dir: str, sense: str, videos: bool, noise: str | None, learn_from: str,
         seed: int | None, fresh: bool, report_path: str | None, confidence: float,
         world: str, as_json: bool) -> None:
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
    the same scene and script, are reused (said so; --fresh starts over). With --world W
    the cases run in W (the demonstrations are still recorded and learned in the
    simulator, and W's runs are not filmed). Exit 0 when every case reaches the goal with
    the paper's plans, 1 when not.

    \b
    Examples:
      petrictl demo --out /tmp/demo
      petrictl demo --out /tmp/demo --fresh
      petrictl demo --out /tmp/demo --json
      petrictl demo --out /tmp/demo-noisy --noise realistic
      petrictl demo --out /tmp/demo --report /tmp/demo/index.html
    """
    if report_path is not None and Path(report_path).parent.resolve() != Path(out_dir).resolve():
        check_output(report_path, "the report")  # (--out itself the demo makes)

    factory = resolve_world(world)
    load_factory(factory)  # a --world that cannot be loaded, before the recordings
    view = DemoView(len(CASES), as_json=as_json, tty=progress_enabled())
    report = run_demo(Path(out_dir), sense=sense, videos=videos and factory == SIM_WORLD,
                      seed=seed, noise=noise, learn_from=learn_from, progress=view.stage,
                      on_case=view.case, fresh=fresh, world_factory=factory,
                      confidence=confidence)
    view.finish(report)
    if report_path is not None:
        done = write_demo_reports(report, report_path)
        click.echo(f"wrote the reports: {done.path} and one per case", err=True)
    if as_json:
        emit_json(report.to_dict())
    if not report.ok:
        exit_with(EXIT_VIOLATED)
