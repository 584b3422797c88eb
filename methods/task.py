"""The task a method is given: all it may know of the run, and nothing of the harness.

The harness builds a `Task` from its scenario (the control period, the number of steps,
the reference, the obstacles over time, the seed) and hands it to `Method.reset`.  A
method never sees the scenario file, its success thresholds or the plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from mmbench.methods.failures import FailureCounter

Array = npt.NDArray[np.float64]

__all__ = ["Array", "FailureCounter", "ObstacleState", "ReferenceLike", "Task", "TaskObstacle"]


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
    """

    center: Array
    radius: float
    detection_radius: float


@dataclass(frozen=True)
class TaskObstacle:
    """A sphere obstacle over time.

    Attributes:
        center: Centre at t = 0 [m], world frame.
        radius: R_o [m].
        detection_radius: R_d = R_o + R_E [m].
    """

    center: tuple[float, float, float]
    radius: float
    detection_radius: float

    def at(self, t: float) -> ObstacleState:
        """The obstacle as it is at time t [s]."""
        return ObstacleState(np.asarray(self.center, dtype=float), self.radius,
                             self.detection_radius)  # fmt: skip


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

    def obstacles_at(self, t: float) -> tuple[ObstacleState, ...]:
        """Every obstacle as it is at time t [s]."""
        return tuple(o.at(t) for o in self.obstacles)

    def obstacle_arrays(self, t: float = 0.0) -> tuple[Array, Array]:
        """Centres (m, 3) [m] and detection radii R_d (m,) [m] of the obstacles at t."""
        now = self.obstacles_at(t)
        centers = np.array([o.center for o in now], dtype=float).reshape(len(now), 3)
        return centers, np.array([o.detection_radius for o in now], dtype=float)
