"""Issue 32, items 4, 10 and 12: ``validate`` reads every kind of file petrictl reads with the
loader the commands use; an unknown key is exit 2 with ``FILE:LINE:`` in every file (and a
"did you mean" for a near typo); the small messages a new user tripped over."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import HIER_YAMLS, NETS
from report_runs import vib_log

from petrictl.cli.main import cli
from petrictl.errors import FormatError
from petrictl.io import read_net
from petrictl.scenario.faults import load_faults
from petrictl.scenario.perturbation import load_perturbations
from petrictl.scenario.scene import load_scene
from petrictl.scenario.script import load_script

B3_SCENE = NETS / "blocks3" / "scene.yaml"
B3_NET = NETS / "blocks3" / "net.yaml"


def run(*args: object):
    return CliRunner().invoke(cli, [str(a) for a in args])


def _kind_of(path: Path) -> str:
    """The kind a shipped file is, by where it lies under nets/."""
    if path.name == "scene.yaml":
        return "scene"
    if path.name == "faults.yaml":
        return "faults"
    return {"demos": "script", "perturb": "perturbations"}.get(path.parent.name, "net")


SHIPPED = sorted(p for p in NETS.glob("**/*") if p.suffix in (".yaml", ".pnml"))


# ----- item 4: every shipped file validates clean, as its own kind --------------------------
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(NETS)))
def test_every_shipped_file_validates_clean_as_its_kind(path: Path) -> None:
    task = path.relative_to(NETS).parts[0]
    extra = []
    if (NETS / task / "scene.yaml").exists():  # scripts and perturbations against their task
        extra = ["--scene", NETS / task / "scene.yaml", "--net", NETS / task / "net.yaml"]
    res = run("validate", path, *extra, "--json")
    assert res.exit_code == 0, res.output
    entry = json.loads(res.stdout)[str(path)]
    assert entry["valid"] is True and entry["kind"] == _kind_of(path)


@pytest.mark.parametrize("path", HIER_YAMLS, ids=lambda p: str(p.relative_to(NETS)))
def test_a_hierarchical_net_is_read_once_and_flattened(path: Path, monkeypatch) -> None:
    import petrictl.cli.validatecmd
    import petrictl.io.hier

    flat = read_net(path)
    reads: list[Path] = []
    for module in (petrictl.cli.validatecmd, petrictl.io.hier):
        real = module.read_bytes_capped
        monkeypatch.setattr(module, "read_bytes_capped",
                            lambda f, *a, real=real, **k: reads.append(Path(f)) or
                            real(f, *a, **k))
    res = run("validate", path, "--json")
    assert res.exit_code == 0, res.output
    entry = json.loads(res.stdout)[str(path)]
    assert (entry["places"], entry["transitions"]) == (flat.n_places, flat.n_transitions)
    assert reads.count(path) == 1  # the file itself once (its sub-nets once each), not twice
    assert len(reads) == len(set(reads))


def test_validate_a_scene_is_a_scene_not_a_net() -> None:
    res = run("validate", B3_SCENE)
    assert res.exit_code == 0, res.output
    assert res.stdout == f"{B3_SCENE}: valid scene (3 objects, 5 regions)\n"
    assert "camera" not in res.stderr


def _broken(tmp_path: Path, name: str, source: Path, old: str, new: str) -> Path:
    text = source.read_text()
    assert old in text
    out = tmp_path / name
    out.write_text(text.replace(old, new, 1))
    return out


_LOADERS = {"scene": load_scene, "script": load_script, "perturbations": load_perturbations,
            "faults": load_faults}


@pytest.mark.parametrize("kind, source, old, new", [
    ("scene", B3_SCENE, "radius: 0.08}\n  CL", "radius: -1}\n  CL"),
    ("script", NETS / "blocks3" / "demos" / "fix-green.yaml", "yaw: 15", "yaw: steep"),
    ("perturbations", NETS / "blocks3" / "perturb" / "vi-b.yaml", "when: during",
     "when: durring"),
    ("faults", NETS / "blocks3" / "faults.yaml", "weight: 3", "weight: -3"),
])
def test_validate_gives_the_loaders_own_file_line_error(tmp_path, kind, source, old,
                                                         new) -> None:
    bad = _broken(tmp_path, source.name, source, old, new)
    with pytest.raises(FormatError) as info:
        _LOADERS[kind](bad)
    res = run("validate", bad)
    assert res.exit_code == 2
    assert res.stderr == f"petrictl: error: {info.value}\n"
    assert re.match(rf"{re.escape(str(bad))}:\d+: ", str(info.value))
    data = json.loads(run("validate", bad, "--json").stdout)[str(bad)]
    assert data == {"valid": False, "kind": kind, "problems": [str(info.value)]}


def test_kind_can_be_given_and_an_unknown_kind_is_refused(tmp_path) -> None:
    as_net = run("validate", "--kind", "net", B3_SCENE)
    assert as_net.exit_code == 2 and "unknown top-level key 'petrictl_scene'" in as_net.stderr
    odd = tmp_path / "odd.yaml"
    odd.write_text("foo: 1\n")
    res = run("validate", odd)
    assert res.exit_code == 2
    assert res.stderr.startswith(f"petrictl: error: {odd}: cannot tell the kind")
    assert "--kind" in res.stderr
    both = tmp_path / "both.yaml"
    both.write_text("places: {}\nobjects: {}\n")
    assert "net and of a scene" in run("validate", both).stderr


def test_a_run_log_validates_and_a_truncated_one_is_refused(tmp_path) -> None:
    log = vib_log(tmp_path / "run.jsonl")
    res = run("validate", log, "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)[str(log)]["kind"] == "run-log"
    cut = tmp_path / "cut.jsonl"
    cut.write_text("".join(log.read_text().splitlines(keepends=True)[:-1]))
    bad = run("validate", cut)
    assert bad.exit_code == 2 and "truncated" in bad.stderr and str(cut) in bad.stderr


def _trace(directory: Path, frames: int, meta_frames: int, obj: str = "red") -> Path:
    directory.mkdir()
    rows = [{"frame": k, "t": k / 30, "hand": None,
             "objects": {obj: {"pos": [0.5, -0.3, 0.065], "quat": [0, 0, 0, 1]}}}
            for k in range(frames)]
    (directory / "trace.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (directory / "meta.json").write_text(json.dumps({"petrictl_recording": 1,
                                                     "frames": meta_frames, "fps": 30}))
    return directory


def test_a_recording_validates_and_one_whose_trace_is_short_is_refused(tmp_path) -> None:
    good = _trace(tmp_path / "good", 10, 10)
    res = run("validate", good)
    assert res.exit_code == 0, res.output
    assert res.stdout == f"{good}: valid recording (10 frames)\n"
    assert run("validate", good / "meta.json").exit_code == 0
    short = _trace(tmp_path / "short", 8, 10)
    bad = run("validate", short)
    assert bad.exit_code == 2
    assert bad.stderr == (f"petrictl: error: {short / 'trace.jsonl'}: truncated trace: 8 frames, "
                          f"the metadata says 10\n")
    assert run("validate", good, "--scene", B3_SCENE).exit_code == 0  # red is in the scene
    alien = run("validate", _trace(tmp_path / "alien", 5, 5, "purple"), "--scene", B3_SCENE)
    assert alien.exit_code == 2 and "the trace shows object 'purple'" in alien.stderr


# ----- item 12: an unknown key is exit 2 with FILE:LINE: in every file ----------------------
_DEMO = NETS / "blocks3" / "demos" / "fix-green.yaml"
_PERTURB = NETS / "blocks3" / "perturb" / "vi-b.yaml"
_FAULTS = NETS / "blocks3" / "faults.yaml"


@pytest.mark.parametrize("source, old, new, line, words", [
    # a scene: objects (the two), regions, camera, robot, placements, top level
    (B3_SCENE, "{colour: red,  ", "{colour: red, shape: pyramid, ", 12,
     "object red: unknown shape 'pyramid' (expected one of box, cylinder, bowl, tray)"),
    (B3_SCENE, "{colour: red,  ", "{colur: red, ", 12,
     "object red: unknown key 'colur' (did you mean 'colour'?)"),
    (B3_SCENE, "L:  {center: [0.50,  0.30], radius", "L:  {center: [0.50,  0.30], radus", 16,
     "region L: unknown key 'radus' (did you mean 'radius'?)"),
    (B3_SCENE, "fov: 50", "fvo: 50", 21, "camera: unknown key 'fvo' (did you mean 'fov'?)"),
    (B3_SCENE, "base: [0, 0, 0]", "bse: [0, 0, 0]", 25, "robot: unknown key 'bse'"),
    (B3_SCENE, "start: {at: L}", "start: {at: L, yow: 3}", 14,
     "object blue start: unknown key 'yow' (did you mean 'yaw'?)"),
    (B3_SCENE, "green: {at: C, on:", "green: {at: C, onn:", 30,
     "goal green: unknown key 'onn' (did you mean 'on'?)"),
    (B3_SCENE, "table_height: 0.0", "table_hieght: 0.0", 7,
     "unknown scene key 'table_hieght' (did you mean 'table_height'?)"),
    (B3_SCENE, "mass: 0.10, start: {at: L}", "mass: heavy, start: {at: L}", 14,
     "object blue: 'mass' must be a positive number, not 'heavy'"),
    # a demonstration script: a move, the top level
    (_DEMO, "{object: red, to: CR}", "{object: red, too: CR}", 4,
     "setup #1: unknown key 'too' (did you mean 'to'?)"),
    (_DEMO, "moves:", "movs:", 7, "unknown key 'movs' (did you mean 'moves'?)"),
    # a perturbation file: an entry, its spec, the top level
    (_PERTURB, "misplace: {offset", "misplace: {ofset", 4,
     "perturbation #1: misplace: unknown key 'ofset' (did you mean 'offset'?)"),
    (_PERTURB, "perturbations:", "perturbation:", 3,
     "unknown key 'perturbation' (did you mean 'perturbations'?)"),
    # a fault model: the top level (with its line), a kind's key and its name
    (_FAULTS, "actions: [1, 3]", "action: [1, 3]", 7,
     "unknown key 'action' (did you mean 'actions'?)"),
    (_FAULTS, "{kind: slip, weight: 1}", "{kind: slip, wieght: 1}", 12,
     "fault kind #2: unknown key 'wieght' (did you mean 'weight'?)"),
    (_FAULTS, "{kind: slip, weight: 1}", "{kind: slips, weight: 1}", 12,
     "fault kind #2: unknown kind 'slips' (did you mean 'slip'?)"),
    # a net: a place's key
    (B3_NET, "p1: {name", "p1: {tokn: 1, name", 9, "place p1: unknown key 'tokn'"),
])
def test_an_unknown_key_is_exit_2_at_its_line(tmp_path, source, old, new, line, words) -> None:
    bad = _broken(tmp_path, source.name, source, old, new)
    res = run("validate", bad)
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith(f"petrictl: error: {bad}:{line}: "), res.stderr
    assert words in res.stderr


def test_shapes_are_one_table() -> None:
    from petrictl.scenario.scene import SHAPES, parse_scene

    scene = parse_scene(B3_SCENE.read_text().replace("{colour: red,  ", "{colour: red, "
                                                     "shape: box, "), "s.yaml")
    assert scene.object("red").shape == "box" == SHAPES[0]


# ----- item 10: small messages --------------------------------------------------------------
def test_a_missing_region_lists_the_regions(tmp_path) -> None:
    demo = tmp_path / "d.yaml"
    demo.write_text("moves:\n  - {object: red, to: D}\n")
    res = run("validate", demo, "--scene", B3_SCENE)
    assert res.exit_code == 2
    assert res.stderr == (f"petrictl: error: {demo}:2: moves #1: the scene has no region 'D' "
                          f"(regions: L, CL, C, CR, R)\n")
    plan = load_perturbations(_broken(tmp_path, "p.yaml", _PERTURB, "misplace: {offset: "
                                      "[0.0, -0.06], yaw: 15}", "move: {object: red, to: D}"))
    with pytest.raises(FormatError, match=r"p\.yaml:4: perturbation #1: the scene has no "
                                          r"region 'D' \(regions: L, CL, C, CR, R\)"):
        plan.check(load_scene(B3_SCENE), source=str(tmp_path / "p.yaml"))


def test_after_as_a_key_suggests_when_after(tmp_path) -> None:
    bad = tmp_path / "p.yaml"
    bad.write_text("perturbations:\n  - {after: t1, move: {object: red, to: CR}}\n")
    res = run("validate", bad)
    assert res.exit_code == 2
    assert res.stderr == (f"petrictl: error: {bad}:2: perturbation #1: unknown key 'after' "
                          f"(did you mean 'when: after'?)\n")


def test_a_bad_arc_is_reported_at_its_own_line_in_file_line_form(tmp_path) -> None:
    bad = tmp_path / "n.yaml"
    bad.write_text("places:\n  a: {}\ntransitions:\n  t:\n    name: move a\n    kind: action\n"
                   "    in: [a, zz]\n    out: [a]\n")
    res = run("validate", bad)
    assert res.exit_code == 2
    assert res.stderr == f"petrictl: error: {bad}:7: arc zz->t: unknown source 'zz'\n"


def test_perceive_says_frame_for_one_and_frames_for_many(tmp_path) -> None:
    rows = []
    for k in range(60):
        objects = {"red": {"pos": [0.5, -0.3, 0.065], "quat": [0, 0, 0, 1]},
                   "green": {"pos": [0.5, -0.3, 0.02], "quat": [0, 0, 0, 1]},
                   "blue": {"pos": [0.5, 0.3, 0.025], "quat": [0, 0, 0, 1]}}
        if k == 30:
            objects.pop("blue")
        if 40 <= k <= 44:
            objects.pop("red")
        rows.append({"frame": k, "t": k / 30, "objects": objects, "hand": None})
    trace = tmp_path / "t.jsonl"
    trace.write_text("".join(json.dumps(r) + "\n" for r in rows))
    res = run("perceive", trace, "--scene", B3_SCENE)
    assert res.exit_code == 0, res.output
    assert "blue not visible in frame 30\n" in res.stdout
    assert "red not visible in frames 40-44\n" in res.stdout


def test_the_demo_legend_explains_exactly_the_table_columns() -> None:
    from petrictl.demo import TABLE_LEGEND, DemoReport

    header = DemoReport("/tmp/x", [], 0.0, {}, {}).table()[0].split()
    explained = re.findall(r"(?:^|; )([\w ]+?):", TABLE_LEGEND)
    assert explained == header
