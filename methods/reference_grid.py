"""The reference sampled once on the scenario's step grid, for methods' hot paths.

`Reference.position` costs microseconds a call; a method that needs the reference at
t and t + dt every step reads it from here instead.  Off the grid (a different
reference, or a time that is not k * dt, as `bench perf` may pass) it falls back to the
reference itself, so it is never wrong, only sometimes slower.
"""

from __future__ import annotations

import numpy as np

from mmbench.bench.scenario import Scenario
from mmbench.bench.trajectory import Reference
from mmbench.methods.base import Array, Observation


class ReferenceGrid:
    """Reference positions p(k dt) [m] and secants (p((k+1) dt) - p(k dt)) / dt [m/s]."""

    def __init__(self, scenario: Scenario) -> None:
        self.ref = scenario.reference
        self.dt = scenario.dt
        self.positions = self.ref.position(np.arange(scenario.steps + 2) * self.dt)
        self.secants = np.diff(self.positions, axis=0) / self.dt

    def _on_grid(self, obs: Observation, ref: Reference) -> bool:
        return ref is self.ref and 0 <= obs.k < len(self.secants) and obs.t == obs.k * self.dt

    def pair(self, obs: Observation, ref: Reference) -> tuple[Array, Array]:
        """Reference position [m] at t and its secant [m/s] over [t, t + dt]."""
        if self._on_grid(obs, ref):
            return self.positions[obs.k], self.secants[obs.k]
        p_ref = ref.position(obs.t)
        return p_ref, (ref.position(obs.t + self.dt) - p_ref) / self.dt

    def ahead(self, obs: Observation, ref: Reference) -> Array:
        """Reference position [m] at t + dt."""
        if self._on_grid(obs, ref):
            return self.positions[obs.k + 1]
        return ref.position(obs.t + self.dt)
