"""A box's pose from depth: the plane of its visible top face, with the estimate's uncertainty.

The colour pipeline (:mod:`petrictl.learn.perception`) locates a box as if it stood upright
and only turned about the vertical. That cannot tell a bar that toppled onto its side from
one that was placed (its top is a centimetre higher, nothing else differs in the outline),
nor a bar that leans. The depth camera can: the box's pixels, back-projected into the
world, show its top face, and a plane fitted to it gives the box's up axis and the height
of its top above what it rests on.

:func:`estimate_pose` takes a box's back-projected points and the heights it could rest on
and returns a :class:`PoseEstimate`: one of :data:`POSES` or ``undecided``. The rules:

1. **Top face.** A box's planes are split off its points one by one (sequential RANSAC:
   the plane through random triples that holds the most points within
   :data:`INLIER_FLOOR`), each grown by a robust fit ``z = a x + b y + c`` (the points
   within ``max(3 sigma, INLIER_FLOOR)`` of the plane, sigma the residual's robust spread,
   taken again a few rounds); of the faces found (wide enough, nothing of the box above
   them) the top is the least tilted, refitted without the points on the other planes
   (the strip of the next face along its edge). A leaning box's top is thus not mixed with
   the side it meets along its highest edge, which the camera often sees larger. A top
   too foreshortened to make a plane of its own (a box leaning away from the camera) is
   fitted square to that side: its normal perpendicular to the side's, one angle left.
   With no face found so (and for a container, whose rim stands over its parallel floor),
   the face is grown from the points within :data:`TOP_BAND` of the highest ones. Fewer
   than :data:`MIN_POINTS` points, or a residual RMS over :data:`MAX_RESIDUAL`:
   ``undecided`` (no face to trust).
2. **Tilt** = the angle of the plane's normal from vertical, with its standard error from
   the fit's covariance (delta method), never below :data:`TILT_SE_FLOOR` (what the
   sensor's quantisation and the face's edges leave even on a clean fit). ``tilted`` when
   ``tilt - Z * se > TILT_DEG`` and ``tilt + Z * se`` is below the steepest tilted face
   (:func:`steepest_tilt`: ``90 - TILT_DEG`` for a cube, whose faces are alike; 45 when
   only faces of the base's size fit the face seen; else :data:`MAX_TILT`, since a
   steeper face may be a side and which axis is up is then undecided); undecided when
   ``|tilt - TILT_DEG| <= Z * se``.
3. **Up axis** (a box that does not lean): the top's height above each surface it may rest
   on (the table, the tops of the objects seen under it) is compared with each of the box's
   three extents; the best pair names the up axis. Another up axis of a different extent
   (a different state) within :data:`HEIGHT_MARGIN` of the best: undecided; a face whose
   footprint is smaller than the top face seen is no candidate. The base axis (the
   scene's third extent) is ``upright``; another one is ``lying`` (the bar on its side or
   end), but only within :data:`LYING_TOLERANCE` (else undecided). No pair within
   :data:`REST_TOLERANCE`: the box does not rest on anything the camera knows of
   (carried, or resting on something hidden): the estimate says so and the caller keeps
   its upright reading with the bottom where the depth puts it.

``turned`` (the yaw about the vertical) is decided by the caller, which measures the yaw,
with the same rule: a yaw deviation within ``Z`` standard errors of the turn threshold is
undecided (:func:`decide_angle`).

The thresholds are the abstraction's (:data:`~petrictl.learn.abstraction.TILT_DEG`,
:data:`~petrictl.learn.abstraction.YAW_DEG`): the camera decides the state the ground truth
would get, or says it cannot.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from petrictl.learn.abstraction import TILT_DEG, pose_limits, yaw_deviation
from petrictl.net import ObjectState

__all__ = [
    "HEIGHT_MARGIN",
    "MAX_RESIDUAL",
    "MAX_TILT",
    "MIN_POINTS",
    "POSES",
    "RIM_RESIDUAL",
    "TILT_SE_FLOOR",
    "TILT_SYS_SHARE",
    "UNDECIDED",
    "PoseEstimate",
    "PoseReading",
    "TopPlane",
    "Z",
    "angle_undecided",
    "apparent_size",
    "bootstrap_angle",
    "box_yaw",
    "decide_angle",
    "estimate_cylinder_pose",
    "estimate_pose",
    "face_yaw",
    "fit_top_plane",
    "line_angle",
    "outline_yaw",
    "quat_from_matrix",
    "rect_angle",
    "rotation_for",
    "steepest_tilt",
]

#: The pose states a box can be decided in (``turned`` is decided by the caller).
POSES = ("upright", "turned", "lying", "tilted")
#: The estimate's word for a pose it cannot decide within its uncertainty.
UNDECIDED = "undecided"
#: Standard errors between a measured angle and a threshold for the side to be decided.
Z = 3.0
#: Standard errors between a measured yaw and the turn threshold for the side to be decided
#: (see the module docstring: the yaw's errors are measured to be Gaussian-like, with an
#: RMS of its standard error).
YAW_Z = Z
#: Points (m) within this height of the highest ones start the top-face fit.
TOP_BAND = 0.006
#: Smallest inlier distance (m) to the plane when the face is grown (the sensor's steps).
INLIER_FLOOR = 0.003
#: Fewest top-face points for a plane (a box's top face has a few hundred at the scene's
#: camera; a few dozen means most of it is hidden).
MIN_POINTS = 25
#: Largest RMS residual (m) of a trusted top-face fit (the realistic sensor gives about
#: 1.5 mm at a metre; more means the "face" mixes faces or objects).
MAX_RESIDUAL = 0.004
#: Largest RMS residual (m) of a container's top, its rim: a ring one wall thick, whose
#: pixels nearly all mix the rim with the walls inside and out (the realistic sensor gives
#: 4-5 mm on the kitchen's bowl; its tilt's standard error grows with it).
RIM_RESIDUAL = 0.008
#: Smallest standard error (degrees) of a tilt: the fit's own error on a clean face is a
#: tenth of a degree, but the face's edges (pixels that mix the face and a side) and the
#: depth steps bias it by about as much again; the floor keeps ``Z`` floors honest.
TILT_SE_FLOOR = 0.7
#: Steepest top face (degrees) of a ``tilted`` reading: a face steeper than this (within
#: its uncertainty) may be a side face of a box leaning the other way (at 45 degrees the
#: two cannot be told), so which axis is up is undecided.
MAX_TILT = 40.0
#: The share of a face's tilt added (in quadrature) to its standard error: a leaning face
#: meets its upper side along its highest edge, and the pixels mixing the two bias the
#: plane by more the steeper it leans (measured: ``python benchmarks/perception.py
#: --poses``, the tilted rows).
TILT_SYS_SHARE = 0.08
#: Another up axis whose height misfit is within this (m) of the best one's: undecided.
HEIGHT_MARGIN = 0.004
#: Largest height misfit (m) of the best (extent, support) pair for the box to count as
#: resting on a surface the camera knows (the colour pipeline's snap distance).
REST_TOLERANCE = 0.015
#: Largest height misfit (m) of a ``lying`` reading: a box seen on another face must show
#: it by its height (the top's height is measured to about a millimetre; the rest, within
#: ``REST_TOLERANCE``, is the upright reading's snap onto its support).
LYING_TOLERANCE = 0.006
#: Extents within this share of each other are the same face size: the same state.
SAME_EXTENT = 0.1
#: A top face may exceed a candidate face's footprint by this share plus FACE_PIXELS (m):
#: the edge pixels that mix a face with its sides.
FACE_SLACK = 0.15
FACE_PIXELS = 0.006
_ROUNDS = 4


@dataclass(frozen=True)
class TopPlane:
    """The plane ``z = a x + b y + c`` fitted to a box's top face: its unit normal (z > 0),
    the face's points' centroid, RMS residual (m), number of points, and the tilt (degrees
    from vertical) with its standard error."""

    normal: np.ndarray
    centroid: np.ndarray
    residual: float
    points: int
    tilt_deg: float
    tilt_se: float
    inliers: np.ndarray
    #: The sides (m, ascending) of the smallest rectangle around the face's points.
    sides: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class PoseEstimate:
    """What depth says of a box's pose.

    ``state`` is ``upright``, ``lying``, ``tilted`` or ``undecided`` (``turned`` is the
    caller's, on top of ``upright``); ``up_axis`` the body axis found vertical (2 for
    upright; None when undecided or tilted); ``bottom`` the height (m) it rests at (None:
    resting on nothing known); ``plane`` the fit (None: no top face); ``reason`` why it is
    undecided, in words.
    """

    state: str
    up_axis: int | None = None
    bottom: float | None = None
    plane: TopPlane | None = None
    reason: str = ""


@dataclass(frozen=True)
class PoseReading:
    """One box's measured pose angles with their one-sigma uncertainty: what a belief over
    its pose states is built from (the decision rules of this module use the same numbers).

    ``state`` is the depth estimate's (``upright``, ``lying``, ``tilted``, ``undecided``;
    the turn is decided from ``yaw``); ``up_axis`` the body axis found vertical (2: its
    base; None: undecided); ``tilt_deg`` the top face's angle from horizontal and
    ``tilt_sigma`` its standard error (degrees; both None when the face was not measured:
    a box with something on it, whose top face is covered); ``yaw`` the measured yaw
    (radians, modulo the footprint's symmetry) and ``yaw_sigma`` its standard error
    (degrees; infinite when the turn could not be measured); ``points`` and ``residual``
    (m, RMS) the top face's fit.
    """

    state: str
    up_axis: int | None
    tilt_deg: float | None
    tilt_sigma: float | None
    yaw: float
    yaw_sigma: float
    points: int = 0
    residual: float = 0.0


def _plane(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Least squares ``z = a x + b y + c`` on centred points: ((a, b, c), covariance of
    (a, b), residual RMS)."""
    c = pts.mean(axis=0)
    x, y, z = (pts - c).T
    design = np.stack([x, y, np.ones_like(x)], axis=1)
    coef, *_ = np.linalg.lstsq(design, z, rcond=None)
    r = z - design @ coef
    dof = max(1, len(z) - 3)
    s2 = float(r @ r) / dof
    try:
        cov = s2 * np.linalg.inv(design.T @ design)[:2, :2]
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.inf)
    return np.array([coef[0], coef[1], c[2] - coef[0] * c[0] - coef[1] * c[1]]), cov, \
        math.sqrt(float(r @ r) / len(z))


