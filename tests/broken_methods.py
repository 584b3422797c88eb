"""Methods that break one clause of the `Method` contract each, on purpose, for `bench
check`'s tests (tests/unit/run/test_check.py), and `Toy`, which keeps them all.

Each broken one is `Toy` with one fault: `bench check` must fail it on that clause,
with the fault as evidence.  They are named by class, `tests/broken_methods.py:Class`,
or registered for one test (`tests/unit/run/test_check.py`'s `broken` fixture).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mmbench.methods.base import Command, Method, Observation, Settings
from mmbench.methods.errors import Diverged, OutOfDomain, SolverFailure
from mmbench.methods.task import Task
from mmbench.robots.model import Robot

FAULT_AT = 10  # the step a fault shows at (past the timing's warm-up steps)


@dataclass(frozen=True)
class ToySettings(Settings):
    kp: float = 5.0  # feedback gain [1/s]
    nan_at: int = -1  # the step whose command gets a NaN (-1: none): a fault --set plants


class Toy(Method):
    """A resolved-rate tracker: the reference's velocity plus a proportional pull, through
    the Jacobian's pseudo-inverse.  Keeps every clause (with its default settings)."""

    Settings = ToySettings

    def reset(self, robot: Robot, task: Task, state: np.ndarray) -> None:
        self.robot, self.task = robot, task

    def step(self, obs: Observation) -> Command:
        p, J = self.robot.ee_position_jacobian(obs.state)
        ref, dt = self.task.reference, self.task.dt
        xd = (ref.position(obs.t + dt) - ref.position(obs.t)) / dt
        u = np.linalg.pinv(J) @ (xd + self.settings.kp * (ref.position(obs.t) - p))
        if obs.k == self.settings.nan_at:
            u[1] = np.nan
        return Command(u, info={"error_m": float(np.linalg.norm(ref.position(obs.t) - p))})


class WrongLength(Toy):
    """Drops the last arm joint's rate: u one entry short of the robot's inputs."""

    def step(self, obs: Observation) -> Command:
        return Command(super().step(obs).u[:-1])


@dataclass(frozen=True)
class NanSettings(ToySettings):
    nan_at: int = FAULT_AT


class NanCommand(Toy):
    """A NaN in the command's second entry at step `FAULT_AT`."""

    Settings = NanSettings


class LeakyReset(Toy):
    """An integral term made in the constructor and never cleared by `reset`: a reset
    instance starts from what its last run left."""

    def __init__(self, settings: ToySettings | None = None) -> None:
        super().__init__(settings)
        self.integral = np.zeros(3)

    def step(self, obs: Observation) -> Command:
        p = self.robot.ee_position(obs.state)
        self.integral += (self.task.reference.position(obs.t) - p) * self.task.dt
        _, J = self.robot.ee_position_jacobian(obs.state)
        return Command(super().step(obs).u + np.linalg.pinv(J) @ self.integral)


class LeakyClass(Toy):
    """Counts its steps in a class attribute, shared by every instance: each run sees
    how many steps ran before it in the process."""

    steps_so_far: ClassVar[int] = 0

    def step(self, obs: Observation) -> Command:
        LeakyClass.steps_so_far += 1
        cmd = super().step(obs)
        return Command(cmd.u * (1.0 + 1e-9 * LeakyClass.steps_so_far))


class Unseeded(Toy):
    """Dithers its command with a generator seeded from the OS, not from `task.seed`."""

    def reset(self, robot: Robot, task: Task, state: np.ndarray) -> None:
        super().reset(robot, task, state)
        self.rng = np.random.default_rng()

    def step(self, obs: Observation) -> Command:
        cmd = super().step(obs)
        return Command(cmd.u + 1e-6 * self.rng.standard_normal(cmd.u.shape))


class RaisesValueError(Toy):
    """Raises a ValueError, not a `MethodFailure`, at step `FAULT_AT`."""

    def step(self, obs: Observation) -> Command:
        if obs.k == FAULT_AT:
            raise ValueError(f"gain matrix singular at step {obs.k}")
        return super().step(obs)


class OpensFile(Toy):
    """Reads a file in its step at step `FAULT_AT`: outside its task."""

    def step(self, obs: Observation) -> Command:
        if obs.k == FAULT_AT:
            with open(os.devnull) as f:
                f.read()
        return super().step(obs)


class ClaimsHolonomic(Toy):
    """Claims both base types (the default) but refuses a holonomic base in `reset`."""

    def reset(self, robot: Robot, task: Task, state: np.ndarray) -> None:
        if robot.limits.base == "holonomic":
            raise OutOfDomain("a holonomic base", quantity="the robot's base")
        super().reset(robot, task, state)


class UnknownBase(Toy):
    """Claims a base type no robot has."""

    base_types = ("tracks",)


class DivergesAtOnce(Toy):
    """Raises `Diverged` at its first step, every run: it keeps the contract, honestly,
    but gives no command to check and no step to time (`lm_net_paper`'s case)."""

    def step(self, obs: Observation) -> Command:
        raise Diverged(
            f"the update blew up at step {obs.k}", quantity="the update", value=float("inf")
        )


class FailsInReset(Toy):
    """Raises `SolverFailure` in `reset` on the base types it claims: not a step-0
    divergence, a method that cannot start, so `command` fails."""

    def reset(self, robot: Robot, task: Task, state: np.ndarray) -> None:
        raise SolverFailure("the solver would not build")
