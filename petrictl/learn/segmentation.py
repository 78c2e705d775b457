"""Segmentation: per-frame object positions → rest segments and the motions between them.

A frame is *still* for an object when its positions over a centred window of
:data:`WINDOW_S` seconds stay within a small range; with hysteresis the object becomes
moving only when the range exceeds ``move_tol`` and still again only when it falls below
``still_tol`` (so a shaky estimate does not chop a rest into pieces). A **rest segment**
is a maximal run of frames in which every seen object is still, lasting at least
``min_rest`` seconds (0.4 s by default). A **motion** lies between two consecutive rests;
it names the objects whose symbolic state changed (or, when no state changed, those that
were displaced by more than :data:`DISPLACED`), with each one's path and the times.

The state of a rest segment is :func:`~petrictl.learn.abstraction.abstract_states` of its
median positions (and, for orientations, the pose of the frame nearest the median), so a
noisy frame cannot change it. A frame in which an object is not seen (NaN position) does
not break a rest; an object unseen during the whole rest has state ``None``, unless a seen
object rests where the rests before last saw it: then it is kept there (the support is
physically there; the run's belief does the same).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from petrictl.learn.abstraction import abstract_states
from petrictl.net import ObjectState
from petrictl.scenario.scene import Scene

__all__ = [
    "DISPLACED",
    "WINDOW_S",
    "Motion",
    "Segment",
    "segment_rests",
    "segment_track",
    "still_flags",
    "true_runs",
]

#: Width (s) of the centred window over which stillness is judged.
WINDOW_S = 0.2
#: A displacement (m) between two rests that makes an object count as moved.
DISPLACED = 0.02


@dataclass
class Segment:
    """A rest: frames ``start..end`` (inclusive), each object's state and median position."""

    start: int
    end: int
    states: dict[str, ObjectState | None]
    positions: dict[str, np.ndarray | None] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The JSON form: ``{start, end, states: {object: {at, on, under[, pose]} | null}}``."""
        states = {}
        for name, st in self.states.items():
            if st is None:
                states[name] = None
            else:
                d = st.to_dict()
                d.pop("object")
                states[name] = d
        return {"start": self.start, "end": self.end, "states": states}


@dataclass
class Motion:
    """What happened between two rests: frames ``start..end``, the objects that moved,
    their paths (N, 3) and the times (N,) of the path samples."""

    start: int
    end: int
    objects: tuple[str, ...]
    paths: dict[str, np.ndarray]
    times: np.ndarray
    #: The objects of ``objects`` that were displaced (more than :data:`DISPLACED`): the
    #: others only changed state (a block that another was put on is now "under" it).
    moved: tuple[str, ...] | None = None

    @property
    def displaced(self) -> tuple[str, ...]:
        """The objects that moved (``objects`` when ``moved`` was not measured)."""
        return self.objects if self.moved is None else self.moved

    def to_dict(self) -> dict:
        """The JSON form: ``{start, end, objects, moved}``."""
        return {"start": self.start, "end": self.end, "objects": list(self.objects),
                "moved": list(self.displaced)}


def _displaced(s0: Segment, s1: Segment, name: str) -> bool:
    """True when ``name`` is more than :data:`DISPLACED` from where it rested before (an
    object seen in only one of the rests counts as moved)."""
    p0, p1 = s0.positions.get(name), s1.positions.get(name)
    if p0 is None or p1 is None:
        return True
    return bool(np.linalg.norm(np.asarray(p1) - np.asarray(p0)) > DISPLACED)


def still_flags(track: np.ndarray, fps: float, *, still_tol: float = 0.004,
                move_tol: float = 0.008) -> np.ndarray:
    """Per frame, whether one object is still: (N, 3) positions (NaN = unseen) → (N,) bool.

    The range (max − min, largest over x, y, z) of the positions in a centred window of
    :data:`WINDOW_S` seconds is compared with the two thresholds, with hysteresis.
    Unseen frames count as still (they neither start nor end a motion), except a gap after
    which the object is seen elsewhere (by more than ``move_tol``): it moved while hidden
    (a demonstrator's hand over the block it carries), so the gap is a motion; and frames
    unseen to the end of the track are still whatever came before them.
    """
    track = np.asarray(track, float)
    n = len(track)
    half = max(1, round(WINDOW_S * fps / 2))
    spread = np.zeros(n)
    for k in range(n):
        window = track[max(0, k - half): k + half + 1]
        window = window[np.all(np.isfinite(window), axis=1)]
        if len(window) >= 2:
            spread[k] = float(np.max(window.max(0) - window.min(0)))
    flags = np.ones(n, bool)
    still = True
    for k in range(n):
        if not np.all(np.isfinite(track[k])):
            flags[k] = still
            continue
        if still and spread[k] > move_tol:
            still = False
        elif not still and spread[k] < still_tol:
            still = True
        flags[k] = still
    seen = np.all(np.isfinite(track), axis=1)
    for a, b in true_runs(~seen):
        if a > 0 and b + 1 < n and \
                float(np.max(np.abs(track[b + 1] - track[a - 1]))) > move_tol:
            flags[a:b + 1] = False
        elif b + 1 == n:
            # hidden to the end (the lower box of a stack, once the upper one is on it):
            # nothing says it moves, so the others' last rest stands
            flags[a:] = True
    return flags


def true_runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of True as inclusive (start, end) pairs."""
    out = []
    k, n = 0, len(flags)
    while k < n:
        if flags[k]:
            j = k
            while j + 1 < n and flags[j + 1]:
                j += 1
            out.append((k, j))
            k = j + 1
        else:
            k += 1
    return out


def segment_rests(positions: Mapping[str, np.ndarray], fps: float, *, min_rest: float = 0.4,
                  still_tol: float = 0.004, move_tol: float = 0.008) -> list[tuple[int, int]]:
    """The rest intervals (inclusive frame pairs) in which every seen object is still."""
    if not positions:
        return []
    n = len(next(iter(positions.values())))
    all_still = np.ones(n, bool)
    for track in positions.values():
        all_still &= still_flags(track, fps, still_tol=still_tol, move_tol=move_tol)
    min_frames = max(1, round(min_rest * fps))
    return [(a, b) for a, b in true_runs(all_still) if b - a + 1 >= min_frames]


def _median_pose(name: str, a: int, b: int, positions: Mapping[str, np.ndarray],
                 quats: Mapping[str, np.ndarray] | None
                 ) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The median position of ``name`` over frames ``a..b`` and the orientation of the seen
    frame nearest to it that decided it (None when the object is not seen in the rest;
    the orientation None when no frame decided it: :func:`_undecided_kept`)."""
    track = positions[name][a:b + 1]
    seen = np.all(np.isfinite(track), axis=1)
    if seen.sum() < max(1, 0.3 * len(track)):
        return None
    med = np.median(track[seen], axis=0)
    quat = np.array([0.0, 0.0, 0.0, 1.0])
    if quats is not None and name in quats:
        # the seen frames that decided the orientation (NaN: left undecided)
        idx = np.flatnonzero(seen & np.all(np.isfinite(quats[name][a:b + 1]), axis=1))
        if len(idx) == 0:
            return med, None
        nearest = idx[int(np.argmin(np.linalg.norm(track[idx] - med, axis=1)))]
        quat = np.asarray(quats[name][a + nearest], float)
    return med, quat


def _undecided_kept(poses: dict[str, tuple[np.ndarray, np.ndarray | None] | None],
                    last: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> None:
    """Give an object whose orientation no frame of the rest decided the orientation of
    the rest before when it stands where it stood then (it was not moved), else upright
    and square (what an RGB-only fit takes every box to be)."""
    for n, pose in poses.items():
        if pose is None or pose[1] is not None:
            continue
        before = last.get(n)
        if before is not None and np.linalg.norm(pose[0] - before[0]) <= DISPLACED:
            poses[n] = (pose[0], before[1])
        else:
            poses[n] = (pose[0], np.array([0.0, 0.0, 0.0, 1.0]))


def _fill_gaps(track: np.ndarray) -> np.ndarray:
    """A path with unseen (NaN) frames filled by linear interpolation over time."""
    track = np.array(track, float)
    seen = np.all(np.isfinite(track), axis=1)
    if seen.all() or not seen.any():
        return track
    idx = np.arange(len(track))
    for d in range(3):
        track[:, d] = np.interp(idx, idx[seen], track[seen, d])
    return track


def _held_hidden(poses: dict[str, tuple[np.ndarray, np.ndarray] | None],
                 last: Mapping[str, tuple[np.ndarray, np.ndarray]], scene: Scene
                 ) -> dict[str, ObjectState | None]:
    """A rest's states, an object unseen in it kept where the rests before last saw it when
    a seen object rests on it there (``poses`` is updated with the pose so kept).

    The run's belief does the same (:mod:`petrictl.learn.beliefstate`, the hidden-block
    case): something resting where the object was is the support physically there, so
    the object did not go. A box under the upper box of a stack, with another stack
    in front of it, is all but hidden from the camera; without this its rest would have
    no state, and neither would the box on it. An unseen object nothing rests on keeps no
    state: it may have been taken away behind what hides it."""
    states = abstract_states(poses, scene)
    hidden = [n for n, p in poses.items() if p is None and n in last]
    if not hidden:
        return states
    trial = abstract_states({**poses, **{n: last[n] for n in hidden}}, scene)
    held = [n for n in hidden if trial.get(n) is not None and
            any(poses.get(u) is not None for u in trial[n].under)]
    if not held:
        return states
    poses.update({n: last[n] for n in held})
    return abstract_states(poses, scene)


def segment_track(positions: Mapping[str, np.ndarray], times: Sequence[float] | np.ndarray,
                  scene: Scene, *, fps: float, quats: Mapping[str, np.ndarray] | None = None,
                  min_rest: float = 0.4, still_tol: float = 0.004, move_tol: float = 0.008
                  ) -> tuple[list[Segment], list[Motion]]:
    """Rest segments with their symbolic states, and the motions between them.

    ``positions``: object → (N, 3) centres per frame (NaN when not seen); ``quats``:
    object → (N, 4) orientations (x, y, z, w) when known (the trace; a video gives the
    fitted yaw as a quaternion, NaN in a frame that left it undecided). Returns
    ``(segments, motions)``.
    """
    times = np.asarray(times, float)
    rests = segment_rests(positions, fps, min_rest=min_rest, still_tol=still_tol,
                          move_tol=move_tol)
    segments: list[Segment] = []
    last: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for a, b in rests:
        poses = {n: _median_pose(n, a, b, positions, quats) for n in scene.object_names
                 if n in positions}
        _undecided_kept(poses, last)
        states = _held_hidden(poses, last, scene)
        last.update({n: p for n, p in poses.items() if p is not None})
        segments.append(Segment(a, b, states,
                                {n: None if p is None else p[0] for n, p in poses.items()}))
    motions: list[Motion] = []
    for s0, s1 in pairwise(segments):
        start, end = s0.end, s1.start
        changed = [n for n in scene.object_names if s0.states.get(n) != s1.states.get(n)]
        if not changed:
            for n in scene.object_names:
                p0, p1 = s0.positions.get(n), s1.positions.get(n)
                if p0 is not None and p1 is not None and np.linalg.norm(p1 - p0) > DISPLACED:
                    changed.append(n)
        paths = {n: _fill_gaps(positions[n][start:end + 1]) for n in changed
                 if n in positions}
        moved = tuple(n for n in changed if _displaced(s0, s1, n))
        motions.append(Motion(start, end, tuple(changed), paths, times[start:end + 1].copy(),
                              moved=moved))
    return segments, motions
