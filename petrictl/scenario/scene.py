"""Scenes: the objects, the named workspace regions, the camera and the robot, from YAML.

A scene is the shared description of the world that the simulator builds, the simulated
person acts in, and perception interprets. It is plain data with no PyBullet inside, so
perception and learning can use it without starting a simulator. The format is in
``docs/formats.md``; ``nets/blocks3/scene.yaml`` is the paper's setup.

World frame: metres, z up, the table top is the plane ``z = table_height``; the robot's
base is at ``robot.base`` and it looks along +x, so its left is +y (regions are named as
the robot sees them: L is at +y).

The camera follows OpenGL / PyBullet conventions: :meth:`Camera.view_matrix` and
:meth:`Camera.projection_matrix` return the same column-major 16-lists as
``pybullet.computeViewMatrix`` and ``pybullet.computeProjectionMatrixFOV``, and
:meth:`Camera.project` maps world points to pixel coordinates (u right, v down).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from petrictl.errors import FormatError
from petrictl.fsutil import read_bytes_capped
from petrictl.io.yamlio import check_keys, check_value, line_of, load_yaml_with_lines

__all__ = [
    "CONTAINERS",
    "NOISE_PROFILES",
    "POSES",
    "SCENE_FORMAT_VERSION",
    "SHAPES",
    "Camera",
    "CameraNoise",
    "Part",
    "Placement",
    "Region",
    "RobotSpec",
    "Scene",
    "SceneObject",
    "camera_noise",
    "data_to_scene",
    "load_scene",
    "parse_scene",
    "scene_to_data",
    "with_noise",
]

SCENE_FORMAT_VERSION = 1

#: The shapes an object may have (``objects.N.shape``), the first the default. One table,
#: so a new shape is one more entry here and in the simulator's body builder.
SHAPES: tuple[str, ...] = ("box", "cylinder", "bowl", "tray")
#: The shapes that are open containers: a floor and walls, objects can be put ``in`` them.
CONTAINERS: tuple[str, ...] = ("bowl", "tray")
#: The shapes with no yaw of their own: turned about the vertical, they are the same state.
ROUND: tuple[str, ...] = ("cylinder", "bowl")
#: A bowl is modelled as an open container with this many flat wall segments round a disc
#: floor (a many-sided bowl: PyBullet has no hollow round primitive).
BOWL_SIDES = 12
#: The poses a placement may ask for (``pose``): upright (the default) or lying on a side.
POSES: tuple[str, ...] = ("upright", "lying")
#: The keys of a placement (``start``, ``goal``, a move's target); ``to`` is ``at``.
_PLACEMENT_KEYS = ("at", "to", "on", "in", "offset", "yaw", "pose")

_NAMED_COLOURS = {
    "red": (0.85, 0.12, 0.10),
    "green": (0.10, 0.70, 0.15),
    "blue": (0.10, 0.25, 0.90),
    "yellow": (0.95, 0.85, 0.10),
    "orange": (0.95, 0.50, 0.05),
    "purple": (0.55, 0.15, 0.75),
    "cyan": (0.10, 0.80, 0.85),
    "magenta": (0.90, 0.10, 0.70),
}


@dataclass(frozen=True)
class Placement:
    """Where an object is put: a region, what it rests on (empty = table, or the floor of
    the container ``inside``), a deliberate error (``offset`` in metres on the table plane,
    ``yaw`` in degrees), and its ``pose`` (``upright``, or ``lying`` on its side)."""

    at: str
    on: tuple[str, ...] = ()
    offset: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    #: The container it is put in (file key ``in``), or None.
    inside: str | None = None
    pose: str = POSES[0]

    @classmethod
    def from_data(cls, data: Any, where: str, source: str | None = None,
                  line: int | None = None, extra: tuple[str, ...] = ()) -> Placement:
        """Parse ``{at, on, offset, yaw}`` (``to`` is accepted for ``at``); ``extra`` are
        the further keys the mapping may hold (a move's ``object``), any other is refused."""
        if not isinstance(data, Mapping):
            raise FormatError(f"{where}: expected a mapping with 'at' (and 'on')",
                              source=source, line=line)
        line = getattr(data, "line", None) or line
        check_keys(data, (*extra, *_PLACEMENT_KEYS), where, source, line)
        at = data.get("at", data.get("to"))
        if not isinstance(at, str):
            raise FormatError(f"{where}: needs a region name in 'at'", source=source, line=line)
        on = data.get("on") or ()
        if isinstance(on, str):
            on = (on,)
        offset = data.get("offset", (0.0, 0.0))
        try:
            off = (float(offset[0]), float(offset[1]))
            yaw = float(data.get("yaw", 0.0))
        except (TypeError, ValueError, IndexError, KeyError):
            raise FormatError(f"{where}: 'offset' must be [dx, dy] and 'yaw' a number",
                              source=source, line=line) from None
        inside = data.get("in")
        if inside is not None and not isinstance(inside, str):
            raise FormatError(f"{where}: 'in' names one container, not {inside!r}",
                              source=source, line=line_of(data, "in") or line)
        pose = check_value(data.get("pose", POSES[0]), POSES, where, "pose", source,
                           line_of(data, "pose") or line)
        return cls(at=at, on=tuple(sorted(str(o) for o in on)), offset=off, yaw=yaw,
                   inside=inside, pose=pose)

    def to_dict(self) -> dict[str, Any]:
        """The file form (offset, yaw, in and pose only when set)."""
        out: dict[str, Any] = {"at": self.at, "on": list(self.on)}
        if self.inside is not None:
            out["in"] = self.inside
        if self.offset != (0.0, 0.0):
            out["offset"] = list(self.offset)
        if self.yaw:
            out["yaw"] = self.yaw
        if self.pose != POSES[0]:
            out["pose"] = self.pose
        return out


@dataclass(frozen=True)
class Part:
    """One rigid piece of an object's body, in the object's own frame: a ``box`` (``half``
    its half extents) or a ``cylinder`` (``half`` = radius, radius, half length) at
    ``centre``, turned by ``yaw`` radians about the object's z axis. A box or a cylinder is
    one part; a container is its floor and its walls."""

    kind: str
    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float = 0.0


@dataclass(frozen=True)
class SceneObject:
    """A rigid object: ``size`` is its full extent (x, y, z) in metres when unrotated (a
    cylinder's and a container's bounding box: every placement question is asked of it).

    A ``cylinder`` stands on its round base, its axis the object's z. A container (``bowl``
    or ``tray``) is a floor ``wall`` thick and walls ``wall`` thick round an ``inner``
    footprint (a tray's ``[x, y]``, a bowl's diameter twice), ``size[2]`` high in all."""

    name: str
    colour: tuple[float, float, float]
    size: tuple[float, float, float]
    start: Placement
    mass: float = 0.1
    #: One of :data:`SHAPES`.
    shape: str = SHAPES[0]
    #: A container's inner footprint (x, y) and its wall (and floor) thickness; zero else.
    inner: tuple[float, float] = (0.0, 0.0)
    wall: float = 0.0

    @property
    def container(self) -> bool:
        """Whether objects can be put in it (a bowl or a tray)."""
        return self.shape in CONTAINERS

    @property
    def round(self) -> bool:
        """Whether it has no yaw of its own (a cylinder, a bowl): turned, it is the same."""
        return self.shape in ROUND

    @property
    def floor_top(self) -> float:
        """Height of a container's floor top above the bottom of its body (0 else)."""
        return self.wall if self.container else 0.0

    def inside_footprint(self, local_xy: Sequence[float], margin: float = 0.0) -> bool:
        """Whether a point (in the container's own frame, xy) lies over its inner floor."""
        x, y = float(local_xy[0]), float(local_xy[1])
        if self.shape == "bowl":
            return math.hypot(x, y) <= self.inner[0] / 2 + margin
        return abs(x) <= self.inner[0] / 2 + margin and abs(y) <= self.inner[1] / 2 + margin

    def parts(self) -> tuple[Part, ...]:
        """The rigid pieces of its body (:class:`Part`), in its own frame: what the
        simulator builds, the camera draws and the motion checks collide with."""
        sx, sy, sz = (s / 2 for s in self.size)
        if self.shape == "box":
            return (Part("box", (0.0, 0.0, 0.0), (sx, sy, sz)),)
        if self.shape == "cylinder":
            return (Part("cylinder", (0.0, 0.0, 0.0), (sx, sx, sz)),)
        t, wall_half = self.wall, (self.size[2] - self.wall) / 2
        wall_z = -sz + t + wall_half
        if self.shape == "tray":
            ix, iy = self.inner[0] / 2, self.inner[1] / 2
            return (Part("box", (0.0, 0.0, -sz + t / 2), (sx, sy, t / 2)),
                    Part("box", (ix + t / 2, 0.0, wall_z), (t / 2, sy, wall_half)),
                    Part("box", (-ix - t / 2, 0.0, wall_z), (t / 2, sy, wall_half)),
                    Part("box", (0.0, iy + t / 2, wall_z), (ix, t / 2, wall_half)),
                    Part("box", (0.0, -iy - t / 2, wall_z), (ix, t / 2, wall_half)))
        r_in = self.inner[0] / 2  # a bowl: a disc floor and BOWL_SIDES flat walls round it
        edge = (r_in + t) * math.tan(math.pi / BOWL_SIDES)  # half the outer edge: no gaps
        walls = tuple(Part("box", ((r_in + t / 2) * math.cos(a), (r_in + t / 2) * math.sin(a),
                                   wall_z), (t / 2, edge, wall_half), a)
                      for a in (2 * math.pi * k / BOWL_SIDES for k in range(BOWL_SIDES)))
        return (Part("cylinder", (0.0, 0.0, -sz + t / 2), (sx, sx, t / 2)), *walls)

    @property
    def rgb255(self) -> tuple[int, int, int]:
        """The colour as 0–255 integers (as it appears in rendered frames, before lighting)."""
        return tuple(round(c * 255) for c in self.colour)  # type: ignore[return-value]


@dataclass(frozen=True)
class Region:
    """A named workspace region: a centre on the table plane and a radius of tolerance."""

    name: str
    center: tuple[float, float]
    radius: float


@dataclass(frozen=True)
class CameraNoise:
    """How far the camera's frames are from perfect, as in a consumer RGB-D camera.

    ``rgb_sigma``: Gaussian noise on each colour channel (0..255 units). ``lighting``: the
    scene's brightness drifts, each frame, by a gain drawn in ``1 ± lighting`` (and a tint
    of a third of that per channel). ``depth_sigma``: depth noise in metres at 1 m, growing
    with the square of the distance (as a stereo or structured-light sensor's does).
    ``depth_step``: depth quantisation in metres at 1 m (also growing with the square).
    ``depth_missing``: the fraction of depth pixels that come back empty (0.0 m), at random
    and along depth edges, where real sensors lose most. ``seed``: noise is drawn from a
    generator seeded by this and the world's seed, so a run replays exactly. All zero:
    the clean camera (the default).
    """

    rgb_sigma: float = 0.0
    lighting: float = 0.0
    depth_sigma: float = 0.0
    depth_step: float = 0.0
    depth_missing: float = 0.0
    seed: int = 0

    @property
    def clean(self) -> bool:
        """No field but the seed is set: frames come out as rendered."""
        return not any(v for k, v in self.to_dict().items() if k != "seed")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


#: Named noise profiles: ``camera: {noise: realistic}`` in a scene, or ``--noise realistic``.
#: ``realistic`` is a consumer depth camera at about a metre (RealSense D435 class: depth
#: noise of 1-2 mm and steps of about 1 mm at 1 m, a few per cent of pixels empty).
NOISE_PROFILES: dict[str, CameraNoise] = {
    "clean": CameraNoise(),
    "realistic": CameraNoise(rgb_sigma=4.0, lighting=0.12, depth_sigma=0.0015,
                             depth_step=0.001, depth_missing=0.02),
    # a short-range camera on the wrist (RealSense D405 class), a third of a metre from
    # what it looks at: more depth noise per metre squared than the scene camera, at a
    # ninth of the squared distance; more pixels lost (the gripper's edges, glare near)
    "wrist": CameraNoise(rgb_sigma=5.0, lighting=0.15, depth_sigma=0.004,
                         depth_step=0.002, depth_missing=0.04),
}
#: The profile a wrist camera takes for ``--noise PROFILE`` (its own, a short-range one).
WRIST_NOISE = {"clean": "clean", "realistic": "wrist", "wrist": "wrist"}


@dataclass(frozen=True)
class Camera:
    """A pinhole camera looking from ``eye`` at ``target``; ``fov`` is vertical, in degrees;
    ``noise`` says how far its frames are from perfect (clean by default)."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov: float = 60.0
    width: int = 320
    height: int = 240
    near: float = 0.05
    far: float = 3.0
    fps: int = 30
    noise: CameraNoise = CameraNoise()

    @property
    def aspect(self) -> float:
        return self.width / self.height

    def _view(self) -> np.ndarray:
        """The 4x4 view matrix (world -> camera), as PyBullet computes it."""
        eye = np.asarray(self.eye, float)
        f = np.asarray(self.target, float) - eye
        f /= np.linalg.norm(f)
        s = np.cross(f, np.asarray(self.up, float))
        s /= np.linalg.norm(s)
        u = np.cross(s, f)
        view = np.eye(4)
        view[0, :3], view[1, :3], view[2, :3] = s, u, -f
        view[:3, 3] = -view[:3, :3] @ eye
        return view

    def _proj(self) -> np.ndarray:
        """The 4x4 projection matrix (camera -> clip), as PyBullet computes it."""
        t = 1.0 / math.tan(math.radians(self.fov) / 2.0)
        n, f = self.near, self.far
        proj = np.zeros((4, 4))
        proj[0, 0] = t / self.aspect
        proj[1, 1] = t
        proj[2, 2] = (f + n) / (n - f)
        proj[2, 3] = 2 * f * n / (n - f)
        proj[3, 2] = -1.0
        return proj

    def view_matrix(self) -> list[float]:
        """Column-major 4x4, as ``pybullet.computeViewMatrix`` returns it."""
        return [float(x) for x in self._view().T.reshape(-1)]

    def projection_matrix(self) -> list[float]:
        """Column-major 4x4, as ``pybullet.computeProjectionMatrixFOV`` returns it."""
        return [float(x) for x in self._proj().T.reshape(-1)]

    def project(self, points: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
        """World points (N, 3) → pixel coordinates (N, 2): u to the right, v down."""
        pts = np.atleast_2d(np.asarray(points, float))
        homo = np.hstack([pts, np.ones((len(pts), 1))])
        clip = (self._proj() @ self._view() @ homo.T).T
        ndc = clip[:, :2] / clip[:, 3:4]
        u = (ndc[:, 0] + 1.0) * 0.5 * self.width
        v = (1.0 - ndc[:, 1]) * 0.5 * self.height
        return np.stack([u, v], axis=1)

    def ray(self, u: float, v: float) -> tuple[np.ndarray, np.ndarray]:
        """The viewing ray through pixel (u, v): origin (the eye) and unit direction."""
        ndc = np.array([2.0 * u / self.width - 1.0, 1.0 - 2.0 * v / self.height, 1.0, 1.0])
        inv = np.linalg.inv(self._proj() @ self._view())
        far = inv @ ndc
        far = far[:3] / far[3]
        eye = np.asarray(self.eye, float)
        d = far - eye
        return eye, d / np.linalg.norm(d)

    def unproject_to_plane(self, u: float, v: float, z: float) -> np.ndarray:
        """The world point where the ray through pixel (u, v) meets the plane at height z."""
        origin, d = self.ray(u, v)
        if abs(d[2]) < 1e-9:
            raise ValueError("ray is parallel to the plane")
        s = (z - origin[2]) / d[2]
        return origin + s * d

    def depth_to_metres(self, depth_buffer: np.ndarray) -> np.ndarray:
        """PyBullet's non-linear depth buffer (0..1) → distance along the view axis (m)."""
        n, f = self.near, self.far
        return f * n / (f - (f - n) * np.asarray(depth_buffer, float))


@dataclass(frozen=True)
class RobotSpec:
    """The robot: a URDF from ``pybullet_data``, its base position and home joint angles."""

    urdf: str = "franka_panda/panda.urdf"
    base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    home: tuple[float, ...] = (0.0, -0.6, 0.0, -2.4, 0.0, 1.9, 0.785)
    #: A camera on the hand (``robot: {wrist_camera: {...}}``), None without one: its
    #: intrinsics and noise; its eye, target and up are placeholders, since where it looks
    #: follows from the arm's joints (:mod:`petrictl.sim.wrist`).
    wrist: Camera | None = None


@dataclass(frozen=True)
class Scene:
    """A whole scene. ``objects`` keeps the file's order (learning numbers places by it)."""

    name: str
    objects: tuple[SceneObject, ...]
    regions: Mapping[str, Region]
    camera: Camera
    robot: RobotSpec = field(default_factory=RobotSpec)
    goal: Mapping[str, Placement] | None = None
    table_height: float = 0.0
    time_step: float = 1.0 / 240.0
    seed: int = 0
    source: str | None = None
    #: The demonstrator's gloved hand and forearm are seen by the camera (``person: {hand:
    #: visible}``); hidden by default.
    hand_visible: bool = False

    def object(self, name: str) -> SceneObject:
        """The object called ``name`` (KeyError when there is none)."""
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(name)

    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    def region_of(self, xy: Sequence[float]) -> str | None:
        """The region whose centre is nearest to ``xy`` and within its radius, or None."""
        best, best_d = None, math.inf
        for r in self.regions.values():
            d = math.dist(xy, r.center)
            if d <= r.radius and d < best_d:
                best, best_d = r.name, d
        return best

    def target_xy(self, placement: Placement, supports_xy: Sequence[Sequence[float]] = ()
                  ) -> tuple[float, float]:
        """Where on the table plane an object is put for ``placement``.

        On the table: the region's centre. On supports: the mean of the supports'
        positions when they are given (a bridge over two blocks), else the region centre.
        The placement's deliberate ``offset`` is added.
        """
        if supports_xy:
            cx = float(np.mean([s[0] for s in supports_xy]))
            cy = float(np.mean([s[1] for s in supports_xy]))
        else:
            cx, cy = self.regions[placement.at].center
        return cx + placement.offset[0], cy + placement.offset[1]


# ----- reading --------------------------------------------------------------------------
def _floats(value: Any, n: int, where: str, source: str | None, line: int | None
            ) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        out = ()
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise FormatError(f"{where}: expected {n} numbers", source=source, line=line)
    return out


def _number(data: Mapping[str, Any], key: str, default: float, where: str,
            source: str | None, line: int | None, *, positive: bool = False) -> float:
    """``data[key]`` (``default`` when absent) as a finite number, > 0 when ``positive``;
    FormatError naming the key's line otherwise."""
    value = data.get(key, default)
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (positive and value <= 0):
        kind = "a positive number" if positive else "a number"
        prefix = f"{where}: " if where else ""
        raise FormatError(f"{prefix}'{key}' must be {kind}, not {value!r}", source=source,
                          line=_lines(data, key) or line)
    return float(value)


def _colour(value: Any, where: str, source: str | None, line: int | None
            ) -> tuple[float, float, float]:
    if isinstance(value, str):
        if value.lower() in _NAMED_COLOURS:
            return _NAMED_COLOURS[value.lower()]
        if value.startswith("#") and len(value) == 7:
            return tuple(int(value[i:i + 2], 16) / 255 for i in (1, 3, 5))  # type: ignore
        raise FormatError(f"{where}: unknown colour {value!r} (use a name, #rrggbb or [r, g, b])",
                          source=source, line=line)
    rgb = _floats(value, 3, where, source, line)
    if any(c > 1.0 for c in rgb):
        rgb = tuple(c / 255.0 for c in rgb)
    if any(c < 0 or c > 1 for c in rgb):
        raise FormatError(f"{where}: colour components must be 0..1 or 0..255",
                          source=source, line=line)
    return rgb  # type: ignore[return-value]


_lines = line_of

_SCENE_KEYS = ("petrictl_scene", "name", "description", "objects", "regions", "camera",
               "robot", "goal", "table_height", "time_step", "seed", "person")
_OBJECT_KEYS = ("colour", "color", "shape", "size", "mass", "start", "radius", "height",
                "inner", "wall_height", "wall_thickness")
#: The size keys each shape takes (any other size key is refused for it).
_SHAPE_KEYS = {"box": ("size",), "cylinder": ("radius", "height"),
               "tray": ("inner", "wall_height", "wall_thickness"),
               "bowl": ("inner", "wall_height", "wall_thickness")}
_SIZE_KEYS = ("size", "radius", "height", "inner", "wall_height", "wall_thickness")
_REGION_KEYS = ("center", "radius")
_CAMERA_KEYS = ("eye", "target", "up", "fov", "width", "height", "near", "far", "fps", "noise")
_ROBOT_KEYS = ("urdf", "base", "home", "wrist_camera")
_WRIST_KEYS = ("fov", "width", "height", "near", "far", "noise")


def _regions(data: Mapping[str, Any], source: str | None) -> dict[str, Region]:
    """The scene's named regions (at least one; ``table`` is reserved)."""
    regions_data = data.get("regions")
    if not isinstance(regions_data, Mapping) or not regions_data:
        raise FormatError("a scene needs 'regions' (name: {center: [x, y], radius: r})",
                          source=source, line=_lines(data, "regions"))
    regions: dict[str, Region] = {}
    for name, rd in regions_data.items():
        line = _lines(regions_data, name)
        if not isinstance(rd, Mapping) or "center" not in rd:
            raise FormatError(f"region {name}: needs 'center'", source=source, line=line)
        check_keys(rd, _REGION_KEYS, f"region {name}", source, line)
        center = _floats(rd["center"], 2, f"region {name} center", source, line)
        radius = _number(rd, "radius", 0.05, f"region {name}", source, line, positive=True)
        if str(name) == "table":
            raise FormatError("region 'table' is reserved: it names where an object rests "
                              "outside every region", source=source, line=line)
        regions[str(name)] = Region(str(name), (center[0], center[1]), radius)
    return regions


def _objects(data: Mapping[str, Any], source: str | None) -> list[SceneObject]:
    """The scene's objects in file order (their start placements not yet checked)."""
    objects_data = data.get("objects")
    if not isinstance(objects_data, Mapping) or not objects_data:
        raise FormatError("a scene needs 'objects'", source=source, line=_lines(data, "objects"))
    objects: list[SceneObject] = []
    for name, od in objects_data.items():
        line = _lines(objects_data, name)
        if not isinstance(od, Mapping):
            raise FormatError(f"object {name}: expected a mapping", source=source, line=line)
        check_keys(od, _OBJECT_KEYS, f"object {name}", source, line)
        shape = check_value(od.get("shape", SHAPES[0]), SHAPES, f"object {name}", "shape",
                            source, _lines(od, "shape") or line)
        size3, inner, wall = _shape_size(od, shape, f"object {name}", source, line)
        start = Placement.from_data(od.get("start"), f"object {name} start", source, line)
        objects.append(SceneObject(
            name=str(name), colour=_colour(od.get("colour", od.get("color", name)),
                                           f"object {name} colour", source, line),
            size=size3, start=start, shape=shape, inner=inner, wall=wall,
            mass=_number(od, "mass", 0.2 if shape in CONTAINERS else 0.1, f"object {name}",
                         source, line, positive=True)))
    return objects


def _shape_size(od: Mapping[str, Any], shape: str, where: str, source: str | None,
                line: int | None
                ) -> tuple[tuple[float, float, float], tuple[float, float], float]:
    """An object's bounding size, inner footprint and wall thickness from the size keys of
    its shape (a box's ``size``; a cylinder's ``radius`` and ``height``; a container's
    ``inner``, ``wall_height``, ``wall_thickness``); FormatError at the key's line for a
    size key of another shape, a bad number, or walls no thicker than nothing."""
    for key in _SIZE_KEYS:
        if key in od and key not in _SHAPE_KEYS[shape]:
            raise FormatError(f"{where}: '{key}' is not a size of a {shape} (it takes "
                              f"{', '.join(_SHAPE_KEYS[shape])})", source=source,
                              line=_lines(od, key) or line)
    if shape == "box":
        size = od.get("size", 0.05)
        size3 = (float(size),) * 3 if isinstance(size, int | float) and \
            not isinstance(size, bool) else _floats(size, 3, f"{where} size", source,
                                                    _lines(od, "size") or line)
        if min(size3) <= 0:
            raise FormatError(f"{where}: sizes must be positive", source=source,
                              line=_lines(od, "size") or line)
        return size3, (0.0, 0.0), 0.0  # type: ignore[return-value]
    if shape == "cylinder":
        r = _number(od, "radius", 0.03, where, source, line, positive=True)
        h = _number(od, "height", 0.08, where, source, line, positive=True)
        return (2 * r, 2 * r, h), (0.0, 0.0), 0.0
    t = _number(od, "wall_thickness", 0.006, where, source, line, positive=True)
    wh = _number(od, "wall_height", 0.04, where, source, line, positive=True)
    if wh <= 2 * t:
        raise FormatError(f"{where}: 'wall_height' must be more than twice the "
                          f"'wall_thickness' (the floor is as thick as a wall)",
                          source=source, line=_lines(od, "wall_height") or line)
    ix, iy = _inner(od, shape, where, source, line)
    return (ix + 2 * t, iy + 2 * t, wh), (ix, iy), t


def _inner(od: Mapping[str, Any], shape: str, where: str, source: str | None,
           line: int | None) -> tuple[float, float]:
    """A container's inner footprint: a tray's ``[x, y]``, a bowl's diameter (twice)."""
    value = od.get("inner", 0.10 if shape == "bowl" else (0.14, 0.10))
    at = _lines(od, "inner") or line
    if shape == "bowl":
        ok = isinstance(value, int | float) and not isinstance(value, bool) and \
            math.isfinite(value) and value > 0
        if not ok:
            raise FormatError(f"{where}: a bowl's 'inner' is its inner diameter, a positive "
                              f"number, not {value!r}", source=source, line=at)
        return float(value), float(value)
    ix, iy = _floats(value, 2, f"{where} inner (a tray's [x, y])", source, at)
    if ix <= 0 or iy <= 0:
        raise FormatError(f"{where}: a tray's 'inner' sizes must be positive", source=source,
                          line=at)
    return ix, iy


def _check_placement(p: Placement, where: str, regions: Mapping[str, Region],
                     names: set[str], source: str | None, line: int | None,
                     containers: Sequence[str] = ()) -> None:
    """FormatError when a placement names a region, support object or container the scene
    lacks."""
    if p.at not in regions:
        raise FormatError(f"{where}: unknown region {p.at!r} (regions: "
                          f"{', '.join(regions)})", source=source, line=line)
    for s in p.on:
        if s not in names:
            raise FormatError(f"{where}: unknown support object {s!r}", source=source,
                              line=line)
    if p.inside is not None and p.inside not in containers:
        raise FormatError(f"{where}: 'in' names no container of the scene: {p.inside!r} "
                          f"(containers: {', '.join(containers) or 'none'})", source=source,
                          line=line)


def _camera(data: Mapping[str, Any], source: str | None) -> Camera:
    """The scene camera (defaults for what the file leaves out), checked."""
    cd = data.get("camera") or {}
    if not isinstance(cd, Mapping):
        raise FormatError("'camera' must be a mapping", source=source, line=_lines(data, "camera"))
    cl = _lines(data, "camera")
    check_keys(cd, _CAMERA_KEYS, "camera", source, cl)
    try:
        camera = Camera(
            eye=_floats(cd.get("eye", (1.05, 0.0, 0.75)), 3, "camera eye", source, cl),
            target=_floats(cd.get("target", (0.5, 0.0, 0.0)), 3, "camera target", source, cl),
            up=_floats(cd.get("up", (0.0, 0.0, 1.0)), 3, "camera up", source, cl),
            fov=float(cd.get("fov", 60.0)), width=int(cd.get("width", 320)),
            height=int(cd.get("height", 240)), near=float(cd.get("near", 0.05)),
            far=float(cd.get("far", 3.0)), fps=int(cd.get("fps", 30)),
            noise=camera_noise(cd.get("noise"), source, _lines(cd, "noise") or cl))
    except (TypeError, ValueError) as exc:
        raise FormatError(f"camera: {exc}", source=source, line=cl) from None
    if camera.width <= 0 or camera.height <= 0 or camera.fps <= 0 or not 0 < camera.fov < 180:
        raise FormatError("camera: width, height, fps must be positive and fov in (0, 180)",
                          source=source, line=cl)
    return camera


_NOISE_KEYS = ("profile", *(f.name for f in dataclasses.fields(CameraNoise)))


def camera_noise(value: Any, source: str | None = None, line: int | None = None
                 ) -> CameraNoise:
    """``camera.noise`` of a scene: absent (clean), a profile name (``clean``,
    ``realistic``), or a mapping of the :class:`CameraNoise` fields, optionally over a
    ``profile``; FormatError (exit 2) naming the file and line for anything else."""
    if value is None:
        return CameraNoise()
    if isinstance(value, str):
        value = {"profile": value}
    if not isinstance(value, Mapping):
        raise FormatError("camera noise: a profile name or a mapping", source=source, line=line)
    check_keys(value, _NOISE_KEYS, "camera noise", source, line)
    profile = str(value.get("profile", "clean"))
    if profile not in NOISE_PROFILES:
        raise FormatError(f"camera noise: unknown profile {profile!r} (one of "
                          f"{', '.join(NOISE_PROFILES)})", source=source, line=line)
    fields = NOISE_PROFILES[profile].to_dict()
    try:
        for key in _NOISE_KEYS[1:]:
            if key in value:
                fields[key] = int(value[key]) if key == "seed" else float(value[key])
    except (TypeError, ValueError):
        raise FormatError(f"camera noise: {key} must be a number", source=source,
                          line=line) from None
    if any(fields[k] < 0 for k in _NOISE_KEYS[1:-1]) or fields["depth_missing"] >= 1 \
            or fields["lighting"] >= 1:
        raise FormatError("camera noise: values must be >= 0, lighting and depth_missing "
                          "below 1", source=source, line=line)
    return CameraNoise(**fields)


def with_noise(scene: Scene, noise: str | CameraNoise | None) -> Scene:
    """``scene`` with its camera's noise replaced (a profile name or a CameraNoise; None
    keeps the scene's own), e.g. for ``--noise realistic``, which also makes the person's
    hand visible (``clean`` hides it)."""
    if noise is None:
        return scene
    hand = scene.hand_visible
    robot = scene.robot
    if isinstance(noise, str):
        hand = noise != "clean"
        if robot.wrist is not None:  # the wrist camera takes its own profile of the kind
            wrist = camera_noise(WRIST_NOISE.get(noise, noise), scene.source)
            robot = dataclasses.replace(robot, wrist=dataclasses.replace(robot.wrist,
                                                                         noise=wrist))
        noise = camera_noise(noise, scene.source)
    return dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, noise=noise),
                               hand_visible=hand, robot=robot)


