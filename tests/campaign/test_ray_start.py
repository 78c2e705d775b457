"""A local Ray that fails to start is shut down and reported in one line, not left running."""

from __future__ import annotations

import sys
import types

import pytest

from petrictl.campaign.engines import RayEngine
from petrictl.errors import PetrictlError


def _fake_ray(calls: list[str]) -> types.ModuleType:
    """A stand-in ``ray`` whose start times out, as a loaded machine's did."""
    ray = types.ModuleType("ray")

    def init(**_: object) -> None:
        calls.append("init")
        raise TimeoutError("node timed out during startup")

    ray.init = init  # type: ignore[attr-defined]
    ray.is_initialized = lambda: False  # type: ignore[attr-defined]
    ray.shutdown = lambda: calls.append("shutdown")  # type: ignore[attr-defined]
    return ray


def test_a_start_that_times_out_is_shut_down_and_named(monkeypatch) -> None:
    calls: list[str] = []
    monkeypatch.setitem(sys.modules, "ray", _fake_ray(calls))
    want = r"a local Ray did not start .*no episode was run"
    with pytest.raises(PetrictlError, match=want), RayEngine(2):
        pytest.fail("the engine must not be entered")
    assert calls == ["init", "shutdown"]
