"""A camera's frames as a real RGB-D sensor gives them: noise, drifting light, lost depth.

The simulator renders perfect frames; :class:`SensorNoise` spoils them as the scene's
``camera.noise`` (:class:`~petrictl.scenario.scene.CameraNoise`) says, from a seeded
generator, so perception is tested on what a consumer depth camera really returns:

- colour: each frame's brightness is scaled by a gain in ``1 ± lighting`` with a small
  per-channel tint, then Gaussian noise of ``rgb_sigma`` is added (clipped to 0..255);
- depth: Gaussian noise of ``depth_sigma · z²`` (error grows with the square of the
  distance, as for stereo and structured light), then quantised to steps of
  ``depth_step · z²``;
- missing depth: ``0.0`` (what real drivers report) at a random ``depth_missing / 2`` of
  the pixels and at half of the pixels along depth edges (where sensors lose most).

The segmentation mask stays exact: it is the ground truth the benchmarks judge against.

>>> import numpy as np
>>> from petrictl.scenario.scene import NOISE_PROFILES
>>> noisy = SensorNoise(NOISE_PROFILES["realistic"], seed=3)
>>> rgb = np.full((4, 5, 3), 100, np.uint8); depth = np.full((4, 5), 1.0, np.float32)
>>> r, d = noisy.apply(rgb, depth)
>>> r.dtype, d.dtype, r.shape == rgb.shape, bool(np.all((d == 0) | (abs(d - 1) < 0.01)))
(dtype('uint8'), dtype('float32'), True, True)
>>> SensorNoise(NOISE_PROFILES["clean"]).apply(rgb, depth)[0] is rgb
True
"""

from __future__ import annotations

import numpy as np

from petrictl.scenario.scene import CameraNoise

__all__ = ["EDGE_JUMP", "SensorNoise"]

#: A depth jump (metres) between neighbouring pixels that counts as an edge.
EDGE_JUMP = 0.01


class SensorNoise:
    """Applies ``noise`` to frames, drawing from a generator seeded by ``noise.seed`` and
    ``seed`` (the world's), one frame after another."""

    def __init__(self, noise: CameraNoise, seed: int = 0):
        self.noise = noise
        self.rng = np.random.default_rng([int(noise.seed), int(seed) & 0xFFFFFFFF])

    def apply(self, rgb: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rgb, depth)`` as the sensor returns them (the inputs when it is clean)."""
        if self.noise.clean:
            return rgb, depth
        return self._colour(rgb), self._depth(depth)

    def _colour(self, rgb: np.ndarray) -> np.ndarray:
        n, rng = self.noise, self.rng
        out = rgb.astype(np.float32)
        if n.lighting:
            gain = 1.0 + rng.uniform(-n.lighting, n.lighting)
            tint = 1.0 + rng.uniform(-n.lighting / 3, n.lighting / 3, size=3)
            out *= np.float32(gain) * tint.astype(np.float32)
        if n.rgb_sigma:
            out += rng.standard_normal(out.shape, dtype=np.float32) * np.float32(n.rgb_sigma)
        return np.clip(out + 0.5, 0, 255).astype(np.uint8)

    def _depth(self, depth: np.ndarray) -> np.ndarray:
        n, rng = self.noise, self.rng
        z = depth.astype(np.float32)
        z2 = z * z
        if n.depth_sigma:
            z = z + rng.standard_normal(z.shape, dtype=np.float32) * np.float32(n.depth_sigma) * z2
        if n.depth_step:
            step = np.maximum(np.float32(n.depth_step) * z2, np.float32(1e-6))
            z = np.round(z / step) * step
        if n.depth_missing:
            lost = rng.random(z.shape, dtype=np.float32) < n.depth_missing / 2
            lost |= _edges(depth) & (rng.random(z.shape, dtype=np.float32) < 0.5)
            z = np.where(lost, np.float32(0.0), z)
        return z.astype(np.float32)


def _edges(depth: np.ndarray) -> np.ndarray:
    """Pixels with a neighbour (4-connected) more than :data:`EDGE_JUMP` nearer or farther."""
    out = np.zeros(depth.shape, dtype=bool)
    dy = np.abs(np.diff(depth, axis=0)) > EDGE_JUMP
    dx = np.abs(np.diff(depth, axis=1)) > EDGE_JUMP
    out[1:] |= dy
    out[:-1] |= dy
    out[:, 1:] |= dx
    out[:, :-1] |= dx
    return out
