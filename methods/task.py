"""The task a method is given: all it may know of the run, and nothing of the harness.

The harness builds a `Task` from its scenario (the control period, the number of steps,
the reference, the obstacles over time, the seed) and hands it to `Method.reset`.  A
method never sees the scenario file, its success thresholds or the plant (nor its
`[plant]` mismatch table).

Obstacles may move (`TaskObstacle.velocity` or `.path`).  A method reads them as they are
now, `obstacles_at(obs.t)`, each step: their position and velocity at the step's time.
Reading a later time is prediction, which only a method given a prediction setting does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from mmbench.methods.failures import FailureCounter

Array = npt.NDArray[np.float64]

__all__ = [
    "Array",
    "FailureCounter",
    "ObstacleState",
    "ReferenceLike",
    "Task",
    "TaskObstacle",
    "is_moving",
    "obstacle_motion",
]


class ReferenceLike(Protocol):
    """The desired end-effector position p(t) [m], world frame, readable at any time t
    [s]: ahead of now (an MPC reads its horizon) and past the end (it holds the goal)."""

    def position(self, t: npt.ArrayLike) -> Array:
        """p(t) [m]: shape (3,) for a scalar t, (..., 3) for an array of times."""
        ...


@dataclass(frozen=True)
class ObstacleState:
    """One obstacle at one time.

    Attributes:
        center: Sphere centre [m], world frame, shape (3,).
        radius: R_o [m].
        detection_radius: R_d = R_o + R_E [m]; inside it the end-effector's own sphere
            (radius R_E) touches the obstacle.
        velocity: Velocity of the centre [m/s], world frame, shape (3,); zeros for a
            standing obstacle.
    """

    center: Array
    radius: float
    detection_radius: float
    velocity: Array = field(default_factory=lambda: np.zeros(3))


Path4 = tuple[tuple[float, float, float, float], ...]


def is_moving(velocity: tuple[float, float, float] | None, path: Path4 | None) -> bool:
    """Whether an obstacle with this `velocity` or `path` moves at all."""
    return path is not None or (velocity is not None and any(velocity))


def obstacle_motion(
    center: tuple[float, float, float],
    velocity: tuple[float, float, float] | None,
    path: Path4 | None,
    t: npt.ArrayLike,
) -> tuple[Array, Array]:
    """Centre [m] and its velocity [m/s] at times t [s] (shape (3,) for a scalar t, (n, 3)
    for n times) of an obstacle that starts at `center` and moves at constant `velocity`,
    or along `path`, timed waypoints (t_i, x_i, y_i, z_i) with t_i increasing: linear
    between them, the first point held before t_0 and the last after the end."""
    ts = np.asarray(t, dtype=float)
    if path is not None:
        P = np.asarray(path, dtype=float)
        tk = P[:, 0]
        pos = np.stack([np.interp(ts, tk, P[:, 1 + i]) for i in range(3)], axis=-1)
        # the segment each t lies on (right-continuous at a waypoint); none outside the path
        seg = np.clip(np.searchsorted(tk, ts, side="right") - 1, 0, len(tk) - 2)
        slope = np.diff(P[:, 1:], axis=0) / np.diff(tk)[:, None]
        inside = (ts >= tk[0]) & (ts < tk[-1])
        vel = np.where(inside[..., None], slope[seg], 0.0)
        return pos, vel
    c = np.asarray(center, dtype=float)
    v = np.zeros(3) if velocity is None else np.asarray(velocity, dtype=float)
    return c + ts[..., None] * v, np.broadcast_to(v, ts.shape + (3,)).copy()


@dataclass(frozen=True)
class TaskObstacle:
    """A sphere obstacle over time.

    Attributes:
        center: Centre at t = 0 [m], world frame.
        radius: R_o [m].
        detection_radius: R_d = R_o + R_E [m].
        velocity: Constant velocity of the centre [m/s] (None: see `path`, else standing).
        path: Timed waypoints (t [s], x, y, z [m]) the centre follows (`obstacle_motion`).
    """

    center: tuple[float, float, float]
    radius: float
    detection_radius: float
    velocity: tuple[float, float, float] | None = None
    path: Path4 | None = None

    @property
    def moving(self) -> bool:
        return is_moving(self.velocity, self.path)

    def at(self, t: float) -> ObstacleState:
        """The obstacle as it is at time t [s]: its centre and velocity then."""
        if not self.moving:
            return ObstacleState(
                np.asarray(self.center, dtype=float), self.radius, self.detection_radius
            )
        c, v = obstacle_motion(self.center, self.velocity, self.path, t)
        return ObstacleState(c, self.radius, self.detection_radius, v)


@dataclass(frozen=True)
class Task:
    """What a method is asked to do in one run.

    Attributes:
        dt: Control period [s]: `step` is called at t = k dt, k = 0 .. steps - 1.
        steps: Number of control periods.
        reference: Desired end-effector position p(t) [m], world frame.
        obstacles: Sphere obstacles; `obstacles_at(t)` gives them as they are at t.
        ee_radius: R_E [m], the end-effector's own radius (the safety margin).
        seed: The run's seed, for a method that draws random numbers.
    """

    dt: float
    steps: int
    reference: ReferenceLike
    obstacles: tuple[TaskObstacle, ...] = ()
    ee_radius: float = 0.1
    seed: int = 0

    @property
    def moving_obstacles(self) -> bool:
        """Whether any obstacle moves: a method then reads them at every step."""
        return any(o.moving for o in self.obstacles)

    def obstacles_at(self, t: float) -> tuple[ObstacleState, ...]:
        """Every obstacle as it is at time t [s]."""
        return tuple(o.at(t) for o in self.obstacles)

    def obstacle_arrays(self, t: float = 0.0) -> tuple[Array, Array]:
        """Centres (m, 3) [m] and detection radii R_d (m,) [m] of the obstacles at t."""
        now = self.obstacles_at(t)
        centers = np.array([o.center for o in now], dtype=float).reshape(len(now), 3)
        return centers, np.array([o.detection_radius for o in now], dtype=float)
