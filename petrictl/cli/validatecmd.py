"""``petrictl validate``: check any file petrictl reads before using it.

Each kind of file is read by its own loader, the one the commands use (no second
validator), so ``validate`` refuses exactly what ``record``, ``run`` or ``campaign`` would,
with the same ``FILE:LINE: reason``. The kind is told by the file (docs/formats.md,
"Checking a file"): the extension for PNML, a version key (``petrictl``,
``petrictl_scene``, ``petrictl_faults``, ``petrictl_recording``), else the one kind whose
keys the file has; ``--kind`` says it outright.
"""

from __future__ import annotations

import difflib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

from petrictl.cli.common import emit_json, exit_with, json_option
from petrictl.errors import EXIT_INPUT, FormatError, InputError, PetrictlError
from petrictl.fsutil import read_bytes_capped
from petrictl.io import read_net
from petrictl.io.hier import hier_from_yaml
from petrictl.io.yamlio import load_yaml_with_lines
from petrictl.net import Net
from petrictl.scenario.faults import faults_from_data
from petrictl.scenario.perturbation import perturbations_from_data
from petrictl.scenario.scene import Scene, data_to_scene, load_scene
from petrictl.scenario.script import script_from_data

__all__ = ["KINDS", "detect_kind", "validate"]

#: A file's facts for ``--json`` and the words of its line (``3 objects, 5 regions``).
Facts = dict[str, Any]

#: The keys that say a YAML file's kind: its version key, else the keys only it has.
_VERSION_KEYS = {"petrictl": "net", "petrictl_scene": "scene", "petrictl_faults": "faults"}
_SIGNS = {"net": ("places", "transitions"), "scene": ("objects", "regions", "camera"),
          "script": ("moves", "setup"), "perturbations": ("perturbations",),
          "faults": ("kinds", "faults_per_episode")}


@dataclass(frozen=True)
class Context:
    """What a file is checked against besides itself (``--scene``, ``--net``)."""

    scene: Scene | None = None
    net: Net | None = None


def _net(path: str, data: Any, ctx: Context) -> Facts:
    """A net: its YAML already loaded (a hierarchical net, one with refined transitions,
    flattened with its sub-nets, which are read), else read as the commands read it (by
    extension)."""
    yaml_net = data is not None and Path(path).suffix.lower() in (".yaml", ".yml")
    net = hier_from_yaml(data, path).flat() if yaml_net else read_net(path)
    return {"places": net.n_places, "transitions": net.n_transitions, "arcs": net.n_arcs}


def _scene(path: str, data: Any, ctx: Context) -> Facts:
    scene = data_to_scene(data, path)
    facts: Facts = {"objects": len(scene.objects), "regions": len(scene.regions)}
    shapes = [o.shape for o in scene.objects]
    # the shapes beyond boxes: ``5 objects, 5 regions, 2 cylinders, 1 bowl, 1 tray``
    facts.update({f"{k}s": shapes.count(k) for k in ("cylinder", "bowl", "tray")
                  if k in shapes})
    return facts


def _script(path: str, data: Any, ctx: Context) -> Facts:
    script = script_from_data(data, path)
    if ctx.scene is not None:
        script.check(ctx.scene)
    return {"setup moves": len(script.setup), "moves": len(script.moves)}


def _perturbations(path: str, data: Any, ctx: Context) -> Facts:
    plan = perturbations_from_data(data, path)
    plan.check(ctx.scene, None if ctx.net is None else ctx.net.transition_ids, source=path)
    return {"perturbations": len(plan.items)}


def _faults(path: str, data: Any, ctx: Context) -> Facts:
    return {"fault kinds": len(faults_from_data(data, path).kinds)}


def _run_log(path: str, data: Any, ctx: Context) -> Facts:
    from petrictl.report.model import load_run  # the report's reader: nets and all

    run = load_run(path)
    return {"events": len(run.events), "nets": len(run.nets)}


