"""Perception: camera frames → where each object is, by colour.

One pipeline serves recorded video (RGB only) and the robot's camera during a run (RGB
and depth), so a state learned from a demonstration is recognised during execution.

Per frame (:func:`observe_frame`):

1. **Colour segmentation.** One RGB→HSV conversion; for each scene object an
   ``inRange`` mask with thresholds derived from its colour (:func:`colour_thresholds`:
   a hue window around the object's hue, narrowed when two objects have close hues, and
   saturation/value floors that accept shaded faces but not the grey table, the white
   robot or the background). Where two objects' colours meet, the codec mixes them into
   a hue between (magenta on yellow leaves a red seam): pixels near both objects of a
   pair whose mix is an object's hue are not that object's (:func:`blend_pairs`).
   Connected components smaller than a fifth of the largest are dropped (compression
   speckle). The blob gives centroid, box and area.
2. **Visibility.** A blob smaller than :data:`VISIBLE_FRACTION` of the object's expected
   projected area (at the camera's target) means the object is occluded / not visible:
   its position is ``None``; so does a sliver (under :data:`SLIVER_FRACTION`) whose sides
   along one image axis both run along nearer blobs, since nothing then places its box
   along that axis.
3. **Image → workspace.** The box model is fitted to the blob: the box's 8 corners are
   projected through the scene camera and the box's centre is moved until the projected
   bounding box (grown by :data:`BLEED` pixels, the edge bleed of the renderer and the
   codec) matches the blob's — Gauss–Newton on the box sides that no nearer object's
   blob touches (a block resting on another is nearer the camera than its support;
   otherwise the blob whose bottom edge is lower in the image is), so a bar lying on a
   block does not bias the block's top edge. The box's bottom height comes from:

   - **depth** (the live camera): the blob's pixels back-projected; the bottom is
     snapped onto the table or a support when within :data:`SNAP`;
   - else the **image-space stacking relation**: a blob that sits directly above
     another's and touches it rests on it, and its bottom is the support's top (resolved
     bottom-up) — unless standing behind that object on the table fits as well and is
     physically possible (it would not be inside another box), since a block behind
     another also sits above it in the image;
   - else the **table plane**.

   A single RGB frame cannot tell a lifted block from one further away, so a lifted
   pose is considered only for objects known to be moving (``moving``, from the frames
   around; :func:`perceive_frames` does this in a second pass). A carried block
   (``carried``: the rests it comes from and goes to) is fitted in the vertical plane
   through those two rests, since a hand carries a block roughly along the line from
   where it was to where it goes; without them the height is fitted from the blob's
   apparent size (weaker: a few pixels of scale).
4. Elongated objects (the green bar) also get their yaw fitted, since a turned bar is an
   error state of its own (see :mod:`petrictl.learn.abstraction`). A square block's turn
   cannot be told from its outline, so with depth every upright box's yaw is measured on
   its faces: the box fitted to all its back-projected points
   (:func:`~petrictl.learn.depthpose.box_yaw`, robust least squares), started from the
   colour fit's yaw and from its top face's (a minimum-area rectangle, or a bar's major
   axis; the line of its side face for a block with something on it), with the fit's own
   standard error. A cube turned on its support is then seen turned, as the abstraction
   asks.
5. **Pose from depth** (:mod:`petrictl.learn.depthpose`): the plane of each box's top
   face on its back-projected depth gives its up axis, with the estimate's uncertainty: a
   box lying on a side (its top a face's height above its support), leaning (the plane's
   tilt), and the yaw measured on the face (a bar's major axis). A pose it cannot decide
   within its uncertainty is *undecided* (:attr:`FrameObservation.undecided`, and
   :meth:`FrameObservation.decide` for the turn and tilt thresholds with the
   abstraction's hysteresis): such an object gets no state, never a guessed one.

Measured on ``petrictl record`` videos of the three demonstrations of
``nets/blocks3/demos`` (``python benchmarks/perception.py DIR``): positions within 2 cm
of the trace on the table plane in 99-100 % of the visible object-frames; about 150-200
frames per second for one pass of :func:`observe_frame` at 320×240.

:func:`observe_world` runs the pipeline on a live :class:`~petrictl.sim.world.World`
(``sense="camera"``) or reads its ground truth (``sense="truth"``), then abstracts the
states. cv2 is imported inside the functions that need it.
"""

from __future__ import annotations

import colorsys
import math
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from petrictl.errors import InputError
from petrictl.learn.abstraction import abstract_states, quat_from_yaw
from petrictl.learn.depthpose import (
    RIM_RESIDUAL,
    UNDECIDED,
    YAW_SYS_SIDE,
    YAW_SYS_TOP,
    PoseEstimate,
    PoseReading,
    TopPlane,
    angle_undecided,
    apparent_size,
    bootstrap_angle,
    box_yaw,
    estimate_cylinder_pose,
    estimate_pose,
    face_yaw,
    line_angle,
    outline_yaw,
    quat_from_matrix,
    rect_angle,
    rotation_for,
)
from petrictl.learn.segmentation import Motion, Segment, segment_track, still_flags, true_runs
from petrictl.net import ObjectState
from petrictl.scenario.recording import (
    Recording,
    RecordingRef,
    Trace,
    check_same_scene,
    check_trace,
    iter_video,
    open_recording,
    read_depth,
    read_trace,
)
from petrictl.scenario.rosbag import read_bag
from petrictl.scenario.scene import Scene

__all__ = [
    "VISIBLE_FRACTION",
    "Blob",
    "FrameObservation",
    "Perceiver",
    "Perception",
    "blend_pairs",
    "colour_thresholds",
    "observe_frame",
    "observe_world",
    "perceive_frames",
    "perceive_recording",
]

#: A blob below this fraction of the expected projected area: the object is not visible.
VISIBLE_FRACTION = 0.15
#: Depth-derived bottom heights within this distance (m) of a support are snapped onto it.
SNAP = 0.015
#: Bottom heights this far (m) above the table/support make a blob a lifted object.
LIFTED = 0.02
#: How far (pixels) a resting object's blob extends beyond its projected box: the
#: renderer's and the codec's edge bleed, measured on recordings (see benchmarks).
BLEED = 0.4
#: The same for a moving object: mp4v compression eats into moving edges instead.
BLEED_MOVING = 0.0
#: Rests closer than this (m) on the table plane: a carry is a lift and put-down in place.
PLANE_MIN_MOVE = 0.02
#: A yaw-0 fit better than this (pixels RMS) is not tried with turned starts.
YAW_SKIP_RMS = 0.6
#: A blob with more than this share of its pixels inside a support's own outline rests
#: on it, never behind it (:meth:`Perceiver._over_support`).
OVER_SUPPORT = 0.1
#: Two hues this close or closer (degrees, the shorter way round) mix into a hue between
#: them at their seam (:func:`blend_pairs`); farther apart (cyan and red) the mix is grey.
BLEND_ARC = 170.0
#: An object's hue must lie this far (degrees) inside a pair's arc to be that pair's mix.
BLEND_MARGIN = 10.0
#: A pixel within this many pixels of both objects of such a pair lies on their seam.
BLEND_PIXELS = 2
#: A blob under this fraction of the expected area with no usable side along one image
#: axis is a sliver between nearer objects, not fitted (:meth:`Perceiver._drop_slivers`).
SLIVER_FRACTION = 0.3
#: Gauss–Newton stops when a step moves the box less than this (m).
STEP_TOL = 1e-4

#: Box fits a :class:`Perceiver` remembers (:meth:`Perceiver._fit`): a fit is a pure function
#: of its arguments, and a still block gives the same blob box, sides and start frame after
#: frame (about 70 % of a lesson's fits), so a repeated fit is looked up, not solved again.
FIT_MEMO = 4096
#: Where in continuous image coordinates (u right, v down, pixel (i, j) spanning
#: [i, i+1) x [j, j+1)) PyBullet's TinyRenderer samples pixel (i, j): measured on rendered
#: boxes of known pose (the rows are flipped from OpenGL's bottom-up order, hence the
#: different v). With these the box fit has no bias (about 1 mm RMS on the table plane).
SAMPLE_U = 0.0
SAMPLE_V = 1.0
#: Points within this height (m) of a box's highest depth point are taken as its top face
#: (the rest, of a block with something on it, as its side faces).
TOP_FACE_BAND = 0.006
#: The top face's outline is trusted only when its sides are within this fraction of the
#: box's footprint (else part of it is hidden and its turn is not measured).
TOP_FACE_TOLERANCE = 0.25
#: A lying box's top face is taken for whole, and its outline's centre for the box's, when
#: each side is within this (m) of the face's (its edge pixels: about a pixel each side).
WHOLE_FACE_SLACK = 0.004
#: Fewest face points for a block's turn to be measured.
TOP_FACE_MIN_POINTS = 30
#: An occluder pixel (the person's glove or sleeve, anything dark and grey that is neither
#: the table nor a block): HSV saturation and value at most these (0..255). The table is a
#: lighter grey even under the realistic profile's dimmest light.
OCCLUDER_MAX_S = 60
OCCLUDER_MAX_V = 105
#: A blob whose outline (a ring RING_PIXELS wide around it) runs along an occluder for
#: more than this share is partly hidden: its fit would be biased, so it is not seen.
OCCLUDED_SHARE = 0.10
RING_PIXELS = 2
#: A video of at most this many frames (a taught lesson: about a hundred) is kept in
#: memory between the two passes of :func:`perceive_frames` (about 70 MB at 320x240)
#: instead of being decoded twice; a longer one is decoded again.
KEEP_FRAMES = 300


@dataclass(frozen=True)
class Blob:
    """One object's pixels in a frame: centroid (u, v), box (u0, v0, u1, v1), area."""

    centroid: tuple[float, float]
    box: tuple[int, int, int, int]
    area: int
    contour: np.ndarray | None = None


