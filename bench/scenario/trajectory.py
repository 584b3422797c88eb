"""Reference trajectories of the end-effector position in the world frame.

A path (line, circle, waypoints) is parametrised by arc length; a timing law maps time
to arc length.  `Reference.position(t)` and `Reference.velocity(t)` accept any time,
including times ahead of now (MPC reads the horizon) and past the end (hold the goal).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

TRAJECTORY_KINDS = ("line", "circle", "waypoints")
TIMINGS = ("uniform", "min_jerk")


@dataclass(frozen=True)
class Line:
    start: tuple[float, float, float]
    end: tuple[float, float, float]

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.subtract(self.end, self.start)))

    @cached_property
    def _a_u(self) -> tuple[Array, Array]:
        a, b = np.asarray(self.start, dtype=float), np.asarray(self.end, dtype=float)
        return a, (b - a) / max(self.length, 1e-300)

    def point(self, s: Array) -> Array:
        a, u = self._a_u
        return a + np.multiply.outer(s, u)

    def point1(self, s: float) -> Array:
        a, u = self._a_u
        return a + s * u

    def tangent(self, s: Array) -> Array:
        a, b = np.asarray(self.start), np.asarray(self.end)
        u = (b - a) / max(self.length, 1e-300)
        return np.broadcast_to(u, (*np.shape(s), 3)).copy()


@dataclass(frozen=True)
class Circle:
    """Horizontal circle, counter-clockwise seen from above."""

    center: tuple[float, float, float]
    radius: float
    start_angle: float = 0.0
    turns: float = 1.0

    @property
    def length(self) -> float:
        return 2.0 * np.pi * self.radius * self.turns

    def point(self, s: Array) -> Array:
        a = self.start_angle + np.asarray(s) / self.radius
        c = np.asarray(self.center)
        out = np.empty((*np.shape(a), 3))
        out[..., 0] = c[0] + self.radius * np.cos(a)
        out[..., 1] = c[1] + self.radius * np.sin(a)
        out[..., 2] = c[2]
        return out

    def point1(self, s: float) -> Array:
        a = self.start_angle + s / self.radius
        c = self.center
        return np.array([c[0] + self.radius * math.cos(a), c[1] + self.radius * math.sin(a), c[2]])

    def tangent(self, s: Array) -> Array:
        a = self.start_angle + np.asarray(s) / self.radius
        out = np.zeros((*np.shape(a), 3))
        out[..., 0] = -np.sin(a)
        out[..., 1] = np.cos(a)
        return out


@dataclass(frozen=True)
class Waypoints:
    """Piecewise-linear path through the points."""

    points: tuple[tuple[float, float, float], ...]

    @cached_property
    def _cum(self) -> Array:
        seg = np.linalg.norm(np.diff(np.asarray(self.points), axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def length(self) -> float:
        return float(self._cum[-1])

    def _segment(self, s: Array) -> tuple[npt.NDArray[np.intp], Array]:
        cum = self._cum
        idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(cum) - 2)
        return idx, cum

    def point(self, s: Array) -> Array:
        p = np.asarray(self.points)
        s = np.asarray(s, dtype=float)
        idx, cum = self._segment(s)
        seglen = cum[idx + 1] - cum[idx]
        frac = np.where(seglen > 0, (s - cum[idx]) / np.where(seglen > 0, seglen, 1.0), 0.0)
        frac = np.clip(frac, 0.0, 1.0)
        return p[idx] + (p[idx + 1] - p[idx]) * frac[..., None]

    @cached_property
    def _cum_list(self) -> list[float]:
        return [float(c) for c in self._cum]

    def point1(self, s: float) -> Array:
        cum = self._cum_list
        i = min(max(bisect.bisect_right(cum, s) - 1, 0), len(cum) - 2)
        seg = cum[i + 1] - cum[i]
        frac = min(max((s - cum[i]) / seg, 0.0), 1.0) if seg > 0 else 0.0
        a, b = self.points[i], self.points[i + 1]
        return np.array([a[j] + (b[j] - a[j]) * frac for j in range(3)])

    def tangent(self, s: Array) -> Array:
        p = np.asarray(self.points)
        idx, _ = self._segment(np.asarray(s, dtype=float))
        d = p[idx + 1] - p[idx]
        n = np.linalg.norm(d, axis=-1, keepdims=True)
        return d / np.where(n > 0, n, 1.0)


Path = Line | Circle | Waypoints


@dataclass(frozen=True)
class Reference:
    """Desired end-effector position p(t) [m] and velocity [m/s], world frame."""

    path: Path
    duration: float
    timing: str = "uniform"

    def _progress(self, t: npt.ArrayLike) -> tuple[Array, Array]:
        """Arc length s(t) [m] and its rate [m/s]; held at the ends outside [0, T]."""
        T = self.duration
        L = self.path.length
        tau = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)
        inside = (np.asarray(t) >= 0.0) & (np.asarray(t) <= T)
        if self.timing == "uniform":
            s, ds = L * tau, np.where(inside, L / T, 0.0)
        else:  # min_jerk
            s = L * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
            ds = np.where(inside, L / T * (30 * tau**2 - 60 * tau**3 + 30 * tau**4), 0.0)
        return s, ds

    @cached_property
    def _length(self) -> float:
        return self.path.length

    def position(self, t: npt.ArrayLike) -> Array:
        if isinstance(t, float | int):  # the per-step hot path: plain floats, no broadcasting
            tau = min(max(t / self.duration, 0.0), 1.0)
            if self.timing != "uniform":
                tau = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
            return self.path.point1(self._length * tau)
        s, _ = self._progress(t)
        return self.path.point(s)

    def velocity(self, t: npt.ArrayLike) -> Array:
        s, ds = self._progress(t)
        return self.path.tangent(s) * np.asarray(ds)[..., None]

    def initial_direction(self) -> Array:
        """Unit direction of the first motion (tangent at s = 0)."""
        return self.path.tangent(np.asarray(0.0))