def fit_top_plane(pts: np.ndarray, *, convex: bool = True, box: bool = False
                  ) -> TopPlane | None:
    """The box's top face as a plane (rule 1 of the module docstring), None when fewer than
    :data:`MIN_POINTS` points make it.

    A convex body's top face is the least tilted of its faces seen (:func:`_top_face`: the
    faces are split by sequential RANSAC, so a leaning box's top is not mixed with the side
    it meets along its highest edge, which the camera often sees larger). When no face is
    found so, or for a body that is not convex (a container, whose top is its rim above a
    parallel floor), the face is grown from the highest strip; one that is not flat is
    grown again from the largest plane no steeper than 45 degrees that random triples of
    the points find (:func:`_largest_plane`), and kept when flatter. A ``box`` may have
    its top fitted square to the side seen below it (:func:`_beside`)."""
    if len(pts) < MIN_POINTS:
        return None
    got = _top_face(pts, box) if convex else None
    if got is None:
        got = _top_strip_face(pts)
    if got is None:
        return None
    coef, cov, rms, sel = got
    a, b = float(coef[0]), float(coef[1])
    normal = np.array([-a, -b, 1.0]) / math.sqrt(a * a + b * b + 1.0)
    slope = math.hypot(a, b)
    tilt = math.degrees(math.atan(slope))
    # delta method: d tilt / d (a, b) = (a, b) / (slope (1 + slope^2)), in radians
    if slope > 1e-9:
        g = np.array([a, b]) / (slope * (1.0 + slope * slope))
        var = float(g @ cov @ g)
    else:
        var = float(np.trace(cov)) / 2.0
    se = max(TILT_SE_FLOOR, math.hypot(math.degrees(math.sqrt(max(var, 0.0))),
                                       TILT_SYS_SHARE * tilt))
    return TopPlane(normal, pts[sel].mean(axis=0), rms, int(sel.sum()), tilt, se, sel,
                    _sides(pts[sel][:, :2]))


