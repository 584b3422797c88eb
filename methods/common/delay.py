"""Delay compensation, as a controller that knows its actuation delay does it.

With a delay of d control periods, the command a method returns at step k acts at step
k + d, and the d commands it sent before it are still to act, in order.  So the method
plans from the state they will bring, at the time they will bring it: `ahead` predicts
that state from the measured one with the robot's own kinematic model (the plant's
exact base arc, `robots.kinematics`, and the arm integrated, each command clipped to
the robot's limits as the plant clips it), and returns the observation at the time
t + d dt (its step index k kept: the method's own count of its calls); `sent` (or `out`)
queues the command returned.  With d = 0 (every method's default) it is the
identity and keeps nothing.

The model is the nominal one: the plant's own scales and slip (`[plant]`) are not
known to the method, and noise on the measured state is carried through.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from mmbench.methods.base import Array, Command, Observation
from mmbench.robots.kinematics import nominal_step
from mmbench.robots.model import Robot

__all__ = ["DelayCompensation", "check_delay_steps"]

MAX_DELAY_STEPS = 1000  # the plant's own bound on `delay_steps`


def check_delay_steps(value: int) -> None:
    """`ValueError` unless `value` is a whole number of periods in [0, MAX_DELAY_STEPS]."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"delay_steps = {value!r}: a whole number of control periods")
    if not 0 <= value <= MAX_DELAY_STEPS:
        raise ValueError(f"delay_steps = {value}: must be in [0, {MAX_DELAY_STEPS}]")


class DelayCompensation:
    """The commands in flight, and the state and time they lead to."""

    def __init__(self, steps: int, robot: Robot, dt: float) -> None:
        check_delay_steps(steps)
        self.steps, self.robot, self.dt = steps, robot, dt
        # what the plant holds at the start: zero commands (`[plant] delay_steps`)
        self.queue: deque[Array] = deque(np.zeros(robot.nu) for _ in range(steps))

    def predict(self, state: Array) -> Array:
        """The state after the queued commands, from `state`."""
        s = np.array(state, dtype=float)
        for u in self.queue:
            s = nominal_step(self.robot.limits, s, u, self.dt)
        return s

    def ahead(self, obs: Observation) -> Observation:
        """The observation the command planned now acts on: the time d periods on and
        the predicted state (the step index kept); `obs` itself without a delay."""
        if not self.steps:
            return obs
        return Observation(obs.k, obs.t + self.steps * self.dt, self.predict(obs.state))

    def out(self, cmd: Command) -> Command:
        """`cmd`, its input queued (`sent`): what a step returns."""
        self.sent(cmd.u)
        return cmd

    def sent(self, u: Array) -> None:
        """Queue the command just returned; the oldest has now acted."""
        if self.steps:
            self.queue.popleft()
            self.queue.append(np.array(u, dtype=float))
