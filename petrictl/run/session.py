"""One run, wired in one place: net, scene, perturbations, seed, sense, teacher, limits, log.

``petrictl run``, ``petrictl demo`` and the campaign (:mod:`petrictl.campaign`) all run
through :func:`run_session`: from a :class:`SessionConfig` it makes the world, wires the
run log, the captions and the video's clock into the loop's listener, runs
:func:`petrictl.run.loop.execute` and, when asked, saves the extended net with its history.
:func:`config_from_files` builds the configuration of ``petrictl run`` from its files: the
net checked against the scene, the perturbations against both, the unknown-state handler
and the directory the lessons go to.

The world is made by ``world_factory`` (``"module:function"``, importable in a spawned
worker process), called as ``factory(config)`` and returning ``(world, extender)``: the
world as a context manager and the learner of taught corrections. The default,
:func:`sim_world`, is the PyBullet world (:func:`make_world`) with the video-learning
extender; the tests give a symbolic world; a world outside the package is named by its
``module:function`` or by the name it registers in the entry-point group
:data:`WORLD_GROUP` (:func:`resolve_world`; docs/worlds.md). Every world is checked against
the protocol (:func:`petrictl.run.world.check_world`) before the robot moves.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.io import READ_FORMATS, format_of, read_net, write_net
from petrictl.learn.recovery import apply_extension
from petrictl.net import Net, parse_marking
from petrictl.run.levels import level_planner, save_by_level
from petrictl.run.log import RunLog, library_versions, video_stamped, video_time
from petrictl.run.loop import (
    Limits,
    RunResult,
    UnknownHandler,
    default_planner,
    execute,
    learning_extender,
)
from petrictl.run.simworld import SimWorld
from petrictl.run.world import check_world, net_objects
from petrictl.scenario.perturbation import PerturbationPlan, load_perturbations
from petrictl.scenario.scene import Scene, load_scene, with_noise
from petrictl.scenario.script import DemoScript, load_script
from petrictl.sim.provenance import resolve_scene

__all__ = ["SIM_WORLD", "WORLD_GROUP", "SessionConfig", "SessionResult", "captioned",
           "check_net_scene", "check_output", "check_save_path", "choose_handler",
           "config_from_files", "lesson_dir", "load_factory", "make_session_world",
           "make_world", "resolve_world", "run_session", "save_net", "sim_world", "world_names"]

#: A filmed run keeps every third camera frame (10 fps for the usual 30 fps camera): rendering
#: is most of a filmed run's time, and only the frames kept are rendered (``run --record``,
#: ``campaign --record``).
RECORD_EVERY = 3

#: The default world factory: PyBullet, camera, the video-learning extender.
SIM_WORLD = "petrictl.run.session:sim_world"
#: The entry-point group in which a package registers its worlds (``NAME = "module:factory"``).
WORLD_GROUP = "petrictl.worlds"
#: The worlds petrictl itself has, by name (entry points may add others).
BUILTIN_WORLDS = {"sim": SIM_WORLD}

Listener = Callable[[dict[str, Any]], None]


@dataclass
class SessionConfig:
    """Everything one run needs.

    ``scene`` is a loaded :class:`~petrictl.scenario.scene.Scene` (or whatever the world
    factory reads); ``goal`` the marking to cover (None: the net's); ``on_unknown`` decides
    about unknown states (None: stop with ``needs help``); ``log`` is the JSON-lines run
    log's path (None: kept in memory only); ``teach_dir`` keeps the recordings of taught
    corrections; ``video`` films the run (every ``video_every``-th frame). ``listeners``
    receive each event as the log wrote it (a narrator, a live viewer). ``save`` writes the
    net as it is at the end, each lesson with its history record, starting from
    ``net_file`` (the file ``net`` was read from). ``generalise`` gives each taught
    error state its pose twin (:func:`petrictl.learn.recovery.extend_from_perception`):
    one lesson then covers the block seen turned and not turned. ``mode`` names how
    unknown states are handled (``ask``, ``teach``, ``stop``, a teacher's policy; None:
    ``teach`` with a handler, else ``stop``); ``scene_file``, ``perturb_file``,
    ``teach_file`` and ``noise`` say where the scene, perturbations and teaching script
    came from. The ``start`` event's options are built from all these by
    :meth:`start_options`, nowhere else; ``options`` only adds labels (a demo's case, a
    campaign's round and episode).
    """

    net: Net
    scene: Any
    perturbations: PerturbationPlan = field(default_factory=PerturbationPlan)
    seed: int | None = None
    sense: str = "camera"
    learn_from: str = "video"
    on_unknown: UnknownHandler | None = None
    limits: Limits = field(default_factory=Limits)
    log: str | Path | None = None
    teach_dir: str | Path | None = None
    world_factory: str = SIM_WORLD
    options: dict[str, Any] = field(default_factory=dict)
    goal: np.ndarray | None = None
    gui: bool = False
    video: str | Path | None = None
    video_every: int = 1
    listeners: Sequence[Listener] = ()
    save: str | Path | None = None
    net_file: str | None = None
    generalise: bool = True
    mode: str | None = None
    scene_file: str | None = None
    perturb_file: str | None = None
    teach_file: str | None = None
    noise: str | None = None
    #: Called with the world once it is made; the listener it returns gets every event
    #: while the world is open (a campaign's :class:`petrictl.run.referee.Referee`).
    referee: Callable[[Any], Listener] | None = None

    def start_options(self) -> dict[str, Any]:
        """The ``start`` event's ``options``: the run's settings as the configuration has
        them (the one place they are assembled), then the labels of ``options``."""
        limits = self.limits
        return {"sense": self.sense, "learn_from": self.learn_from,
                "on_unknown": self.mode or ("teach" if self.on_unknown else "stop"),
                "teach": self.teach_file, "perturb": self.perturb_file,
                "scene": self.scene_file, "net_file": self.net_file,
                "max_actions": limits.max_actions, "attempts": limits.attempts_per_error,
                "timeout": limits.wall_time, "confidence": limits.confidence,
                "record": None if self.video is None else str(self.video), "gui": self.gui,
                "noise": self.noise, "generalise": self.generalise, **self.options}


@dataclass
class SessionResult(RunResult):
    """A run's :class:`~petrictl.run.loop.RunResult` with the events its log holds."""

    events: list[dict[str, Any]] = field(default_factory=list)
    log: Path | None = None


# ----- checks before the robot moves -------------------------------------------------
def check_output(path: str | None, what: str) -> None:
    """Refuse an output file that cannot be written before the robot starts (InputError).

    A run that has learned a correction must not end in a path that cannot be written,
    so ``--save`` and ``--log`` are checked first: the directory exists and is writable.
    """
    if path is None:
        return
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"cannot write {what}: directory {str(directory)!r} does not exist",
                         source=path)
    if not os.access(directory, os.W_OK):
        raise InputError(f"cannot write {what}: directory {str(directory)!r} is not writable",
                         source=path)


def check_save_path(path: str | None) -> None:
    """Refuse ``--save`` to a file the next run could not read, or not write (InputError)."""
    check_output(path, "the net")
    if path is not None and format_of(path) not in READ_FORMATS:
        kind = Path(path).suffix or "a file without extension"
        raise InputError(f"cannot save the net as {kind} (use .yaml or .pnml: the next run "
                         f"reads it)", source=path)


def check_net_scene(net: Net, scene: Scene, *, net_source: str | None = None,
                    scene_source: str | None = None) -> None:
    """Refuse a net that cannot run in ``scene``: a place without an object state, or an
    object the scene lacks (InputError naming the file)."""
    try:
        objects = net_objects(net)
    except InputError as exc:  # name the file, not only the net
        raise InputError(exc.reason, source=net_source) from None
    missing = [o for o in objects if o not in scene.object_names]
    if missing:
        raise InputError(f"the scene has no object(s) {', '.join(missing)} of net "
                         f"{net.name!r}", source=scene_source)


def choose_handler(on_unknown: str | None, script: DemoScript | None, *, interactive: bool,
                   ask: Callable[[], UnknownHandler]) -> tuple[str, UnknownHandler | None]:
    """The ``--on-unknown`` mode and its handler.

    The default mode is ``teach`` when a demonstration is given, else ``ask`` when
    ``interactive``, else ``stop``. ``teach`` answers every unknown state with ``script``;
    ``ask`` uses the handler ``ask()`` makes; ``stop`` has none (the run ends
    ``needs help``).
    """
    mode = on_unknown or ("teach" if script is not None else
                          "ask" if interactive else "stop")
    if mode == "teach" and script is None:
        raise InputError("--on-unknown teach needs --teach DEMO (a demonstration script)")
    if mode == "teach":
        return mode, lambda situation: script
    if mode == "ask":
        return mode, ask()
    return mode, None


def lesson_dir(save: str | None, log: str | None) -> Path | None:
    """Where the recordings of taught corrections go: beside the saved net, else beside the
    log (``OUT.lessons/``); None (a temporary directory) when the run keeps neither."""
    keep = save or log
    return None if keep is None else Path(f"{keep}.lessons")


def config_from_files(net_file: str, *, scene_file: str | None = None,
                      goal: str | None = None, perturb_file: str | None = None,
                      teach_file: str | None = None, on_unknown: str | None = None,
                      interactive: bool = False,
                      ask: Callable[[str | None, Scene], UnknownHandler] | None = None,
                      save: str | None = None, log: str | None = None,
                      noise: str | None = None,
                      say: Callable[[str], None] = lambda _text: None,
                      **settings: Any) -> SessionConfig:
    """The configuration of ``petrictl run NET``, every file read and checked.

    The scene is ``scene_file`` or the one the net remembers (a note about it goes to
    ``say``); the net is checked against it, the perturbations against both, the teaching
    script against the scene; ``noise`` names the camera's noise profile over the scene's
    own (None keeps it). ``ask(teach_file, scene)`` makes the handler of
    ``--on-unknown ask``. ``settings`` are further :class:`SessionConfig` fields (seed,
    sense, limits, video, …). Bad input raises InputError naming the file.
    """
    net = read_net(net_file)
    scene_file, note = resolve_scene(net, net_file, scene_file)
    if note is not None:
        say(note)
    scene = with_noise(load_scene(scene_file), noise)
    check_net_scene(net, scene, net_source=net_file, scene_source=scene_file)
    goal_vec = parse_marking(net, goal) if goal is not None else None
    plan = load_perturbations(perturb_file) if perturb_file else PerturbationPlan()
    plan.check(scene, net.transition_ids, source=perturb_file)
    script = None
    if teach_file is not None:
        script = load_script(teach_file)
        script.check(scene)
    mode, handler = choose_handler(
        on_unknown, script, interactive=interactive,
        ask=lambda: None if ask is None else ask(teach_file, scene))
    return SessionConfig(net=net, scene=scene, perturbations=plan, goal=goal_vec,
                         on_unknown=handler, log=log, save=save, net_file=net_file,
                         teach_dir=lesson_dir(save, log), mode=mode,
                         scene_file=str(scene_file), perturb_file=perturb_file,
                         teach_file=teach_file, noise=noise, **settings)


# ----- the world ---------------------------------------------------------------------
def world_names() -> dict[str, str]:
    """The worlds ``--world NAME`` can pick: the built-in ones and those the installed
    packages register in :data:`WORLD_GROUP`, as ``{name: "module:factory"}``."""
    out = dict(BUILTIN_WORLDS)
    for ep in metadata.entry_points(group=WORLD_GROUP):
        out.setdefault(ep.name, ep.value)
    return out


def resolve_world(spec: str) -> str:
    """The ``module:factory`` of ``--world spec``: ``spec`` itself when it has a colon, else
    the world registered under that name (InputError listing the names when none is)."""
    if ":" in spec:
        return spec
    names = world_names()
    if spec not in names:
        raise InputError(f"--world {spec}: no world of that name (registered: "
                         f"{', '.join(sorted(names))}; or give MODULE:FACTORY)")
    return names[spec]


def load_factory(spec: str) -> Callable[[SessionConfig], tuple[Any, Any]]:
    """The factory named by ``"module:function"`` (or a registered world's name).

    InputError naming ``spec`` for a malformed one, a module that cannot be imported, a
    factory the module lacks or one that is not callable."""
    target = resolve_world(spec)
    module, _, attr = target.partition(":")
    if not module or not attr:
        raise InputError(f"--world {spec}: a world factory is MODULE:FACTORY, not "
                         f"{target!r}")
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise InputError(f"--world {spec}: cannot import module {module!r} ({exc})") from None
    except Exception as exc:  # the module's own code failed on import: say so, not a trace
        raise InputError(f"--world {spec}: importing module {module!r} failed: "
                         f"{type(exc).__name__}: {exc}") from None
    factory = getattr(mod, attr, None)
    if factory is None:
        raise InputError(f"--world {spec}: module {module!r} has no factory {attr!r}")
    if not callable(factory):
        raise InputError(f"--world {spec}: {target} is not callable (a factory is called "
                         f"with the run's SessionConfig)")
    return factory


def make_session_world(config: SessionConfig) -> tuple[Any, Any]:
    """``(world, extender)`` from ``config.world_factory``, checked: a pair, a world that
    speaks the protocol (:func:`petrictl.run.world.check_world`), a callable extender (or
    None). InputError naming the factory otherwise."""
    spec = config.world_factory
    made = load_factory(spec)(config)
    if not isinstance(made, tuple) or len(made) != 2:
        raise InputError(f"--world {spec}: the factory must return (world, extender), not "
                         f"{type(made).__name__}")
    world, extender = made
    check_world(world, spec)
    if extender is not None and not callable(extender):
        raise InputError(f"--world {spec}: the extender the factory returned is not "
                         f"callable")
    return world, extender


def make_world(scene: Scene, **kwargs: Any) -> Any:
    """The PyBullet world a run acts in (a seam for tests: they hand in a fake here)."""
    return SimWorld(scene, **kwargs)


def sim_world(config: SessionConfig) -> tuple[Any, Any]:
    """The PyBullet world of ``config`` (:func:`make_world`) and the video-learning
    extender."""
    world = make_world(config.scene, sense=config.sense, seed=config.seed, gui=config.gui,
                       video=config.video,
                       teach_dir=config.teach_dir, video_every=config.video_every)
    return world, learning_extender(config.scene, source=config.learn_from,
                                    generalise=config.generalise)


# ----- the run -----------------------------------------------------------------------
def captioned(listener: Listener, world: Any) -> Listener:
    """``listener`` that also hands each event to ``world.note`` (the video's captions),
    when the world has one (a fake world does not)."""
    note = getattr(world, "note", None)
    if note is None:
        return listener

    def both(event: dict[str, Any]) -> None:
        listener(event)
        note(event)

    return both


def _listener(config: SessionConfig, log: RunLog, world: Any) -> Listener:
    """The loop's listener: the log first, then ``config.listeners`` with the logged event,
    the world's captions; a filmed run's events are stamped with the video's time."""

    others = [*config.listeners, *([config.referee(world)] if config.referee else [])]

    def listen(event: dict[str, Any]) -> None:
        record = log.write(event)
        for other in others:
            other(record)

    out = captioned(listen, world)
    if config.video is not None:
        out = video_stamped(out, lambda: video_time(world))
    return out


def run_session(config: SessionConfig) -> SessionResult:
    """Run ``config.net`` once in a fresh world; the log (when asked) is written whole,
    and the net saved (``config.save``) with the history of what it learned.

    The net is checked against the scene first (InputError: a place without an object
    state, an object the scene lacks).

    Returns the :class:`~petrictl.run.loop.RunResult` of :func:`petrictl.run.loop.execute` (which
    always ends with a verdict) with the run's events.
    """
    if isinstance(config.scene, Scene):  # (a world factory may read something else)
        check_net_scene(config.net, config.scene, net_source=config.net_file)
    seed = getattr(config.scene, "seed", None) if config.seed is None else config.seed
    config.seed = seed
    log = RunLog(None if config.log is None else str(config.log))
    config.perturbations.reset()
    world, extender = make_session_world(config)
    with world:
        result = execute(config.net, world, goal=config.goal, on_unknown=config.on_unknown,
                         extender=extender, perturbations=config.perturbations,
                         limits=config.limits, listener=_listener(config, log, world),
                         start={"seed": seed, "versions": library_versions(),
                                "options": config.start_options()},
                         levels=level_planner(config.net_file, config.net, default_planner))
    # (an MCAP log gets the video's frames, now that the world has closed the video)
    video = config.video if config.video is not None and Path(config.video).is_file() \
        else None
    log.flush(video=video)
    if config.save is not None:
        goal = None if config.goal is None else config.net.marking_dict(config.goal)
        save_net(config.net_file, result, config.save, goal=goal)
    fields = {f.name: getattr(result, f.name) for f in dataclasses.fields(RunResult)}
    return SessionResult(**fields, events=log.events, log=log.path)


def save_net(net_file: str | None, result: RunResult, out: str | Path,
             goal: Mapping[str, int] | None = None) -> None:
    """Write the run's final net to ``out``: each learned extension through
    :func:`petrictl.learn.recovery.apply_extension` (atomic, with its record in
    ``OUT.history.jsonl``) starting from ``net_file``, or the net as it was when nothing
    was learned.

    A hierarchical ``net_file`` keeps each lesson learned inside a sub-task in the
    sub-task's own file (:func:`petrictl.run.levels.save_by_level`).

    ``goal`` (``{place: tokens}``) is the goal the run checked its lessons against (its
    ``--goal``); the check that guards the write uses the same one, so a lesson the run
    accepted is not refused at the door.
    """
    lessons = [e.extension for e in result.extensions if e.extension is not None]
    if net_file is not None and save_by_level(net_file, lessons, out, goal)[1]:
        return  # a hierarchy: each lesson in its sub-task's file (run/levels.py)
    written = False
    if lessons and net_file is not None:
        for ext in lessons:
            options = None if goal is None else {"goal": ext.net.vector(goal)}
            done = apply_extension(out if written else net_file, ext, out=out,
                                   check_options=options)
            written = written or done.written
    if not written:  # nothing learned, or every lesson was already in the net
        write_net(result.net, out)
