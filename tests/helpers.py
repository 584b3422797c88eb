"""Shared test set-up: a method reset on a scenario, as the runner would do it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mmbench.bench.scenario import Scenario, initial_state, load_scenario
from mmbench.methods.base import Method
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