def _top_strip_face(pts: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray] | None:
    """The face grown from the points within :data:`TOP_BAND` of the highest ones, or from
    the largest plane no steeper than 45 degrees when that is flatter (see
    :func:`fit_top_plane`)."""
    z = pts[:, 2]
    got = _grow(pts, z > float(np.percentile(z, 95)) - TOP_BAND)
    if got is None or got[2] > MAX_RESIDUAL:
        seed = _largest_plane(pts)
        again = None if seed is None else _grow(pts, seed)
        if again is not None and (got is None or again[2] < got[2]):
            got = again
    return got


#: Planes split off a body's points in search of its top face: a box shows at most three
#: faces, and the noise may leave one in two parts.
MAX_FACES = 4
#: Steepest plane (degrees) that may be a box's top face: the least tilted of three
#: orthogonal axes is at most ``acos(1 / sqrt(3))`` = 54.7 degrees from the vertical; a
#: steeper plane is split off and not grown (``z = a x + b y + c`` is no fit to it).
TOP_STEEPEST = 60.0
#: Narrowest face (m, the short side of the rectangle round its points, over the cosine
#: of its tilt) taken for a face: a narrower strip of points on one plane runs along an
#: edge, where two faces meet.
FACE_MIN_WIDTH = 0.01
#: Largest share of a body's points that may lie above a face's plane (by more than the
#: inlier band) for it to be a face of a convex body: nothing of the body rises above the
#: plane of one of its faces (a plane fitted across an edge's two faces does not pass:
#: the edge rises above it; nor does the table's under the body).
ABOVE_SHARE = 0.03


#: Fewest points of a top face fitted square to a side face seen (:func:`_beside`): the
#: side fixes all of the top's normal but one angle.
BESIDE_MIN_POINTS = 10


def _top_face(pts: np.ndarray, box: bool = False
              ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray] | None:
    """A convex body's top face: its planes split off one by one (the largest plane through
    random triples of the points not yet taken, :func:`_largest_plane`); each no steeper
    than :data:`TOP_STEEPEST` is grown (:func:`_grow`) and kept as a face when it is at
    least :data:`FACE_MIN_WIDTH` wide and no point of the body rises above it
    (:func:`_supporting`). The least tilted face is returned: the body axis nearest the
    vertical, the abstraction's up axis. A ``box`` whose top shows too few points for a
    face of its own (a box leaning away from the camera shows its top foreshortened and
    the side below it large) has its top fitted square to the first steep side found
    (:func:`_beside`). None when no face is found."""
    free = np.ones(len(pts), bool)
    faces = []
    planes = []  # every plane split off: its points
    for _ in range(MAX_FACES):
        seed = _largest_plane(pts, free, steepest=90.0)
        if seed is None:
            break
        got = _grow(pts, seed) if _seed_tilt(pts[seed]) <= TOP_STEEPEST else None
        free &= ~seed if got is None else ~(got[3] | seed)
        planes.append(seed if got is None else got[3])
        if got is not None and _supporting(pts, got) and \
                min(_sides(pts[got[3]][:, :2])) >= FACE_MIN_WIDTH * _cos_tilt(got[0]):
            faces.append(got)
    if faces:
        top = min(faces, key=lambda f: math.hypot(float(f[0][0]), float(f[0][1])))
        return _clear_of(pts, top, [m for m in planes if m is not top[3]])
    steep = [m for m in planes if _seed_tilt(pts[m]) > TOP_STEEPEST]
    if box and steep:
        got = _beside(pts, steep[0])
        if got is not None and _supporting(pts, got):
            return got
    return None


