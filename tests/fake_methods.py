"""Methods that misbehave on purpose, for the runner's failure handling tests."""

import time
from dataclasses import dataclass

import numpy as np

from mmbench.methods.base import Command, Method, Settings


@dataclass(frozen=True)
class FakeSettings(Settings):
    fail_at: int = 50


class Boom(Method):
    """Moves a little, then raises mid-run."""

    Settings = FakeSettings

    def reset(self, robot, task, state):
        self.nu = robot.nu

    def step(self, obs):
        if obs.k == self.settings.fail_at:
            raise RuntimeError("boom")
        return Command(np.zeros(self.nu))


class NanCommand(Boom):
    def step(self, obs):
        u = np.zeros(self.nu)
        if obs.k >= self.settings.fail_at:
            u[0] = np.nan
        return Command(u)


class BareArray(Boom):
    """Returns an ndarray instead of a Command (a common slip in a user's first method)."""

    def step(self, obs):
        return np.zeros(self.nu)


class BadInfo(Boom):
    def step(self, obs):
        return Command(np.zeros(self.nu), info=None)


class OddStatus(Boom):
    def step(self, obs):
        from mmbench.methods.errors import MethodFailure

        raise MethodFailure("exploded", "not a runs.csv status")


class Recorder(Boom):
    """Keeps what the runner handed it, so a test can check the method's view."""

    seen: list = []

    def reset(self, robot, task, state):
        super().reset(robot, task, state)
        Recorder.seen.append(task)

    def step(self, obs):
        return Command(np.zeros(self.nu))


@dataclass(frozen=True)
class SleepSettings(Settings):
    sleep_ms: float = 0.0


class Sleeper(Method):
    """Holds still, taking `sleep_ms` per step: a known step time."""

    Settings = SleepSettings

    def reset(self, robot, task, state):
        self.nu = robot.nu

    def step(self, obs):
        if self.settings.sleep_ms:
            time.sleep(self.settings.sleep_ms / 1e3)
        return Command(np.zeros(self.nu))
