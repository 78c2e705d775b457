"""Learning a correction: extend a task net with a recovery subnet from one demonstration.

Section V (case b) and VI-B of Chang & Kulić, in the P/T form of DESIGN.md. Action ``T``
was attempted and the world ended in a state the net does not know; a person then showed
how to put it right. The recording starts in that unknown state and ends in known places.
:func:`extend_from_perception` adds

* an ``outcome`` transition of ``T`` (same preset as ``T``; its postset holds the states
  observed in the recording's first rest for the objects of ``T``'s preset — existing
  places where they are known, new places for the unknown ones), and
* ``recovery`` transitions, one per demonstrated motion, from the error states of the
  objects whose state changed to their next states; the last ones must be places the net
  already had, otherwise the correction does not lead back into the task (InputError).

An outcome or recovery that the net already has is reused and reported, not added again.
:func:`apply_extension` then runs the recovery check (the five rules of DESIGN.md) and
writes the extended net and its history record only when the check passes (or when
forced), in the crash-safe order of :mod:`petrictl.learn.history`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from petrictl.errors import InputError, Violated
from petrictl.net import Net, ObjectState, format_marking

#: Markings the search for a plan from a fully known start may expand (learn --extend
#: refuses a known error only when it finds one within this budget).
KNOWN_PLAN_STATES = 200_000

__all__ = [
    "ApplyResult",
    "Extension",
    "ExtensionRefused",
    "apply_extension",
    "extend_from_perception",
    "extend_net",
]


class ExtensionRefused(Violated):
    """The extended net fails the recovery check; nothing was written (exit 1)."""

    def __init__(self, message: str, report: Any):
        self.report = report
        super().__init__(message)


@dataclass
class Extension:
    """What one recovery demonstration adds to a net.

    ``net`` is the extended net (the base itself when nothing is new); ``outcome`` and
    ``recovery`` name the outcome transition and the recovery transitions, new or reused;
    ``reused`` says which of them already existed.
    """

    net: Net
    base: Net
    failed: str
    added_places: list[str] = field(default_factory=list)
    added_transitions: list[str] = field(default_factory=list)
    outcome: str | None = None
    recovery: list[str] = field(default_factory=list)
    reused: list[str] = field(default_factory=list)
    error_marking: dict[str, int] = field(default_factory=dict)
    final_marking: dict[str, int] = field(default_factory=dict)
    recording: str | None = None

    @property
    def added(self) -> bool:
        """True when the extension adds anything."""
        return bool(self.added_places or self.added_transitions)

    def describe(self) -> list[str]:
        """Readable lines: what is added or reused."""
        net = self.net
        lines = []
        for p in self.added_places:
            lines.append(f"new place {p}: {net.place(p).label}")
        for t in self.added_transitions:
            tr = net.transition(t)
            arcs = (f"{', '.join(net.preset(t))} -> {', '.join(net.postset(t))}")
            extra = f" of {tr.outcome_of}" if tr.outcome_of else ""
            lines.append(f"new {tr.kind} transition {t}{extra}: {tr.label} ({arcs})")
        for t in self.reused:
            tr = net.transition(t)
            lines.append(f"already in the net: {tr.kind} transition {t} ({tr.label})")
        if self.error_marking:
            lines.append(f"error marking: {format_marking(net, net.vector(self.error_marking))}")
        return lines

    def to_dict(self) -> dict[str, Any]:
        return {"failed": self.failed, "added_places": list(self.added_places),
                "added_transitions": list(self.added_transitions), "outcome": self.outcome,
                "recovery": list(self.recovery), "reused": list(self.reused),
                "error_marking": dict(self.error_marking),
                "final_marking": dict(self.final_marking), "recording": self.recording}


def _next_id(prefix: str, taken: Sequence[str]) -> Callable[[], str]:
    """A generator of fresh ids ``prefix<k>`` continuing the net's numbering."""
    nums = [int(m.group(1)) for i in taken if (m := re.fullmatch(rf"{prefix}(\d+)", i))]
    counter = [max(nums, default=0)]
    used = set(taken)

    def fresh() -> str:
        while True:
            counter[0] += 1
            nid = f"{prefix}{counter[0]}"
            if nid not in used:
                used.add(nid)
                return nid
    return fresh


def _refuse_known_error(net: Net, failed: str, first: Mapping[str, ObjectState],
                        by_state: Mapping[ObjectState, str], objects: Sequence[str],
                        recording: str | None) -> None:
    """InputError when the demonstration starts in a *known* error: every object in a
    place of the net and the goal reachable from there. The robot recovers from that by
    replanning (the paper's case a); a recovery subnet is for a state the net does not know
    (or one from which no plan exists, which the executor then treats as unknown). Only
    asked for a new outcome: the same correction again is "nothing to add"."""
    from petrictl.errors import BudgetExceeded, NoPath
    from petrictl.plan import plan

    if net.goal is None or any(first[o] not in by_state for o in objects):
        return
    start = {by_state[first[o]]: 1 for o in objects}
    marked = [p for p in net.place_ids if p in start]
    try:
        found = plan(net, start, cover=net.marking_dict(net.goal), max_states=KNOWN_PLAN_STATES)
    except (NoPath, BudgetExceeded):
        return
    label = f"{recording}: " if recording else ""
    raise InputError(f"{label}the recording starts in known places "
                     f"({', '.join(marked)}), a known error of {failed} that the robot "
                     f"recovers from by replanning ({' '.join(found.path) or 'already at the goal'}"
                     f"); a recovery demonstration starts in a state the net does not know")


