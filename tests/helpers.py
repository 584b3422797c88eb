"""Shared test set-up: a method reset on a scenario, as the runner would do it; a scenario cut
short; a method stepped on the plant."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mmbench.bench.run.plant import Plant
from mmbench.bench.scenario.model import Scenario, initial_state, load_scenario
from mmbench.methods.base import Command, Method, Observation
from mmbench.methods.registry import make_method
from mmbench.robots.model import Robot, load_robot


@dataclass(frozen=True)
class Started:
    method: Method
    scenario: Scenario
    robot: Robot
    state: np.ndarray  # the start state s0 (the method was reset with a copy)


def started(name: str, scenario: str | Path | Scenario, overrides: dict | None = None) -> Started:
    """Method `name` reset on `scenario` (a name, a .toml path or a Scenario)."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(str(scenario))
    robot = load_robot(sc.robot)
    method = make_method(name, overrides)
    s0 = initial_state(sc, robot)
    method.reset(robot, sc.task(), s0.copy())
    return Started(method, sc, robot, s0)


def task_velocity(robot: Robot, s: np.ndarray, xd: np.ndarray):
    """A stand-in for a method's `grid.pair` that makes its task velocity xd at state s:
    the reference is where the end-effector is (no feedback) and its secant is xd."""
    p = robot.ee_position(s)
    xd = np.asarray(xd, dtype=float)
    return lambda obs: (p, xd)


def scenario_slice(name: str, duration: float) -> Scenario:
    """Shipped scenario `name` cut to its first `duration` seconds."""
    return dataclasses.replace(load_scenario(name), duration=duration)


def drive(
    method: Method, scenario: Scenario, steps: int, start: int = 0
) -> Iterator[tuple[int, Command]]:
    """Reset `method` on `scenario` and step it on the plant; yields (k, command) from
    step `start` on."""
    robot = load_robot(scenario.robot)
    plant = Plant(robot.limits)
    s = initial_state(scenario, robot)
    method.reset(robot, scenario.task(), s.copy())
    for k in range(steps):
        cmd = method.step(Observation(k, k * scenario.dt, s.copy()))
        if k >= start:
            yield k, cmd
        s = plant.step(s, cmd.u, scenario.dt).state
