"""The reference sampled once on the task's step grid, for methods' hot paths.

`position(t)` of a reference costs microseconds a call; a method that needs the
reference at t and t + dt every step reads it from here instead.  Off the grid (a time
that is not k * dt, as `bench perf` may pass) it falls back to the reference itself, so
it is never wrong, only sometimes slower.
"""

from __future__ import annotations

import numpy as np

from mmbench.methods.base import Observation
from mmbench.methods.task import Array, Task


class ReferenceGrid:
    """Reference positions p(k dt) [m] and secants (p((k+1) dt) - p(k dt)) / dt [m/s]."""

    def __init__(self, task: Task) -> None:
        self.ref = task.reference
        self.dt = task.dt
        self.positions = self.ref.position(np.arange(task.steps + 2) * self.dt)
        self.secants = np.diff(self.positions, axis=0) / self.dt

    def _on_grid(self, obs: Observation) -> bool:
        return 0 <= obs.k < len(self.secants) and obs.t == obs.k * self.dt

    def pair(self, obs: Observation) -> tuple[Array, Array]:
        """Reference position [m] at t and its secant [m/s] over [t, t + dt]."""
        if self._on_grid(obs):
            return self.positions[obs.k], self.secants[obs.k]
        p_ref = self.ref.position(obs.t)
        return p_ref, (self.ref.position(obs.t + self.dt) - p_ref) / self.dt

    def ahead(self, obs: Observation) -> Array:
        """Reference position [m] at t + dt."""
        if self._on_grid(obs):
            return self.positions[obs.k + 1]
        return self.ref.position(obs.t + self.dt)
