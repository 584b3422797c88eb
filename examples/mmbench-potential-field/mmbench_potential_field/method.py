"""Potential field: damped least squares towards the reference plus a repulsive velocity.

The classic artificial potential field (Khatib, 1986) at the velocity level: the
end-effector's desired velocity is the reference's, plus a proportional pull towards
it, plus, inside each obstacle's detection sphere R_d = R_o + R_E, a push along the
outward normal that grows linearly from 0 at R_d to `v_push` at the safety margin's
edge, plus the obstacle's own velocity along that normal when it approaches.  Damped
least squares maps the task velocity to the plant's inputs (base and arm together).
No constraint is hard: where the pull and the push balance, the method stalls, the
weakness potential fields are known for, and what a benchmark should show.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmbench.methods.base import Command, Method, Observation
from mmbench.methods.task import Task
from mmbench.robots.model import Robot


@dataclass(frozen=True)
class Settings:
    """PotentialField's settings.

    Attributes:
        gain: Pull towards the reference [1/s].
        damping: Damping of the least squares [m].
        v_push: Repulsive speed at the safety margin's edge [m/s].
    """

    gain: float = 5.0
    damping: float = 0.05
    v_push: float = 1.0

    def __post_init__(self) -> None:
        for key in ("gain", "v_push"):
            if not getattr(self, key) >= 0:
                raise ValueError(f"{key} = {getattr(self, key)}: must be >= 0")
        if not self.damping > 0:
            raise ValueError(f"damping = {self.damping}: must be > 0")


class PotentialField(Method):
    """Artificial potential field: DLS pull to the reference, linear push off each sphere."""

    Settings = Settings
    base_types = ("diff_drive", "holonomic")

    def reset(self, robot: Robot, task: Task, state: np.ndarray) -> None:
        self.robot = robot
        self.task = task

    def push(self, p: np.ndarray, t: float) -> np.ndarray:
        """The repulsive velocity [m/s] at end-effector position `p` at time `t`."""
        v = np.zeros(3)
        for ob in self.task.obstacles_at(t):
            offset = p - ob.center
            dist = float(np.linalg.norm(offset))
            if dist >= ob.detection_radius or dist == 0.0:
                continue
            normal = offset / dist
            depth = (ob.detection_radius - dist) / (ob.detection_radius - ob.radius)
            approach = max(0.0, float(ob.velocity @ normal))
            v += (self.settings.v_push * min(depth, 1.0) + approach) * normal
        return v

    def step(self, obs: Observation) -> Command:
        s = self.settings
        p, J = self.robot.ee_position_jacobian(obs.state)
        t, dt = obs.t, self.task.dt
        p_ref = self.task.reference.position(t)
        v_ref = (self.task.reference.position(t + dt) - p_ref) / dt
        v = v_ref + s.gain * (p_ref - p) + self.push(p, t)
        u = J.T @ np.linalg.solve(J @ J.T + s.damping**2 * np.eye(3), v)
        return Command(u)
