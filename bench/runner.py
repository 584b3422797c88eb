"""The loop: for each step, time `method.step`, integrate the plant, record.

A method that raises, returns a non-finite or mis-shaped command, or lets the error grow
past the scenario's bound ends its own run with a status; the runner never crashes and
the other runs go on.
"""

from __future__ import annotations

import json
import time
import traceback
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd

from mmbench.bench.errors import BenchError
from mmbench.bench.plant import Plant
from mmbench.bench.results import rows, traces
from mmbench.bench.results.runs_file import STATUSES, run_id
from mmbench.bench.scenario import Scenario, initial_state, scenario_for_robot
from mmbench.methods.base import Command, Method, Observation, settings_dict
from mmbench.methods.errors import MethodFailure
from mmbench.methods.registry import make_settings, method_class
from mmbench.robots.model import Robot, load_robot


@dataclass(frozen=True)
class RunResult:
    """One run: its row (the `runs.csv` columns) and its per-step trace."""

    row: dict[str, Any]
    trace: pd.DataFrame


def settings_json(settings: Any) -> str:
    return json.dumps(settings_dict(settings), sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class RunSpec:
    """One run to make: the key of its row.

    Attributes:
        method: Registry name.
        settings: The method's settings object (parsed and coerced once, by the caller).
        scenario: The scenario as given (before it is adapted to the robot).
        robot: Robot name.
        seed: The run's seed.
    """

    method: str
    settings: Any
    scenario: Scenario
    robot: str
    seed: int = 0

    @cached_property
    def settings_json(self) -> str:
        return settings_json(self.settings)

    @cached_property
    def run_id(self) -> str:
        return run_id(self.method, self.settings_json, self.scenario.name, self.robot, self.seed)


def run(
    method_name: str,
    scenario: Scenario,
    *,
    settings: Any | None = None,
    overrides: dict[str, Any] | None = None,
    robot_name: str | None = None,
    seed: int = 0,
    method: Method | None = None,
) -> RunResult:
    """Run one method on one scenario, with `settings` (an object) or `overrides` (a
    dict, coerced here) or the method's own.  `BenchError` only for the user's mistakes
    (unknown names, bad settings); everything the method does wrong becomes the row."""
    if method is not None:
        settings = method.settings
    elif settings is None:
        settings = make_settings(method_name, overrides)
    spec = RunSpec(method_name, settings, scenario, robot_name or scenario.robot, seed)
    return execute(spec, method)


def execute(spec: RunSpec, method: Method | None = None) -> RunResult:
    """Make the run `spec` (with `method`, an instance, if given)."""
    if method is None:
        method = method_class(spec.method)(spec.settings)
    robot = load_robot(spec.robot)
    scenario = scenario_for_robot(spec.scenario, robot.name)
    s = initial_state(scenario, robot)
    return _loop(spec, method, scenario, robot, s)


def _loop(spec: RunSpec, method: Method, sc: Scenario, robot: Robot, s0: np.ndarray) -> RunResult:
    seed = spec.seed
    plant = Plant(robot.limits)
    ref = sc.reference
    n, dt = sc.steps, sc.dt
    nu, ns = robot.nu, robot.n_state
    S = np.full((n + 1, ns), np.nan)
    P = np.full((n + 1, 3), np.nan)
    U = np.full((n + 1, nu), np.nan)
    UA = np.full((n + 1, nu), np.nan)
    SAT = np.zeros(n + 1, dtype=bool)
    T_NS = np.zeros(n + 1, dtype=np.int64)
    infos: list[dict[str, float]] = [{}]
    S[0], P[0] = s0, robot.ee_position(s0)
    status, message, diverged_step, done = "ok", "", np.nan, 0
    bound = sc.success.diverge_error_m

    t0 = time.perf_counter_ns()
    try:
        method.reset(robot, sc.task(seed), s0.copy())
        setup_ms = (time.perf_counter_ns() - t0) / 1e6
    except MethodFailure as exc:
        setup_ms = (time.perf_counter_ns() - t0) / 1e6
        status, message = _failure_status(exc), exc.message
        n = 0
    except Exception as exc:  # a method's bug is its row, not our crash
        setup_ms = (time.perf_counter_ns() - t0) / 1e6
        status, message, n = "error", _describe(exc), 0

    s = s0
    noise = sc.noise
    rng = np.random.default_rng(seed)
    sigma = np.concatenate(
        [[noise.base_xy_m] * 2, [noise.heading_rad], [noise.joints] * robot.n_arm]
    )
    for k in range(n):
        measured = s + sigma * rng.standard_normal(ns) if noise.active else s.copy()
        obs = Observation(k=k, t=k * dt, state=measured)
        try:
            a = time.perf_counter_ns()
            cmd = method.step(obs)
            T_NS[k + 1] = time.perf_counter_ns() - a
        except MethodFailure as exc:
            status, message = _failure_status(exc), f"step {k}: {exc.message}"
            if status == "diverged":
                diverged_step = k
            break
        except Exception as exc:
            status, message = "error", f"step {k}: {_describe(exc)}"
            break
        problem = _check_command(cmd, nu)
        if problem:
            status, message = "error", f"step {k}: {problem}"
            break
        u = np.asarray(cmd.u, dtype=float)
        if not np.all(np.isfinite(u)):
            status, message, diverged_step = "diverged", f"step {k}: non-finite command", k
            break
        ps = plant.step(s, u, dt)
        s = ps.state
        p = robot.ee_position(s)
        S[k + 1], P[k + 1], U[k + 1], UA[k + 1], SAT[k + 1] = s, p, u, ps.u_applied, ps.saturated
        infos.append(cmd.info)
        done = k + 1
        err = float(np.linalg.norm(p - ref.position((k + 1) * dt)))
        if not np.isfinite(err) or err > bound:
            status, diverged_step = "diverged", k
            message = f"step {k}: tracking error {err:.3g} m exceeds the bound {bound} m"
            break

    trace = traces.build_trace(robot, sc, S[: done + 1], P[: done + 1], U[: done + 1],
                               UA[: done + 1], SAT[: done + 1], T_NS[: done + 1], infos)  # fmt: skip
    row = _row(spec, sc, robot, rows.Outcome(status, message, diverged_step, setup_ms), trace)
    return RunResult(row=row, trace=trace)


def _check_command(cmd: object, nu: int) -> str:
    """What is wrong with a method's return value ("" if nothing)."""
    if not isinstance(cmd, Command):
        return f"step returned {type(cmd).__name__}, expected methods.base.Command"
    try:
        u = np.asarray(cmd.u, dtype=float)
    except (TypeError, ValueError) as exc:
        return f"command u is not numeric: {exc}"
    if u.shape != (nu,):
        return f"command has shape {u.shape}, expected ({nu},)"
    if not isinstance(cmd.info, dict) or not all(
        isinstance(v, int | float | np.integer | np.floating) for v in cmd.info.values()
    ):
        return "command info must be a dict of scalars"
    return ""


def _failure_status(exc: MethodFailure) -> str:
    return exc.status if exc.status in STATUSES else "error"


def _describe(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno}" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _row(spec: RunSpec, sc: Scenario, robot: Robot, outcome: rows.Outcome,
         trace: pd.DataFrame) -> dict[str, Any]:  # fmt: skip
    who = rows.Identity(spec.run_id, spec.method, spec.settings_json, sc.name, robot.name,
                        int(spec.seed))  # fmt: skip
    return rows.build_row(who, outcome, sc, trace)


__all__ = ["RunResult", "run", "BenchError"]
