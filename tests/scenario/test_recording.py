"""The one home of recordings (petrictl/scenario/recording.py): metadata, checks, versions.

No simulator: recordings here are synthetic trace recordings in the ``petrictl record``
layout (tests/learn_fakes.py).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from learn_fakes import BLOCKS_SCENE, OBJECTS, blocks_poses, write_trace_recording

import petrictl
from petrictl.cli.main import cli
from petrictl.errors import InputError
from petrictl.run import log as runlog
from petrictl.scenario import recording
from petrictl.scenario.recording import (
    META_NAME,
    RECORDING_FILES,
    check_same_scene,
    check_trace,
    library_versions,
    open_recording,
    read_meta,
    read_trace,
    resolve_recording,
)
from petrictl.scenario.scene import load_scene
from petrictl.sim.recorder import RecordingInfo

SCENE = load_scene(BLOCKS_SCENE)

#: meta.json contents that are refused, and the words every command refuses them with.
BAD_META = [
    ("", "empty recording metadata"),
    ("  \n", "empty recording metadata"),
    ("{not json", "corrupt recording metadata"),
    ("[1, 2]", "not a petrictl recording"),
    ('{"petrictl_recording": 2}', "not a petrictl recording"),
    ('{"scene": {}}', "not a petrictl recording"),
]


@pytest.fixture
def rec(tmp_path: Path) -> Path:
    """A two-rest trace recording of the blocks scene (red moved)."""
    p = blocks_poses(SCENE)
    return write_trace_recording(tmp_path / "rec", SCENE, [p["start"], p["red_moved"]])


def _error_line(result) -> str:
    assert "Traceback" not in result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, result.stderr
    return lines[0]


@pytest.mark.parametrize(("text", "words"), BAD_META)
def test_read_meta_refuses_naming_the_file(tmp_path: Path, text: str, words: str) -> None:
    path = tmp_path / META_NAME
    path.write_text(text)
    with pytest.raises(InputError, match=words) as exc:
        read_meta(path)
    assert exc.value.source == str(path)


def test_read_meta_reads_a_recordings_metadata(rec: Path) -> None:
    meta = read_meta(rec / META_NAME)
    assert meta["petrictl_recording"] == recording.RECORDING_FORMAT
    assert meta["frames"] == len(read_trace(rec / "trace.jsonl").times)


@pytest.mark.parametrize(("text", "words"), BAD_META)
def test_perceive_and_learn_refuse_bad_metadata_alike(rec: Path, tmp_path: Path, text: str,
                                                       words: str) -> None:
    """The three readers of meta.json are one: perceive and learn give the same line."""
    (rec / META_NAME).write_text(text)
    runner = CliRunner()
    perceive = runner.invoke(cli, ["perceive", str(rec), "--scene", str(BLOCKS_SCENE),
                                   "--from", "trace"])
    learn = runner.invoke(cli, ["learn", str(rec), "--scene", str(BLOCKS_SCENE),
                                "--from", "trace", "-o", str(tmp_path / "n.yaml")])
    assert perceive.exit_code == learn.exit_code == 2
    line = _error_line(perceive)
    assert line == _error_line(learn)
    assert line.startswith("petrictl: error: ") and str(rec / META_NAME) in line
    assert words in line
    assert not (tmp_path / "n.yaml").exists()


def test_open_recording_without_metadata(rec: Path) -> None:
    (rec / META_NAME).unlink()
    found = open_recording(rec)
    assert found.meta is None and found.video is None
    assert found.trace == str(rec / "trace.jsonl")
    with pytest.raises(InputError, match=r"has no meta\.json"):
        resolve_recording(rec, OBJECTS, source="trace")


def test_check_trace(rec: Path) -> None:
    trace = read_trace(rec / "trace.jsonl")
    check_trace(trace, OBJECTS, frames=len(trace.times), complete=True)
    with pytest.raises(InputError, match="shows object 'blue' that the scene lacks"):
        check_trace(trace, ["red", "green"])
    with pytest.raises(InputError, match="no poses of yellow"):
        check_trace(trace, [*OBJECTS, "yellow"], complete=True)
    check_trace(trace, [*OBJECTS, "yellow"])  # not asked to be complete
    n = len(trace.times)
    with pytest.raises(InputError, match=f"truncated trace: {n} frames, the metadata says "
                                         f"{n + 1}") as exc:
        check_trace(trace, OBJECTS, frames=n + 1)
    assert exc.value.source == str(rec / "trace.jsonl")


def test_check_same_scene_compares_the_metadata(rec: Path, tmp_path: Path) -> None:
    ref = resolve_recording(rec, OBJECTS, source="trace")
    check_same_scene([ref], SCENE)
    other = dict(read_meta(rec / META_NAME))
    other["scene"] = {**other["scene"], "regions": {"X": {"center": [0.5, 0.0],
                                                          "radius": 0.05}}}
    moved = tmp_path / "moved"
    moved.mkdir()
    (moved / "trace.jsonl").write_bytes((rec / "trace.jsonl").read_bytes())
    (moved / META_NAME).write_text(json.dumps(other))
    ref2 = resolve_recording(moved, OBJECTS, source="trace")
    with pytest.raises(InputError, match="are of different scenes \\(their regions differ\\)"):
        check_same_scene([ref, ref2])
    with pytest.raises(InputError, match="another scene than"):
        check_same_scene([ref2], SCENE)


def test_one_library_versions() -> None:
    """Recordings and run logs record the same versions, read from package metadata."""
    assert runlog.library_versions is library_versions
    versions = library_versions()
    assert set(versions) == {"petrictl", "numpy", "scipy", "pybullet", "opencv", "python"}
    assert versions["python"] == ".".join(map(str, sys.version_info[:3]))
    for key in ("numpy", "scipy", "pybullet"):
        assert versions[key] == metadata.version(key)
    assert versions["opencv"] is not None  # the project depends on it


def test_the_recorder_lists_the_files_of_the_home() -> None:
    info = RecordingInfo(out_dir="x", frames=1, fps=30, sim_seconds=0.1, wall_seconds=0.1,
                         seed=0)
    assert info.to_dict()["files"] == list(RECORDING_FILES)
    assert RECORDING_FILES == ("video.mp4", "trace.jsonl", "meta.json")


def test_scenario_is_plain_data() -> None:
    """Importing the scenario layer starts no simulator, no OpenCV and nothing above it."""
    code = ("import sys\n"
            "import petrictl.scenario.scene, petrictl.scenario.script\n"
            "import petrictl.scenario.perturbation, petrictl.scenario.recording\n"
            "import petrictl.scenario.video\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('pybullet', 'cv2')\n"
            "             or m.startswith(('petrictl.sim', 'petrictl.learn', 'petrictl.run')))\n"
            "print(bad)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=Path(petrictl.__file__).resolve().parent.parent)
    assert out.stdout.strip() == "[]"


_coord = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False, width=32)
_pose = st.one_of(st.none(), st.tuples(st.lists(_coord, min_size=3, max_size=3),
                                       st.lists(_coord, min_size=4, max_size=4)))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.dictionaries(st.sampled_from(OBJECTS), _pose, max_size=3), min_size=1,
                max_size=12))
def test_read_trace_against_a_plain_reader(tmp_path_factory, rows) -> None:
    """read_trace gives per object the poses of its lines (NaN where a line lacks it),
    the times and the frame numbers, checked against a plain loop over the JSON lines."""
    path = tmp_path_factory.mktemp("t") / "trace.jsonl"
    lines = [{"frame": k, "t": k / 30,
              "objects": {o: None if p is None else {"pos": p[0], "quat": p[1]}
                          for o, p in row.items()}, "hand": None}
             for k, row in enumerate(rows)]
    path.write_text("".join(json.dumps(line) + "\n" for line in lines))
    trace = read_trace(path)
    names = list(dict.fromkeys(o for row in rows for o in row))
    assert list(trace.positions) == names
    assert trace.frames.tolist() == list(range(len(rows)))
    assert trace.times.tolist() == [k / 30 for k in range(len(rows))]
    for o in names:
        for k, row in enumerate(rows):
            pose = row.get(o)
            if pose is None:
                assert all(math.isnan(v) for v in trace.positions[o][k])
            else:
                assert trace.positions[o][k].tolist() == pose[0]
                assert trace.quats[o][k].tolist() == pose[1]


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 6.0, allow_nan=False), min_size=1, max_size=12))
def test_depth_frames_round_trip_within_a_tenth_of_a_millimetre(tmp_path_factory,
                                                                values) -> None:
    import numpy as np

    frames = [np.full((3, 4), v, np.float32) for v in values]
    path = tmp_path_factory.mktemp("depth") / recording.DEPTH_NAME
    recording.write_depth(path, frames)
    back = recording.read_depth(path)
    assert back.shape == (len(values), 3, 4) and back.dtype == np.float32
    assert np.allclose(back, np.stack(frames), atol=recording.DEPTH_UNIT / 2 + 1e-6)


@pytest.mark.parametrize("content", [b"not a zip", b""])
def test_a_bad_depth_file_is_refused_naming_it(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / recording.DEPTH_NAME
    path.write_bytes(content)
    with pytest.raises(InputError) as exc:
        recording.read_depth(path)
    assert str(path) in str(exc.value) and "depth" in str(exc.value)


def test_a_depth_file_of_the_wrong_shape_is_refused(tmp_path: Path) -> None:
    import numpy as np

    path = tmp_path / recording.DEPTH_NAME
    np.savez_compressed(path, depth=np.zeros((2, 3), np.uint16))
    with pytest.raises(InputError, match="uint16 array"):
        recording.read_depth(path)


def test_open_recording_finds_the_depth_beside_the_video(tmp_path: Path) -> None:
    (tmp_path / "video.mp4").write_bytes(b"")
    assert open_recording(tmp_path).depth is None
    (tmp_path / recording.DEPTH_NAME).write_bytes(b"")
    assert open_recording(tmp_path).depth == str(tmp_path / recording.DEPTH_NAME)
