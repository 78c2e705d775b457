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
from petrictl.scenario.scene import Placement, Scene, SceneObject

__all__ = ["FREE_MARGIN", "LYING", "Layout", "quat_from_yaw", "quat_mul", "rects_overlap", "yaw_of"]

#: Room left around a block put down beside another (m): the robot's fingers fit in it.
FREE_MARGIN = 0.035
#: A block counts as resting on another when its bottom is within this of the other's top.
REST_GAP = 0.01


#: The turn that topples an object onto its side: a quarter turn about its x axis.
LYING = np.array([math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4)])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The quaternion product ``a * b`` (x, y, z, w): ``b`` first, then ``a``."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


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


#: Room (m) a placement in a container leaves between the object and the walls: more than
#: the lowering's check keeps (the robot's ``LOWER_MARGIN``, 3 mm), for a camera's error.
WALL_ROOM = 0.007


def _fits(container: SceneObject, local: Sequence[float], reach: Sequence[float]) -> bool:
    """Whether a footprint reaching ``reach`` (x, y) from ``local`` (in the container's
    frame) lies over its inner floor, :data:`WALL_ROOM` clear of the walls."""
    if container.shape == "bowl":
        return container.inside_footprint((math.hypot(*local) + max(reach), 0.0), -WALL_ROOM)
    return container.inside_footprint((abs(local[0]) + reach[0], abs(local[1]) + reach[1]),
                                      -WALL_ROOM)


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
        yaw = math.radians(placement.yaw)
        if placement.inside is not None:
            x, y, base = self._in_container(name, placement, sxy, yaw, free_spot)
        else:
            x, y = self.scene.target_xy(placement, sxy)
            if free_spot and not supports and placement.offset == (0.0, 0.0):
                x, y = self.free_spot(name, placement.at, (x, y), yaw)
            base = self.scene.table_height
        base = max([self.top_z(s) for s in supports] + [base])
        half = self.half_extents(name)
        if placement.pose == "lying":  # toppled onto its side: the body's y axis is up
            z = base + half[1] + clearance
            return np.array([x, y, z]), quat_mul(quat_from_yaw(yaw), LYING)
        z = base + half[2] + clearance
        return np.array([x, y, z]), quat_from_yaw(yaw)

    def floor_top(self, container: str) -> float:
        """Height of a container's floor top, as it stands (upright) in the pose source."""
        obj = self.scene.object(container)
        return float(self.pose(container)[0][2] - self.half_extents(container)[2]
                     + obj.floor_top)

    def _in_container(self, name: str, placement: Placement, sxy: Sequence[np.ndarray],
                      yaw: float, free_spot: bool) -> tuple[float, float, float]:
        """``(x, y, floor top)`` for ``name`` put in ``placement.inside``: the mean of its
        supports inside; else the centre of ``placement.at`` when that is a cell of the
        container (:meth:`cell_in`: a grid position inside a tray); else the container's
        centre or, when something already stands there, the nearest spot over the floor
        that fits it (plus the offset)."""
        box = str(placement.inside)
        if box not in self.object_names or not self.scene.object(box).container:
            raise InputError(f"{box!r} is not a container of the scene",
                             source=self.scene.source)
        cell = self.cell_in(box, placement.at)
        centre = self.pose(box)[0][:2] if cell is None else np.asarray(cell, float)
        xy = np.mean(sxy, axis=0) if sxy else centre
        x, y = float(xy[0]) + placement.offset[0], float(xy[1]) + placement.offset[1]
        if free_spot and not sxy and cell is None and placement.offset == (0.0, 0.0):
            x, y = self.free_spot_in(name, box, yaw)
        return x, y, self.floor_top(box)

    def cell_in(self, container: str, region: str) -> tuple[float, float] | None:
        """The centre of ``region`` when it is a cell of ``container``: a region whose
        centre lies over the container's inner floor, other than the region the container
        stands in (a place in a grid inside a tray). None otherwise (the region the
        container stands in: the object goes to a free spot anywhere in it)."""
        reg = self.scene.regions.get(region)
        pos, q = self.pose(container)
        if reg is None or self.scene.region_of(pos[:2]) == region:
            return None
        c, s = math.cos(yaw_of(q)), math.sin(yaw_of(q))
        d = np.asarray(reg.center, float) - pos[:2]
        local = (c * d[0] + s * d[1], -s * d[0] + c * d[1])
        return tuple(reg.center) if self.scene.object(container).inside_footprint(local) \
            else None

    def contents(self, container: str) -> list[str]:
        """The objects in ``container``: their centre over its inner floor (in its own
        frame), their bottom below its rim and not below its floor. Empty for an object
        that is not a container."""
        obj = self.scene.object(container)
        if not obj.container or not self.located(container):
            return []
        pos, q = self.pose(container)
        rim, bottom = self.top_z(container), pos[2] - self.half_extents(container)[2]
        c, s = math.cos(yaw_of(q)), math.sin(yaw_of(q))
        out = []
        for n in self.located_names():
            if n == container:
                continue
            d = self.pose(n)[0][:2] - pos[:2]
            local = (c * d[0] + s * d[1], -s * d[0] + c * d[1])
            lo = self.aabb(n)[0][2]
            if obj.inside_footprint(local) and bottom - 0.005 <= lo < rim:
                out.append(n)
        return out

    def free_spot_in(self, name: str, container: str, yaw: float) -> tuple[float, float]:
        """The spot over ``container``'s floor nearest its centre where ``name`` (turned
        by ``yaw``) fits inside the walls beside what is in it already (rings of 5 mm,
        every 30 degrees), with :data:`FREE_MARGIN` of room to its neighbours inside for
        the fingers if that fits anywhere, else less; the centre when nothing fits."""
        obj = self.scene.object(container)
        pos, q = self.pose(container)
        cyaw = yaw_of(q)
        c, s = math.cos(cyaw), math.sin(cyaw)
        hx, hy = (float(v) for v in self.half_extents(name)[:2])
        d = yaw - cyaw  # its footprint's reach along the container's own axes
        if self.scene.object(name).round:
            reach = (hx, hx)
        else:
            reach = (abs(hx * math.cos(d)) + abs(hy * math.sin(d)),
                     abs(hx * math.sin(d)) + abs(hy * math.cos(d)))
        others = [self.footprint(n) for n in self.contents(container) if n != name]
        spots = []
        for r in np.arange(0.0, max(obj.inner) / 2 + 1e-9, 0.005):
            for a in (np.radians(np.arange(0, 360, 30)) if r else (0.0,)):
                local = (r * math.cos(a), r * math.sin(a))
                if _fits(obj, local, reach):
                    spots.append(pos[:2] + np.array([c * local[0] - s * local[1],
                                                     s * local[0] + c * local[1]]))
        for room in (FREE_MARGIN, 0.02, 0.01, 0.004):
            for xy in spots:
                if not any(rects_overlap(xy, np.array([hx, hy]) + room, yaw, oc, oh, oy)
                           for oc, oh, oy in others):
                    return float(xy[0]), float(xy[1])
        return float(pos[0]), float(pos[1])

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
                 supports: Sequence[str] = (), *, inside: str | None = None) -> list[str]:
        """The objects in the way of ``name`` put down at ``xy`` turned by ``yaw`` on
        ``supports`` (or the table, or the floor of the container ``inside``): those,
        other than the supports and that container (its walls are the lowering's to
        check), whose footprint overlaps it and that reach above the supports' top."""
        half = self.half_extents(name)[:2]
        floor = self.scene.table_height if inside is None else self.floor_top(inside)
        base = max((self.top_z(s) for s in supports), default=floor)
        top = base + 2 * self.half_extents(name)[2]
        out = []
        for n in self.located_names():
            if n in (name, inside) or n in supports:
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