def _hand_visible(data: Mapping[str, Any], source: str | None) -> bool:
    """``person: {hand: visible|hidden}`` (hidden when absent)."""
    pd = data.get("person") or {}
    line = _lines(data, "person")
    if not isinstance(pd, Mapping):
        raise FormatError("person: a mapping with 'hand' (visible or hidden)", source=source,
                          line=line)
    check_keys(pd, ("hand",), "person", source, line)
    hand = pd.get("hand", "hidden")
    if hand not in ("visible", "hidden"):
        raise FormatError(f"person: hand must be visible or hidden, not {hand!r}",
                          source=source, line=line)
    return hand == "visible"


def _robot(data: Mapping[str, Any], source: str | None) -> RobotSpec:
    """The robot: URDF, base position and home joint angles (defaults where not given)."""
    rd = data.get("robot") or {}
    rl = _lines(data, "robot")
    if not isinstance(rd, Mapping):
        raise FormatError("'robot' must be a mapping", source=source, line=rl)
    check_keys(rd, _ROBOT_KEYS, "robot", source, rl)
    return RobotSpec(
        urdf=str(rd.get("urdf", RobotSpec.urdf)),
        base=_floats(rd.get("base", RobotSpec.base), 3, "robot base", source, rl),
        home=_floats(rd.get("home", RobotSpec().home), 7, "robot home (7 joint angles)", source,
                     _lines(rd, "home") or rl),
        wrist=_wrist_camera(rd, source, rl))


