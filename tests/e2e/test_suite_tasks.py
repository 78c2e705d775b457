"""End to end in the simulator, with the camera: every suite task (nets/suite/*/) is
learned from video — `record` of each demonstration script, `learn` from the videos —
into a net that `check` finds sound, and its clean run reaches the goal; with the clean
and the realistic camera (issue 27's acceptance). A task with a container (a bowl, a tray)
is recorded with depth, as nets/kitchen is: what stands in a tray is partly hidden by its
walls, and one RGB frame cannot tell a box behind another in it from one on it. A case
takes 30-90 s (a six-box palletizing several minutes)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli

SUITE = Path(__file__).resolve().parents[2] / "nets" / "suite"
#: The (task, noise) cases whose learning from video does not pass yet, and why (each said
#: in the task's README): reported as xfail and not run, since each films and perceives a
#: depth video for minutes of CI; run them with ``--runxfail`` when working on them.
NOT_YET = {
    ("palletizing", "clean"): "learned but unsound: in row-first red under cyan shows a "
                              "strip of its front face and is seen off its cell (at T)",
    ("palletizing", "realistic"): "not tried: the clean case fails first",
}
TASKS = sorted(p.name for p in SUITE.iterdir() if (p / "scene.yaml").is_file())
CONTAINER = re.compile(r"shape:\s*(bowl|tray)\b")

pytestmark = pytest.mark.slow


def petrictl(*args: object) -> tuple[int, dict, str]:
    res = CliRunner().invoke(cli, [str(a) for a in args])
    data = json.loads(res.stdout) if res.stdout.strip().startswith("{") else {}
    return res.exit_code, data, res.output


def scene_with(task: str, noise: str, where: Path) -> Path:
    """The task's scene, with the camera's noise profile set (the scene the recordings,
    the learning and the run must share)."""
    text = (SUITE / task / "scene.yaml").read_text()
    assert text.count("fps: 30}") == 1
    out = where / "scene.yaml"
    out.write_text(text.replace("fps: 30}", f"fps: 30, noise: {noise}}}"))
    return out


CASES = [pytest.param(task, noise, id=f"{task}-{noise}",
                      marks=[pytest.mark.xfail(reason=NOT_YET[task, noise], run=False)]
                      if (task, noise) in NOT_YET else [])
         for task in TASKS for noise in ("clean", "realistic")]


@pytest.mark.parametrize("task, noise", CASES)
def test_a_suite_task_is_learned_from_video_sound_and_reaches_its_goal(tmp_path, task, noise):
    scene = scene_with(task, noise, tmp_path)
    depth = ("--depth",) if CONTAINER.search(scene.read_text()) else ()
    recordings = []
    for script in sorted((SUITE / task / "demos").glob("*.yaml")):
        rec = tmp_path / script.stem
        code, _, out = petrictl("record", "--scene", scene, "--script", script, "-o", rec,
                                 *depth)
        assert code == 0, out
        recordings.append(rec)
    net = tmp_path / "net.yaml"
    code, learned, out = petrictl("learn", *recordings, "--scene", scene, "-o", net, "--json")
    assert code == 0 and learned["sound"], learned.get("check", out)
    code, check, _ = petrictl("check", net, "--json")
    assert code == 0 and check["sound"]
    code, run, out = petrictl("run", net, "--scene", scene, "--json")
    assert code == 0 and run["reached_goal"], run.get("reason", out)
