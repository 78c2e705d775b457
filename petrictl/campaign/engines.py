"""Where a campaign's episodes run: a local process pool, or Ray tasks.

Each engine is a context manager holding what it started (no module-level state): entering
starts the pool (or Ray), :meth:`run` yields each episode's line as it finishes, leaving
ends what was started — the workers at once when the campaign was interrupted (Ctrl-C, or
the consumer stopped), after their work otherwise. One engine serves all of a campaign's
rounds, so its workers keep their simulator clients. The episodes run through
:func:`petrictl.campaign.episode.episode_safe`: the same line whatever the engine.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from types import TracebackType
from typing import Any

from petrictl.campaign.episode import episode_safe
from petrictl.errors import InputError, PetrictlError

__all__ = ["QUIET_RAY", "LocalPool", "RayEngine", "make_engine"]

#: Ray settings for a local Ray the campaign starts: no task events, metrics or event
#: statistics (the dashboard is off too), which nobody reads during a campaign and which
#: on a small machine take CPU from the episodes (read when ray is imported; yours win).
QUIET_RAY = {"RAY_task_events_report_interval_ms": "0", "RAY_enable_metrics_collection": "0",
             "RAY_event_stats": "0", "RAY_USAGE_STATS_ENABLED": "0"}

Line = dict[str, Any]


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the campaign, which ends them and writes the summary."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalPool:
    """A ``spawn`` process pool of ``workers`` processes (one PyBullet client each); one
    worker runs the episodes in this process."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> LocalPool:
        if self.workers > 1:
            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             mp_context=mp.get_context("spawn"),
                                             initializer=_ignore_sigint)
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if kind is None:
            pool.shutdown(wait=True)
            return
        self._terminate(pool)

    @staticmethod
    def _terminate(pool: ProcessPoolExecutor) -> None:
        """End the pool's workers now (their episodes are lost; ``resume`` redoes them)."""
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()

    def run(self, tasks: Sequence[Mapping[str, Any]]) -> Iterator[Line]:
        """The episodes' lines as they finish."""
        if self._pool is None:
            for task in tasks:
                yield episode_safe(task)
            return
        futures = [self._pool.submit(episode_safe, t) for t in tasks]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:  # the consumer stopped, or Ctrl-C: the pool cannot go on
            pool, self._pool = self._pool, None
            self._terminate(pool)
            raise


class RayEngine:
    """Ray tasks, one CPU each: a local Ray of ``workers`` CPUs (started, and shut down at
    the end, unless one is running already), or the cluster at ``address``."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers = workers
        self.address = address
        self._ray: Any = None
        self._started = False

    def __enter__(self) -> RayEngine:
        if not self.address:
            for key, value in QUIET_RAY.items():
                os.environ.setdefault(key, value)
        try:
            import ray
        except ImportError:
            raise InputError("--engine ray needs Ray: pip install 'petrictl[ray]'") from None
        self._ray = ray
        if not ray.is_initialized():
            self._started = True
            try:
                self._init(ray)
            except Exception as exc:  # a start that timed out leaves its processes behind
                ray.shutdown()
                self._started = False
                where = self.address or "a local Ray"
                raise PetrictlError(f"{where} did not start ({exc}); no episode was run") \
                    from exc
        return self

    def _init(self, ray: Any) -> None:
        """Join the cluster at ``address``, or start a local Ray of ``workers`` CPUs."""
        if self.address:
            ray.init(address=self.address, log_to_driver=False)
        else:  # the workers import what this process imports (a world of the tests)
            env = {"env_vars": {"PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}}
            ray.init(num_cpus=max(1, self.workers), log_to_driver=False,
                     include_dashboard=False, runtime_env=env)

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False

    def run(self, tasks: Sequence[Mapping[str, Any]]) -> Iterator[Line]:
        """The episodes' lines as they finish."""
        ray = self._ray
        remote = ray.remote(num_cpus=1)(episode_safe)
        pending = [remote.remote(dict(t)) for t in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])


def make_engine(engine: str, workers: int, address: str | None = None
                ) -> LocalPool | RayEngine:
    """The engine named ``engine`` (``local`` or ``ray``), not yet entered."""
    if engine == "ray":
        return RayEngine(workers, address)
    return LocalPool(workers)