def _clear_of(pts: np.ndarray, face: tuple[np.ndarray, np.ndarray, float, np.ndarray],
              others: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """The face's plane refitted without its points within :data:`INLIER_FLOOR` of another
    plane split off (the points ``others`` select, each plane by total least squares):
    along an edge the face grew a strip of the next face, whose pixels pull its plane
    towards it. Its points (its outline, centre and yaw) stay all it grew; the face as it
    was when too few points are left."""
    sel = face[3].copy()
    for other in others:
        if int(other.sum()) < 3:
            continue
        n = _tls_normal(pts[other])
        sel &= np.abs((pts - pts[other].mean(axis=0)) @ n) > INLIER_FLOOR
    if int(sel.sum()) < MIN_POINTS or np.array_equal(sel, face[3]):
        return face
    coef, cov, rms = _plane(pts[sel])
    return coef, cov, rms, face[3]  # the face's outline is still all of its points


def _beside(pts: np.ndarray, side: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray] | None:
    """A box's top face square to its side face (the points ``side`` selects): the plane
    whose normal is perpendicular to the side's that the points not on the side fit best
    (total least squares in the plane of the side's normal's complement: one angle and an
    offset), the points within ``max(3 sigma, INLIER_FLOOR)`` of it taken again a few
    rounds. Returns what :func:`_grow` does (the covariance of (a, b) from the angle's
    variance alone: the side's normal, from many more points, is taken as known), None
    with fewer than :data:`BESIDE_MIN_POINTS` points or a plane steeper than
    :data:`TOP_STEEPEST`."""
    n_s = _tls_normal(pts[side])
    u = np.cross(n_s, [0.0, 0.0, 1.0])
    if np.linalg.norm(u) < 1e-6:
        return None
    u /= np.linalg.norm(u)
    v = np.cross(n_s, u)  # u, v span the normals square to the side's
    sel = _line_seed(pts, ~side, u, v)
    if sel is None:
        return None
    coef = None
    for _ in range(_ROUNDS):
        if int(sel.sum()) < BESIDE_MIN_POINTS:
            return None
        q = np.stack([pts[sel] @ u, pts[sel] @ v], axis=1)
        c = q.mean(axis=0)
        _w, e = np.linalg.eigh(np.cov((q - c).T))
        m, along = e[:, 0], e[:, 1]  # the 2D normal (least spread) and the face's direction
        n = m[0] * u + m[1] * v
        n = -n if n[2] < 0 else n
        d = float(np.mean(pts[sel] @ n))
        resid = pts @ n - d
        mad = float(np.median(np.abs(resid[sel] - np.median(resid[sel]))))
        new = ~side & (np.abs(resid) <= max(3.0 * 1.4826 * mad, INLIER_FLOOR))
        t = (q - c) @ along
        rms = math.sqrt(float(np.mean(resid[sel] ** 2)))
        var_phi = rms * rms / max(float(t @ t), 1e-12)
        coef = (n, d, var_phi, rms)
        if np.array_equal(new, sel):
            break
        sel = new
    if coef is None or int(sel.sum()) < BESIDE_MIN_POINTS:
        return None
    n, d, var_phi, rms = coef
    if math.degrees(math.acos(min(1.0, float(n[2])))) > TOP_STEEPEST:
        return None
    # z = a x + b y + c with (a, b) = -(nx, ny) / nz; d(a, b)/d phi, the normal turning
    # about the side's normal: dn = n_s x n
    dn = np.cross(n_s, n)
    jac = -(dn[:2] * n[2] - n[:2] * dn[2]) / (n[2] * n[2])
    cov = var_phi * np.outer(jac, jac)
    return np.array([-n[0] / n[2], -n[1] / n[2], d / n[2]]), cov, rms, sel


def _line_seed(pts: np.ndarray, among: np.ndarray, u: np.ndarray, v: np.ndarray
               ) -> np.ndarray | None:
    """The points (of those ``among`` selects) within :data:`INLIER_FLOOR` of the plane
    spanned by ``u x v`` and a normal ``cos phi u + sin phi v`` no steeper than
    :data:`TOP_STEEPEST` that holds the most: a line through each pair of them in the
    ``(u, v)`` projection (RANSAC; another face square to the side, such as the second
    side seen, is another line there). None when no line holds BESIDE_MIN_POINTS."""
    idx = np.flatnonzero(among)
    if len(idx) < BESIDE_MIN_POINTS:
        return None
    q = np.stack([pts[idx] @ u, pts[idx] @ v], axis=1)
    rng = np.random.default_rng(0)
    pairs = rng.integers(0, len(q), (RANSAC_TRIES, 2))
    d = q[pairs[:, 1]] - q[pairs[:, 0]]
    m = np.stack([-d[:, 1], d[:, 0]], axis=1)
    norm = np.linalg.norm(m, axis=1)
    ok = norm > 1e-9
    m, base = m[ok] / norm[ok, None], q[pairs[ok, 0]]
    nz = np.abs(m[:, 0] * u[2] + m[:, 1] * v[2])
    ok = nz >= math.cos(math.radians(TOP_STEEPEST))
    if not ok.any():
        return None
    m, base, nz = m[ok], base[ok], nz[ok]
    dist = np.abs(np.einsum("kj,knj->kn", m, q[None, :, :] - base[:, None, :]))
    counts = (dist <= INLIER_FLOOR).sum(axis=1)
    best = int(np.lexsort((-nz, -counts))[0])
    if counts[best] < BESIDE_MIN_POINTS:
        return None
    mask = np.zeros(len(pts), bool)
    mask[idx[dist[best] <= INLIER_FLOOR]] = True
    return mask


def _tls_normal(pts: np.ndarray) -> np.ndarray:
    """The unit normal (z >= 0) of the plane through points (N, 3) by total least squares:
    the direction of their least spread."""
    _w, v = np.linalg.eigh(np.cov((pts - pts.mean(axis=0)).T))
    n = v[:, 0]
    return -n if n[2] < 0 else n


def _seed_tilt(pts: np.ndarray) -> float:
    """The tilt (degrees) of the plane through points (N, 3) by total least squares (the
    normal: the direction of their least spread), which a vertical plane does not break."""
    return math.degrees(math.acos(min(1.0, float(_tls_normal(pts)[2]))))


def _cos_tilt(coef: np.ndarray) -> float:
    """The cosine of the tilt of the plane ``z = a x + b y + c``: how much a face's width
    across its slope shrinks seen from above."""
    return 1.0 / math.sqrt(1.0 + float(coef[0]) ** 2 + float(coef[1]) ** 2)


def _supporting(pts: np.ndarray, face: tuple[np.ndarray, np.ndarray, float, np.ndarray]
                ) -> bool:
    """Whether no more than :data:`ABOVE_SHARE` of the points lie above the face's plane by
    more than its inlier band (``max(3 RMS, INLIER_FLOOR)``, measured along the normal)."""
    coef, _cov, rms, _sel = face
    height = (pts[:, 2] - (pts[:, 0] * coef[0] + pts[:, 1] * coef[1] + coef[2])) \
        * _cos_tilt(coef)
    return float(np.mean(height > max(3.0 * rms, INLIER_FLOOR))) <= ABOVE_SHARE


def _grow(pts: np.ndarray, sel: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray] | None:
    """A plane fitted to the points ``sel`` selects, then to the points within
    ``max(3 sigma, INLIER_FLOOR)`` of it, a few rounds: (coefficients, their covariance,
    RMS residual, the points used), None when fewer than :data:`MIN_POINTS` remain."""
    z = pts[:, 2]
    coef = cov = None
    rms = math.inf
    for _ in range(_ROUNDS):
        if int(sel.sum()) < MIN_POINTS:
            return None
        coef, cov, rms = _plane(pts[sel])
        resid = z - (pts[:, 0] * coef[0] + pts[:, 1] * coef[1] + coef[2])
        mad = float(np.median(np.abs(resid[sel] - np.median(resid[sel]))))
        new = np.abs(resid) <= max(3.0 * 1.4826 * mad, INLIER_FLOOR)
        if np.array_equal(new, sel):
            break
        sel = new
    if coef is None or cov is None or int(sel.sum()) < MIN_POINTS:
        return None
    return coef, cov, rms, sel


#: Random point triples tried by :func:`_largest_plane` (seeded: the same points give the
#: same plane).
RANSAC_TRIES = 200


def _largest_plane(pts: np.ndarray, among: np.ndarray | None = None,
                   steepest: float = 45.0) -> np.ndarray | None:
    """The points within :data:`INLIER_FLOOR` of the plane through a random triple of
    the points ``among`` selects (all by default) that holds the most of them, among
    planes no steeper than ``steepest`` degrees (RANSAC); None when no such plane holds
    :data:`MIN_POINTS`. The mask returned is over all the points, those ``among`` only."""
    idx = np.arange(len(pts)) if among is None else np.flatnonzero(among)
    if len(idx) < MIN_POINTS:
        return None
    sub = pts[idx]
    rng = np.random.default_rng(0)
    tri = sub[rng.integers(0, len(sub), (RANSAC_TRIES, 3))]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    ok = (norm > 1e-9) & (np.abs(n[:, 2]) >= norm * math.cos(math.radians(steepest)) - 1e-12)
    if not ok.any():
        return None
    n, tri = n[ok] / norm[ok, None], tri[ok]
    dist = np.abs((sub[None, :, :] - tri[:, None, 0, :]) @ n[:, :, None])[:, :, 0]
    counts = (dist <= INLIER_FLOOR).sum(axis=1)
    best = int(np.argmax(counts))
    if counts[best] < MIN_POINTS:
        return None
    mask = np.zeros(len(pts), bool)
    mask[idx[dist[best] <= INLIER_FLOOR]] = True
    return mask


def _sides(xy: np.ndarray) -> tuple[float, float]:
    """The sides (m, ascending) of the minimum-area rectangle around points (N, 2)."""
    import cv2

    (_cx, _cy), sides, _angle = cv2.minAreaRect((xy * 1000.0).astype(np.float32))
    a, b = sorted(float(v) / 1000.0 for v in sides)
    return a, b


def decide_angle(angle: float, se: float, limit: float, z: float = Z) -> bool | None:
    """Is ``angle`` beyond ``limit`` (degrees)? True or False when ``z`` standard errors
    ``se`` keep it on one side, None (undecided) when they do not."""
    if angle - z * se > limit:
        return True
    if angle + z * se < limit:
        return False
    return None


def estimate_pose(pts: np.ndarray, size: Sequence[float], rests: Sequence[float], *,
                  tilt_limit: float = TILT_DEG, max_residual: float = MAX_RESIDUAL,
                  container: bool = False) -> PoseEstimate:
    """A box's pose from its back-projected points (N, 3) (the rules of the module
    docstring). ``size`` is the box's (x, y, z) extent in the scene (z the base axis),
    ``rests`` the heights it may rest on (the table, the tops of what is seen under it),
    ``tilt_limit`` the tilt threshold (degrees; lower for a box seen tilted before, the
    abstraction's hysteresis); ``max_residual`` the roughest top trusted (a container's
    rim: :data:`RIM_RESIDUAL`); ``container``: the body is an open container, not a convex
    box (its top is its rim, over its floor: :func:`fit_top_plane`)."""
    plane = fit_top_plane(pts, convex=not container, box=not container)
    if plane is None:
        return PoseEstimate(UNDECIDED, reason="too little of its top face is seen")
    if plane.residual > max_residual:
        return PoseEstimate(UNDECIDED, plane=plane,
                            reason=f"its top face is not flat ({1000 * plane.residual:.1f} mm "
                                   f"RMS)")
    size = np.asarray(size, float)
    return _leaning(plane, tilt_limit, size) or _up_axis(plane, size, rests)


def steepest_tilt(plane: TopPlane, size: np.ndarray | None, tilt_limit: float) -> float:
    """The steepest face (degrees) that still reads ``tilted`` (rule 2's upper bound).

    A face leaning ``a`` degrees has its own axis ``a`` from the vertical and every other
    body axis at least ``90 - a``. For a cube every face is alike: whichever face is seen,
    no axis is within ``tilt_limit`` of the vertical while ``a < 90 - tilt_limit``, so the
    cube is ``tilted`` up to there. For another box the seen face's axis is the one nearest
    the vertical below 45 degrees: when only faces of the base's size fit the face seen, it
    is the base leaning (``tilted``) up to 45; else (a side face may be seen, the box may be
    lying) up to :data:`MAX_TILT`."""
    if size is None:
        return MAX_TILT
    if _same_extent(size, 0, 1) and _same_extent(size, 1, 2) and _same_extent(size, 0, 2):
        return 90.0 - tilt_limit
    fitting = [i for i in range(3) if _face_fits(plane.sides, size, i)]
    if fitting and all(_same_extent(size, i, 2) for i in fitting):
        return 45.0
    return MAX_TILT


def _leaning(plane: TopPlane, tilt_limit: float,
             size: np.ndarray | None = None) -> PoseEstimate | None:
    """Rule 2: ``tilted`` when the top's plane leans past ``tilt_limit`` by its standard
    errors and stays below :func:`steepest_tilt` by them, undecided within them, None when
    it does not lean."""
    leaning = decide_angle(plane.tilt_deg, plane.tilt_se, tilt_limit)
    if leaning is None:
        return PoseEstimate(UNDECIDED, plane=plane,
                            reason=f"tilt {plane.tilt_deg:.1f} +- {plane.tilt_se:.1f} deg is "
                                   f"too near {tilt_limit:g}")
    steepest = steepest_tilt(plane, size, tilt_limit)
    if leaning and decide_angle(plane.tilt_deg, plane.tilt_se, steepest) is not False:
        return PoseEstimate(UNDECIDED, plane=plane,
                            reason=f"tilt {plane.tilt_deg:.1f} +- {plane.tilt_se:.1f} deg: "
                                   f"the face may be a side (over {steepest:g})")
    return PoseEstimate("tilted", plane=plane) if leaning else None


def _up_axis(plane: TopPlane, size: np.ndarray, rests: Sequence[float]) -> PoseEstimate:
    """Rule 3: which extent stands vertical, from the top's height above its rests."""
    top = float(plane.centroid[2])
    fits = sorted((abs(top - r - float(size[i])), i, r) for i in range(3) for r in rests
                  if _face_fits(plane.sides, size, i))
    if not fits:
        return PoseEstimate("upright", up_axis=None, bottom=None, plane=plane)
    err, axis, rest = fits[0]
    if err > REST_TOLERANCE:
        return PoseEstimate("upright", up_axis=None, bottom=None, plane=plane)
    for err2, axis2, _rest2 in fits[1:]:
        if err2 - err > HEIGHT_MARGIN:
            break
        if not _same_extent(size, axis, axis2):
            return PoseEstimate(UNDECIDED, plane=plane,
                                reason=f"its top at {100 * top:.1f} cm fits two faces down")
    state = "upright" if _same_extent(size, axis, 2) else "lying"
    if state == "lying" and err > LYING_TOLERANCE:
        return PoseEstimate(UNDECIDED, plane=plane,
                            reason=f"its top at {100 * top:.1f} cm is {1000 * err:.0f} mm from "
                                   f"the nearest face's height")
    return PoseEstimate(state, up_axis=2 if state == "upright" else axis, bottom=rest,
                        plane=plane)


def estimate_cylinder_pose(pts: np.ndarray, radius: float, height: float,
                           rests: Sequence[float], *, tilt_limit: float = TILT_DEG
                           ) -> PoseEstimate:
    """A cylinder's pose from its back-projected points (N, 3): standing on its round base
    (``upright``, or ``tilted`` when its flat top leans) or ``lying`` on its curved side.

    The top's height above each rest is compared with the two heights it can show: its
    ``height`` standing, its diameter lying (a lying cylinder's top is a ridge, not a face:
    no plane is fitted to it, its highest points give the height). The nearer one decides,
    by the box rules (:data:`HEIGHT_MARGIN`, :data:`REST_TOLERANCE`,
    :data:`LYING_TOLERANCE`); a cylinder as tall as it is wide cannot be told by height and
    is undecided. Standing, the plane of its top disc gives the tilt as a box's top face
    does. ``up_axis`` is 2 standing, 0 lying (its axis then lies along the fit's yaw)."""
    if len(pts) < MIN_POINTS:
        return PoseEstimate(UNDECIDED, reason="too little of it is seen")
    if abs(2 * radius - height) <= SAME_EXTENT * max(2 * radius, height):
        return PoseEstimate(UNDECIDED, reason="it is as tall as it is wide: its height "
                                              "cannot tell standing from lying")
    top = float(np.percentile(pts[:, 2], 98))
    fits = sorted((abs(top - r - extent), state, r) for r in rests
                  for extent, state in ((height, "upright"), (2 * radius, "lying")))
    err, state, rest = fits[0]
    if err > REST_TOLERANCE:
        return PoseEstimate("upright", up_axis=None, bottom=None)
    if any(s != state and e - err <= HEIGHT_MARGIN for e, s, _r in fits[1:]):
        return PoseEstimate(UNDECIDED, reason=f"its top at {100 * top:.1f} cm fits it "
                                              f"standing and lying")
    if state == "lying":
        if err > LYING_TOLERANCE:
            return PoseEstimate(UNDECIDED, reason=f"its top at {100 * top:.1f} cm is "
                                                  f"{1000 * err:.0f} mm from lying's height")
        return PoseEstimate("lying", up_axis=0, bottom=rest)
    plane = fit_top_plane(pts)
    if plane is None or plane.residual > MAX_RESIDUAL:
        return PoseEstimate(UNDECIDED, plane=plane, reason="its top disc is not seen flat")
    return _leaning(plane, tilt_limit) or PoseEstimate("upright", up_axis=2, bottom=rest,
                                                       plane=plane)


def _face_fits(sides: tuple[float, float], size: np.ndarray, up: int) -> bool:
    """Whether a top face of these sides can be the face of the box with body axis ``up``
    vertical: no larger than that face's footprint (beyond :data:`FACE_SLACK`); smaller is
    allowed, since part of a face may be hidden."""
    foot = sorted(float(size[i]) for i in range(3) if i != up)
    return all(s <= f * (1.0 + FACE_SLACK) + FACE_PIXELS for s, f in zip(sides, foot, strict=True))


def _same_extent(size: np.ndarray, i: int, j: int) -> bool:
    """Whether the box's extents along axes ``i`` and ``j`` are the same face size."""
    a, b = float(size[i]), float(size[j])
    return abs(a - b) <= SAME_EXTENT * max(a, b)


#: For each up axis, the body axes that lie along the fitted box's horizontal x and y
#: directions (the colour fit's box is axis-aligned but for its yaw): the footprint of a
#: bar on its side keeps its long axis where the upright fit found it.
_LAYOUT = {2: (0, 1), 0: (2, 1), 1: (0, 2)}


def apparent_size(size: Sequence[float], up_axis: int) -> np.ndarray:
    """The box's extents along the fit's (x, y, vertical) when body axis ``up_axis`` is up."""
    a, b = _LAYOUT[up_axis]
    return np.array([size[a], size[b], size[up_axis]], float)


def rotation_for(up_axis: int, yaw: float, normal: np.ndarray | None = None) -> np.ndarray:
    """The rotation (3x3, columns = the body axes in the world) of a box whose body axis
    ``up_axis`` points up (along ``normal`` when given, else world z), laid out as
    :func:`apparent_size` says, turned by ``yaw`` (radians) about the vertical."""
    up = np.array([0.0, 0.0, 1.0]) if normal is None else np.asarray(normal, float)
    up = up / np.linalg.norm(up)
    hx = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    hx = hx - up * float(hx @ up)
    hx = hx / np.linalg.norm(hx)
    hy = np.cross(up, hx)
    a, b = _LAYOUT[up_axis]
    rot = np.zeros((3, 3))
    rot[:, up_axis], rot[:, a], rot[:, b] = up, hx, hy
    if np.linalg.det(rot) < 0:
        rot[:, b] = -hy
    return rot


def quat_from_matrix(rot: np.ndarray) -> tuple[float, float, float, float]:
    """The quaternion ``(x, y, z, w)`` of a rotation matrix (Shepperd's method)."""
    m = np.asarray(rot, float)
    tr = float(np.trace(m))
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1e-12, 1.0 + m[i, i] - m[j, j] - m[k, k]))
        v = [0.0, 0.0, 0.0]
        v[i] = s / 4
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = (v[0], v[1], v[2], (m[k, j] - m[j, k]) / s)
    return tuple(float(x) for x in q)  # type: ignore[return-value]


