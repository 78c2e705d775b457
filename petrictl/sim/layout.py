"""Where things stand and where a block can go: geometry over a source of object poses.

The robot's skills need the same questions answered whatever tells them where the objects
are: where would this block rest on those supports, is that spot free, what is in the way,
what rests on this block, is it still in the workspace. :class:`Layout` answers them from
two primitives, :meth:`Layout.pose` and :meth:`Layout.aabb`, which a subclass gives:

- :class:`petrictl.sim.world.World` from the simulator's ground truth (set-up, the person,
  ``--sense truth``);
- :class:`petrictl.sim.belief.Belief` from what the camera saw (``--sense camera``), so the
  arm acts on perceived poses and a camera error can become a manipulation error.

The sizes of the objects come from the scene (the robot knows what it handles); only
where they are comes from the pose source.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from petrictl.errors import InputError
from petrictl.scenario.scene import Placement, Scene

__all__ = ["FREE_MARGIN", "Layout", "quat_from_yaw", "rects_overlap", "yaw_of"]

#: Room left around a block put down beside another (m): the robot's fingers fit in it.
FREE_MARGIN = 0.035
#: A block counts as resting on another when its bottom is within this of the other's top.
REST_GAP = 0.01


def quat_from_yaw(yaw_rad: float) -> np.ndarray:
    """The quaternion (x, y, z, w) of a rotation by ``yaw_rad`` about +z."""
    return np.array([0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0)])


def yaw_of(quat: Sequence[float]) -> float:
    """The rotation about +z (radians) of a quaternion (x, y, z, w)."""
    x, y, z, w = (float(q) for q in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def rects_overlap(c1: np.ndarray, h1: np.ndarray, yaw1: float,
                  c2: np.ndarray, h2: np.ndarray, yaw2: float) -> bool:
    """Whether two rectangles (centre, half sizes, yaw) overlap (separating axis test)."""
    axes = []
    for yaw in (yaw1, yaw2):
        axes += [np.array([math.cos(yaw), math.sin(yaw)]),
                 np.array([-math.sin(yaw), math.cos(yaw)])]
    d = np.asarray(c2, float) - np.asarray(c1, float)

    def reach(h: np.ndarray, yaw: float, axis: np.ndarray) -> float:
        ux = np.array([math.cos(yaw), math.sin(yaw)])
        uy = np.array([-math.sin(yaw), math.cos(yaw)])
        return h[0] * abs(float(ux @ axis)) + h[1] * abs(float(uy @ axis))

    return all(abs(float(d @ ax)) < reach(h1, yaw1, ax) + reach(h2, yaw2, ax) for ax in axes)


class Layout:
    """Placement geometry over :meth:`pose` / :meth:`aabb`, which a subclass provides."""

    scene: Scene

    # ----- what a subclass gives ------------------------------------------------------------
    @property
    def object_names(self) -> tuple[str, ...]:
        return self.scene.object_names

    def half_extents(self, name: str) -> np.ndarray:
        """Half the object's size (x, y, z) in its own frame (from the scene)."""
        return np.asarray(self.scene.object(name).size, float) / 2.0

    def located(self, name: str) -> bool:
        """Whether the source knows where ``name`` is (a camera may not see it)."""
        return True

    def located_names(self) -> list[str]:
        """The objects whose pose is known, in scene order."""
        return [n for n in self.object_names if self.located(n)]

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Position and quaternion (x, y, z, w) of one object."""
        raise NotImplementedError

    def aabb(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box (min xyz, max xyz) of one object."""
        raise NotImplementedError

    # ----- derived --------------------------------------------------------------------------
    def top_z(self, name: str) -> float:
        """Height of the object's highest point."""
        return float(self.aabb(name)[1][2])

    def footprint(self, name: str) -> tuple[np.ndarray, np.ndarray, float]:
        """The object's rectangle on the table plane: centre xy, half sizes, yaw (radians)."""
        pos, q = self.pose(name)
        return pos[:2].copy(), self.half_extents(name)[:2].copy(), yaw_of(q)

    def resting_on(self, name: str) -> list[str]:
        """The objects standing on ``name``: their bottom within :data:`REST_GAP` of its
        top, their footprint over its footprint, their centre higher than its centre."""
        top, (c, h, y) = self.top_z(name), self.footprint(name)
        z = self.pose(name)[0][2]
        out = []
        for n in self.located_names():
            if n == name:
                continue
            lo = self.aabb(n)[0]
            if abs(lo[2] - top) <= REST_GAP and self.pose(n)[0][2] > z \
                    and rects_overlap(c, h, y, *self.footprint(n)):
                out.append(n)
        return out

    def placement_pose(self, name: str, placement: Placement, *, clearance: float = 0.0,
                       free_spot: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Where ``name`` would rest for ``placement``, from the supports' poses: xy from
        :meth:`Scene.target_xy` (plus the deliberate offset), z on top of the highest
        support (or the table), yaw from the placement (degrees).

        On the table, when another object already stands on the region's centre, the
        nearest free spot inside the region is taken instead (``free_spot``; not for a
        deliberate offset), so two blocks put in one region stand side by side.
        """
        if placement.at not in self.scene.regions:
            raise InputError(f"unknown region {placement.at!r}", source=self.scene.source)
        supports = [s for s in placement.on if s != name]
        for s in supports:
            if s not in self.object_names:
                raise InputError(f"unknown support object {s!r}", source=self.scene.source)
        sxy = [self.pose(s)[0][:2] for s in supports]
        x, y = self.scene.target_xy(placement, sxy)
        yaw = math.radians(placement.yaw)
        if free_spot and not supports and placement.offset == (0.0, 0.0):
            x, y = self.free_spot(name, placement.at, (x, y), yaw)
        base = max((self.top_z(s) for s in supports), default=self.scene.table_height)
        z = base + self.half_extents(name)[2] + clearance
        return np.array([x, y, z]), quat_from_yaw(yaw)

    def free_spot(self, name: str, region: str, xy: Sequence[float], yaw: float,
                  margin: float = FREE_MARGIN) -> tuple[float, float]:
        """``xy`` when ``name`` (turned by ``yaw``) fits there with ``margin`` to every
        other object standing on the table; else the nearest spot that fits inside the
        region (rings of 1 cm, every 30 degrees), with less room when the margin fits
        nowhere, else ``xy`` itself. The margin leaves room for the robot's fingers
        between neighbours."""
        spot = self.find_free_spot(name, region, xy, yaw, margin)
        return (float(xy[0]), float(xy[1])) if spot is None else spot

    def find_free_spot(self, name: str, region: str, xy: Sequence[float], yaw: float,
                       margin: float = FREE_MARGIN) -> tuple[float, float] | None:
        """Like :meth:`free_spot`, but None when nothing fits in the region."""
        reg = self.scene.regions[region]
        half = self.half_extents(name)[:2]
        top = self.scene.table_height + 2 * self.half_extents(name)[2]
        others = [self.footprint(n) for n in self.located_names() if n != name
                  and self.aabb(n)[0][2] < top and self.aabb(n)[1][2] > self.scene.table_height]
        if not others:
            return float(xy[0]), float(xy[1])
        centre = np.asarray(xy, float)
        candidates = [centre]
        for r in np.arange(0.01, reg.radius + 1e-9, 0.01):
            for a in np.radians(np.arange(0, 360, 30)):
                c = centre + r * np.array([math.cos(a), math.sin(a)])
                if math.dist(c, reg.center) <= reg.radius:
                    candidates.append(c)
        # the full margin if it fits anywhere in the region, else less room
        for room in sorted({margin, min(margin, 0.02), min(margin, 0.01), 0.003}, reverse=True):
            for c in candidates:
                if not any(rects_overlap(c, half + room, yaw, oc, oh, oy)
                           for oc, oh, oy in others):
                    return float(c[0]), float(c[1])
        return None

    def blocking(self, name: str, xy: Sequence[float], yaw: float,
                 supports: Sequence[str] = ()) -> list[str]:
        """The objects in the way of ``name`` put down at ``xy`` turned by ``yaw`` on
        ``supports`` (or the table): those, other than the supports, whose footprint
        overlaps it and that reach above the supports' top."""
        half = self.half_extents(name)[:2]
        base = max((self.top_z(s) for s in supports), default=self.scene.table_height)
        top = base + 2 * self.half_extents(name)[2]
        out = []
        for n in self.located_names():
            if n == name or n in supports:
                continue
            lo, hi = self.aabb(n)
            if hi[2] > base + 0.005 and lo[2] < top:
                oc, oh, oy = self.footprint(n)
                if rects_overlap(np.asarray(xy, float), half, yaw, oc, oh, oy):
                    out.append(n)
        return out

    def workspace_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The xy box (min, max) that counts as the workspace: the regions plus 15 cm."""
        c = np.array([r.center for r in self.scene.regions.values()], float)
        rad = max(r.radius for r in self.scene.regions.values())
        return c.min(axis=0) - rad - 0.15, c.max(axis=0) + rad + 0.15

    def in_workspace(self, name: str) -> bool:
        """Whether object ``name`` is on or above the table inside the workspace box."""
        pos, _ = self.pose(name)
        lo, hi = self.workspace_bounds()
        return bool(np.all(pos[:2] >= lo) and np.all(pos[:2] <= hi)
                    and pos[2] > self.scene.table_height - 0.01)
