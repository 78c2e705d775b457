"""SIGKILL at random moments of ``learn --extend`` and ``undo``: nothing is ever lost.

Each round starts ``petrictl learn --extend`` (when the net is the old one) or ``petrictl
undo`` (when it is the extended one) as a subprocess on a small trace recording and kills it
with SIGKILL after a random delay. Half of the rounds are killed at a random moment of
the whole run; the other half set the history's test hook ``PETRICTL_HISTORY_PAUSE`` (the
process lingers between its write steps), wait until the history record is appended and
kill within the next moments, so the kill lands just before or just after the net is
replaced. After every kill the net file must parse and
be byte for byte the old net or the new one, and the history must agree with it: the
extension is in effect exactly when the net is the new one.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from learn_fakes import BLOCKS_NET, BLOCKS_SCENE, ROOT, blocks_poses, write_trace_recording

from petrictl.io import read_net
from petrictl.learn.history import history_paths, read_history
from petrictl.scenario.scene import load_scene

pytestmark = pytest.mark.slow  # kills dozens of petrictl processes at random moments

KILLS = 30
MAX_ROUNDS = 90
#: Seconds the history pauses between its write steps in the aimed rounds.
PAUSE = 0.2
#: Upper bound on one round (s): the test stays bounded even on a loaded machine.
ROUND_LIMIT = 30.0


def _command(net: Path, rec: Path, op: str) -> list[str]:
    base = [sys.executable, "-m", "petrictl"]
    if op == "extend":
        return [*base, "learn", "--extend", str(net), "--failed", "t3", str(rec), "--from",
                "trace", "--scene", str(BLOCKS_SCENE)]
    return [*base, "undo", str(net)]


def _env(pause: float | None) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("PETRICTL_HISTORY_PAUSE", None)
    if pause:
        env["PETRICTL_HISTORY_PAUSE"] = str(pause)
    return env


def _run_to_end(cmd: list[str]) -> float:
    t0 = time.monotonic()
    subprocess.run(cmd, check=True, capture_output=True, env=_env(None), timeout=ROUND_LIMIT)
    return time.monotonic() - t0


def test_sigkill_at_random_moments_leaves_old_or_new_net(tmp_path):
    scene = load_scene(BLOCKS_SCENE)
    poses = blocks_poses(scene)
    rec = write_trace_recording(tmp_path / "fix", scene, [poses["green_tilted"], poses["done"]])
    # the new net, made once without interruption (in a directory of its own)
    ref = tmp_path / "ref" / "net.yaml"
    ref.parent.mkdir()
    shutil.copy(BLOCKS_NET, ref)
    old = ref.read_bytes()
    durations = {"extend": _run_to_end(_command(ref, rec, "extend"))}
    new = ref.read_bytes()
    assert new != old and read_net(ref).n_transitions == 5
    durations["undo"] = _run_to_end(_command(ref, rec, "undo"))
    assert ref.read_bytes() == old

    net = tmp_path / "work" / "net.yaml"
    net.parent.mkdir()
    shutil.copy(BLOCKS_NET, net)
    jsonl = net.with_name(net.name + ".history.jsonl")
    rng = random.Random(20130514)
    killed = changed = rounds = 0
    while killed < KILLS and rounds < MAX_ROUNDS:
        rounds += 1
        is_new = net.read_bytes() == new
        op = "undo" if is_new else "extend"
        aimed = rounds % 2 == 0
        size0 = jsonl.stat().st_size if jsonl.exists() else 0
        proc = subprocess.Popen(_command(net, rec, op), env=_env(PAUSE if aimed else None),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if aimed:
            # wait (bounded) for the record to be appended, then kill within the pause
            # before the net is replaced, or just after it
            deadline = time.monotonic() + ROUND_LIMIT
            while proc.poll() is None and time.monotonic() < deadline:
                if jsonl.exists() and jsonl.stat().st_size > size0:
                    break
                time.sleep(0.005)
            delay = rng.uniform(0.0, 2 * PAUSE)
        else:
            delay = rng.uniform(0.0, durations[op] * 1.2)
        try:
            proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            killed += 1
        proc.wait(timeout=ROUND_LIMIT)

        data = net.read_bytes()
        assert data in (old, new), f"round {rounds}: the net is neither the old nor the new one"
        read_net(net)  # parses
        now_new = data == new
        changed += now_new != is_new
        hist = read_history(net)
        assert not hist.drift, f"round {rounds}: the history does not know the net"
        assert len(hist.stack()) == (1 if now_new else 0), f"round {rounds}: history disagrees"
        if hist.entries:
            assert hist.entries[-1]["after"] == hist.current
    assert killed >= KILLS, f"only {killed} of {rounds} rounds were killed before they ended"
    # the kills landed at different moments: some before the rename, some after it
    assert 0 < changed < rounds
    print(f"{rounds} rounds, {killed} SIGKILLs, {changed} of them after the rename, "
          f"{len(read_history(net).interrupted)} interrupted records")
    # after all this, the history still works: bring the net to the new one, then undo it
    if net.read_bytes() != new:
        subprocess.run(_command(net, rec, "extend"), check=True, capture_output=True,
                       env=_env(None), timeout=ROUND_LIMIT)
    subprocess.run(_command(net, rec, "undo"), check=True, capture_output=True,
                   env=_env(None), timeout=ROUND_LIMIT)
    assert net.read_bytes() == old
    # and no temporary file of a killed writer is left over once a change has completed
    _, store = history_paths(net)
    leftovers = [p.name for p in [*net.parent.iterdir(), *store.iterdir()]
                 if p.name.endswith(".tmp")]
    assert leftovers == []
