"""Session-scoped recordings of the paper's demonstrations, made once per test session.

``tests/conftest.py`` imports these fixtures, so every test module can ask for them by
name and all modules share one recording of each script per session. Do not import them
into a test module: a fixture imported there is a separate definition, recorded again.

Each fixture records one script of ``nets/blocks3/demos/`` with the simulated person in
PyBullet (DIRECT mode, fixed seed) into a session temporary directory and returns its
path. Recording takes about 5-15 s per script on this machine, so each is made at most
once per session, and only when a test asks for it. Under pytest-xdist (``-n 2``) the
workers share one recording of each script: the first worker to ask records it into the
session's directory above the workers' own, under a lock, and the others wait for it and
read it (the tests only read recordings; one that changes files copies it first).
"""

from __future__ import annotations

import fcntl
import os
import shutil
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
    """The recording of ``script_name``: made once per session, whatever the workers."""
    base = factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):  # base is .../popen-gwN: share its parent
        base = base.parent
    recordings = base / "recordings"
    recordings.mkdir(exist_ok=True)
    out, done = recordings / script_name, recordings / f"{script_name}.done"
    with open(recordings / f"{script_name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # the others wait here while one records
        if not done.exists():
            if out.exists():  # a worker that failed while recording left it half made
                shutil.rmtree(out)
            record(load_scene(SCENE), load_script(DEMOS / f"{script_name}.yaml"), out,
                   seed=SEED)
            done.touch()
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