@dataclass
class FrameObservation:
    """What one frame shows: per object its blob, visibility, position and yaw.

    ``positions[name]`` is the box centre (x, y, z) in the world, or None when the object
    is not visible; ``yaw`` is in radians (0 unless fitted); ``supports`` the image-space
    stacking relation used (object → the objects it was seen resting on).
    """

    positions: dict[str, np.ndarray | None]
    visible: dict[str, bool]
    blobs: dict[str, Blob | None] = field(default_factory=dict)
    yaw: dict[str, float] = field(default_factory=dict)
    supports: dict[str, tuple[str, ...]] = field(default_factory=dict)
    #: Objects whose pose depth found other than upright (lying, tilted): their full
    #: orientation, a quaternion (x, y, z, w); the others are upright, turned by ``yaw``.
    quats: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    #: Objects located, but whose pose cannot be decided within the estimate's uncertainty
    #: (:mod:`petrictl.learn.depthpose`), with the reason: they are in no state to name.
    undecided: dict[str, str] = field(default_factory=dict)
    #: Per upright object seen with depth: (tilt, its standard error, the yaw's standard
    #: error) in degrees, for deciding ``tilted`` and ``turned`` (:meth:`states`).
    angles: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    #: Per object seen with depth: its measured pose angles with their standard errors
    #: (:class:`~petrictl.learn.depthpose.PoseReading`), for a belief over its pose.
    readings: dict[str, PoseReading] = field(default_factory=dict)

    def quat(self, name: str) -> tuple[float, float, float, float]:
        """The object's orientation as a quaternion (x, y, z, w)."""
        q = self.quats.get(name)
        return q if q is not None else quat_from_yaw(self.yaw.get(name, 0.0))

    def poses(self) -> dict[str, tuple[np.ndarray, tuple[float, float, float, float]] | None]:
        """Positions as ``(centre, quaternion)`` poses for the state abstraction."""
        return {n: None if p is None else (p, self.quat(n)) for n, p in self.positions.items()}

    def states(self, scene: Scene, previous: Mapping[str, ObjectState | None] | None = None
               ) -> dict[str, ObjectState | None]:
        """Each object's symbolic state (:func:`~petrictl.learn.abstraction.abstract_states`
        of :meth:`poses`), None for an undecided one: a pose the camera cannot decide is
        never guessed, so the object is in no state the robot can name."""
        return self.decide(scene, previous)[0]

    def decide(self, scene: Scene, previous: Mapping[str, ObjectState | None] | None = None
               ) -> tuple[dict[str, ObjectState | None], dict[str, str]]:
        """:meth:`states`, and the undecided objects with the reason: those whose pose the
        depth estimate left undecided, and those whose tilt or turn lies within the
        estimate's uncertainty of the abstraction's threshold (with ``previous``'s
        hysteresis, :func:`~petrictl.learn.depthpose.angle_undecided`)."""
        states = abstract_states(self.poses(), scene, previous=previous)
        previous = previous or {}
        undecided = dict(self.undecided)
        for n, st in states.items():
            if st is not None and n not in undecided and n in self.angles and \
                    dict(st.attrs).get("pose") != "lying":
                tilt, tilt_se, yaw_se = self.angles[n]
                round_ = scene.object(n).round  # no yaw to decide: turned is the same
                reason = angle_undecided((tilt, tilt_se, 0.0 if round_ else yaw_se),
                                         0.0 if round_ else self.yaw.get(n, 0.0),
                                         previous.get(n))
                if reason is not None:
                    undecided[n] = reason
        return {n: None if n in undecided else st for n, st in states.items()}, undecided


#: The standard error (degrees) of a tray's yaw measured on its outline
#: (:func:`~petrictl.learn.depthpose.outline_yaw`): its error on 80 rendered trays at random
#: turns with the realistic camera was 0.17 RMS, 0.4 at most (its rim's major axis, the
#: bar's method, was 3.1 RMS and 8 at most: biased by the walls' faces in the top band).
TRAY_YAW_SE = 0.5
#: Points (m) within this of a lying cylinder's highest ones make its top ridge.
RIDGE_BAND = 0.004


#: A box whose top is covered is believed upright only while its own points stay below its
#: upright top: more than :data:`COVERED_RISE_SHARE` of them higher than
#: :data:`COVERED_RISE` (m) above it, and it leans.
COVERED_RISE = 0.006
COVERED_RISE_SHARE = 0.03


def covered_rise(pts: np.ndarray, height: float, bottom: float) -> str | None:
    """Why a box whose top face is covered cannot be taken as upright, from its own
    back-projected points (N, 3): they rise above the top it has upright, its ``height``
    (m) over its bottom (a cube tipped 27 degrees under the bar raises a corner 17 mm).
    The bottom is the lower of ``bottom``, where it is believed to rest (the caller keeps
    it no lower than what it is seen resting on: a block mostly hidden is located badly),
    and its own points' low end (their first percentile, so one noisy point decides
    nothing): a believed bottom too high would make an upright box rise. None when they do
    not rise (or there are too few points)."""
    if len(pts) < TOP_FACE_MIN_POINTS:
        return None
    z = pts[:, 2]
    top = min(bottom, float(np.percentile(z, 1))) + height
    above = float(np.mean(z > top + COVERED_RISE))
    if above <= COVERED_RISE_SHARE:
        return None
    return (f"its top is covered and {100 * above:.0f}% of its points are more than "
            f"{1000 * COVERED_RISE:.0f} mm above where its top is upright: it may lean")


def _ridge(pts: np.ndarray) -> tuple[tuple[float, float], float] | None:
    """A lying cylinder's axis from its back-projected points (N, 3): the centroid (x, y)
    of its top ridge (the points within :data:`RIDGE_BAND` of its highest ones, which lie
    over its axis) and the ridge's direction (radians, its principal axis on the table);
    None when too few points make a ridge."""
    top = float(np.percentile(pts[:, 2], 98))
    ridge = pts[pts[:, 2] >= top - RIDGE_BAND][:, :2]
    if len(ridge) < 10:
        return None
    c = ridge.mean(axis=0)
    _w, vecs = np.linalg.eigh(np.cov((ridge - c).T))
    d = vecs[:, -1]
    return (float(c[0]), float(c[1])), math.atan2(float(d[1]), float(d[0]))


def colour_thresholds(scene: Scene) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """HSV ``inRange`` bounds (OpenCV scale: H 0..179, S and V 0..255) for every object.

    The hue window is ±10 (±20°) around the object's hue, narrowed to half the distance to
    the nearest other object's hue; a window that crosses 0 is split in two ranges.
    Saturation must reach 45 % of the object's own (at least 90); value at least 35, so the
    dark side faces of a box still count.
    """
    hsv = {o.name: colorsys.rgb_to_hsv(*o.colour) for o in scene.objects}
    out: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for name, (h, s, _v) in hsv.items():
        hue = h * 180.0
        tol = 10.0
        for other, (h2, s2, _v2) in hsv.items():
            if other != name and s2 > 0.3:
                d = abs(hue - h2 * 180.0)
                d = min(d, 180.0 - d)
                tol = min(tol, max(2.0, d / 2.0))
        s_min = max(90.0, 0.45 * s * 255.0)
        lo, hi = hue - tol, hue + tol
        ranges = []
        if lo < 0:
            ranges.append((lo + 180.0, 179.0))
            lo = 0.0
        if hi > 179:
            ranges.append((0.0, hi - 180.0))
            hi = 179.0
        ranges.append((lo, hi))
        out[name] = [(np.array([math.floor(a), s_min, 35], np.uint8),
                      np.array([math.ceil(b), 255, 255], np.uint8)) for a, b in ranges]
    return out


def _hue_deg(colour: tuple[float, float, float]) -> tuple[float, float]:
    """A colour's hue (degrees) and saturation (0..1)."""
    h, s, _v = colorsys.rgb_to_hsv(*colour)
    return h * 360.0, s


def blend_pairs(scene: Scene) -> dict[str, list[tuple[str, str]]]:
    """Per object, the pairs of other objects whose colours mixed give its hue.

    Where two objects' blobs meet, the renderer's anti-aliasing and the codec's chroma
    blur mix their colours, and the mix of two saturated hues less than 180 degrees apart
    has a hue between them: magenta meeting yellow leaves a red seam, yellow meeting cyan a
    green one, the tray's purple meeting yellow a red one. With six box hues 60 degrees
    apart every box's hue is such a mix. The pairs are those whose shorter hue arc (under
    :data:`BLEND_ARC` degrees) holds the object's hue strictly inside it.
    """
    hues = {o.name: _hue_deg(o.colour) for o in scene.objects}
    out: dict[str, list[tuple[str, str]]] = {}
    for name, (h, _s) in hues.items():
        pairs = []
        others = [n for n, (_h, s) in hues.items() if n != name and s > 0.3]
        for i, a in enumerate(others):
            for b in others[i + 1:]:
                ha, hb = hues[a][0], hues[b][0]
                arc = (hb - ha) % 360.0  # from a to b, counter-clockwise
                if arc > 180.0:
                    ha, hb, arc = hb, ha, 360.0 - arc
                if arc >= BLEND_ARC:
                    continue
                inside = (h - ha) % 360.0
                if BLEND_MARGIN < inside < arc - BLEND_MARGIN:
                    pairs.append((a, b))
        out[name] = pairs
    return out


def _without_blends(masks: Mapping[str, np.ndarray],
                    blends: Mapping[str, list[tuple[str, str]]]) -> dict[str, np.ndarray]:
    """``masks`` (uint8, one per object) with each object's seam pixels removed: those
    within :data:`BLEND_PIXELS` of both objects of a pair whose mix gives its hue
    (:func:`blend_pairs`). An object seen whole keeps all but the odd pixel where two such
    neighbours meet it; a seam between two others, which is all a hidden object's colour
    amounts to there, goes."""
    import cv2

    kernel = np.ones((2 * BLEND_PIXELS + 1,) * 2, np.uint8)
    near: dict[str, np.ndarray] = {}
    out = dict(masks)
    for name, pairs in blends.items():
        mask = masks[name]
        if not pairs or not mask.any():
            continue
        seam = np.zeros_like(mask)
        for a, b in pairs:
            if not masks[a].any() or not masks[b].any():
                continue
            for n in (a, b):
                if n not in near:
                    near[n] = cv2.dilate(masks[n], kernel)
            seam |= near[a] & near[b]
        if seam.any():
            out[name] = mask & ~seam
    return out


def _occluders(hsv: np.ndarray) -> np.ndarray | None:
    """Where something dark and grey stands in front (bools, from the frame in HSV), None
    when nothing does."""
    import cv2

    mask = cv2.inRange(hsv, (0, 0, 0), (180, OCCLUDER_MAX_S, OCCLUDER_MAX_V))
    return mask.astype(bool) if mask.any() else None


def _partly_hidden(found: Mapping[str, tuple[np.ndarray, np.ndarray]],
                   occluder: np.ndarray | None) -> set[str]:
    """The objects an occluder hides in part, and those hidden in part behind them (a block
    under the one the hand lowers): their blobs would give biased poses, so they are not
    seen in this frame. Nothing when there is no occluder."""
    if occluder is None:
        return set()
    mask = occluder.copy()
    hidden: set[str] = set()
    grew = True
    while grew:  # bounded: each round hides one more object or ends
        grew = False
        for name, (us, vs) in found.items():
            if name not in hidden and len(us) and _hidden_in_part(us, vs, mask):
                hidden.add(name)
                mask[vs, us] = True
                grew = True
    return hidden