#: The part of a yaw's standard error (degrees) that resampling a face's points cannot see:
#: the face's edge pixels (which mix it with its sides) and the depth steps bias its
#: outline alike in every resample. Per method: a bar's major axis (its long face averages
#: the edges out), a square face's outline, a side face's line. These face estimates start
#: the box fit (:func:`box_yaw`), whose own standard error is the one perception reports;
#: on realistic frames a face's outline errs by about 2 degrees RMS, the box fit by about
#: half a degree (``python benchmarks/perception.py --poses``).
YAW_SYS_BAR = 0.4
YAW_SYS_TOP = 0.9
YAW_SYS_SIDE = 0.8
#: Resamples of a face's points for the standard error of its yaw (the bootstrap).
YAW_RESAMPLES = 24


def _wrap(a: float, period: float) -> float:
    return (a + period / 2) % period - period / 2


def bootstrap_angle(pts: np.ndarray, angle: Callable[[np.ndarray], float], period: float,
                    systematic: float, *, seed: int = 0) -> tuple[float, float]:
    """``angle(pts)`` (radians, modulo ``period``) and its standard error (degrees): the
    RMS spread of the angle over :data:`YAW_RESAMPLES` bootstrap resamples of the points
    (what the points' scatter and their number leave uncertain: fewer or rougher points,
    a larger spread) combined in quadrature with ``systematic`` (degrees, what resampling
    cannot see)."""
    yaw = _wrap(angle(pts), period)
    rng = np.random.default_rng(seed)
    spread = [_wrap(angle(pts[rng.integers(0, len(pts), len(pts))]) - yaw, period)
              for _ in range(YAW_RESAMPLES)]
    boot = math.degrees(float(np.sqrt(np.mean(np.square(spread)))))
    return yaw, math.hypot(boot, systematic)


