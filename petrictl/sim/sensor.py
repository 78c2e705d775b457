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
Drawing fresh Gaussian noise for every pixel of every frame would cost more than perceiving
the frame, so each frame's noise is a window, at a random offset, into a bank of
:data:`BANK_FRAMES` frames' worth of noise drawn once (a frame's noise is then independent
of its pixels and of the previous frame's, though not of every earlier frame's).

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

__all__ = ["EDGE_JUMP", "MOVED_DEPTH", "MOVED_PIXELS", "SensorNoise", "frames_differ"]

#: Image differencing: a pixel whose depth changed by more than this (m) between two
#: frames saw something move (over 4 standard deviations of the difference of two
#: ``realistic`` frames at the table, so noise alone almost never passes it) ...
MOVED_DEPTH = 0.015
#: ... and a frame pair differs when more pixels than this did (a 5 cm block a metre away
#: covers about 170; one moving 1.5 cm changes some 40 along its edges).
MOVED_PIXELS = 25

#: A depth jump (metres) between neighbouring pixels that counts as an edge.
EDGE_JUMP = 0.01
#: How many frames' worth of noise the bank holds.
BANK_FRAMES = 8


class SensorNoise:
    """Applies ``noise`` to frames, drawing from a generator seeded by ``noise.seed`` and
    ``seed`` (the world's), one frame after another."""

    def __init__(self, noise: CameraNoise, seed: int = 0):
        self.noise = noise
        self.rng = np.random.default_rng([int(noise.seed), int(seed) & 0xFFFFFFFF])
        self._normal: np.ndarray | None = None
        self._uniform: np.ndarray | None = None
        self._rgb_noise: np.ndarray | None = None  # whole grey levels, int16

    def _window(self, kind: str, shape: tuple[int, ...]) -> np.ndarray:
        """``shape`` values from the bank of ``kind`` (``normal`` or ``uniform``), at a
        random offset (the bank is drawn on first use, for the frame size seen)."""
        size = int(np.prod(shape))
        bank = self._normal if kind == "normal" else self._uniform
        if bank is None or len(bank) < 2 * size:
            n = BANK_FRAMES * size
            bank = (self.rng.standard_normal(n, dtype=np.float32) if kind == "normal"
                    else self.rng.random(n, dtype=np.float32))
            if kind == "normal":
                self._normal = bank
            else:
                self._uniform = bank
        start = int(self.rng.integers(0, len(bank) - size + 1))
        return bank[start:start + size].reshape(shape)

    def apply(self, rgb: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rgb, depth)`` as the sensor returns them: the inputs themselves when it is
        clean, new arrays otherwise (the inputs are never changed)."""
        if self.noise.clean:
            return rgb, depth
        return self._colour(rgb), self._depth(depth)

    def _colour(self, rgb: np.ndarray) -> np.ndarray:
        import cv2

        n, rng = self.noise, self.rng
        out = rgb
        if n.lighting:  # one gain and tint per frame: a look-up table per channel
            gain = 1.0 + rng.uniform(-n.lighting, n.lighting)
            tint = 1.0 + rng.uniform(-n.lighting / 3, n.lighting / 3, size=3)
            levels = np.arange(256, dtype=np.float32)[:, None] * np.float32(gain) * tint
            lut = np.clip(levels + 0.5, 0, 255).astype(np.uint8)
            out = cv2.LUT(np.ascontiguousarray(out), lut.reshape(1, 256, 3))
        if n.rgb_sigma:
            if self._rgb_noise is None or self._rgb_noise.size < 2 * out.size:
                self._rgb_noise = np.round(self.rng.standard_normal(
                    BANK_FRAMES * out.size, dtype=np.float32) * n.rgb_sigma).astype(np.int16)
            start = int(rng.integers(0, self._rgb_noise.size - out.size + 1))
            wide = out.astype(np.int16)
            wide += self._rgb_noise[start:start + out.size].reshape(out.shape)
            out = np.clip(wide, 0, 255).astype(np.uint8)
        return out if out is not rgb else rgb.copy()

    def _depth(self, depth: np.ndarray) -> np.ndarray:
        n = self.noise
        z = depth.astype(np.float32)
        z2 = z * z
        if n.depth_sigma:
            z = z + self._window("normal", z.shape) * (np.float32(n.depth_sigma) * z2)
        if n.depth_step:
            step = np.maximum(np.float32(n.depth_step) * z2, np.float32(1e-6))
            z = np.round(z / step) * step
        if n.depth_missing:
            coin = self._window("uniform", z.shape)
            lost = coin < n.depth_missing / 2
            lost |= _edges(depth) & (coin > 0.5)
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


def frames_differ(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two depth frames (metres, 0.0 where lost) show something moving: more than
    :data:`MOVED_PIXELS` pixels with depth in both whose depth changed by more than
    :data:`MOVED_DEPTH`. A camera-only robot's way to know the world is at rest, robust
    to the sensor's noise and to its changing light (colour is not used)."""
    valid = (a > 0) & (b > 0)
    return int(np.count_nonzero(valid & (np.abs(a - b) > MOVED_DEPTH))) > MOVED_PIXELS