def _recording(path: str, data: Any, ctx: Context) -> Facts:
    """A recording as learning and perception take it (``resolve_recording``): its
    metadata, and its trace complete and of the scene's objects (``--scene``, else those of
    the scene the metadata names)."""
    from petrictl.scenario.recording import (
        META_NAME,
        TRACE_NAME,
        TRACE_SUFFIXES,
        read_meta,
        read_trace,
        resolve_recording,
    )

    p = Path(path)
    if p.name == META_NAME:
        return {"frames": read_meta(path).get("frames")}
    trace = p / TRACE_NAME if p.is_dir() else p
    source = "trace" if trace.suffix in TRACE_SUFFIXES and trace.exists() else "video"
    meta_path = (p if p.is_dir() else p.parent) / META_NAME
    meta = read_meta(meta_path) if meta_path.exists() else {}
    objects = list(ctx.scene.object_names) if ctx.scene is not None else \
        list((meta.get("scene") or {}).get("objects") or {})
    if not objects and source == "trace":
        objects = list(read_trace(trace).positions)
    ref = resolve_recording(path, objects, source=source)
    return {"frames": (ref.meta or {}).get("frames")}


def _campaign(path: str, data: Any, ctx: Context) -> Facts:
    from petrictl.report.campaign import read_campaign

    _summary, episodes = read_campaign(path)
    return {"episodes": len(episodes)}


#: kind -> (its loader, whether it reads loaded YAML), in the order ``--kind`` lists them.
KINDS: dict[str, tuple[Callable[[str, Any, Context], Facts], bool]] = {
    "net": (_net, True), "scene": (_scene, True), "script": (_script, True),
    "perturbations": (_perturbations, True), "faults": (_faults, True),
    "run-log": (_run_log, False), "recording": (_recording, False),
    "campaign": (_campaign, False),
}


def _first_json_line(path: str) -> Any:
    """The first non-blank line of a JSON(-lines) file, decoded (None when it is not)."""
    for line in read_bytes_capped(path).splitlines():
        if line.strip():
            try:
                return json.loads(line)
            except (ValueError, UnicodeDecodeError):
                return None
    return None


def _kind_of_directory(p: Path) -> str:
    if (p / "episodes.jsonl").exists():
        return "campaign"
    return "recording"


def _kind_of_data(data: Any, path: str) -> str:
    """The kind of loaded YAML: by its version key, else the one kind whose keys it has."""
    if isinstance(data, list):
        return "perturbations"
    if not isinstance(data, Mapping):
        raise FormatError("not a petrictl file: a YAML mapping was expected", source=path)
    for key, kind in _VERSION_KEYS.items():
        if key in data:
            return kind
    kinds = [k for k, signs in _SIGNS.items() if any(s in data for s in signs)]
    if not kinds:  # a typo of the telling key (``perturbation:``): its loader names it
        kinds = [k for k, signs in _SIGNS.items()
                 if any(difflib.get_close_matches(str(key), signs, n=1, cutoff=0.8)
                        for key in data)]
    if len(kinds) == 1:
        return kinds[0]
    said = (f"it has the keys of a {' and of a '.join(kinds)}" if kinds else
            f"its keys ({', '.join(map(str, data))}) are those of no petrictl file")
    raise FormatError(f"cannot tell the kind of this file: {said}; give --kind "
                      f"({', '.join(KINDS)})", source=path)


def detect_kind(path: str, data: Any = None) -> str:
    """The kind of the file at ``path`` (``data``: its loaded YAML, when it is YAML)."""
    p = Path(path)
    if p.is_dir():
        return _kind_of_directory(p)
    suffix = p.suffix.lower()
    if suffix in (".pnml", ".xml"):
        return "net"
    if suffix in (".json", ".jsonl", ".ndjson"):
        first = _first_json_line(path)
        if isinstance(first, dict) and "event" in first:
            return "run-log"
        if isinstance(first, dict) and ("petrictl_recording" in first or "objects" in first):
            return "recording"
        raise FormatError("cannot tell the kind of this JSON file (a run log or a "
                          "recording's trace or meta.json is expected); give --kind",
                          source=path)
    if suffix in (".mp4", ".avi", ".mkv", ".mov", ".m4v", ".webm"):
        return "recording"
    return _kind_of_data(data, path)


_NOT_YAML = (".pnml", ".xml", ".json", ".jsonl", ".ndjson", ".mp4", ".avi", ".mkv", ".mov",
             ".m4v", ".webm")