def _cut_by_frame(us: np.ndarray, vs: np.ndarray, width: int, height: int) -> bool:
    """Does the blob reach the image's edge? Then the frame cuts the object off, as a hand
    in front would: its blob gives a biased centre and pose (a wrist camera looking at one
    block sees the next at its edge), so it is not seen in this frame."""
    return bool(len(us)) and (int(us.min()) <= 0 or int(vs.min()) <= 0 or
                              int(us.max()) >= width - 1 or int(vs.max()) >= height - 1)


def _hidden_in_part(us: np.ndarray, vs: np.ndarray, occluder: np.ndarray) -> bool:
    """Does the blob's outline run along an occluder for more than OCCLUDED_SHARE?"""
    import cv2

    h, w = occluder.shape
    r = RING_PIXELS
    u0, u1 = max(0, int(us.min()) - r), min(w, int(us.max()) + r + 1)
    v0, v1 = max(0, int(vs.min()) - r), min(h, int(vs.max()) + r + 1)
    near = occluder[v0:v1, u0:u1]
    if not near.any():  # nothing dark around the blob (the usual case): not hidden
        return False
    blob = np.zeros((v1 - v0, u1 - u0), np.uint8)
    blob[vs - v0, us - u0] = 1
    grown = cv2.dilate(blob, np.ones((2 * r + 1, 2 * r + 1), np.uint8)).astype(bool)
    ring = grown & ~blob.astype(bool)
    n = int(ring.sum())
    return n > 0 and int(np.count_nonzero(near[ring])) > OCCLUDED_SHARE * n