def _wrist_camera(rd: Mapping[str, Any], source: str | None, rl: int | None
                  ) -> Camera | None:
    """``robot.wrist_camera``: absent (no wrist camera), ``true`` (the defaults) or a
    mapping of intrinsics and ``noise``, checked like the scene camera's."""
    wd = rd.get("wrist_camera")
    if wd is None or wd is False:
        return None
    line = _lines(rd, "wrist_camera") or rl
    if wd is True:
        wd = {}
    if not isinstance(wd, Mapping):
        raise FormatError("robot wrist_camera: true or a mapping", source=source, line=line)
    check_keys(wd, _WRIST_KEYS, "robot wrist_camera", source, line)
    try:
        cam = Camera(eye=(0.0, 0.0, 0.3), target=(0.0, 0.0, 0.0), up=(1.0, 0.0, 0.0),
                     fov=float(wd.get("fov", 58.0)), width=int(wd.get("width", 240)),
                     height=int(wd.get("height", 180)), near=float(wd.get("near", 0.03)),
                     far=float(wd.get("far", 1.5)),
                     noise=camera_noise(wd.get("noise"), source, _lines(wd, "noise") or line))
    except (TypeError, ValueError) as exc:
        raise FormatError(f"robot wrist_camera: {exc}", source=source, line=line) from None
    if cam.width <= 0 or cam.height <= 0 or not 0 < cam.fov < 180 or \
            not 0 < cam.near < cam.far:
        raise FormatError("robot wrist_camera: width, height must be positive, fov in "
                          "(0, 180) and 0 < near < far", source=source, line=line)
    return cam