def extend_from_perception(net: Net, failed: str, perception: Any, objects: Sequence[str], *,
                           recording: str | None = None) -> Extension:
    """Build the recovery subnet for ``failed`` from a perceived recovery demonstration.

    ``objects`` is the scene's object order. Raises InputError (exit 2) when the net has no
    such action, when the recording does not start in an error of ``failed`` or does not
    end in known places, or when a rest has an unknown state.
    """
    from petrictl.learn.induction import rest_steps

    t = net.transition(failed)
    if t.kind == "outcome":
        raise InputError(f"{failed} is an outcome transition, not an action the robot takes; "
                         f"name the action that failed ({t.outcome_of})")
    by_state: dict[ObjectState, str] = {}
    for p in net.places:
        if p.state is not None:
            by_state.setdefault(p.state, p.id)
    pre_states = []
    for pid in net.preset(failed):
        st = net.place(pid).state
        if st is None:
            raise InputError(f"place {pid} (in the preset of {failed}) carries no object "
                             f"state, so a demonstration cannot be matched to the net")
        pre_states.append(st)
    t_objects = [s.object for s in pre_states]
    unknown_objs = [o for o in t_objects if o not in objects]
    if unknown_objs:
        raise InputError(f"the net's {failed} involves object {unknown_objs[0]!r} that the "
                         f"scene lacks")
    rests, steps = rest_steps(perception, objects, source=recording)
    first, last = rests[0], rests[-1]

    new_place = _next_id("p", [*net.place_ids, *net.transition_ids])
    new_trans = _next_id("t", [*net.place_ids, *net.transition_ids])
    b = net.to_builder()
    ext = Extension(net=net, base=net, failed=failed, recording=recording)
    added_states: dict[ObjectState, str] = {}

    def place_for(state: ObjectState) -> str:
        pid = by_state.get(state) or added_states.get(state)
        if pid is None:
            pid = new_place()
            added_states[state] = pid
            b.add_place(pid, name=state.describe(), state=state)
            ext.added_places.append(pid)
        return pid

    # every object outside T's preset must already be in a known state at the start
    for o in objects:
        if o not in t_objects and first[o] not in by_state:
            raise InputError(f"{recording + ': ' if recording else ''}at the start the state "
                             f"of {o} ({first[o].describe()}) is unknown, but {failed} does not "
                             f"involve {o}: this is not an error of {failed}")
    # the outcome: same preset as T, postset = the observed states of T's objects
    out_post = sorted({place_for(first[o]) for o in t_objects})
    t_post = sorted(net.postset(failed))
    if out_post == t_post:
        raise InputError(f"{recording + ': ' if recording else ''}the recording starts in the "
                         f"state that {failed} is meant to produce "
                         f"({', '.join(t_post)}): there is no error to learn from")
    pre_set = sorted(net.preset(failed))
    same = [o for o in net.outcomes_of(failed) if sorted(net.postset(o.id)) == out_post]
    if same:
        ext.outcome = same[0].id
        ext.reused.append(same[0].id)
    else:
        # a new outcome of a fully known start: a known error, unless no plan exists
        _refuse_known_error(net, failed, first, by_state, objects, recording)
        oid = new_trans()
        meant = {net.place(p).state for p in t_post}
        changes = [first[o].describe() for o in t_objects if first[o] not in meant]
        b.add_transition(oid, name=f"{failed} fails: {'; '.join(changes) or 'no change'}",
                         kind="outcome", outcome_of=failed, action=t.action)
        for p in pre_set:
            b.add_arc(p, oid)
        for p in out_post:
            b.add_arc(oid, p)
        ext.outcome = oid
        ext.added_transitions.append(oid)

    if not steps:
        raise InputError(f"{recording + ': ' if recording else ''}the recording shows no "
                         f"correction: every rest has the same states")
    # the end must be known: the changed objects' final states are places of the base net
    changed_ever = [o for o in objects if first[o] != last[o]]
    for o in changed_ever:
        if last[o] not in by_state:
            raise InputError(f"{recording + ': ' if recording else ''}the correction does not "
                             f"end in known places: at the end {last[o].describe()} is not a "
                             f"place of the net (a recovery must lead back into the task)")
    existing = {(tr.action, tuple(sorted(net.preset(tr.id))), tuple(sorted(net.postset(tr.id))))
                : tr.id for tr in net.transitions if tr.kind in ("action", "recovery")}
    made: dict[tuple, str] = {}
    for step in steps:
        pre = tuple(sorted(place_for(s) for s in step.before.values()))
        post = tuple(sorted(place_for(s) for s in step.after.values()))
        key = (step.action, pre, post)
        if key in existing:
            ext.recovery.append(existing[key])
            if existing[key] not in ext.reused:
                ext.reused.append(existing[key])
            continue
        if key in made:
            ext.recovery.append(made[key])
            continue
        rid = new_trans()
        b.add_transition(rid, name=f"{step.action.describe()} (recovers {failed})",
                         kind="recovery", action=step.action, motion=step.motion)
        for p in pre:
            b.add_arc(p, rid)
        for p in post:
            b.add_arc(rid, p)
        made[key] = rid
        ext.recovery.append(rid)
        ext.added_transitions.append(rid)

    err = {place_for(s): 1 for s in first.values()}
    fin = {place_for(s): 1 for s in last.values()}
    ext.error_marking, ext.final_marking = err, fin
    if ext.added:
        if ext.outcome in ext.added_transitions:
            b.set_marking(f"error_{ext.outcome}", err)
        ext.net = b.build()
    return ext