def _hull_area(pts: np.ndarray, bleed: float = 0.0) -> float:
    """Area of the convex hull of a few 2-D points (monotone chain + shoelace), grown by
    ``bleed`` pixels all round (area + bleed × perimeter)."""
    p = sorted(map(tuple, pts))
    if len(p) < 3:
        return 0.0

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    upper: list[tuple] = []
    for q in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    hull = np.array(lower[:-1] + upper[:-1])
    x, y = hull[:, 0], hull[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    if bleed:
        area += bleed * float(np.sum(np.hypot(np.diff(x, append=x[0]), np.diff(y, append=y[0]))))
    return area


def _solve(jac: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The Gauss–Newton step: least squares of ``jac @ step = -r`` by the normal equations
    (tiny systems: 2–4 unknowns), with a little damping so a flat direction stays put."""
    jtj = jac.T @ jac
    jtj.flat[::len(jtj) + 1] += 1e-9 + 1e-6 * jtj.trace()  # the diagonal
    return np.linalg.solve(jtj, -(jac.T @ r))


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


class Perceiver:
    """The per-scene precomputation (thresholds, camera matrix, expected areas) and the
    per-frame pipeline. Make one per scene and call :meth:`observe` on every frame."""

    def __init__(self, scene: Scene):
        self.scene = scene
        cam = scene.camera
        self.width, self.height = cam.width, cam.height
        self.matrix = cam._proj() @ cam._view()
        self._inverse = np.linalg.inv(cam._proj() @ cam._view())
        self._eye = np.asarray(cam.eye, float)
        self._view = cam._view()
        self.thresholds = colour_thresholds(scene)
        self.blends = blend_pairs(scene)
        self.sizes = {o.name: np.asarray(o.size, float) for o in scene.objects}
        target = np.asarray(cam.target, float)
        self.expected_area = {}
        for o in scene.objects:
            c = np.array([target[0], target[1], scene.table_height + o.size[2] / 2])
            uv = self._project(self._corners(c, self.sizes[o.name], 0.0)[None])[0]
            self.expected_area[o.name] = _hull_area(uv)
        self.elongated = {o.name: max(o.size[:2]) >= 1.5 * min(o.size[:2]) for o in scene.objects}
        self._fits: dict[tuple[Any, ...], tuple[np.ndarray, float, float]] = {}

    # ----- geometry -------------------------------------------------------------------
    @staticmethod
    def _corners(centre: np.ndarray, size: np.ndarray, yaw: float) -> np.ndarray:
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return centre + (_SIGNS * (size / 2.0)) @ rot.T

    def _project(self, pts: np.ndarray) -> np.ndarray:
        """World points (..., 3) → pixels (..., 2), u right, v down (continuous)."""
        shape = pts.shape[:-1]
        flat = pts.reshape(-1, 3)
        clip = flat @ self.matrix[:, :3].T + self.matrix[:, 3]
        ndc = clip[:, :2] / clip[:, 3:4]
        u = (ndc[:, 0] + 1.0) * 0.5 * self.width
        v = (1.0 - ndc[:, 1]) * 0.5 * self.height
        return np.stack([u, v], axis=1).reshape(*shape, 2)

    def _unproject(self, u: float, v: float, z: float) -> np.ndarray:
        """:meth:`Camera.unproject_to_plane`, step for step (the same numbers), with the
        camera's matrices computed once instead of at every call."""
        ndc = np.array([2.0 * u / self.width - 1.0, 1.0 - 2.0 * v / self.height, 1.0, 1.0])
        far = self._inverse @ ndc
        far = far[:3] / far[3]
        d = far - self._eye
        d = d / np.linalg.norm(d)
        if abs(d[2]) < 1e-9:
            raise ValueError("ray is parallel to the plane")
        s = (z - self._eye[2]) / d[2]
        return self._eye + s * d

    # ----- segmentation -----------------------------------------------------------------
    def pixels(self, rgb: np.ndarray, hsv: np.ndarray | None = None
               ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every object's cleaned blob as pixel coordinates ``(us, vs)`` (full image)."""
        import cv2

        if hsv is None:
            hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)
        raw = {}
        for name, ranges in self.thresholds.items():
            mask = cv2.inRange(hsv, ranges[0][0], ranges[0][1])
            for lo, hi in ranges[1:]:
                mask |= cv2.inRange(hsv, lo, hi)
            raw[name] = mask
        out = {}
        for name, mask in _without_blends(raw, self.blends).items():
            rows = np.flatnonzero(mask.any(axis=1))
            if len(rows) == 0:
                out[name] = (np.zeros(0, np.intp), np.zeros(0, np.intp))
                continue
            cols = np.flatnonzero(mask[rows[0]:rows[-1] + 1].any(axis=0))
            r0, c0 = int(rows[0]), int(cols[0])
            crop = np.ascontiguousarray(mask[r0:int(rows[-1]) + 1, c0:int(cols[-1]) + 1])
            n, labels, stats, _ = cv2.connectedComponentsWithStats(crop, connectivity=8)
            areas = stats[1:, cv2.CC_STAT_AREA]
            keep = np.flatnonzero(areas >= max(3, 0.2 * areas.max())) + 1
            if len(keep) < n - 1:
                crop = np.isin(labels, keep)
            vs, us = np.nonzero(crop)
            out[name] = (us + c0, vs + r0)
        return out

    def masks(self, rgb: np.ndarray) -> dict[str, np.ndarray]:
        """The cleaned binary mask (uint8 0/1) of every object."""
        out = {}
        for name, (us, vs) in self.pixels(rgb).items():
            mask = np.zeros((rgb.shape[0], rgb.shape[1]), np.uint8)
            mask[vs, us] = 1
            out[name] = mask
        return out

    # ----- fitting ----------------------------------------------------------------------
    def forget_fits(self) -> None:
        """Drop the remembered box fits (a benchmark timing a first pass)."""
        self._fits.clear()

    def _fit(self, name: str, obs: np.ndarray, use: np.ndarray, *, x0: np.ndarray,
             free_z: bool, fit_yaw: bool, area: float | None, bleed: float = BLEED,
             size: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
        """:meth:`_solve_fit`, remembered: the same arguments (bit for bit) give the
        result solved the first time, a copy (up to ``FIT_MEMO`` fits, then forgotten)."""
        key = (name, np.asarray(obs, float).tobytes(), np.asarray(use, bool).tobytes(),
               np.asarray(x0, float).tobytes(), bool(free_z), bool(fit_yaw),
               None if area is None else float(area), float(bleed),
               None if size is None else np.asarray(size, float).tobytes())
        hit = self._fits.get(key)
        if hit is None:
            hit = self._solve_fit(name, obs, use, x0=x0, free_z=free_z, fit_yaw=fit_yaw,
                                  area=area, bleed=bleed, size=size)
            if len(self._fits) >= FIT_MEMO:
                self._fits.clear()
            self._fits[key] = (hit[0].copy(), hit[1], hit[2])
        return hit[0].copy(), hit[1], hit[2]

    def _solve_fit(self, name: str, obs: np.ndarray, use: np.ndarray, *, x0: np.ndarray,
                   free_z: bool, fit_yaw: bool, area: float | None, bleed: float = BLEED,
                   size: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
        """Gauss–Newton fit of the box centre (and z, yaw) to the observed box sides.

        ``obs`` = (u0, u1, v0, v1) of the blob (continuous pixel edges), ``use`` which of
        them are trustworthy; ``size`` the box's extents along the fit's axes (the scene's
        unless given: a box lying on a side has them permuted). Returns (centre, yaw, rms
        misfit in pixels).
        """
        size = self.sizes[name] if size is None else np.asarray(size, float)
        params = [x0[0], x0[1]] + ([x0[2]] if free_z else [])
        yaw_index = len(params)
        if fit_yaw:
            params.append(0.0)
        best = None
        starts = [0.0, math.radians(12), -math.radians(12)] if fit_yaw else [0.0]
        for yaw0 in starts:
            if best is not None and best[2] < YAW_SKIP_RMS:
                break  # the unturned fit already explains the blob
            p = np.array(params, float)
            if fit_yaw:
                p[yaw_index] = yaw0
            rms = math.inf
            for _ in range(12):
                r, jac = self._residuals(name, p, obs, use, x0[2], free_z, fit_yaw, area, size,
                                         bleed=bleed)
                rms = float(np.sqrt(np.mean(r * r)))
                try:
                    step = _solve(jac, r)
                except np.linalg.LinAlgError:
                    break
                if not np.all(np.isfinite(step)):
                    break
                step[:2] = np.clip(step[:2], -0.05, 0.05)
                p = p + step
                if np.max(np.abs(step[:yaw_index])) < STEP_TOL:
                    break
            r, _ = self._residuals(name, p, obs, use, x0[2], free_z, fit_yaw, area, size,
                                   bleed=bleed, jacobian=False)
            rms = float(np.sqrt(np.mean(r * r)))
            if best is None or rms < best[2] - 1e-6:
                best = (p.copy(), float(p[yaw_index]) if fit_yaw else 0.0, rms)
        assert best is not None
        p, yaw, rms = best
        centre = np.array([p[0], p[1], p[2] if free_z else x0[2]])
        return centre, yaw, rms

    def _residuals(self, name: str, p: np.ndarray, obs: np.ndarray, use: np.ndarray,
                   z_fixed: float, free_z: bool, fit_yaw: bool, area: float | None,
                   size: np.ndarray, bleed: float = BLEED, jacobian: bool = True
                   ) -> tuple[np.ndarray, np.ndarray]:
        k = len(p)
        eps = np.full(k, 1e-3)
        if fit_yaw:
            eps[-1] = 1e-2
        sets = np.vstack([p, p + np.diag(eps)]) if jacobian else p[None]
        centres = np.stack([sets[:, 0], sets[:, 1],
                            sets[:, 2] if free_z else np.full(len(sets), z_fixed)], axis=1)
        yaws = sets[:, -1] if fit_yaw else np.zeros(len(sets))
        local = _SIGNS * (size / 2.0)  # (8, 3)
        cy, sy = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
        corners = np.empty((len(sets), 8, 3))
        corners[:, :, 0] = centres[:, 0:1] + cy * local[:, 0] - sy * local[:, 1]
        corners[:, :, 1] = centres[:, 1:2] + sy * local[:, 0] + cy * local[:, 1]
        corners[:, :, 2] = centres[:, 2:3] + local[:, 2]
        uv = self._project(corners)
        b = bleed
        pred = np.stack([uv[:, :, 0].min(1) - b, uv[:, :, 0].max(1) + b,
                         uv[:, :, 1].min(1) - b, uv[:, :, 1].max(1) + b], axis=1)[:, use]
        target = obs[use]
        if area is not None:
            areas = np.sqrt([_hull_area(q, b) for q in uv])
            pred = np.hstack([pred, areas[:, None]])
            target = np.append(target, math.sqrt(area))
        r0 = pred[0] - target
        if not jacobian:
            return r0, np.zeros((len(r0), k))
        jac = ((pred[1:] - pred[0]) / eps[:, None]).T
        return r0, jac

    def _predict(self, centres: np.ndarray, yaw: float, size: np.ndarray, use: np.ndarray,
                 bleed: float) -> np.ndarray:
        """Predicted box sides (u0, u1, v0, v1)[use] for K centres (K, 3) → (K, m)."""
        local = _SIGNS * (size / 2.0)
        c, s = math.cos(yaw), math.sin(yaw)
        corners = np.empty((len(centres), 8, 3))
        corners[:, :, 0] = centres[:, 0:1] + c * local[:, 0] - s * local[:, 1]
        corners[:, :, 1] = centres[:, 1:2] + s * local[:, 0] + c * local[:, 1]
        corners[:, :, 2] = centres[:, 2:3] + local[:, 2]
        uv = self._project(corners)
        return np.stack([uv[:, :, 0].min(1) - bleed, uv[:, :, 0].max(1) + bleed,
                         uv[:, :, 1].min(1) - bleed, uv[:, :, 1].max(1) + bleed],
                        axis=1)[:, use]

    def _fit_plane(self, name: str, obs: np.ndarray, use: np.ndarray, p0: np.ndarray,
                   p1: np.ndarray, z0: float, yaw: float) -> np.ndarray:
        """Fit a carried box whose centre lies in the vertical plane through the rests
        it came from (``p0``) and goes to (``p1``): parameters (s along p0→p1, z)."""
        size = self.sizes[name]
        d = np.array([p1[0] - p0[0], p1[1] - p0[1], 0.0])
        along = float(np.hypot(d[0], d[1])) >= PLANE_MIN_MOVE
        base = np.array([p0[0], p0[1], 0.0])

        def centres(q: np.ndarray) -> np.ndarray:
            q = np.atleast_2d(q)
            s = q[:, 0] if along else np.zeros(len(q))
            z = q[:, -1]
            return base + s[:, None] * d + z[:, None] * np.array([0.0, 0.0, 1.0])

        q = np.array([0.5, z0]) if along else np.array([z0])
        if along:
            # start from the lateral progress of the blob between the two rests
            q[0] = 0.5
        eps = np.full(len(q), 1e-3)
        target = obs[use]
        for _ in range(15):
            sets = np.vstack([q, q + np.diag(eps)])
            pred = self._predict(centres(sets), yaw, size, use, BLEED_MOVING)
            r = pred[0] - target
            jac = ((pred[1:] - pred[0]) / eps[:, None]).T
            step = _solve(jac, r)
            if not np.all(np.isfinite(step)):
                break
            step = np.clip(step, -0.1, 0.1)
            q = q + step
            if np.max(np.abs(step)) < STEP_TOL:
                break
        return centres(q)[0]

    # ----- one frame --------------------------------------------------------------------
    def observe(self, rgb: np.ndarray, *, depth: np.ndarray | None = None,
                contours: bool = False, moving: frozenset[str] | set[str] = frozenset(),
                carried: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None
                ) -> FrameObservation:
        """Run the whole pipeline on one RGB frame (H×W×3 uint8), with optional depth (m).

        Without depth, objects are taken to rest on the table or on what they are seen
        resting on, except those named in ``moving`` (known to be in motion from the
        frames around): for them a lifted pose is considered too. ``carried`` maps a moving
        object to the rest positions it comes from and goes to; a lifted one is then
        placed in the vertical plane through them (a hand carries a block roughly along
        the line from where it was to where it goes), which removes the monocular depth
        ambiguity.
        """
        import cv2

        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"expected an H×W×3 image, got shape {rgb.shape}")
        h, w = rgb.shape[:2]
        if (w, h) != (self.width, self.height):
            rgb = cv2.resize(rgb, (self.width, self.height), interpolation=cv2.INTER_AREA)
            if depth is not None:
                depth = cv2.resize(depth, (self.width, self.height),
                                   interpolation=cv2.INTER_NEAREST)
        blobs, visible, pix, label = self._blobs(rgb, contours)
        supports = self._image_supports(pix, label)
        if depth is not None:
            self._depth_pruned(supports, pix, depth)
        side_ok = self._usable_sides(blobs, pix, supports, label)
        if self._drop_slivers(blobs, visible, pix, supports, label, side_ok):
            side_ok = self._usable_sides(blobs, pix, supports, label)
        positions, yaws, poses = self._locate(blobs, pix, supports, side_ok, depth=depth,
                                              moving=moving, carried=carried)
        return FrameObservation(positions=positions, visible=visible, blobs=blobs, yaw=yaws,
                                supports=supports, quats=poses.quats(yaws),
                                undecided=dict(poses.undecided), angles=poses.angles(),
                                readings=poses.readings(yaws))

    def _blobs(self, rgb: np.ndarray, contours: bool
               ) -> tuple[dict[str, Blob | None], dict[str, bool],
                          dict[str, tuple[np.ndarray, np.ndarray]], np.ndarray]:
        """Step 1-2: each object's blob (None when too small to be visible), its pixels, and
        a label image (object index per pixel, -1 for none)."""
        import cv2

        hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)
        found_pixels = self.pixels(rgb, hsv)
        hidden = _partly_hidden(found_pixels, _occluders(hsv)) | \
            {n for n, (us, vs) in found_pixels.items()
             if _cut_by_frame(us, vs, self.width, self.height)}
        names = self.scene.object_names
        blobs: dict[str, Blob | None] = {}
        visible: dict[str, bool] = {}
        pix: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        label = np.full((self.height, self.width), -1, np.int16)
        for i, name in enumerate(names):
            us, vs = found_pixels[name]
            area = len(us)
            if area < max(4.0, VISIBLE_FRACTION * self.expected_area[name]) or \
                    name in hidden:
                blobs[name], visible[name] = None, False
                continue
            visible[name] = True
            pix[name] = (us, vs)
            label[vs, us] = i
            contour = None
            if contours:
                mask = np.zeros((self.height, self.width), np.uint8)
                mask[vs, us] = 1
                found, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL,
                                            cv2.CHAIN_APPROX_SIMPLE)
                contour = max(found, key=cv2.contourArea) if found else None
            blobs[name] = Blob((float(us.mean()) + 0.5, float(vs.mean()) + 0.5),
                               (int(us.min()), int(vs.min()), int(us.max()) + 1,
                                int(vs.max()) + 1), area, contour)
        return blobs, visible, pix, label

    def _image_supports(self, pix: Mapping[str, tuple[np.ndarray, np.ndarray]],
                        label: np.ndarray) -> dict[str, tuple[str, ...]]:
        """Image-space stacking: per visible object, the objects whose pixels lie just below
        its bottom edge (what it is seen resting on)."""
        names = self.scene.object_names
        # Image-space stacking: A rests on B when B's pixels lie just below A's bottom edge.
        supports: dict[str, tuple[str, ...]] = {}
        for i, name in enumerate(names):
            if name not in pix:
                continue
            us, vs = pix[name]
            bottom = np.full(self.width, -1)
            np.maximum.at(bottom, us, vs)
            cols = np.flatnonzero(bottom >= 0)
            found = []
            for j, other in enumerate(names):
                if j == i or other not in pix:
                    continue
                hits = 0
                for dv in (1, 2, 3):
                    rows = np.minimum(bottom[cols] + dv, self.height - 1)
                    hits = max(hits, int(np.count_nonzero(label[rows, cols] == j)))
                if hits >= max(2, 0.15 * len(cols)):
                    found.append(other)
            supports[name] = tuple(sorted(found))
        return supports

    def _depth_pruned(self, supports: dict[str, tuple[str, ...]],
                      pix: Mapping[str, tuple[np.ndarray, np.ndarray]],
                      depth: np.ndarray) -> None:
        """Drop the image supports that depth shows are not under the object: where an
        object's lowest visible pixels (its bottom edge in the image, over the support)
        lie more than :data:`SNAP` below the support's top, it stands behind the support,
        seen past its top edge (a cup behind a block in a tray), not on it; and where its
        top is lower than the support's top plus its own smallest extent (less
        :data:`SNAP`), it cannot rest on it (a cup lying behind a block). Only the
        scenes with a shape beyond boxes are pruned (the blocks' pipeline is kept as it
        was measured)."""
        if all(o.shape == "box" for o in self.scene.objects):
            return
        tops = {}
        for name, px in pix.items():
            pts = self._depth_points(px, depth)
            tops[name] = float(np.percentile(pts[:, 2], 90)) if len(pts) >= 3 else None
        for name, sup in supports.items():
            us, vs = pix[name]
            edge = np.full(self.width, -1)
            np.maximum.at(edge, us, vs)
            cols = np.flatnonzero(edge >= 0)
            low = self._depth_points((cols, edge[cols]), depth)
            if len(low) < 3:
                continue
            bottom = float(np.median(low[:, 2]))
            least = float(self.sizes[name].min())
            supports[name] = tuple(
                s for s in sup if tops.get(s) is None or tops.get(name) is None
                or (bottom >= tops[s] - SNAP  # type: ignore[operator]
                    and tops[name] >= tops[s] + least - SNAP))  # type: ignore[operator]

    def _usable_sides(self, blobs: Mapping[str, Blob | None],
                      pix: Mapping[str, tuple[np.ndarray, np.ndarray]],
                      supports: Mapping[str, tuple[str, ...]], label: np.ndarray
                      ) -> dict[str, np.ndarray]:
        """Per visible object, which of its box sides (left, right, top, bottom in the image)
        may be fitted: not at the image border and not touching a nearer object's blob."""
        names = self.scene.object_names
        # Which box sides touch another object's blob (occluded: do not fit them).
        # Occlusion order: a block resting on another is in front of it; otherwise the
        # blob whose bottom edge is lower in the image is nearer the camera.
        n_obj = len(names)
        occluder = np.zeros((n_obj, n_obj + 1), bool)  # [i, j + 1]: j may hide i
        for i, a in enumerate(names):
            for j, b in enumerate(names):
                if i == j or a not in pix or b not in pix:
                    continue
                if a in supports.get(b, ()):
                    occluder[i, j + 1] = True
                elif b not in supports.get(a, ()):
                    occluder[i, j + 1] = blobs[b].box[3] >= blobs[a].box[3]  # type: ignore
        side_ok: dict[str, np.ndarray] = {}
        for i, name in enumerate(names):
            if name not in pix:
                continue
            u0, v0, u1, v1 = blobs[name].box  # type: ignore[union-attr]
            us, vs = pix[name]
            ok = np.ones(4, bool)
            occ = occluder[i]
            # boundary profiles: per column the top/bottom pixel, per row the left/right
            top = np.full(self.width, self.height)
            bot = np.full(self.width, -1)
            left = np.full(self.height, self.width)
            right = np.full(self.height, -1)
            np.minimum.at(top, us, vs)
            np.maximum.at(bot, us, vs)
            np.minimum.at(left, vs, us)
            np.maximum.at(right, vs, us)
            cols = np.flatnonzero(bot >= 0)
            rows = np.flatnonzero(right >= 0)
            edges = ((rows, left[rows], -1, True), (rows, right[rows], 1, True),
                     (cols, top[cols], -1, False), (cols, bot[cols], 1, False))
            at_border = (u0 <= 0, u1 >= self.width, v0 <= 0, v1 >= self.height)
            for k, (idx, edge, sign, horizontal) in enumerate(edges):
                if at_border[k]:
                    ok[k] = False
                    continue
                hit = np.zeros(len(idx), bool)
                for step in (1, 2):
                    e = edge + sign * step
                    if horizontal:
                        lab = label[idx, np.clip(e, 0, self.width - 1)]
                    else:
                        lab = label[np.clip(e, 0, self.height - 1), idx]
                    hit |= occ[lab + 1]
                if hit.mean() > 0.25:
                    ok[k] = False
            side_ok[name] = ok
        return side_ok

    def _drop_slivers(self, blobs: dict[str, Blob | None], visible: dict[str, bool],
                      pix: dict[str, tuple[np.ndarray, np.ndarray]],
                      supports: dict[str, tuple[str, ...]], label: np.ndarray,
                      side_ok: Mapping[str, np.ndarray]) -> bool:
        """Make unseen the objects of which only a sliver shows between nearer ones: a blob
        under :data:`SLIVER_FRACTION` of the expected area with no usable side along one
        image axis (both its left and right, or both its top and bottom, run along nearer
        blobs) leaves the box's place along that axis to the fit's start, and gives a
        wrong pose (the lower box of a stack behind another stack: seen a box to one side,
        off its cell). Returns whether any was dropped (``blobs``, ``visible``, ``pix``,
        ``supports`` and ``label`` are updated)."""
        drop = [n for n, ok in side_ok.items()
                if blobs[n] is not None and
                blobs[n].area < SLIVER_FRACTION * self.expected_area[n] and  # type: ignore
                not ((ok[0] or ok[1]) and (ok[2] or ok[3]))]
        for name in drop:
            us, vs = pix.pop(name)
            label[vs, us] = -1
            blobs[name], visible[name] = None, False
            supports.pop(name, None)
        for name in supports if drop else ():
            supports[name] = tuple(s for s in supports[name] if s not in drop)
        return bool(drop)

    def _locate(self, blobs: Mapping[str, Blob | None],
                pix: Mapping[str, tuple[np.ndarray, np.ndarray]],
                supports: dict[str, tuple[str, ...]], side_ok: Mapping[str, np.ndarray], *,
                depth: np.ndarray | None, moving: frozenset[str] | set[str],
                carried: Mapping[str, tuple[np.ndarray, np.ndarray]] | None
                ) -> tuple[dict[str, np.ndarray | None], dict[str, float], _DepthPoses]:
        """Step 3-4: fit each visible object's box, supports first (see :meth:`observe`).
        ``supports`` is updated when a block is found standing behind its image support.
        With depth, each box's pose is estimated from its top face too (step 5)."""
        names = self.scene.object_names
        positions: dict[str, np.ndarray | None] = {n: None for n in names}
        yaws: dict[str, float] = {}
        poses = _DepthPoses()
        order = self._bottom_up(names, supports, pix)
        for name in order:
            blob = blobs[name]
            assert blob is not None
            size = self.sizes[name]
            u0, v0, u1, v1 = blob.box
            obs = np.array([u0 + SAMPLE_U - 0.5, u1 + SAMPLE_U - 0.5,
                            v0 + SAMPLE_V - 0.5, v1 + SAMPLE_V - 0.5])
            use = side_ok[name]
            if use.sum() < 2:
                use = np.ones(4, bool)
            fit_yaw = self.elongated[name] and bool(use.all())
            table = self.scene.table_height
            sup = [s for s in supports.get(name, ()) if positions.get(s) is not None]
            if depth is not None:
                covered = any(name in supports.get(o, ()) for o in order if o != name)
                centre, yaw = self._locate_depth(name, blob, obs, use, fit_yaw, pix[name],
                                                 depth, positions, sup, covered, poses,
                                                 sides_hidden=not side_ok[name].all())
            else:
                candidates = [max(self._floor(s, positions) or  # a container: its floor
                                  float(positions[s][2]) + self.sizes[s][2] / 2  # type: ignore
                                  for s in sup)] if sup else [table]
                z_bottom = candidates[0]
                x0 = self._start(blob, z_bottom + size[2] / 2, size)
                centre, yaw, _ = self._fit(name, obs, use, x0=x0, free_z=False,
                                           fit_yaw=fit_yaw, area=None)
                if sup and name not in moving and use[3]:
                    behind = self._behind(name, blob, obs, use, x0, pix[name], sup,
                                          positions, yaws)
                    if behind is not None:
                        (centre, yaw), z_bottom = behind, table
                        supports[name] = ()
                if name in moving and use.all() and carried and name in carried:
                    p0, p1 = carried[name]
                    centre = self._fit_plane(name, obs, use, p0, p1, float(centre[2]), yaw)
                    if centre[2] - size[2] / 2 < z_bottom + LIFTED / 2:
                        centre[2] = z_bottom + size[2] / 2
                elif name in moving and use.all():
                    free, _, _ = self._fit(name, obs, use, x0=centre, free_z=True,
                                           fit_yaw=False, area=float(blob.area))
                    if free[2] - size[2] / 2 > z_bottom + LIFTED:
                        centre, _, _ = self._fit(name, obs, use, x0=free, free_z=True,
                                                 fit_yaw=False, area=float(blob.area),
                                                 bleed=BLEED_MOVING)
                        yaw = 0.0
            positions[name] = centre
            yaws[name] = yaw
            covered = any(name in supports.get(o, ()) for o in order if o != name)
            if depth is not None and name not in poses.up:
                yaws[name] = self._depth_yaw(name, pix[name], depth, covered, yaw, centre,
                                             poses)
                if self.scene.object(name).shape == "tray":  # by its outline, not its rim
                    got = outline_yaw(self._depth_points(pix[name], depth)[:, :2],
                                      self.sizes[name][:2])
                    yaws[name] = yaws[name] if got is None else got
                    poses.yaw_se[name] = TRAY_YAW_SE if got is not None else math.inf
        return positions, yaws, poses

    def _depth_yaw(self, name: str, px: tuple[np.ndarray, np.ndarray], depth: np.ndarray,
                   covered: bool, fitted: float, centre: np.ndarray, poses: _DepthPoses
                   ) -> float:
        """An upright box's yaw (radians) measured on its depth points, its standard error
        noted in ``poses`` (infinite when it could not be measured: the turn is then
        undecided): the box fitted to all its depth points
        (:func:`~petrictl.learn.depthpose.box_yaw`, the box at its located centre's
        height), started from the colour fit's yaw ``fitted``, from an eighth turn off it
        and from its top face's (a bar's: the major axis of the face, :func:`face_yaw`; a
        square block's: :meth:`_block_yaw`). ``fitted`` is kept when unmeasured."""
        if self.elongated[name]:
            top = poses.faces.get(name)
            face = None if top is None else face_yaw(top[:, :2], self.sizes[name][:2])
        else:
            face = self._block_yaw(name, px, depth, covered)
        starts = [fitted, fitted + math.pi / 4] + ([] if face is None else [face[0]])
        got = box_yaw(self._depth_points(px, depth), self.sizes[name], centre, starts)
        if got is None:
            poses.yaw_se[name] = math.inf
            return fitted
        poses.yaw_se[name] = got[1]
        return got[0]

    @staticmethod
    def _whole_face(xy: np.ndarray, foot: np.ndarray) -> bool:
        """Whether a top face's points fill the box's footprint (a minimum-area rectangle
        within :data:`TOP_FACE_TOLERANCE` of it): none of it is hidden."""
        import cv2

        (_cx, _cy), sides, _angle = cv2.minAreaRect((xy * 1000.0).astype(np.float32))
        want = np.sort(np.asarray(foot, float) * 1000.0)
        return bool(np.all(np.abs(np.sort(sides) - want) <= TOP_FACE_TOLERANCE * want))

    def _locate_depth(self, name: str, blob: Blob, obs: np.ndarray, use: np.ndarray,
                      fit_yaw: bool, px: tuple[np.ndarray, np.ndarray], depth: np.ndarray,
                      positions: Mapping[str, np.ndarray | None], sup: list[str],
                      covered: bool, poses: _DepthPoses, *, sides_hidden: bool = False
                      ) -> tuple[np.ndarray, float]:
        """One box located with depth: its bottom from the depth of its pixels, its pose
        from the plane of its top face (:func:`~petrictl.learn.depthpose.estimate_pose`),
        then the colour fit of the box as it lies; an upright box with ``sides_hidden``
        (some of its image sides touch a nearer object) is placed by its top face where
        that is seen whole (:meth:`_face_located`). Returns (centre, yaw); a pose other
        than upright, or undecided, is recorded in ``poses``."""
        size = self.sizes[name]
        z_bottom = self._depth_bottom(name, px, depth, positions, sup)
        pts = self._depth_points(px, depth)
        # a support's top: where it was located, but never lower than its smallest extent
        # above the table (a block whose own top is hidden is located less well)
        table = self.scene.table_height
        rests = [table] + [self._floor(s, positions) or  # a container: its floor
                           max(float(positions[s][2]) + poses.height(s, self),  # type: ignore
                               table + float(self.sizes[s].min())) for s in sup]
        rests += self._floors_under(pts, positions)
        if self.scene.object(name).shape == "cylinder":
            est = estimate_cylinder_pose(pts, float(size[0]) / 2, float(size[2]), rests)
        elif self.scene.object(name).container:  # its top is its rim, a thin ring
            est = estimate_pose(pts, size, rests, max_residual=RIM_RESIDUAL, container=True)
        else:
            est = estimate_pose(pts, size, rests)
        if covered and est.state != "lying":
            # its top face is (partly) under what rests on it: the plane of what is left
            # is no evidence of a lean; an undecided reading there keeps the upright one,
            # unless its own sides rise above where its top would be upright (a box
            # tipped under what rests on it): then nothing shows its pose
            risen = covered_rise(pts, float(size[2]), max(z_bottom, *rests))
            est = PoseEstimate("upright", plane=est.plane) if risen is None else \
                PoseEstimate(UNDECIDED, reason=risen)
        up = est.up_axis if est.state == "lying" and est.up_axis is not None else 2
        fsize = apparent_size(size, up)
        if est.state == "lying" and est.bottom is not None:
            z_bottom = est.bottom
        x0 = self._start(blob, z_bottom + fsize[2] / 2, fsize)
        elongated = max(fsize[:2]) >= 1.5 * min(fsize[:2])
        centre, yaw, _ = self._fit(name, obs, use, x0=x0, free_z=False,
                                   fit_yaw=fit_yaw or (up != 2 and elongated and bool(use.all())),
                                   area=None, size=None if up == 2 else fsize)
        if est.state == "lying" and est.plane is not None and \
                self.scene.object(name).shape == "box" and \
                np.all(np.abs(np.sort(est.plane.sides) - np.sort(fsize[:2])) <= WHOLE_FACE_SLACK):
            # a lying box's top face seen whole: the centre of its outline is the box's
            # (the colour fit may slide a centimetre or two along a long footprint)
            centre[:2] = _face_centre(est.plane, pts)[:2]
        if est.state == "lying" and self.scene.object(name).shape == "cylinder":
            ridge = _ridge(pts)  # a cup on its side: its axis under its top ridge
            if ridge is not None and est.bottom is not None:
                (x, y), yaw = ridge
                centre = np.array([x, y, est.bottom + float(size[0]) / 2])
        if sides_hidden and self._face_located(name, est, pts, covered):
            centre[:2] = _face_centre(est.plane, pts)[:2]  # type: ignore[arg-type]
        if est.state == "tilted" and est.plane is not None:
            # a leaning box: its centre lies half its height below its top face's centre,
            # along the face's normal; its yaw is the face's. The face's centre is that of
            # the rectangle around its points seen from above (the projection of a
            # rectangle is centrally symmetric), not their mean: the camera samples the
            # face's near part more densely than its far part.
            centre = _face_centre(est.plane, pts) - est.plane.normal * (size[2] / 2.0)
            got = face_yaw(pts[est.plane.inliers][:, :2], size[:2])
            yaw = yaw if got is None else got[0]
        poses.record(name, est, up, yaw, fsize[2])
        if est.plane is not None:
            poses.faces[name] = pts[est.plane.inliers]
            if not covered:
                poses.tilt[name] = (est.plane.tilt_deg, est.plane.tilt_se)
        return centre, yaw

    def _face_located(self, name: str, est: PoseEstimate, pts: np.ndarray, covered: bool
                      ) -> bool:
        """Whether an upright box is better located by its top face than by its outline:
        some of its image sides are hidden (a tray's wall, a box beside it), so the colour
        fit rests on one or two edges, and a pixel's flicker of one of them (the noise, a
        compressed video) moves the centre by a centimetre with every frame; its top face,
        seen whole in depth (nothing on it), has no hidden edge."""
        obj = self.scene.object(name)
        if covered or est.state != "upright" or est.plane is None or \
                obj.shape != "box" or obj.container:
            return False
        face = pts[est.plane.inliers][:, :2]
        return len(face) >= TOP_FACE_MIN_POINTS and \
            self._whole_face(face, self.sizes[name][:2])

    def _depth_points(self, px: tuple[np.ndarray, np.ndarray], depth: np.ndarray
                      ) -> np.ndarray:
        """A blob's pixels with a valid depth, back-projected into the world (N, 3)."""
        us, vs = px
        d = depth[vs, us].astype(float)
        good = np.isfinite(d) & (d > self.scene.camera.near) & (d < self.scene.camera.far)
        return self._backproject(us[good] + SAMPLE_U, vs[good] + SAMPLE_V, d[good])

    def _block_yaw(self, name: str, px: tuple[np.ndarray, np.ndarray], depth: np.ndarray,
                   covered: bool) -> tuple[float, float] | None:
        """A square block's turn (radians, modulo its quarter-turn symmetry) and its standard
        error (degrees, :func:`~petrictl.learn.depthpose.bootstrap_angle`), measured on its
        depth pixels back-projected into the world; None when it cannot be measured.

        The box sides of the blob cannot tell a cube's turn (its outline hardly changes);
        its faces can. A free block: the outline of its top face (the points near its
        highest one), fitted with a minimum-area rectangle whose sides must match the
        block's footprint. A block with something on it: the line of its side face towards
        the camera (a robust line fit; with a second face in view it under-measures the
        turn, never invents one). A pixel of the blob whose depth the sensor lost (most
        are along the block's outline, where its depth jumps to the table's) takes the
        nearest depth around it in the blob, so the face's outline is not eaten into.
        """
        us, vs = px
        d = self._filled(px, depth)
        good = np.isfinite(d) & (d > self.scene.camera.near) & (d < self.scene.camera.far)
        if good.sum() < TOP_FACE_MIN_POINTS:
            return None
        pts = self._backproject(us[good] + SAMPLE_U, vs[good] + SAMPLE_V, d[good])
        near_top = pts[:, 2] > float(np.percentile(pts[:, 2], 95)) - TOP_FACE_BAND
        face = pts[~near_top if covered else near_top][:, :2]
        if len(face) < TOP_FACE_MIN_POINTS:
            return None
        if covered:
            yaw, se = bootstrap_angle(face, line_angle, math.pi / 2, YAW_SYS_SIDE)
        else:
            yaw, se = bootstrap_angle(face, rect_angle, math.pi / 2, YAW_SYS_TOP)
            if not self._whole_face(face, self.sizes[name][:2]):
                return None
        return yaw, se

    def _filled(self, px: tuple[np.ndarray, np.ndarray], depth: np.ndarray) -> np.ndarray:
        """The depth of a blob's pixels, a lost one (0 or out of range) given the nearest
        valid depth among its blob neighbours (3x3), or 0 when it has none."""
        import cv2

        us, vs = px
        d = depth[vs, us].astype(np.float32)
        cam = self.scene.camera
        lost = ~(np.isfinite(d) & (d > cam.near) & (d < cam.far))
        if not lost.any():
            return d
        u0, v0 = int(us.min()), int(vs.min())
        patch = np.full((int(vs.max()) - v0 + 3, int(us.max()) - u0 + 3), np.inf, np.float32)
        patch[vs - v0 + 1, us - u0 + 1] = np.where(lost, np.inf, d)
        near = cv2.erode(patch, np.ones((3, 3), np.uint8), borderValue=np.inf)
        got = near[vs[lost] - v0 + 1, us[lost] - u0 + 1]
        d[lost] = np.where(np.isfinite(got), got, 0.0)
        return d

    def _collides(self, name: str, centre: np.ndarray,
                  positions: Mapping[str, np.ndarray | None]) -> bool:
        """Would a box of ``name`` at ``centre`` overlap another located box (by 5 mm)?"""
        half = self.sizes[name] / 2
        for other, pos in positions.items():
            if other == name or pos is None:
                continue
            gap = np.abs(np.asarray(pos) - centre) - (half + self.sizes[other] / 2)
            if np.all(gap < -0.005):
                return True
        return False

    def _behind(self, name: str, blob: Blob, obs: np.ndarray, use: np.ndarray,
                x0: np.ndarray, px: tuple[np.ndarray, np.ndarray], sup: list[str],
                positions: Mapping[str, np.ndarray | None], yaws: Mapping[str, float]
                ) -> tuple[np.ndarray, float] | None:
        """Resting on its image supports, or standing behind them on the table? The
        (centre, yaw) of standing behind, or None for resting on them.

        Behind is fitted without the bottom side (hidden behind the support) and is
        chosen only when it fits those sides at least as well as resting on the supports
        does, on at least three sides (two sides fit any position exactly: no evidence),
        when the box would not be inside another one there (a block on a block cannot
        also be behind it), and when the blob does not lie inside the supports'
        outlines (:meth:`_over_support`)."""
        behind_use = use.copy()
        behind_use[3] = False
        if behind_use.sum() < 3:
            return None
        size = self.sizes[name]
        x1 = self._start(blob, self.scene.table_height + size[2] / 2, size)
        c1, y1, rms1 = self._fit(name, obs, behind_use, x0=x1, free_z=False, fit_yaw=False,
                                 area=None)
        _, _, rms_on = self._fit(name, obs, behind_use, x0=x0, free_z=False, fit_yaw=False,
                                 area=None)
        if rms1 <= rms_on and not self._collides(name, c1, positions) and \
                not self._over_support(px, sup, positions, yaws):
            return c1, y1
        return None

    def _over_support(self, px: tuple[np.ndarray, np.ndarray], sup: list[str],
                      positions: Mapping[str, np.ndarray | None],
                      yaws: Mapping[str, float]) -> bool:
        """Is a blob seen inside the outlines of its supports' own boxes?

        A block standing behind others is hidden wherever the front blocks' boxes
        project, so its visible pixels lie outside their outlines; a block resting on
        them covers their top faces, inside. More than :data:`OVER_SUPPORT` of the blob's
        pixels inside the supports' outlines (together: a bridge covers a part of each;
        shrunk by a pixel for the edge bleed) rule "behind" out, however well it fits: a
        smaller block on a larger one is seen narrower than its box (its lower corners
        blend into the support's colour), which a block further away on the table
        matches.
        """
        import cv2

        us, vs = px
        if len(us) == 0:
            return False
        mask = np.zeros((self.height, self.width), np.uint8)
        for s in sup:
            centre = positions.get(s)
            if centre is None:
                continue
            uv = self._project(self._corners(np.asarray(centre, float), self.sizes[s],
                                             float(yaws.get(s, 0.0)))[None])[0]
            cv2.fillConvexPoly(mask, cv2.convexHull(np.round(uv).astype(np.int32)), 1)
        mask = cv2.erode(mask, np.ones((3, 3), np.uint8))
        return bool(mask[vs, us].mean() > OVER_SUPPORT)

    def _start(self, blob: Blob, z_centre: float, size: np.ndarray) -> np.ndarray:
        """A first guess of the centre: the blob centroid unprojected at the centre height."""
        try:
            p = self._unproject(blob.centroid[0], blob.centroid[1], z_centre)
        except ValueError:
            p = np.array([*self.scene.camera.target[:2], z_centre])
        return np.array([p[0], p[1], z_centre])

    def _depth_bottom(self, name: str, px: tuple[np.ndarray, np.ndarray], depth: np.ndarray,
                      positions: Mapping[str, np.ndarray | None], sup: list[str]) -> float:
        """The box's bottom height from the depth of its pixels, snapped onto a support."""
        us, vs = px
        d = depth[vs, us].astype(float)
        good = np.isfinite(d) & (d > self.scene.camera.near) & (d < self.scene.camera.far)
        size = self.sizes[name]
        table = self.scene.table_height
        if good.sum() < 3:
            return table
        pts = self._backproject(us[good] + SAMPLE_U, vs[good] + SAMPLE_V, d[good])
        top = float(np.percentile(pts[:, 2], 90))
        # nothing rests below the table: a box whose top is hidden (under the bar) shows
        # only its sides' lower part, whose highest point is no top
        bottom = max(top - size[2], table)
        candidates = [table] + [self._floor(s, positions) or  # a container: its floor
                                float(positions[s][2]) + self.sizes[s][2] / 2  # type: ignore
                                for s in sup]
        candidates += self._floors_under(pts, positions)
        near = min(candidates, key=lambda c: abs(c - bottom))
        return near if abs(near - bottom) <= SNAP else bottom

    def _floor(self, name: str, positions: Mapping[str, np.ndarray | None]) -> float | None:
        """The height of container ``name``'s floor top where it was located (None for an
        object that is not a container, or one not located): what rests in it rests there,
        never on its rim."""
        obj = self.scene.object(name)
        pos = positions.get(name)
        if not obj.container or pos is None:
            return None
        return float(pos[2]) - obj.size[2] / 2 + obj.floor_top

    def _floors_under(self, pts: np.ndarray, positions: Mapping[str, np.ndarray | None]
                      ) -> list[float]:
        """The floors of the located containers whose inner footprint the points' centre
        lies over (in the container's located frame, upright): an object inside a bowl
        whose walls hide its lower part is not seen "on" the bowl, but rests on its floor."""
        if not len(pts):
            return []
        xy = pts[:, :2].mean(axis=0)
        out = []
        for c in self.scene.objects:
            floor = self._floor(c.name, positions)
            if floor is None:
                continue
            d = xy - np.asarray(positions[c.name], float)[:2]  # type: ignore[index]
            if c.inside_footprint(d, -0.002) or (c.shape == "tray" and  # a tray's own yaw
                                                 math.hypot(*d) < min(c.inner) / 2):
                out.append(floor)
        return out

    def _backproject(self, u: np.ndarray, v: np.ndarray, dist: np.ndarray) -> np.ndarray:
        """Pixels with their distance along the view axis → world points (N, 3)."""
        cam = self.scene.camera
        view = self._view
        t = 1.0 / math.tan(math.radians(cam.fov) / 2.0)
        xn = (2.0 * u / self.width - 1.0) * cam.aspect / t
        yn = (1.0 - 2.0 * v / self.height) / t
        cam_pts = np.stack([xn * dist, yn * dist, -dist], axis=1)
        rot, trans = view[:3, :3], view[:3, 3]
        return (cam_pts - trans) @ rot

    @staticmethod
    def _bottom_up(names: tuple[str, ...], supports: Mapping[str, tuple[str, ...]],
                   pix: Mapping[str, Any]) -> list[str]:
        """Visible objects ordered so that every support comes before what rests on it
        (a cycle, which noise could make, is broken in scene order)."""
        order: list[str] = []
        pending = [n for n in names if n in pix]
        while pending:
            for n in pending:
                if all(s in order or s not in pix for s in supports.get(n, ())):
                    break
            else:
                n = pending[0]
            order.append(n)
            pending.remove(n)
        return order


def _face_centre(plane: TopPlane, pts: np.ndarray) -> np.ndarray:
    """The centre of a box's top face: the centre of the minimum-area rectangle around its
    points' (x, y), raised onto the fitted plane."""
    import cv2

    xy = pts[plane.inliers][:, :2]
    (cx, cy), _sides, _angle = cv2.minAreaRect((xy * 1000.0).astype(np.float32))
    x, y = cx / 1000.0, cy / 1000.0
    n, c = plane.normal, plane.centroid
    z = float(c[2]) - (n[0] * (x - c[0]) + n[1] * (y - c[1])) / n[2]
    return np.array([x, y, z])


class _DepthPoses:
    """What the depth pose estimates of one frame found: per object not upright, its up
    axis (and the top face's normal when it leans) and vertical extent; the undecided
    ones with the reason."""

    def __init__(self) -> None:
        self.up: dict[str, tuple[int, np.ndarray | None]] = {}
        self.heights: dict[str, float] = {}
        self.undecided: dict[str, str] = {}
        #: The top face's points (N, 3), and its tilt with the standard error (degrees).
        self.faces: dict[str, np.ndarray] = {}
        self.tilt: dict[str, tuple[float, float]] = {}
        #: The standard error (degrees) of each upright box's measured yaw.
        self.yaw_se: dict[str, float] = {}
        #: Each box's depth estimate (state, up axis) and its top face's (points, RMS).
        self.states: dict[str, tuple[str, int | None]] = {}
        self.fits: dict[str, tuple[int, float]] = {}

    def angles(self) -> dict[str, tuple[float, float, float]]:
        """Per upright box: (tilt, its standard error, the yaw's standard error), degrees;
        a tilt not measured (a box with something on it) is (0, 0): taken as flat."""
        return {n: (*self.tilt.get(n, (0.0, 0.0)), se) for n, se in self.yaw_se.items()}

    def record(self, name: str, est: PoseEstimate, up: int, yaw: float,
               height: float) -> None:
        """Note one box's estimate (``up``: the body axis it stands on, ``height``: its
        vertical extent)."""
        self.heights[name] = height
        self.states[name] = (est.state, up if est.state != UNDECIDED else None)
        if est.plane is not None:
            self.fits[name] = (est.plane.points, est.plane.residual)
        if est.state == UNDECIDED:
            self.undecided[name] = f"its pose is undecided: {est.reason}"
        elif est.state == "lying":
            self.up[name] = (up, None)
        elif est.state == "tilted" and est.plane is not None:
            self.up[name] = (2, est.plane.normal)

    def readings(self, yaws: Mapping[str, float]) -> dict[str, PoseReading]:
        """Every estimated box's angles with their standard errors (:class:`PoseReading`):
        the tilt where its top face was measured, the yaw where its turn was."""
        out = {}
        for n, (state, up) in self.states.items():
            tilt = self.tilt.get(n)
            points, rms = self.fits.get(n, (0, 0.0))
            out[n] = PoseReading(state, up, None if tilt is None else tilt[0],
                                 None if tilt is None else tilt[1], float(yaws.get(n, 0.0)),
                                 self.yaw_se.get(n, math.inf), points, rms)
        return out

    def height(self, name: str, per: Perceiver) -> float:
        """How far the top of ``name`` lies above its centre: half its vertical extent."""
        return self.heights.get(name, float(per.sizes[name][2])) / 2.0

    def quats(self, yaws: Mapping[str, float]) -> dict[str, tuple[float, float, float, float]]:
        """The orientation of every box not upright, from its up axis and fitted yaw."""
        return {n: quat_from_matrix(rotation_for(up, yaws.get(n, 0.0), normal))
                for n, (up, normal) in self.up.items()}


_PERCEIVERS: dict[int, Perceiver] = {}


def _perceiver(scene: Scene) -> Perceiver:
    key = id(scene)
    per = _PERCEIVERS.get(key)
    if per is None or per.scene is not scene:
        per = Perceiver(scene)
        _PERCEIVERS.clear()
        _PERCEIVERS[key] = per
    return per


def observe_frame(rgb: np.ndarray, scene: Scene, *, depth: np.ndarray | None = None,
                  contours: bool = False) -> FrameObservation:
    """Perceive one frame of ``scene``'s camera: each object's blob, visibility and position.

    ``depth`` (H×W metres along the view axis, as ``World.render`` gives it) is used when
    present; without it the table plane and the image-space stacking relations place the
    objects. See the module docstring for the method.
    """
    return _perceiver(scene).observe(rgb, depth=depth, contours=contours)


def observe_world(world: Any, scene: Scene, *, sense: str = "camera",
                  previous: Mapping[str, ObjectState | None] | None = None
                  ) -> dict[str, ObjectState | None]:
    """The symbolic state of every object in a live world.

    ``sense="camera"``: render the scene camera (RGB + depth), :func:`observe_frame`, then
    :func:`~petrictl.learn.abstraction.abstract_states`; ``sense="truth"``: the
    simulator's ground-truth poses, abstracted the same way.
    """
    if sense == "truth":
        poses = {n: (np.asarray(p), np.asarray(q)) for n, (p, q) in world.poses().items()}
        return abstract_states(poses, scene, previous=previous)
    if sense != "camera":
        raise ValueError(f"sense must be 'camera' or 'truth', not {sense!r}")
    rgb, depth, _seg = world.render()
    return observe_frame(rgb, scene, depth=depth).states(scene, previous)


@dataclass
class Perception:
    """What a recording shows: rest segments with states, the motions between them, and
    the per-frame tracks they came from.

    ``positions[name]`` is (frames, 3) with NaN where the object was not visible;
    ``visible[name]`` (frames,) bool; ``hidden[name]`` the inclusive frame ranges in which
    it was not visible (empty for a trace).
    """

    segments: list[Segment]
    motions: list[Motion]
    source: str
    fps: float
    frames: int
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    positions: dict[str, np.ndarray] = field(default_factory=dict)
    visible: dict[str, np.ndarray] = field(default_factory=dict)
    path: str | None = None

    @property
    def hidden(self) -> dict[str, list[tuple[int, int]]]:
        """Per object, the inclusive frame ranges in which it was not visible."""
        return {n: true_runs(~v) for n, v in self.visible.items()}

    def to_dict(self) -> dict[str, Any]:
        """The JSON form printed by ``petrictl perceive --json``."""
        return {"source": self.source, "fps": self.fps, "frames": self.frames,
                "segments": [s.to_dict() for s in self.segments],
                "motions": [m.to_dict() for m in self.motions],
                "hidden": {n: [list(r) for r in rs] for n, rs in self.hidden.items() if rs}}


class _LastFrame:
    """:meth:`Perceiver.observe` that gives its last observation again for a frame equal to
    the last one (the same pixels, depth and arguments: the same observation, since a
    frame's observation depends on nothing else). A video at rest repeats frames: a still
    scene is filmed as the same picture, and the codec decodes it as such."""

    def __init__(self, per: Perceiver):
        self.per = per
        self.last: tuple[Any, ...] | None = None

    def observe(self, rgb: np.ndarray, *, depth: np.ndarray | None = None,
                moving: set[str] | frozenset[str] = frozenset(),
                carried: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None
                ) -> FrameObservation:
        if self.last is not None and self._same(self.last, rgb, depth, moving, carried):
            return self.last[-1]
        obs = self.per.observe(rgb, depth=depth, moving=moving, carried=carried)
        # copies: a caller may hand in the same buffer refilled with the next frame
        self.last = (rgb.copy(), None if depth is None else depth.copy(), set(moving),
                     {n: tuple(np.array(e, copy=True) for e in ends)
                      for n, ends in (carried or {}).items()}, obs)
        return obs

    @staticmethod
    def _same(last: tuple[Any, ...], rgb: np.ndarray, depth: np.ndarray | None,
              moving: set[str] | frozenset[str],
              carried: Mapping[str, tuple[np.ndarray, np.ndarray]] | None) -> bool:
        rgb0, depth0, moving0, carried0, _obs = last
        carried = carried or {}
        if set(moving) != moving0 or set(carried) != set(carried0):
            return False
        if (depth is None) != (depth0 is None) or \
                (depth is not None and not np.array_equal(depth, depth0)):
            return False
        for name, ends in carried.items():
            if not all(np.array_equal(a, b) for a, b in zip(ends, carried0[name], strict=True)):
                return False
        return rgb.shape == rgb0.shape and np.array_equal(rgb, rgb0)


def perceive_frames(frames: Any, scene: Scene, *, fps: float | None = None,
                    depths: Any = None, reopen: Callable[[], Iterable[np.ndarray]] | None = None
                    ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray],
                               dict[str, np.ndarray]]:
    """Run :func:`observe_frame` on a sequence of RGB frames.

    Returns ``(positions, quats, visible)``: per object (N, 3) centres (NaN when not
    visible), (N, 4) quaternions (the fitted yaw; with depth, the orientation of a box
    lying or leaning; NaN where the frame's depth leaves it undecided, as
    :meth:`FrameObservation.decide` says: a box half hidden behind a stack, its turn
    measured on what shows of its top, within its error of the threshold), (N,)
    visibility. The second pass
    (RGB only) needs the frames again: ``reopen()`` gives them anew (a video is decoded
    twice, so memory stays one frame whatever the length); without it the RGB frames are
    kept in memory between the passes.
    """
    per = _perceiver(scene)
    names = scene.object_names
    pos: dict[str, list] = {n: [] for n in names}
    quat: dict[str, list] = {n: [] for n in names}
    vis: dict[str, list] = {n: [] for n in names}
    depth_iter = iter(depths) if depths is not None else None
    kept: list[np.ndarray] = []

    def store(k: int | None, obs: FrameObservation) -> None:
        # an orientation the frame leaves undecided is NaN: a rest takes its pose from
        # the frames that decide it (:func:`~petrictl.learn.segmentation.segment_track`)
        undecided = obs.decide(scene)[1] if obs.angles or obs.undecided else {}
        for n in names:
            p = obs.positions[n]
            p = p if p is not None else np.full(3, np.nan)
            # with depth: a box lying or leaning keeps its orientation
            q = np.full(4, np.nan) if n in undecided and p is not None else obs.quat(n)
            if k is None:
                pos[n].append(p)
                quat[n].append(q)
                vis[n].append(bool(obs.visible[n]))
            else:
                pos[n][k], quat[n][k] = p, q

    rgb_only = True
    seen = _LastFrame(per)
    for rgb in frames:
        depth = next(depth_iter) if depth_iter is not None else None
        store(None, seen.observe(rgb, depth=depth))
        if depth is None and reopen is None:
            kept.append(rgb)
        rgb_only = rgb_only and depth is None
    count = len(pos[names[0]])
    if count and rgb_only:
        # Second pass (RGB only): frames in which an object moves may show it lifted.
        fps = fps or float(scene.camera.fps)
        tracks = {n: np.asarray(pos[n], float).reshape(-1, 3) for n in names}
        moving = {n: ~still_flags(tracks[n], fps) for n in names}
        ends: dict[str, dict[int, tuple[np.ndarray, np.ndarray]]] = {n: {} for n in names}
        for n in names:
            for a, b in true_runs(moving[n]):
                before = tracks[n][:a][np.all(np.isfinite(tracks[n][:a]), axis=1)]
                after = tracks[n][b + 1:][np.all(np.isfinite(tracks[n][b + 1:]), axis=1)]
                if len(before) and len(after):
                    for k in range(a, b + 1):
                        ends[n][k] = (before[-1], after[0])
        again = reopen() if reopen is not None else kept
        try:
            # at most the first pass's frames, even if the file changed in between
            for k, rgb in zip(range(count), again, strict=False):
                now = {n for n in names if moving[n][k]}
                if now:
                    carried = {n: ends[n][k] for n in now if k in ends[n]}
                    store(k, seen.observe(rgb, moving=now, carried=carried))
        finally:
            close = getattr(again, "close", None)
            if close is not None:
                close()  # a reopened video is released at once
    return ({n: np.asarray(v, float).reshape(-1, 3) for n, v in pos.items()},
            {n: np.asarray(v, float).reshape(-1, 4) for n, v in quat.items()},
            {n: np.asarray(v, bool) for n, v in vis.items()})