def _goal(data: Mapping[str, Any], regions: Mapping[str, Region], names: set[str],
          source: str | None, containers: Sequence[str] = ()) -> dict[str, Placement] | None:
    """The scene's goal placements (None when the file gives no goal)."""
    if data.get("goal") is None:
        return None
    gd = data["goal"]
    gl = _lines(data, "goal")
    if not isinstance(gd, Mapping):
        raise FormatError("'goal' must map objects to placements", source=source, line=gl)
    goal = {}
    for name, pd in gd.items():
        gl = _lines(gd, name) or gl
        if name not in names:
            raise FormatError(f"goal: unknown object {name!r}", source=source, line=gl)
        p = Placement.from_data(pd, f"goal {name}", source, gl)
        _check_placement(p, f"goal {name}", regions, names, source, gl, containers)
        goal[str(name)] = p
    return goal


def data_to_scene(data: Any, source: str | None = None) -> Scene:
    """Build and check a Scene from loaded YAML data."""
    if not isinstance(data, Mapping):
        raise FormatError("a scene file must be a YAML mapping", source=source)
    version = data.get("petrictl_scene", SCENE_FORMAT_VERSION)
    if version != SCENE_FORMAT_VERSION:
        raise FormatError(f"scene format version {version!r} is not supported", source=source,
                          line=_lines(data, "petrictl_scene"))
    check_keys(data, _SCENE_KEYS, "", source, noun="scene key")
    regions = _regions(data, source)
    objects = _objects(data, source)
    names = {o.name for o in objects}
    containers = [o.name for o in objects if o.container]
    for obj in objects:
        line = _lines(data["objects"], obj.name)
        _check_placement(obj.start, f"object {obj.name} start", regions, names, source, line,
                         containers)
        if obj.name in obj.start.on or obj.name == obj.start.inside:
            raise FormatError(f"object {obj.name} cannot rest on or in itself", source=source,
                              line=line)
    camera = _camera(data, source)
    robot = _robot(data, source)
    goal = _goal(data, regions, names, source, containers)
    name = data.get("name") or (os.path.splitext(os.path.basename(source))[0] if source
                                else "scene")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise FormatError(f"'seed' must be an integer, not {seed!r}", source=source,
                          line=_lines(data, "seed"))
    return Scene(name=str(name), objects=tuple(objects), regions=regions, camera=camera,
                 robot=robot, goal=goal,
                 table_height=_number(data, "table_height", 0.0, "", source, None),
                 time_step=_number(data, "time_step", 1.0 / 240.0, "", source, None,
                                   positive=True),
                 seed=seed, source=source, hand_visible=_hand_visible(data, source))


