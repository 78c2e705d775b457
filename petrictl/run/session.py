"""One run, wired in one place: net, scene, perturbations, seed, sense, teacher, limits, log.

``petrictl run`` and ``petrictl demo`` each wire a :class:`~petrictl.run.simworld.SimWorld`,
:func:`petrictl.run.execute`, a teaching policy and a run log by hand. :func:`run_session`
does it once from a :class:`SessionConfig`, so that a campaign (:mod:`petrictl.campaign`)
runs thousands of episodes through the same code, and so run and demo can move onto it.

The world is made by ``world_factory`` (``"module:function"``, importable in a spawned
worker process), called as ``factory(config)`` and returning ``(world, extender)``: the
world as a context manager and the learner of taught corrections. The default,
:func:`sim_world`, is the PyBullet world with the video-learning extender; the tests give a
symbolic world.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from petrictl.net import Net
from petrictl.run.loop import Limits, RunResult, UnknownHandler
from petrictl.scenario.perturbation import PerturbationPlan

__all__ = ["SIM_WORLD", "SessionConfig", "load_factory", "run_session", "sim_world"]

#: The default world factory: PyBullet, camera, the video-learning extender.
SIM_WORLD = "petrictl.run.session:sim_world"


@dataclass
class SessionConfig:
    """Everything one run needs. ``scene`` is a loaded :class:`~petrictl.scenario.scene.Scene`
    (or whatever the world factory reads); ``on_unknown`` decides about unknown states
    (None: stop with ``needs help``); ``log`` is the JSON-lines run log's path (None: none);
    ``teach_dir`` keeps the recordings of taught corrections."""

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


def load_factory(spec: str) -> Callable[[SessionConfig], tuple[Any, Any]]:
    """The function named by ``"module:function"`` (ValueError when it is not one)."""
    module, _, attr = spec.partition(":")
    if not module or not attr:
        raise ValueError(f"a world factory is 'module:function', not {spec!r}")
    return getattr(importlib.import_module(module), attr)


def sim_world(config: SessionConfig) -> tuple[Any, Any]:
    """The PyBullet world of ``config`` (DIRECT, no GUI) and the video-learning extender."""
    from petrictl.run.loop import learning_extender
    from petrictl.run.simworld import SimWorld

    world = SimWorld(config.scene, sense=config.sense, seed=config.seed,
                     teach_dir=config.teach_dir)
    return world, learning_extender(config.scene, source=config.learn_from)


def run_session(config: SessionConfig) -> RunResult:
    """Run ``config.net`` once in a fresh world; the log (when asked) is written whole.

    Returns the :class:`~petrictl.run.RunResult` of :func:`petrictl.run.execute`, which
    always ends with a verdict.
    """
    from petrictl.run.log import RunLog, library_versions
    from petrictl.run.loop import execute

    seed = getattr(config.scene, "seed", None) if config.seed is None else config.seed
    config.seed = seed
    log = RunLog(None if config.log is None else str(config.log))
    config.perturbations.reset()
    world, extender = load_factory(config.world_factory)(config)
    with world:
        result = execute(config.net, world, on_unknown=config.on_unknown, extender=extender,
                         perturbations=config.perturbations, limits=config.limits,
                         listener=log.write,
                         start={"seed": seed, "versions": library_versions(),
                                "options": {"sense": config.sense, **config.options}})
    log.flush()
    return result