def _trace_tracks(trace: Trace, scene: Scene, fps: float | None
                  ) -> tuple[float, np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray],
                             dict[str, np.ndarray]]:
    """A pose trace's tracks (a ``trace.jsonl`` or a ROS 2 bag's poses): ``(fps, times,
    positions, quats, visible)`` of the scene's objects."""
    check_trace(trace, scene.object_names, complete=True)
    fps = fps or trace.fps or float(scene.camera.fps)
    positions = {n: trace.positions[n] for n in scene.object_names}
    quats = {n: trace.quats[n] for n in positions}
    visible = {n: np.all(np.isfinite(positions[n]), axis=1) for n in positions}
    return fps, trace.times, positions, quats, visible


def _video_tracks(video: str, scene: Scene, fps: float | None, depth: str | None = None
                  ) -> tuple[float, np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray],
                             dict[str, np.ndarray]]:
    """A video's tracks, seen by :func:`perceive_frames` (the same form as a trace's), with
    the recording's depth frames when it has them (``depth.npz``: an RGB-D recording is
    perceived as the robot's live look is)."""
    vfps, count, frames = iter_video(video)
    fps = fps or (vfps if vfps > 0 else float(scene.camera.fps))
    depths = None
    if depth is not None:
        depths = read_depth(depth)
        if count > 0 and len(depths) != count:
            raise InputError(f"{len(depths)} depth frames for a video of {count}",
                             source=depth)
    # a short video (a lesson) is kept in memory for the second pass, not decoded again
    reopen = None if 0 < count <= KEEP_FRAMES else (lambda: iter_video(video)[2])
    positions, quats, visible = perceive_frames(frames, scene, fps=fps, reopen=reopen,
                                                depths=depths)
    n = len(next(iter(positions.values())))
    return fps, np.arange(n) / fps, positions, quats, visible