def rect_angle(xy: np.ndarray) -> float:
    """The angle (radians) of the minimum-area rectangle around points (N, 2) (cv2)."""
    import cv2

    (_cx, _cy), _sides, deg = cv2.minAreaRect((xy * 1000.0).astype(np.float32))
    return math.radians(float(deg))


def line_angle(xy: np.ndarray) -> float:
    """The direction (radians) of a robust (Huber) line through points (N, 2) (cv2)."""
    import cv2

    vx, vy, _x, _y = cv2.fitLine((xy * 1000.0).astype(np.float32), cv2.DIST_HUBER, 0, 0.01,
                                 0.01).ravel()
    return math.atan2(float(vy), float(vx))


def face_yaw(xy: np.ndarray, foot: Sequence[float], *, seed: int = 0
             ) -> tuple[float, float] | None:
    """The yaw (radians, of the body x axis, modulo the footprint's symmetry) of a box's
    top face from its points' (x, y) (N, 2), with its standard error (degrees,
    :func:`bootstrap_angle`). ``foot`` is the face's (x, y) extent in the body frame. An
    elongated face: the major axis of the points' spread; a square one: the minimum-area
    rectangle around them. None with fewer than :data:`MIN_POINTS` points."""
    if len(xy) < MIN_POINTS:
        return None
    if max(foot) < 1.5 * min(foot):
        return bootstrap_angle(xy, rect_angle, math.pi / 2, YAW_SYS_TOP, seed=seed)
    offset = math.pi / 2 if foot[1] > foot[0] else 0.0

    def major(p: np.ndarray) -> float:
        w, v = np.linalg.eigh(np.cov((p - p.mean(axis=0)).T))
        axis = v[:, int(np.argmax(w))]
        return math.atan2(float(axis[1]), float(axis[0])) - offset

    return bootstrap_angle(xy, major, math.pi, YAW_SYS_BAR, seed=seed)