def parse_scene(text: str | bytes, source: str | None = None) -> Scene:
    """Parse a scene from YAML text."""
    return data_to_scene(load_yaml_with_lines(text, source), source)


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a scene file (FormatError / InputError, exit 2, naming the file and line)."""
    return parse_scene(read_bytes_capped(path), str(path))


def _size_data(obj: SceneObject) -> dict[str, Any]:
    """An object's shape and size keys in the file form (a box's ``size`` alone)."""
    if obj.shape == "box":
        return {"size": list(obj.size)}
    if obj.shape == "cylinder":
        return {"shape": "cylinder", "radius": obj.size[0] / 2, "height": obj.size[2]}
    inner: Any = obj.inner[0] if obj.shape == "bowl" else list(obj.inner)
    return {"shape": obj.shape, "inner": inner, "wall_height": obj.size[2],
            "wall_thickness": obj.wall}


def scene_to_data(scene: Scene) -> dict[str, Any]:
    """The scene as plain data (for ``meta.json`` of recordings and run logs)."""
    return {
        "petrictl_scene": SCENE_FORMAT_VERSION,
        "name": scene.name,
        "objects": {o.name: {"colour": list(o.colour), "mass": o.mass,
                             "start": o.start.to_dict(), **_size_data(o)}
                    for o in scene.objects},
        "regions": {r.name: {"center": list(r.center), "radius": r.radius}
                    for r in scene.regions.values()},
        "camera": {"eye": list(scene.camera.eye), "target": list(scene.camera.target),
                   "up": list(scene.camera.up), "fov": scene.camera.fov,
                   "width": scene.camera.width, "height": scene.camera.height,
                   "near": scene.camera.near, "far": scene.camera.far, "fps": scene.camera.fps,
                   **({} if scene.camera.noise.clean
                      else {"noise": scene.camera.noise.to_dict()})},
        "robot": {"urdf": scene.robot.urdf, "base": list(scene.robot.base),
                  "home": list(scene.robot.home)},
        "goal": None if scene.goal is None else {k: v.to_dict() for k, v in scene.goal.items()},
        "table_height": scene.table_height,
        "time_step": scene.time_step,
        "seed": scene.seed,
        **({"person": {"hand": "visible"}} if scene.hand_visible else {}),
    }