def perceive_recording(path: str | os.PathLike[str], scene: Scene, *, source: str = "video",
                       min_rest: float = 0.4, topics: Mapping[str, str] | None = None
                       ) -> Perception:
    """Perceive a whole recording: rest segments, their symbolic states, and motions.

    ``path`` is a recording directory (``petrictl record``), a video file, a trace
    ``.jsonl`` or a ROS 2 bag; ``source`` chooses what is read from a directory:
    ``"video"`` (what a robot sees) or ``"trace"`` (the recorder's ground-truth poses). A
    bag is read as a trace of poses whatever ``source`` says (its topics: ``topics`` or the
    convention of :mod:`petrictl.scenario.rosbag`). The files are opened and checked by
    :mod:`petrictl.scenario.recording`; bad or missing files raise
    :class:`~petrictl.errors.InputError` (exit 2).
    """
    if source not in ("video", "trace", "bag"):
        raise InputError(f"source must be 'video' or 'trace', not {source!r}")
    rec = open_recording(path)
    if rec.bag is not None:
        source = "bag"
    elif rec.video is None and rec.trace is not None and source == "video" and \
            rec.path == rec.trace:
        source = "trace"  # a bare trace file: there is nothing else to read
    if rec.meta is not None:
        # a recording of another scene (objects, regions; the camera for video) would be
        # perceived wrongly without a word: refuse it, as learning does
        check_same_scene([RecordingRef(str(path), Path(rec.path), source, rec.meta)], scene)
    fps, times, positions, quats, visible = _tracks(rec, source, scene, topics)
    segments, motions = segment_track(positions, times, scene, fps=fps, quats=quats,
                                      min_rest=min_rest)
    return Perception(segments, motions, source, float(fps), len(times),
                      np.asarray(times, float), positions, visible, rec.path)


def _tracks(rec: Recording, source: str, scene: Scene, topics: Mapping[str, str] | None
            ) -> tuple[float, np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray],
                       dict[str, np.ndarray]]:
    """The per-frame tracks of what ``source`` reads in ``rec`` (see :func:`_trace_tracks`)."""
    if source == "bag":
        assert rec.bag is not None
        return _trace_tracks(read_bag(rec.bag, scene.object_names, topics=topics), scene,
                             None)
    if source == "trace":
        if rec.trace is None:
            raise InputError("this recording has no trace.jsonl (use --from video)",
                             source=rec.path)
        return _trace_tracks(read_trace(rec.trace), scene, rec.fps)
    if rec.video is None:
        raise InputError("this recording has no video.mp4 (use --from trace)",
                         source=rec.path)
    return _video_tracks(rec.video, scene, rec.fps, rec.depth)
