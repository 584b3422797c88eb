"""The method interface: one small abstract base every method implements.

A method is reset once per run with the robot, its task and the start state, then
stepped: from the measured state it returns a command in the plant's input space
u = [v, omega, arm joint rates] (a holonomic base: [vx, vy, omega, arm joint rates], vx
and vy in the base frame; `robot.n_base` says how many base inputs).  It never touches
the plant, any file or the harness.
"""

from __future__ import annotations

import abc
import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

from mmbench.methods.task import Array, Task
from mmbench.robots.model import Robot

__all__ = ["Array", "Command", "Method", "Observation", "Settings", "settings_dict"]


@dataclass(frozen=True)
class Observation:
    """What a method sees at step k.

    Attributes:
        k: Step index.
        t: Time [s] of this step, k * dt.
        state: Measured state [x, y, phi, arm...] (a copy; the method may keep it).
    """

    k: int
    t: float
    state: Array


@dataclass(frozen=True)
class Command:
    """A method's output for one step.

    Attributes:
        u: Input [v [m/s], omega [rad/s], arm joint rates [rad/s]].
        info: Per-step extras for the trace (scalars only), e.g. solver iterations.
    """

    u: Array
    info: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Settings:
    """Base of every method's settings: a frozen dataclass of scalars with defaults."""


class Method(abc.ABC):
    """Base class of every method.

    Subclasses set `Settings` to a frozen dataclass (scalar fields with defaults) and
    implement `reset` and `step`.  Work that can be done once (building a solver,
    allocating buffers) belongs in `reset`: it is timed apart from the steps.

    `base_types` names the robot bases the method drives (keys of
    `robots.spec.BASE_TYPES`); `bench check` runs it on a shipped robot of each.  A method
    whose model holds for one base only lists that one (and raises `OutOfDomain` in
    `reset` on any other).
    """

    Settings: ClassVar[type[Any]] = Settings
    base_types: ClassVar[tuple[str, ...]] = ("diff_drive", "holonomic")

    def __init__(self, settings: Any | None = None) -> None:
        self.settings = settings if settings is not None else self.Settings()

    @abc.abstractmethod
    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        """Prepare a run of `task` on `robot` from start state `state`."""

    @abc.abstractmethod
    def step(self, obs: Observation) -> Command:
        """Command for step `obs.k` at time `obs.t`; the task given to `reset` holds
        the reference (readable at any time) and the obstacles."""


def settings_dict(settings: Any) -> dict[str, Any]:
    return dataclasses.asdict(settings)
