"""`petrictl perceive` through click's CliRunner."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli

ROOT = Path(__file__).resolve().parents[2]
SCENE = str(ROOT / "nets" / "blocks3" / "scene.yaml")


def run(*args: str):
    return CliRunner().invoke(cli, ["perceive", *args])


def test_help_ends_with_examples() -> None:
    result = run("--help")
    assert result.exit_code == 0
    assert "Examples:" in result.output
    assert "petrictl perceive /tmp/d1 --scene" in result.output


@pytest.mark.slow  # the simulator
def test_json_from_video_and_trace_agree(recording_red_first: Path) -> None:
    out = {}
    for src in ("video", "trace"):
        result = run(str(recording_red_first), "--scene", SCENE, "--from", src, "--json")
        assert result.exit_code == 0, result.output
        out[src] = json.loads(result.output)
    video, trace = out["video"], out["trace"]
    assert [s["states"] for s in video["segments"]] == [s["states"] for s in trace["segments"]]
    segs = video["segments"]
    assert len(segs) == 4
    assert segs[0]["states"]["blue"] == {"at": "L", "on": [], "under": []}
    assert segs[0]["states"]["red"] == {"at": "R", "on": ["green"], "under": []}
    assert segs[-1]["states"]["green"] == {"at": "C", "on": ["blue", "red"], "under": []}
    assert all({"start", "end", "objects"} <= set(m) for m in video["motions"])
    assert len(video["motions"]) == 3
    assert all(s["start"] <= s["end"] for s in segs)


@pytest.mark.slow  # the simulator
def test_text_output(recording_red_first: Path) -> None:
    result = run(str(recording_red_first), "--scene", SCENE, "--from", "trace")
    assert result.exit_code == 0, result.output
    assert "4 rest segments" in result.output
    assert "red: red at R on green" in result.output
    assert "green: green at C on blue and red" in result.output
    assert "motion: frames" in result.output


@pytest.mark.slow  # the simulator
def test_bare_trace_file_and_hidden_frames(tmp_path: Path,
                                           recording_red_first: Path) -> None:
    lines = (recording_red_first / "trace.jsonl").read_text().splitlines()
    rows = [json.loads(x) for x in lines]
    for row in rows[120:130]:
        row["objects"].pop("blue")  # blue unseen for ten frames
    trace = tmp_path / "t.jsonl"
    trace.write_text("".join(json.dumps(r) + "\n" for r in rows))
    result = run(str(trace), "--scene", SCENE, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["source"] == "trace"
    assert data["hidden"] == {"blue": [[120, 129]]}
    text = run(str(trace), "--scene", SCENE)
    assert "blue not visible in frames 120-129" in text.output


def test_bad_inputs_exit_2_without_traceback(tmp_path: Path) -> None:
    missing = run(str(tmp_path / "nope"), "--scene", SCENE)
    assert missing.exit_code == 2
    assert "no such recording" in missing.output
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"not a video at all")
    broken = run(str(bad), "--scene", SCENE)
    assert broken.exit_code == 2
    assert "cannot open the video" in broken.output and "Traceback" not in broken.output
    half = tmp_path / "half.jsonl"
    half.write_text('{"frame": 0, "t": 0.0, "objects": {"red": {"pos": [0.5, 0')
    truncated = run(str(half), "--scene", SCENE)
    assert truncated.exit_code == 2
    assert "half.jsonl:1" in truncated.output and "truncated" in truncated.output
    no_scene = run(str(half), "--scene", str(tmp_path / "scene.yaml"))
    assert no_scene.exit_code == 2


def test_corrupt_video_gives_one_line_on_stderr_in_a_real_process(tmp_path: Path) -> None:
    """FFmpeg inside OpenCV writes to the process's stderr directly (not through click), so
    only a real process shows whether its "moov atom not found" comes before our line."""
    for name, data in (("garbage.mp4", b"not a video at all" * 10),
                       ("cut.mp4", b"\x00\x00\x00\x18ftypmp42" + bytes(2000))):
        bad = tmp_path / name
        bad.write_bytes(data)
        env = {k: v for k, v in os.environ.items() if k != "OPENCV_FFMPEG_LOGLEVEL"}
        proc = subprocess.run([sys.executable, "-m", "petrictl", "perceive", str(bad),
                               "--scene", SCENE], capture_output=True, text=True, env=env,
                              timeout=120)
        assert proc.returncode == 2
        lines = proc.stderr.splitlines()
        assert len(lines) == 1, proc.stderr
        assert lines[0].startswith("petrictl: error: ") and name in lines[0]


@pytest.mark.slow  # the simulator
def test_trace_with_an_object_the_scene_lacks_or_another_scene(tmp_path: Path,
                                                               recording_red_first: Path
                                                               ) -> None:
    rows = [json.loads(x) for x in (recording_red_first / "trace.jsonl").read_text().splitlines()]
    for row in rows:
        row["objects"]["yellow"] = row["objects"]["blue"]
    extra = tmp_path / "extra.jsonl"
    extra.write_text("".join(json.dumps(r) + "\n" for r in rows))
    r = run(str(extra), "--scene", SCENE)
    assert r.exit_code == 2
    assert "extra.jsonl" in r.output and "'yellow' that the scene lacks" in r.output
    wide = tmp_path / "wide.yaml"
    wide.write_text(Path(SCENE).read_text().replace("radius: 0.08}", "radius: 0.12}"))
    for src in ("video", "trace"):
        r = run(str(recording_red_first), "--scene", str(wide), "--from", src)
        assert r.exit_code == 2, r.output
        assert "another scene" in r.output and "regions" in r.output