def _reads_yaml(p: Path, kind: str | None) -> bool:
    """Whether the file is to be loaded as YAML (once, for telling its kind and reading)."""
    if kind is not None:
        return KINDS[kind][1] and not (kind == "net" and p.suffix.lower() in _NOT_YAML)
    return not p.is_dir() and p.suffix.lower() not in _NOT_YAML


def tell_kind(path: str, kind: str | None = None) -> tuple[str, Any]:
    """``(kind, loaded YAML or None)`` of the file at ``path``: ``kind`` when given, else
    told by the file (FormatError when it cannot be)."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or directory", source=path)
    data = load_yaml_with_lines(read_bytes_capped(path), path) if _reads_yaml(p, kind) \
        else None
    return kind or detect_kind(path, data), data


#: How a kind is named in ``validate``'s lines.
_WHAT = {"script": "demonstration script", "perturbations": "perturbation file",
         "faults": "fault model", "run-log": "run log"}


def _words(facts: Facts) -> str:
    """``3 objects, 1 region``: the counts among ``facts``."""
    return ", ".join(f"{v} {k[:-1] if v == 1 and k.endswith('s') else k}"
                     for k, v in facts.items()
                     if isinstance(v, int) and not isinstance(v, bool) and k != "valid")


def _problems(exc: PetrictlError, path: str) -> list[str]:
    """The error's lines as the user reads them: ``FILE:LINE: reason``."""
    lines = getattr(exc, "lines", None) or [str(exc)]
    return [line if line.startswith(path) else f"{path}: {line}" for line in lines]


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path())
@click.option("--kind", type=click.Choice(list(KINDS)), default=None,
              help="What the files are; by default each file's kind is told by its "
                   "version key (petrictl, petrictl_scene, petrictl_faults, "
                   "petrictl_recording), its extension or its keys.")
@click.option("--scene", "scene_path", type=click.Path(), default=None,
              help="Also check scripts, perturbation files and recordings against this "
                   "scene (the objects and regions they name), as record, run and learn do.")
@click.option("--net", "net_path", type=click.Path(), default=None,
              help="Also check perturbation files against this net (the transitions "
                   "they name), as run does.")
@json_option
def validate(files: tuple[str, ...], kind: str | None, scene_path: str | None,
             net_path: str | None, as_json: bool) -> None:
    """Check that each FILE reads cleanly as the net, scene, script or other file it is.

    FILE is a net (YAML or PNML), a scene, a demonstration script, a perturbation file, a
    fault model, a run log, a recording (its directory, meta.json or trace) or a campaign
    directory. Each file is read by the loader the commands use, so it is refused here exactly as
    there: one line per problem, FILE:LINE: reason, and exit 2 when any file is invalid,
    0 when all are.

    \b
    Examples:
      petrictl validate nets/blocks3/net.yaml nets/blocks3/net.pnml
      petrictl validate nets/blocks3/scene.yaml nets/blocks3/faults.yaml
      petrictl validate nets/blocks3/demos/*.yaml --scene nets/blocks3/scene.yaml
      petrictl validate nets/blocks3/perturb/*.yaml --net nets/blocks3/net.yaml
      petrictl validate --kind script my-demo.yaml
    """
    scene = load_scene(scene_path) if scene_path else None
    net = read_net(net_path) if net_path else None
    results: dict[str, Any] = {}
    for path in files:
        results[path] = _result(path, kind, Context(scene, net))
        if as_json:
            continue
        if results[path]["valid"]:
            got = results[path]["kind"]
            words = _words(results[path])
            click.echo(f"{path}: valid {_WHAT.get(got, got)}" + (f" ({words})" if words else ""))
        for line in results[path].get("problems", ()):
            click.echo(f"petrictl: error: {line}", err=True)
    if as_json:
        emit_json(results)
    if not all(r["valid"] for r in results.values()):
        exit_with(EXIT_INPUT)


def _result(path: str, kind: str | None, ctx: Context) -> dict[str, Any]:
    """One file's entry of ``--json``: ``valid``, ``kind`` and its facts or problems."""
    try:
        kind, data = tell_kind(path, kind)
        facts = KINDS[kind][0](path, data, ctx)
    except PetrictlError as exc:
        return {"valid": False, "kind": kind, "problems": _problems(exc, path)}
    return {"valid": True, "kind": kind, **facts}