def extend_net(net: Net, failed: str, recording: str | os.PathLike[str] | Any, scene: Any, *,
               source: str = "video") -> Extension:
    """Perceive a recovery recording and build the extension for the failed action ``failed``.

    ``recording`` is a path (see :func:`petrictl.learn.induction.resolve_recording`) or a
    perception result. The recording must be of ``scene`` (InputError otherwise).
    """
    from petrictl.learn.induction import check_same_scene, perceive, resolve_recording

    objects = list(scene.object_names)
    if isinstance(recording, str | os.PathLike):
        ref = resolve_recording(recording, objects, source=source)
        check_same_scene([ref], scene)
        perception = perceive(ref, scene)
        label = ref.given
    else:
        perception, label = recording, None
    return extend_from_perception(net, failed, perception, objects, recording=label)


@dataclass
class ApplyResult:
    """What :func:`apply_extension` did: the check's report, whether it wrote, the record."""

    report: Any
    written: bool
    path: Path
    record: dict[str, Any] | None = None


def _refusal(report: Any) -> str:
    parts = []
    for v in report.violations:
        witness = " ".join(v.witness) if v.witness else "(the initial marking)"
        mark = ",".join(p if n == 1 else f"{p}={n}" for p, n in v.marking.items()) or "{}"
        parts.append(f"rule {v.rule} violated: {v.message}; witness: {witness} "
                     f"(reaching {mark})")
    unknown = [r for r, s in report.rules.items() if s == "unknown"]
    if unknown and not parts:
        parts.append(f"rules not decided: {', '.join(unknown)}")
    return "extension refused, nothing written: " + " | ".join(parts)


def apply_extension(net_path: str | os.PathLike[str], ext: Extension, *, force: bool = False,
                    out: str | os.PathLike[str] | None = None, dry_run: bool = False,
                    check: Callable[..., Any] | None = None,
                    check_options: Mapping[str, Any] | None = None) -> ApplyResult:
    """Check the extended net against its base and write it with a history record.

    The five-rule recovery check runs first; a violation raises :class:`ExtensionRefused`
    (exit 1, the rule and its witness, nothing written) unless ``force``. The net goes to
    ``out`` (default: ``net_path`` itself), replaced atomically, with a record appended to
    ``OUT.history.jsonl``. ``dry_run`` checks but writes nothing.
    """
    from petrictl.learn.history import commit, net_bytes

    if check is None:
        from petrictl.analysis.soundness import recovery_check as check
    target = Path(out) if out is not None else Path(net_path)
    if not ext.added:
        return ApplyResult(report=None, written=False, path=target)
    report = check(ext.net, ext.base, **dict(check_options or {}))
    if not report.sound and not force:
        raise ExtensionRefused(_refusal(report), report)
    if dry_run:
        return ApplyResult(report=report, written=False, path=target)
    base_path = Path(net_path)
    suffix = target.suffix or ".yaml"
    data = net_bytes(ext.net, suffix)
    before = None
    if not target.exists():
        before = (base_path.read_bytes() if base_path.exists() and base_path.suffix == suffix
                  else net_bytes(ext.base, suffix))
    record = {
        "op": "extend",
        "failed": ext.failed,
        "added_places": list(ext.added_places),
        "added_transitions": list(ext.added_transitions),
        "outcome": ext.outcome,
        "recovery": list(ext.recovery),
        "recording": ext.recording,
        "from_net": str(base_path),
        "check": {"sound": bool(report.sound), "rules": dict(report.rules),
                  "violations": [v.to_dict() for v in report.violations]},
        "forced": bool(force and not report.sound),
    }
    rec = commit(target, data, record, before_data=before)
    return ApplyResult(report=report, written=True, path=target, record=rec)