def outline_yaw(xy: np.ndarray, foot: Sequence[float]) -> float | None:
    """The yaw (radians, of the body x axis, modulo a half turn) of a rectangular
    container (a tray) from all its points' (x, y) (N, 2): the minimum-area rectangle
    round them is its outline (the rim, the walls and the floor seen inside it all lie
    within it), its longer side the body axis of the longer ``foot``. Its rim alone, a ring
    one wall thick seen with one wall's outer face and the other's inner one, gives a
    biased major axis. None with fewer than :data:`MIN_POINTS` points."""
    if len(xy) < MIN_POINTS:
        return None
    import cv2

    (_cx, _cy), (w, h), deg = cv2.minAreaRect((xy * 1000.0).astype(np.float32))
    a = math.radians(float(deg)) + (0.0 if w >= h else math.pi / 2)  # the long side's
    if foot[1] > foot[0]:
        a -= math.pi / 2
    return (a + math.pi / 2) % math.pi - math.pi / 2


def angle_undecided(angles: tuple[float, float, float], yaw: float,
                    previous: ObjectState | None) -> str | None:
    """Why an upright box's ``tilted`` or ``turned`` cannot be decided, None when both can.

    ``angles`` = (tilt, its standard error, the yaw's standard error) in degrees, ``yaw``
    the measured yaw (radians); the thresholds are the abstraction's, lowered by its
    hysteresis for a box that ``previous`` saw tilted or turned, so the decision is about
    the state the abstraction gives."""
    tilt, tilt_se, yaw_se = angles
    tilt_limit, yaw_limit = pose_limits(previous)
    if tilt_se > 0 and decide_angle(tilt, tilt_se, tilt_limit) is None:
        return f"its pose is undecided: tilt {tilt:.1f} +- {tilt_se:.1f} deg is too near " \
               f"{tilt_limit:g}"
    dev = abs(yaw_deviation(math.degrees(yaw)))
    if not math.isfinite(yaw_se):
        return "its pose is undecided: its turn could not be measured"
    if decide_angle(dev, yaw_se, yaw_limit, YAW_Z) is None:
        return f"its pose is undecided: turn {dev:.1f} +- {yaw_se:.1f} deg is too near " \
               f"{yaw_limit:g}"
    return None


