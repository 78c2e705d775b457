"""Commands ``learn`` (and ``learn --extend``), ``history`` and ``undo``.

They parse arguments, call :mod:`petrictl.learn.induction`, :mod:`petrictl.learn.recovery`
or :mod:`petrictl.learn.history`, and render the result; nothing else.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import click

from petrictl.analysis.soundness import task_soundness
from petrictl.cli.common import (
    budget_options,
    emit_json,
    exit_with,
    json_option,
    load_net,
    progress_enabled,
)
from petrictl.cli.netcmds import net_summary
from petrictl.errors import EXIT_VIOLATED, InputError
from petrictl.fsutil import atomic_write
from petrictl.io import write_net
from petrictl.io.hier import dump_hier
from petrictl.learn.history import commit, history_paths, net_bytes, read_history
from petrictl.learn.history import undo as undo_last
from petrictl.learn.induction import learn_net, off_region_actions
from petrictl.learn.recovery import ExtensionRefused, apply_extension, extend_net, twin_text
from petrictl.learn.subtask import (
    is_hierarchical,
    learn_with_subtasks,
    load_subtasks,
    moved_only,
    store_lesson,
)
from petrictl.net import Net, format_marking, parse_marking
from petrictl.scenario.recording import is_bag
from petrictl.scenario.rosbag import parse_topics
from petrictl.scenario.scene import load_scene, with_noise
from petrictl.sim.provenance import with_scene

__all__ = ["history", "learn", "undo"]


def _summary(net: Net) -> dict[str, Any]:
    """The learned net as ``show --json`` gives it, plus whether each transition has a
    motion model and the ``initial`` and ``goal`` markings."""
    data = net_summary(net)
    for t, item in zip(net.transitions, data["transitions"], strict=True):
        item["motion_model"] = t.motion is not None
    data["initial"] = net.marking_dict(net.initial)
    data["goal"] = net.marking_dict(net.goal) if net.goal is not None else None
    return data


def _progress(msg: str) -> None:
    if progress_enabled():
        click.echo(f"petrictl: {msg}", err=True)


@click.command()
@click.argument("recordings", nargs=-1, metavar="RECORDING...")
@click.option("--scene", "scene_path", required=True, type=click.Path(dir_okay=False),
              help="The scene the recordings were made in (objects, regions, camera).")
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), default=None,
              help="Write the learned net here (.yaml or .pnml). With --extend: where the "
                   "extended net goes (default: NET itself).")
@click.option("--from", "source", type=click.Choice(["video", "trace"]), default="video",
              show_default=True,
              help="What to perceive in a recording directory: the camera video or the "
                   "simulator's pose trace. (A ROS 2 bag is always read as poses.)")
@click.option("--topics", default=None, metavar="MAP",
              help="A ROS 2 bag's pose topics, NAME=/TOPIC,... (PoseStamped); the objects "
                   "not named use /objects/NAME/pose or a /tf child frame NAME "
                   "(docs/formats.md, 'ROS 2 bags').")
@click.option("--initial", default=None, metavar="M",
              help="Override the initial marking (places of the learned net, e.g. p1,p2,p3).")
@click.option("--goal", default=None, metavar="M", help="Override the goal marking.")
@click.option("--name", default=None, help="Name of the learned net (default: the scene's).")
@click.option("--extend", "extend_path", default=None, type=click.Path(dir_okay=False),
              metavar="NET", help="Learn a correction: extend NET from one recovery "
                                  "demonstration instead of learning a new net.")
@click.option("--failed", default=None, metavar="T",
              help="With --extend: the action just performed when the error was seen "
                   "(leave out for an error before the first action).")
@click.option("--expected", default=None, metavar="M",
              help="With --extend: the marking the robot expected when it saw the error "
                   "(default: T's output places, the other objects where the recording "
                   "starts; 'initial' for an error before the first action).")
@click.option("--force", is_flag=True,
              help="With --extend: write the extension even if the recovery check fails.")
@click.option("--dry-run", is_flag=True,
              help="With --extend: show what would be added and the check, write nothing.")
@click.option("--generalise", is_flag=True,
              help="With --extend: each new error state also gets its twin across the "
                   "turned threshold (the block seen turned, or not, is put right by the "
                   "same motion; docs/learning.md, 'Generalised lessons').")
@click.option("--subtask", "subtask_paths", multiple=True, type=click.Path(),
              metavar="NET",
              help="A known sub-task (a net file, or a directory of them; repeatable): a "
                   "run of demonstrated steps that does it becomes one transition refined "
                   "by NET, and a hierarchical YAML net is written (docs/hierarchy.md, "
                   "'Learning with sub-tasks').")
@click.option("--noise", type=click.Choice(["clean", "realistic"]), default=None,
              help="The camera noise the recordings were made with (record --noise), over "
                   "the scene's own camera.noise (docs/formats.md, 'Camera noise').")
@click.option("--moved-only", "moved", is_flag=True,
              help="Leave out the objects no demonstration moved: a net to use as a "
                   "sub-task (--subtask) in tasks of a bigger scene.")
@budget_options
@json_option
def learn(recordings: tuple[str, ...], scene_path: str, out: str | None, source: str,
          topics: str | None, initial: str | None, goal: str | None, name: str | None,
          extend_path: str | None, failed: str | None, expected: str | None, force: bool,
          dry_run: bool, generalise: bool, subtask_paths: tuple[str, ...], noise: str | None,
          moved: bool, max_states: int | None, timeout: float | None, as_json: bool) -> None:
    """Learn a task net from demonstrations, or extend one with a learned correction.

    A RECORDING is a directory made by `petrictl record`, or its video file, or its trace
    file, or a ROS 2 bag of object poses (a rosbag2 directory or an .mcap file: what a
    robot's tracker records; read as a trace). Each motion between two rests becomes a
    transition from the states before of the objects whose state changed to their states
    after; the same state is the same place and the same action with the same pre- and
    postset the same transition, so several demonstrations merge into one net. The first
    recording's first rest is the initial marking and its last rest the goal (override
    with --initial/--goal). Each transition keeps its action and a motion model (a DMP)
    fitted to the demonstrated path. A motion that, fired out of the demonstrated order,
    would put two objects in one region where no demonstration had them together keeps
    the state of the object that was in the way as a side condition (docs/learning.md,
    'Occupancy').

    The learned net is written, then checked as `petrictl check` does (task soundness);
    when it is not sound, each violated rule is printed with why and its witness (the
    firing sequence from the initial marking that shows it) and the exit code is 1. So it
    is when a transition puts an object outside every region (`to table`: no target a
    run can aim at; usually a rest perceived wrongly).

    With --extend NET --failed T (and/or --expected M): the recording starts in the
    unknown state the robot saw after action T (or, with --expected alone, before the
    first action) and ends in known places, any marking from which the goal can be
    reached (a start in known places from which a plan exists is a known error, recovered
    by replanning, and is refused). The objects that differ from the expected marking
    decide the error: T's objects out of place give an outcome transition of T, other
    objects a disturbance transition (the world moved them: never chosen by the robot),
    both a mixed error. It adds those, the new places of the error states, and a recovery
    transition per demonstrated motion, then runs the recovery check (as `petrictl check
    OUT --against NET`). A violated rule refuses the extension (exit 1, nothing written)
    unless --force; the net is replaced atomically and the change is recorded in
    NET.history.jsonl (see `petrictl history`, `undo`).

    With --subtask NET (repeatable; a file or a directory of nets): a run of consecutive
    demonstrated steps that starts in NET's initial states, fires NET's transitions and
    ends in its goal is recognised as that sub-task; it becomes one transition refined by
    NET (by file reference) and the rest is learned around it, into a hierarchical YAML
    net (`show --flat` for the flattened net). A net to be used as a sub-task is learned
    with --moved-only. With --extend on a hierarchical net, a correction of an action
    inside a sub-task is stored in the sub-task's own file (docs/hierarchy.md).

    Writing over an existing file keeps the previous net in its history (`petrictl undo`).

    Exit 0 learned (and sound), 1 learned but not sound (the net is written) or an
    extension refused (nothing written), 2 bad input, 3 a budget was hit first.

    \b
    Examples:
      petrictl learn /tmp/d1 /tmp/d2 --scene nets/blocks3/scene.yaml -o /tmp/learned.yaml
      petrictl learn /tmp/d1/trace.jsonl --scene nets/blocks3/scene.yaml -o n.yaml --json
      petrictl learn /tmp/d1.bag --scene nets/blocks3/scene.yaml -o n.yaml
      petrictl learn --extend nets/blocks3/net.yaml --failed t3 /tmp/d3 \\
          --scene nets/blocks3/scene.yaml -o /tmp/extended.yaml
      petrictl learn --extend nets/blocks4/net.yaml --expected initial /tmp/d4 \\
          --scene nets/blocks4/scene.yaml -o /tmp/extended4.yaml
      petrictl learn /tmp/task --from trace --scene nets/hier12/scene.yaml \\
          --subtask nets/hier12/sub -o /tmp/task.yaml
    """
    if not recordings:
        raise InputError("give at least one RECORDING (a directory from `petrictl record`, "
                         "a video or a trace file)")
    scene = load_scene(scene_path)
    if noise is not None:  # recorded with --noise: the camera the recordings name
        scene = with_noise(scene, noise)
    topic_map = parse_topics(topics)
    if extend_path is not None:
        if subtask_paths:
            raise InputError("--subtask goes with learning a new net, not with --extend")
        _extend(extend_path, (failed, expected), recordings, scene, source, out, force,
                dry_run, max_states, timeout, as_json, generalise=generalise,
                topics=topic_map)
        return
    if failed or expected or force or dry_run or generalise:
        raise InputError("--failed, --expected, --force, --dry-run and --generalise go with "
                         "--extend NET")
    if out is None:
        raise InputError("say where the learned net goes with -o NET")
    if subtask_paths:
        _learn_hier(recordings, scene_path, scene, subtask_paths, out, source=source,
                    name=name, topics=topic_map, marks=(initial, goal), as_json=as_json)
        return
    net = learn_net(list(recordings), scene, source=source, name=name, initial=initial,
                    goal=goal, topics=topic_map, progress=_progress)
    net = with_scene(moved_only(net) if moved else net, scene_path)
    if Path(out).is_file():
        # a net is there already: keep it in the history, so `petrictl undo` restores it
        commit(out, net_bytes(net, Path(out).suffix or ".yaml"),
               {"op": "learn", "recordings": list(recordings),
                "source": "bag" if all(is_bag(r) for r in recordings) else source,
                "added_places": [], "added_transitions": []})
    else:
        write_net(net, out)
    report = task_soundness(net, max_states=max_states, timeout=timeout)
    aimless = off_region_actions(net)
    if as_json:
        emit_json({"output": out, **_summary(net), "sound": report.sound,
                   "check": report.to_dict(), "off_region_actions": aimless})
    else:
        click.echo(f"learned {net.name}: {net.n_places} places, {net.n_transitions} "
                   f"transitions -> {out}")
        for t in net.transitions:
            click.echo(f"  {t.id}: {t.label}  ({', '.join(net.preset(t.id))} -> "
                       f"{', '.join(net.postset(t.id))})")
        click.echo(f"  initial: {format_marking(net, net.initial)}")
        if net.goal is not None:
            click.echo(f"  goal:    {format_marking(net, net.goal)}")
        for line in soundness_lines(net, report):
            click.echo(line)
        for tid in aimless:
            click.echo(f"  {tid} {net.transition(tid).label}: puts "
                       f"{net.transition(tid).action.object} outside every region, which a "
                       f"run cannot aim at (was that rest perceived right?)")
    if not report.sound or aimless:
        exit_with(EXIT_VIOLATED)


def soundness_lines(net: Net, report: Any) -> list[str]:
    """The check of a learned net in words: its verdict and, per violated rule, why and
    the witness (the firing sequence from the initial marking, with the actions named)."""
    if report.sound:
        return [f"check: sound ({report.states} reachable markings)"]
    out = [f"check: NOT sound ({report.states} reachable markings): the net was written, "
           f"but a run of it can go wrong; see why below (docs/learning.md, 'The check "
           f"after learning')"]
    for v in report.violations:
        steps = ", ".join(f"{t} {net.transition(t).label}" for t in v.witness) or "(M0)"
        out.append(f"  {v.rule}: {v.message}")
        out.append(f"    witness: {steps}")
    return out


def _learn_hier(recordings: tuple[str, ...], scene_path: str, scene: Any,
                subtask_paths: tuple[str, ...], out: str, *, source: str, name: str | None,
                topics: dict[str, str] | None, marks: tuple[str | None, str | None],
                as_json: bool) -> None:
    """``learn --subtask``: learn around the recognised sub-tasks, write the hierarchy."""
    if Path(out).suffix not in (".yaml", ".yml"):
        raise InputError(f"{out}: --subtask writes a hierarchical YAML net (give -o NAME.yaml)")
    subtasks = load_subtasks(subtask_paths)
    learned = learn_with_subtasks(list(recordings), scene, subtasks, out_dir=Path(out).parent,
                                  source=source, name=name, topics=topics, progress=_progress)
    net = with_scene(learned.hier.net, scene_path)
    for key, text in zip(("initial", "goal"), marks, strict=True):
        if text is not None:
            net = net.with_marking(key, parse_marking(net, text))
    hier = replace(learned.hier, net=net)
    data = dump_hier(hier).encode()
    if Path(out).is_file():
        commit(out, data, {"op": "learn", "recordings": list(recordings), "source": source,
                           "subtasks": [str(s.path) for s in subtasks],
                           "added_places": [], "added_transitions": []})
    else:
        atomic_write(out, data)
    spans = [{"recording": r, "subtask": s.subtask.name, "steps": [s.start + 1, s.end],
              "fired": list(s.fired)} for r, found in zip(recordings, learned.spans,
                                                          strict=True) for s in found]
    flat = hier.flat()
    report = task_soundness(flat)
    if as_json:
        emit_json({"output": out, **_summary(net), "subtasks": spans, "sound": report.sound,
                   "check": report.to_dict()})
        _exit_unsound(report)
        return
    click.echo(f"learned {net.name}: {net.n_places} places, {net.n_transitions} transitions "
               f"-> {out}")
    for s in spans:
        click.echo(f"  recognised sub-task {s['subtask']} in {s['recording']}: steps "
                   f"{s['steps'][0]}-{s['steps'][1]} ({' '.join(s['fired'])})")
    if not spans:
        click.echo("  no sub-task recognised: the net is flat")
    for t in net.transitions:
        ref = hier.refinements.get(t.id)
        what = f"refined by {ref.ref}" if ref is not None else t.label
        click.echo(f"  {t.id}: {what}  ({', '.join(net.preset(t.id))} -> "
                   f"{', '.join(net.postset(t.id))})")
    click.echo(f"  initial: {format_marking(net, net.initial)}")
    if net.goal is not None:
        click.echo(f"  goal:    {format_marking(net, net.goal)}")
    for line in soundness_lines(flat, report):
        click.echo(line)
    _exit_unsound(report)


def _exit_unsound(report: Any) -> None:
    """Exit 1 when the net just written is not sound (it stays written)."""
    if not report.sound:
        exit_with(EXIT_VIOLATED)


def _extend(net_path: str, error: tuple[str | None, str | None], recordings: tuple[str, ...],
            scene: Any, source: str, out: str | None, force: bool, dry_run: bool,
            max_states: int | None, timeout: float | None, as_json: bool, *,
            generalise: bool = False, topics: dict[str, str] | None = None) -> None:
    """``learn --extend``: build the recovery subnet, check it, write it (or refuse), render.
    ``error`` is (--failed, --expected)."""
    failed, expected_text = error
    if not failed and not expected_text:
        raise InputError("--extend needs --failed T (the action just performed) or "
                         "--expected M (the marking the robot expected; 'initial' for an "
                         "error before the first action)")
    if len(recordings) != 1:
        raise InputError(f"--extend takes exactly one recovery RECORDING (got "
                         f"{len(recordings)})")
    net = load_net(net_path)
    expected = None
    if expected_text is not None:
        expected = net.marking_dict(parse_marking(net, expected_text))
    _progress(f"perceiving {recordings[0]}")
    ext = extend_net(net, failed, recordings[0], scene, source=source, expected=expected,
                     generalise=generalise, topics=topics)
    data: dict[str, Any] = {"net": net_path, "output": out or net_path, "dry_run": dry_run,
                            **ext.to_dict()}
    try:
        stored = None if out not in (None, net_path) else store_lesson(
            net_path, ext, force=force, dry_run=dry_run)
        if stored is not None:  # inside a sub-task: the lesson goes to its own file
            sub_path, level, ext, result = stored
            data.update(output=str(sub_path), subtask=level, **ext.to_dict())
            if not as_json:
                click.echo(f"in sub-task {level}: the lesson is stored in {sub_path}")
            net_path = str(sub_path)
        else:
            if out in (None, net_path) and is_hierarchical(net_path):
                raise InputError(f"{net_path}: the failed action is not inside a sub-task "
                                 f"file, and the hierarchy is not written over with a flat "
                                 f"net: give -o OUT for the extended flattened net")
            result = apply_extension(net_path, ext, force=force, out=out, dry_run=dry_run,
                                     check_options={"max_states": max_states,
                                                    "timeout": timeout})
    except ExtensionRefused as exc:
        if as_json:
            emit_json({**data, "written": False, "refused": True,
                       "check": exc.report.to_dict()})
        else:
            for line in ext.describe():
                click.echo(line)
        raise
    data.update(written=result.written, refused=False,
                check=result.report.to_dict() if result.report is not None else None,
                places=ext.net.n_places, transitions=ext.net.n_transitions)
    if as_json:
        emit_json(data)
        return
    if not ext.added:
        click.echo(f"nothing to add: the net already has this correction "
                   f"({', '.join(ext.reused)})")
        return
    for line in ext.describe():
        click.echo(line)
    rep = result.report
    verdict = "sound" if rep.sound else "NOT sound (forced)"
    click.echo(f"recovery check against {net_path}: {verdict} "
               f"({rep.states} reachable markings)")
    for v in rep.violations:
        click.echo(f"  {v.rule}: {v.message}; witness: {' '.join(v.witness) or '(M0)'}")
    if dry_run:
        click.echo("dry run: nothing written")
    else:
        click.echo(f"wrote {result.path} ({ext.net.n_places} places, "
                   f"{ext.net.n_transitions} transitions); history: "
                   f"{result.path}.history.jsonl")


def _entry_line(rec: dict[str, Any]) -> str:
    """One line of ``petrictl history`` for a record (an extension, a relearned net, an undo)."""
    added = [*rec.get("added_places", []), *rec.get("added_transitions", [])]
    when = rec.get("time", "?")
    if rec["op"] == "undo":
        what = f"removed {', '.join(added)}" if added else "restored the net before it"
        return f"#{rec['seq']}  {when}  undo #{rec.get('undoes')}: {what}"
    if rec["op"] == "learn":
        how = "ROS 2 bags" if rec.get("source") == "bag" else f"--from {rec.get('source')}"
        return (f"#{rec['seq']}  {when}  learned anew over the file from "
                f"{', '.join(rec.get('recordings') or [])} ({how})")
    check = rec.get("check") or {}
    verdict = "sound" if check.get("sound") else ("forced, not sound" if rec.get("forced")
                                                 else "unchecked")
    src = f" from {rec['recording']}" if rec.get("recording") else ""
    cause = f"failed {rec.get('failed')}" if rec.get("failed") else "before the first action"
    if rec.get("kind") in ("disturbance", "mixed"):
        cause += f"; {rec['kind']}"
    twin = twin_text(rec)
    twin = f"; generalised (not taught): {twin}" if twin else ""
    return (f"#{rec['seq']}  {when}  extend ({cause}): added "
            f"{', '.join(added) or 'nothing'}{src}{twin}; check: {verdict}")


@click.command()
@click.argument("net", type=click.Path(dir_okay=False))
@json_option
def history(net: str, as_json: bool) -> None:
    """List the learned extensions (and undos) of NET, from NET.history.jsonl.

    Only the changes in effect for the net file as it is are listed; a change whose
    writing was interrupted (the record was appended but the net never replaced) is
    reported as interrupted. Lines torn by a crash are skipped; a history file with no
    valid record at all is refused (exit 2).

    \b
    Examples:
      petrictl history /tmp/extended.yaml
      petrictl history nets/blocks3/net.yaml --json
    """
    hist = read_history(net)
    if hist.current is None:
        raise InputError("no such net file", source=net)
    if hist.torn and not hist.records:
        # a crash tears at most the one line being appended (a prefix of a JSON record);
        # anything else without a single valid record is not a petrictl history
        jsonl = history_paths(net)[0]
        with jsonl.open("rb") as fh:
            head = fh.read(2)
        if hist.torn > 1 or head != b'{"':
            raise InputError(f"not a petrictl history: none of its {hist.torn} line(s) is "
                             f"a valid record", source=str(jsonl))
    if as_json:
        emit_json(hist.to_dict())
        return
    if not hist.records:
        click.echo(f"{net}: no recorded extensions")
        return
    if hist.drift:
        click.echo(f"{net}: changed outside petrictl since its last recorded change; "
                   f"recorded changes:")
        for rec in hist.records:
            click.echo("  " + _entry_line(rec))
        return
    for rec in hist.entries:
        click.echo(_entry_line(rec))
    for rec in hist.interrupted:
        click.echo(f"(interrupted, not in effect) {_entry_line(rec)}")
    if hist.torn:
        click.echo(f"({hist.torn} torn line(s) skipped)")
    stack = hist.stack()
    click.echo(f"undo would take back #{stack[-1]['seq']}" if stack else "nothing to undo")


@click.command()
@click.argument("net", type=click.Path(dir_okay=False))
@json_option
def undo(net: str, as_json: bool) -> None:
    """Restore NET as it was before its last extension, atomically, and record the undo.

    Each undo takes back one more change (an extension, or a net that `petrictl learn -o
    NET` wrote over an existing file), newest first, as listed by `petrictl history`.

    \b
    Examples:
      petrictl undo /tmp/extended.yaml
      petrictl undo /tmp/extended.yaml --json
    """
    rec = undo_last(net)
    if as_json:
        emit_json({k: v for k, v in rec.items() if k != "sum"})
        return
    removed = [*rec.get("added_places", []), *rec.get("added_transitions", [])]
    what = f"removed {', '.join(removed)}" if removed else "restored the net before it"
    click.echo(f"undid change #{rec['undoes']} of {net}: {what}")
