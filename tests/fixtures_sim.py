"""Session-scoped recordings of the paper's demonstrations, made once per test session.

``tests/conftest.py`` imports these fixtures, so every test module can ask for them by
name and all modules share one recording of each script per session. Do not import them
into a test module: a fixture imported there is a separate definition, recorded again.

Each fixture records one script of ``nets/blocks3/demos/`` with the simulated person in
PyBullet (DIRECT mode, fixed seed) into a session temporary directory and returns its
path. Recording takes about 5-15 s per script on this machine, so each is made at most
once per session, and only when a test asks for it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from petrictl.scenario.scene import load_scene
from petrictl.scenario.script import load_script
from petrictl.sim.recorder import record

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "nets" / "blocks3" / "scene.yaml"
DEMOS = ROOT / "nets" / "blocks3" / "demos"
SEED = 7


def _record(factory: pytest.TempPathFactory, script_name: str) -> Path:
    out = factory.mktemp("rec") / script_name
    record(load_scene(SCENE), load_script(DEMOS / f"{script_name}.yaml"), out, seed=SEED)
    return out


@pytest.fixture(scope="session")
def recording_red_first(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """red-first: red to CR, blue to CL, green on both (the paper's t1 t2 t3)."""
    return _record(tmp_path_factory, "red-first")


@pytest.fixture(scope="session")
def recording_blue_first(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """blue-first: the same task with the first two moves swapped (t2 t1 t3)."""
    return _record(tmp_path_factory, "blue-first")


@pytest.fixture(scope="session")
def recording_fix_green(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """fix-green: green misaligned on red after t3, then set right (the paper's VI-B)."""
    return _record(tmp_path_factory, "fix-green")


@pytest.fixture(scope="session")
def recording_bad_fix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """bad-fix: the same error, then blue moved back to L (a correction that strands)."""
    return _record(tmp_path_factory, "bad-fix")
