"""Discrete dynamic movement primitives: the motion model of a learned transition.

A demonstrated path of the moved object (N x 3 positions over time) is summarised, per
axis, as a point attractor with a learned forcing term (Ijspeert, Nakanishi, Hoffmann,
Pastor and Schaal, "Dynamical movement primitives: learning attractor models for motor
behaviors", Neural Computation 25, 2013; the paper's reference [19] uses the same model).

For each axis::

    tau * dz/dt = alpha_z * (beta_z * (g - y) - z) + f(x)       (transformation system)
    tau * dy/dt = z
    tau * dx/dt = -alpha_x * x                                 (canonical system, x(0) = 1)
    f(x) = (sum_i psi_i(x) w_i / sum_i psi_i(x)) * x            psi_i = exp(-h_i (x - c_i)^2)

The weights ``w_i`` are fitted to the demonstration by locally weighted regression.
Spatial scaling is chosen per axis. On a *transport* axis (the demonstrated displacement
``g - y0`` is at least :data:`TRANSPORT_SHARE` of the axis's extent) the forcing term is
scaled by ``(g - y0) / (g_demo - y0_demo)``, as in the original formulation, so a carry in
the opposite direction mirrors the shape instead of overshooting. On a *shape* axis (the
vertical of a pick-and-place: it starts and ends on the table, so ``g - y0`` is about zero
and the lift is all shape) it is not scaled: scaling by a near-zero amplitude would erase
the lift. So a rollout to a new start and goal keeps the demonstrated lift in metres
while the attractor brings it to the new goal.

A rollout runs the system for the demonstrated duration and then blends out the small
remaining error over the last part of the path (the attractor has converged to within a
fraction of a millimetre by then), so it *ends exactly at the goal* -- the executor relies
on that.

>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 101)
>>> s = 10 * t**3 - 15 * t**4 + 6 * t**5
>>> path = np.stack([0.3 * s, 0 * t, 0.1 * np.sin(np.pi * s)], axis=1)
>>> dmp = DMP.fit(t, path)
>>> out = dmp.rollout((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), 101)
>>> bool(np.abs(out - path).max() < 0.005)
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from petrictl.errors import InputError

__all__ = ["DMP"]

#: Format tag stored with the model in net files.
MODEL_TYPE = "dmp"
MODEL_VERSION = 1
#: An axis whose demonstrated displacement is at least this share of its extent is scaled.
TRANSPORT_SHARE = 0.5
#: The demonstration is resampled to at least this many points for the fit.
FIT_SAMPLES = 300


@dataclass(frozen=True)
class DMP:
    """A fitted discrete DMP over ``dims`` axes (3 for positions).

    ``weights`` has shape ``(dims, n_basis)``; ``y0`` and ``goal`` are the demonstrated
    start and end; ``tau`` the demonstrated duration in seconds.
    """

    weights: np.ndarray
    centers: np.ndarray
    widths: np.ndarray
    tau: float
    y0: np.ndarray
    goal: np.ndarray
    extent: np.ndarray | None = None  # per-axis extent (max - min) of the demonstration
    alpha_z: float = 25.0
    beta_z: float = 6.25
    alpha_x: float = 4.0

    @property
    def dims(self) -> int:
        return int(self.weights.shape[0])

    @property
    def n_basis(self) -> int:
        return int(self.weights.shape[1])

    # ----- fitting ---------------------------------------------------------------------
    @classmethod
    def fit(cls, times: Sequence[float] | np.ndarray, path: Sequence[Sequence[float]] | np.ndarray,
            *, n_basis: int = 40, alpha_z: float = 25.0, alpha_x: float = 4.0) -> DMP:
        """Fit a DMP to a demonstrated ``path`` (N x dims) sampled at ``times`` (N,).

        Velocities and accelerations come from a clamped cubic spline through the samples
        (the time stamps may be uneven). Raises InputError for too short, non-finite or
        non-increasing input.
        """
        t = np.asarray(times, dtype=float).reshape(-1)
        y = np.asarray(path, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        if y.ndim != 2 or len(t) != len(y):
            raise InputError(f"motion path has shape {y.shape} but {len(t)} time stamps")
        if len(t) < 3:
            raise InputError(f"a motion needs at least 3 samples to fit a model (got {len(t)})")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
            raise InputError("motion path or times contain non-finite values")
        if np.any(np.diff(t) <= 0):
            raise InputError("motion time stamps must increase strictly")
        if n_basis < 2:
            raise InputError("a DMP needs at least 2 basis functions")
        from scipy.interpolate import CubicSpline

        t = t - t[0]
        tau = float(t[-1])
        beta_z = alpha_z / 4.0  # critically damped
        extent = np.ptp(y, axis=0)
        # velocities and accelerations from a clamped cubic spline (the demonstration starts
        # and ends at rest) on a fine grid: finite differences of a coarse sampling
        # underestimate the acceleration peaks and so the forcing term
        spline = CubicSpline(t, y, axis=0, bc_type="clamped")
        t = np.linspace(0.0, tau, max(FIT_SAMPLES, len(t)))
        y, yd, ydd = spline(t), spline(t, 1), spline(t, 2)
        x = np.exp(-alpha_x * t / tau)
        centers, widths = cls._basis(n_basis, alpha_x)
        y0, g = y[0].copy(), y[-1].copy()
        # the forcing term each sample needs: tau^2 ydd - alpha_z (beta_z (g - y) - tau yd)
        f_target = tau**2 * ydd - alpha_z * (beta_z * (g - y) - tau * yd)
        psi = np.exp(-widths[None, :] * (x[:, None] - centers[None, :]) ** 2)  # (N, B)
        # locally weighted regression, one weight per basis function and axis
        s = x  # the forcing term's gate
        num = (psi * (s[:, None] * 1.0)).T @ f_target  # (B, dims)
        den = (psi * (s[:, None] ** 2)).sum(axis=0)  # (B,)
        weights = (num / np.maximum(den, 1e-12)[:, None]).T  # (dims, B)
        return cls(weights=weights, centers=centers, widths=widths, tau=tau, y0=y0, goal=g,
                   extent=extent, alpha_z=float(alpha_z), beta_z=float(beta_z),
                   alpha_x=float(alpha_x))

    @staticmethod
    def _basis(n_basis: int, alpha_x: float) -> tuple[np.ndarray, np.ndarray]:
        """Centres spread evenly in time (so exponentially in x) and matching widths."""
        c = np.exp(-alpha_x * np.linspace(0.0, 1.0, n_basis))
        d = np.diff(c)
        h = 1.0 / np.concatenate([d, d[-1:]]) ** 2
        return c, h

    # ----- using -----------------------------------------------------------------------
    def forcing(self, x: np.ndarray) -> np.ndarray:
        """The forcing term f(x) for phases ``x`` (M,), shape (M, dims)."""
        x = np.asarray(x, dtype=float).reshape(-1)
        psi = np.exp(-self.widths[None, :] * (x[:, None] - self.centers[None, :]) ** 2)
        return (psi @ self.weights.T) / np.maximum(psi.sum(axis=1), 1e-12)[:, None] * x[:, None]

    def rollout(self, start: Sequence[float] | np.ndarray, goal: Sequence[float] | np.ndarray,
                n: int, *, duration: float | None = None, substeps: int = 20) -> np.ndarray:
        """Generate ``n`` waypoints (n x dims) from ``start`` to ``goal`` with the learned shape.

        The first waypoint is ``start`` and the last is ``goal`` exactly; ``duration``
        (default: the demonstrated one) only changes the time scale, not the shape.
        """
        if n < 2:
            raise InputError(f"a rollout needs at least 2 waypoints (got {n})")
        y = np.asarray(start, dtype=float).reshape(-1).copy()
        g = np.asarray(goal, dtype=float).reshape(-1)
        if len(y) != self.dims or len(g) != self.dims:
            raise InputError(f"start and goal must have {self.dims} coordinates")
        tau = float(duration) if duration else self.tau
        if tau <= 0:
            raise InputError("duration must be positive")
        y_start = y.copy()
        z = np.zeros(self.dims)
        out = np.empty((n, self.dims))
        out[0] = y
        dt = tau / (n - 1) / substeps
        # the phase is known in closed form, so the forcing term is computed in one go
        steps = (n - 1) * substeps
        phase = np.exp(-self.alpha_x * (np.arange(steps) * dt) / tau)
        force = self.forcing(phase) * self.scale(y_start, g)[None, :]
        for k in range(steps):
            zd = (self.alpha_z * (self.beta_z * (g - y) - z) + force[k]) / tau
            y = y + z / tau * dt
            z = z + zd * dt
            if (k + 1) % substeps == 0:
                out[(k + 1) // substeps] = y
        # blend out the small residual (the attractor's lag) so the path ends at the goal
        residual = g - out[-1]
        ramp = np.linspace(0.0, 1.0, n)
        blend = 10 * ramp**3 - 15 * ramp**4 + 6 * ramp**5
        out += blend[:, None] * residual[None, :]
        out[0] = y_start
        out[-1] = g
        return out

    def scale(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The per-axis spatial scaling of the forcing term for a new start and goal."""
        amp = self.goal - self.y0
        out = np.ones(self.dims)
        if self.extent is None:
            return out
        transport = np.abs(amp) >= TRANSPORT_SHARE * np.maximum(self.extent, 1e-9)
        transport &= np.abs(amp) > 1e-6
        new = np.asarray(goal, float) - np.asarray(start, float)
        out[transport] = new[transport] / amp[transport]
        return out

    def reproduce(self, n: int) -> np.ndarray:
        """The rollout between the demonstrated start and goal (for checking the fit)."""
        return self.rollout(self.y0, self.goal, n)

    # ----- storage ---------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain lists and numbers, as stored in ``Transition.motion`` of a net file."""
        return {
            "type": MODEL_TYPE,
            "version": MODEL_VERSION,
            "tau": round(self.tau, 6),
            "alpha_z": self.alpha_z,
            "beta_z": self.beta_z,
            "alpha_x": self.alpha_x,
            "start": [round(float(v), 6) for v in self.y0],
            "goal": [round(float(v), 6) for v in self.goal],
            "extent": None if self.extent is None else [round(float(v), 6)
                                                        for v in self.extent],
            # one row per basis function, one column per axis (short rows read well in YAML)
            "weights": [[round(float(v), 5) for v in row] for row in self.weights.T],
        }

    @classmethod
    def from_data(cls, data: Mapping[str, Any]) -> DMP:
        """Rebuild from :meth:`to_dict` (InputError naming what is wrong)."""
        if not isinstance(data, Mapping) or data.get("type") != MODEL_TYPE:
            raise InputError("motion model is not a DMP (expected type: dmp)")
        try:
            weights = np.asarray(data["weights"], dtype=float).T
            tau = float(data["tau"])
            y0 = np.asarray(data["start"], dtype=float)
            goal = np.asarray(data["goal"], dtype=float)
            alpha_z = float(data.get("alpha_z", 25.0))
            beta_z = float(data.get("beta_z", alpha_z / 4.0))
            alpha_x = float(data.get("alpha_x", 4.0))
            extent = data.get("extent")
            extent = None if extent is None else np.asarray(extent, dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"bad DMP motion model: {exc}") from None
        if weights.ndim != 2 or weights.shape[1] < 2 or tau <= 0:
            raise InputError("bad DMP motion model: weights must be basis x dims, tau > 0")
        if y0.shape != (weights.shape[0],) or goal.shape != (weights.shape[0],):
            raise InputError("bad DMP motion model: start/goal do not match the weights")
        if not (np.all(np.isfinite(weights)) and np.isfinite(tau)):
            raise InputError("bad DMP motion model: non-finite numbers")
        if extent is not None and extent.shape != y0.shape:
            raise InputError("bad DMP motion model: extent does not match the weights")
        centers, widths = cls._basis(weights.shape[1], alpha_x)
        return cls(weights=weights, centers=centers, widths=widths, tau=tau, y0=y0, goal=goal,
                   extent=extent, alpha_z=alpha_z, beta_z=beta_z, alpha_x=alpha_x)
