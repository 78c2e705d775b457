"""A simulated teacher: the person who, asked about an unknown state, shows a correction.

:func:`correction_script` works out the correction as a demonstration script: from the
state the robot observed to a known marking from which the goal is reachable — the marking
the robot expected when that one will do, else one of the net's named markings. Each object
not already in its state there is moved to it, in an order the robot could follow: a
block is moved only when nothing rests on it, and put onto supports only once they are
where they belong; a block resting on one that must move, and that cannot go to its own
place yet, is first set down in a free region (:func:`_ordered`). The world performs the
script on
camera and the lesson is learned through the ordinary pipeline
(:func:`petrictl.run.learning_extender`).

:class:`TeachPolicy` says whether the teacher agrees: ``always``, ``never`` or
``budget:N`` (in each round, only in the episodes numbered 1..N: fixed in advance, so the
outcome does not depend on which worker finishes first).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from petrictl.errors import InputError, NoPath
from petrictl.learn.abstraction import OFF_REGION
from petrictl.learn.recovery import ERROR_MARKING
from petrictl.net import Net, ObjectState
from petrictl.run.loop import UnknownHandler, UnknownSituation, default_planner
from petrictl.scenario.scene import Placement
from petrictl.scenario.script import DemoScript, Move

__all__ = ["TeachPolicy", "correction_script", "parse_teach", "teacher"]


@dataclass(frozen=True)
class TeachPolicy:
    """Whether the simulated teacher agrees to teach: ``mode`` always, never or budget."""

    mode: str = "always"
    budget: int = 0

    def agrees(self, episode: int) -> bool:
        """True when the teacher teaches in the round's ``episode`` (1-based)."""
        if self.mode == "budget":
            return episode <= self.budget
        return self.mode == "always"

    def __str__(self) -> str:
        return f"budget:{self.budget}" if self.mode == "budget" else self.mode


def parse_teach(text: str) -> TeachPolicy:
    """``always``, ``never`` or ``budget:N`` (InputError otherwise)."""
    if text in ("always", "never"):
        return TeachPolicy(text)
    head, _, n = text.partition(":")
    if head == "budget" and n.isdigit():
        return TeachPolicy("budget", int(n))
    raise InputError(f"--teach must be always, never or budget:N (got {text!r})")


def _targets(net: Net, situation: UnknownSituation) -> list[Mapping[str, int]]:
    """Candidate markings to correct to: the expected one first, then the named ones but
    the goal and the error markings a lesson names (``error_<t>``: the state an error left,
    which is what a correction takes the world out of)."""
    out: list[Mapping[str, int]] = []
    if situation.expected:
        out.append(dict(situation.expected))
    for name in sorted(net.markings):
        if name != "goal" and not name.startswith(ERROR_MARKING):
            out.append(net.marking_dict(net.markings[name]))
    return out


def _goal_reachable(net: Net, tokens: Mapping[str, int], goal: Mapping[str, int]) -> bool:
    try:
        default_planner(net, net.vector(tokens), net.vector(goal))
    except NoPath:
        return False
    return True


def _moves_to(net: Net, tokens: Mapping[str, int],
              states: Mapping[str, ObjectState | None]) -> tuple[Move, ...] | None:
    """The moves that put every object into its state in ``tokens``, table first; None
    when the marking gives some object no state with a region (a person cannot be asked
    to put a block "outside every region")."""
    wanted: dict[str, ObjectState] = {}
    for pid, n in tokens.items():
        st = net.place(pid).state if n else None
        if st is not None:
            wanted[st.object] = st
    moves = []
    for obj, st in wanted.items():
        if st.at is None or st.at == OFF_REGION:
            return None
        seen = states.get(obj)
        # what lies on an object follows from the others' moves: at, on and the pose count
        # (a block turned where it belongs is put down square again)
        if seen is None or _lies(seen) != _lies(st):
            attrs = dict(st.attrs)
            moves.append(Move(obj, Placement(
                at=st.at, on=tuple(st.on), inside=attrs.get("in"),
                pose="lying" if attrs.get("pose") == "lying" else "upright")))
    return _ordered(moves, states, _regions(net))


def _lies(state: ObjectState) -> tuple[str | None, tuple[str, ...], object]:
    """How an object lies, as a correction sets it: region, supports, container and pose."""
    attrs = dict(state.attrs)
    return state.at, tuple(state.on), (attrs.get("in"), attrs.get("pose"))


def _regions(net: Net) -> list[str]:
    """The named regions the net's places use, in order."""
    return sorted({p.state.at for p in net.places if p.state is not None
                   and p.state.at not in (None, OFF_REGION)})


def _ordered(moves: list[Move], states: Mapping[str, ObjectState | None],
             regions: list[str]) -> tuple[Move, ...] | None:
    """``moves`` in an order a robot could follow (a person could carry a block with
    another on it, but a lesson learned from that would be a motion the robot cannot
    make): each step moves a block with nothing on it (a container with nothing in it),
    onto supports and into containers that are done.
    When no move is ready, a block resting on one still to move is set down in a free
    region first (no block there, none to go there). None when no order exists."""
    where = {o: (s.at, tuple(s.on)) for o, s in states.items() if s is not None}
    # what is in a container: it is carried empty, so it is loaded while anything is in it
    held = {o: dict(s.attrs).get("in") for o, s in states.items() if s is not None}
    pending = {m.object: m for m in moves}
    out: list[Move] = []
    for _ in range(3 * len(moves) + 1):
        if not pending:
            return tuple(out)
        loaded = {s for _at, on in where.values() for s in on} | \
            {c for c in held.values() if c is not None}
        ready = sorted((m for m in pending.values() if m.object not in loaded
                        and not set(m.placement.on) & set(pending)
                        and m.placement.inside not in pending),
                       key=lambda m: (len(m.placement.on), m.object))
        if ready:
            move = ready[0]
            del pending[move.object]
        else:
            tops = sorted(o for o, (_at, on) in where.items()
                          if o not in loaded and set(on) & set(pending))
            taken = {at for at, _on in where.values()} | \
                {m.placement.at for m in pending.values()}
            free = [r for r in regions if r not in taken]
            if not tops or not free:
                return None
            move = Move(tops[0], Placement(at=free[0]))
        out.append(move)
        where[move.object] = (move.placement.at, tuple(move.placement.on))
        held[move.object] = move.placement.inside
    return None


def correction_script(situation: UnknownSituation) -> DemoScript | None:
    """The correction the teacher shows for ``situation``, or None when it knows none."""
    net = situation.net
    for tokens in _targets(net, situation):
        if not _goal_reachable(net, tokens, situation.goal):
            continue
        moves = _moves_to(net, tokens, situation.observation.states)
        if moves:
            return DemoScript(setup=(), moves=moves, source="the simulated teacher")
    return None


def teacher(policy: TeachPolicy, episode: int) -> UnknownHandler | None:
    """The ``on_unknown`` handler of an episode: the teacher, or None when it never agrees
    in this episode (the run then ends with ``needs help``)."""
    if not policy.agrees(episode):
        return None
    return correction_script
