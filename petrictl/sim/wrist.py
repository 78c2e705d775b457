"""The camera on the Panda's wrist: where it looks follows from the arm's joints.

A scene may give the robot a wrist camera (``robot: {wrist_camera: {...}}``, docs/formats.md):
its intrinsics and its own noise profile (:data:`~petrictl.scenario.scene.NOISE_PROFILES`
``wrist``). It is mounted on the hand, :data:`MOUNT_BACK` behind the grasp frame along the
fingers and :data:`MOUNT_SIDE` off their axis along the hand's x, and it looks along the
fingers (the hand's z), its image's up along the hand's x. So its pose is the grasp frame's
(forward kinematics of the joints: proprioception, readable while the world is sealed)
composed with the mount: :func:`wrist_camera`. Nothing of where the objects are goes into
it, and the run's perception back-projects the wrist's depth with this pose as it does the
scene camera's.

Looking at a chosen point (:func:`look_poses`): the camera's eye is put :data:`LOOK_DISTANCE`
from it, at an elevation and an azimuth from the candidates (from the robot's side first,
low enough to see under a bar lying on two blocks), and the hand pose that puts the camera
there is the mount undone; :meth:`petrictl.sim.robot.Robot.look_at` takes the first one its
inverse kinematics reaches.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence

import numpy as np

from petrictl.scenario.scene import Camera

__all__ = ["LOOK_DISTANCE", "MOUNT_BACK", "MOUNT_SIDE", "hand_for_camera", "look_poses",
           "quat_matrix", "wrist_camera"]

#: The camera sits this far (m) behind the grasp frame, along the fingers (on the hand) ...
MOUNT_BACK = 0.10
#: ... and this far (m) off the fingers' axis, along the hand's x.
MOUNT_SIDE = 0.06
#: How far (m) the eye is put from the point it looks at.
LOOK_DISTANCE = 0.34
#: Where the eye may be put around the point: (elevation, azimuth offset) in degrees, tried
#: in turn; azimuth 0 is from the robot's side (the point seen from the robot's base).
LOOK_CANDIDATES: tuple[tuple[float, float], ...] = (
    (32.0, 0.0), (32.0, 30.0), (32.0, -30.0), (45.0, 0.0), (45.0, 55.0), (45.0, -55.0),
    (60.0, 0.0))


def quat_matrix(q: Sequence[float]) -> np.ndarray:
    """The rotation matrix of a unit quaternion ``(x, y, z, w)``."""
    x, y, z, w = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _matrix_quat(r: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion ``(x, y, z, w)`` of a rotation matrix (Shepperd's method)."""
    t = float(np.trace(r))
    if t > 0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4)
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        v = [0.0, 0.0, 0.0]
        v[i] = s / 4
        v[j] = (r[j, i] + r[i, j]) / s
        v[k] = (r[k, i] + r[i, k]) / s
        q = (v[0], v[1], v[2], (r[k, j] - r[j, k]) / s)
    n = math.sqrt(sum(c * c for c in q))
    return tuple(float(c) / n for c in q)  # type: ignore[return-value]


def wrist_camera(spec: Camera, hand_pos: Sequence[float], hand_quat: Sequence[float]
                 ) -> Camera:
    """The wrist camera ``spec`` (its intrinsics and noise) placed by the grasp frame's pose
    (``hand_pos``, ``hand_quat`` xyzw): eye at the mount, looking along the fingers."""
    r = quat_matrix(hand_quat)
    eye = np.asarray(hand_pos, float) + r @ np.array([MOUNT_SIDE, 0.0, -MOUNT_BACK])
    target = eye + r[:, 2] * LOOK_DISTANCE
    return dataclasses.replace(spec, eye=_t(eye), target=_t(target), up=_t(r[:, 0]))


def hand_for_camera(eye: Sequence[float], target: Sequence[float]
                    ) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The grasp frame's pose ``(position, quaternion xyzw)`` that puts the wrist camera's
    eye at ``eye`` looking at ``target``, its image upright (the hand's x as near the world's
    up as the view allows): :func:`wrist_camera` undone."""
    e, t = np.asarray(eye, float), np.asarray(target, float)
    z = (t - e) / np.linalg.norm(t - e)
    up = np.array([0.0, 0.0, 1.0])
    x = up - float(up @ z) * z
    if np.linalg.norm(x) < 1e-6:  # looking straight down: the image's up towards +x
        x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.column_stack([x, y, z])
    return e - r @ np.array([MOUNT_SIDE, 0.0, -MOUNT_BACK]), _matrix_quat(r)


def look_poses(point: Sequence[float], base: Sequence[float]
               ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Eye positions to look at ``point`` from, with the point: ``(eye, point)`` for each
    of :data:`LOOK_CANDIDATES`, the azimuth measured from the robot's ``base``."""
    p = np.asarray(point, float)
    home = math.atan2(float(base[1]) - p[1], float(base[0]) - p[0])
    for elevation, offset in LOOK_CANDIDATES:
        el, az = math.radians(elevation), home + math.radians(offset)
        d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        yield p + LOOK_DISTANCE * d, p


def _t(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))