#: What the box fit's covariance cannot see (degrees, in quadrature): the box model's
#: own misfit (a rendered box is exactly a box; a real one has rounded edges) and the
#: depth steps. Clean frames fit to a hundredth of a degree; this keeps their error honest.
YAW_SYS_BOX = 0.3
#: The box fit's Huber scale (m): residuals beyond it (pixels mixing the box and what is
#: behind it) count linearly, not squared.
BOX_HUBER = 0.002


def _box_distance(params: np.ndarray, pts: np.ndarray, half: np.ndarray,
                  z: float) -> np.ndarray:
    """The signed distance of each point (N, 3) to the surface of a box of half extents
    ``half`` centred at ``(x, y, z)`` and turned by ``yaw`` about the vertical."""
    x, y, yaw = (float(v) for v in params)
    c, s = math.cos(yaw), math.sin(yaw)
    d = pts - np.array([x, y, z])
    q = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
    a = np.abs(q) - half
    return np.linalg.norm(np.maximum(a, 0.0), axis=1) + np.minimum(a.max(axis=1), 0.0)


def box_yaw(pts: np.ndarray, size: Sequence[float], centre: Sequence[float],
            starts: Sequence[float]) -> tuple[float, float] | None:
    """An upright box's yaw (radians) and its standard error (degrees) from all its
    back-projected points (N, 3): the box (its scene size, its centre's height fixed at
    ``centre``'s) whose surface the points lie on, by robust least squares (Huber, scale
    :data:`BOX_HUBER`) over (x, y, yaw) from each of ``starts`` (radians), the best fit
    kept, modulo the footprint's symmetry (a half turn for a bar, a quarter for a square).
    Every visible face constrains the yaw (a cube's outline cannot; its faces can).
    The standard error is the fit's own: the residuals' robust variance times the
    inverse of the Gauss-Newton normal matrix, so fewer or rougher points give a larger
    one; combined with :data:`YAW_SYS_BOX`. None with fewer than :data:`MIN_POINTS`."""
    from scipy.optimize import least_squares

    if len(pts) < MIN_POINTS:
        return None
    half = np.asarray(size, float) / 2.0
    z = float(centre[2])
    best = None
    for yaw0 in starts:
        fit = least_squares(_box_distance, [float(centre[0]), float(centre[1]), float(yaw0)],
                            args=(pts, half, z), loss="huber", f_scale=BOX_HUBER,
                            x_scale=[0.01, 0.01, 0.1])
        if best is None or fit.cost < best.cost:
            best = fit
    assert best is not None
    r = best.fun
    w = np.where(np.abs(r) <= BOX_HUBER, 1.0, BOX_HUBER / np.maximum(np.abs(r), 1e-12))
    s2 = float(np.sum(w * r * r) / max(1.0, float(w.sum()) - 3.0))
    cov = s2 * np.linalg.pinv(best.jac.T @ (best.jac * w[:, None]))
    se = math.degrees(math.sqrt(max(float(cov[2, 2]), 0.0)))
    foot = half[:2]
    period = math.pi if max(foot) >= 1.5 * min(foot) else math.pi / 2
    return _wrap(float(best.x[2]), period), math.hypot(se, YAW_SYS_BOX)
