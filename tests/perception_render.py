"""Render test frames of a scene with a few lines of PyBullet (DIRECT, TinyRenderer).

Used by the perception tests to get real rendered pictures of known poses without the
simulator's World class: boxes in the scene's colours on a plane, the scene camera.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from petrictl.scenario.scene import Scene


class BoxRenderer:
    """A PyBullet DIRECT client with the scene's boxes; :meth:`render` poses and renders."""

    def __init__(self, scene: Scene):
        import pybullet as p
        import pybullet_data

        self.p = p
        self.scene = scene
        self.cid = p.connect(p.DIRECT)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.cid)
        self.plane = p.loadURDF("plane.urdf", [0, 0, scene.table_height],
                                physicsClientId=self.cid)
        self.ids: dict[str, int] = {}
        for obj in scene.objects:
            half = [s / 2 for s in obj.size]
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half,
                                      rgbaColor=[*obj.colour, 1.0], physicsClientId=self.cid)
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.cid)
            self.ids[obj.name] = p.createMultiBody(obj.mass, col, vis, [0, 0, -1],
                                                   physicsClientId=self.cid)

    def render(self, poses: Mapping[str, tuple[Sequence[float], Sequence[float]] | None]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Place the boxes (None / missing = far away) and render (rgb, depth_m, seg)."""
        p = self.p
        for name, bid in self.ids.items():
            pose = poses.get(name)
            pos, quat = ((5.0, 5.0, -1.0), (0, 0, 0, 1)) if pose is None else pose
            p.resetBasePositionAndOrientation(bid, list(pos), list(quat),
                                              physicsClientId=self.cid)
        cam = self.scene.camera
        _, _, rgba, depth, seg = p.getCameraImage(
            cam.width, cam.height, cam.view_matrix(), cam.projection_matrix(),
            renderer=p.ER_TINY_RENDERER, physicsClientId=self.cid)
        rgb = np.asarray(rgba, np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3].copy()
        depth_m = cam.depth_to_metres(np.asarray(depth, np.float32).reshape(
            cam.height, cam.width)).astype(np.float32)
        return rgb, depth_m, np.asarray(seg).reshape(cam.height, cam.width)

    def close(self) -> None:
        """Disconnect the client."""
        self.p.disconnect(self.cid)
