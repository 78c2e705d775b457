"""Every file petrictl writes gets the mode a plain ``open`` would give it.

A new file gets ``0o666`` less the umask (``-rw-r--r--`` under 022, ``-rw-r-----`` under
027), a replaced file keeps its own mode. ``mkstemp`` alone would make every atomic write
private (``-rw-------``), so a colleague or a CI job under another user could not read a
learned net. Each writer is run under both umasks.
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import BLOCKS3_YAML, NETS

from petrictl.analysis.graphio import write_graph
from petrictl.analysis.statespace import explore
from petrictl.analysis.tree import reachability_tree, write_tree
from petrictl.cli.main import cli
from petrictl.fsutil import atomic_write
from petrictl.io import read_net
from petrictl.io.dot import write_dot
from petrictl.io.pnml import write_pnml
from petrictl.io.yamlio import write_yaml
from petrictl.learn.history import commit, history_paths
from petrictl.net import Net
from petrictl.render.net import draw_net
from petrictl.run.log import RunLog
from petrictl.scenario.scene import load_scene
from petrictl.scenario.script import DemoScript, load_script
from petrictl.sim.recorder import record

UMASKS = (0o022, 0o027)


@pytest.fixture(params=UMASKS, ids=lambda m: f"umask{m:03o}")
def umask(request: pytest.FixtureRequest) -> Iterator[int]:
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def blocks3() -> Net:
    return read_net(BLOCKS3_YAML)


def _yaml(out: Path) -> list[Path]:
    write_yaml(blocks3(), out / "net.yaml")
    return [out / "net.yaml"]


def _pnml(out: Path) -> list[Path]:
    write_pnml(blocks3(), out / "net.pnml")
    return [out / "net.pnml"]


def _dot(out: Path) -> list[Path]:
    write_dot(blocks3(), out / "net.dot")
    return [out / "net.dot"]


def _pictures(out: Path) -> list[Path]:
    net = blocks3()
    draw_net(net, out / "net.svg")
    draw_net(net, out / "net.png")
    tree = reachability_tree(net, net.marking_dict(net.initial))
    write_tree(tree, out / "tree.svg")
    write_tree(tree, out / "tree.txt")
    return [out / "net.svg", out / "net.png", out / "tree.svg", out / "tree.txt"]


def _graph(out: Path) -> list[Path]:
    ss = explore(blocks3())
    for name in ("reach.json", "reach.graphml", "reach.dot"):
        write_graph(ss, out / name)
    return [out / "reach.json", out / "reach.graphml", out / "reach.dot"]


def _runlog(out: Path) -> list[Path]:
    log = RunLog(out / "run.jsonl")
    log.write({"event": "start", "net": "x"})
    log.write({"event": "verdict", "verdict": "goal reached"})
    return [out / "run.jsonl"]


def _history(out: Path) -> list[Path]:
    net = out / "net.yaml"
    commit(net, BLOCKS3_YAML.read_bytes(), {"op": "learn"}, before_data=b"")
    jsonl, store = history_paths(net)
    return [net, jsonl, *sorted(p for p in store.iterdir() if not p.name.startswith("."))]


def _report_json(out: Path) -> list[Path]:
    atomic_write(out / "report.json", json.dumps({"ok": True}) + "\n")
    return [out / "report.json"]


WRITERS: dict[str, Callable[[Path], list[Path]]] = {
    "yaml": _yaml, "pnml": _pnml, "dot": _dot, "pictures": _pictures, "graph": _graph,
    "runlog": _runlog, "history": _history, "report": _report_json,
}


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_new_files_get_the_umask_mode(writer: str, umask: int, tmp_path: Path) -> None:
    files = WRITERS[writer](tmp_path)
    assert files
    for path in files:
        assert mode(path) == 0o666 & ~umask, f"{path.name}: {oct(mode(path))}"


@pytest.mark.parametrize("writer", ["yaml", "pnml", "pictures", "runlog", "report"])
def test_replaced_files_keep_their_mode(writer: str, umask: int, tmp_path: Path) -> None:
    files = WRITERS[writer](tmp_path)
    for path in files:
        path.chmod(0o640 if umask == 0o022 else 0o604)
    WRITERS[writer](tmp_path)
    for path in files:
        assert mode(path) == (0o640 if umask == 0o022 else 0o604), path.name


def test_cli_convert_writes_a_readable_net(umask: int, tmp_path: Path) -> None:
    out = tmp_path / "net.pnml"
    result = CliRunner().invoke(cli, ["convert", str(BLOCKS3_YAML), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert mode(out) == 0o666 & ~umask


@pytest.mark.slow
def test_a_recording_is_readable(umask: int, tmp_path: Path) -> None:
    """The video (OpenCV), the trace and meta.json of a recording: one short move."""
    script_file = tmp_path / "one.yaml"
    script_file.write_text("moves:\n  - {object: red, to: CR}\n")
    script: DemoScript = load_script(script_file)
    out = tmp_path / "rec"
    record(load_scene(NETS / "blocks3" / "scene.yaml"), script, out, seed=1)
    for name in ("video.mp4", "trace.jsonl", "meta.json"):
        assert mode(out / name) == 0o666 & ~umask, name
