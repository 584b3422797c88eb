"""The loop: for each step, time `method.step`, integrate the plant, record.

A method that raises, returns a non-finite or mis-shaped command, or lets the error grow
past the scenario's bound ends its own run with a status; the runner never crashes and
the other runs go on.
"""

from __future__ import annotations

import gc
import json
import math
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mmbench.bench.errors import BenchError
from mmbench.bench.run import failures, interrupts
from mmbench.bench.run import row as rows
from mmbench.bench.run.plant_mismatch import make_plant
from mmbench.bench.run.record import Record
from mmbench.bench.scenario.model import Scenario, initial_state, scenario_for_robot
from mmbench.bench.store.runs_file import run_id
from mmbench.methods.base import Command, Method, Observation, settings_dict
from mmbench.methods.registry import get_entry, make_settings, method_class, method_origin
from mmbench.methods.task import Task
from mmbench.robots import get_spec, is_robot_file
from mmbench.robots.model import Robot, load_robot

_SCALARS = (int, float, np.integer, np.floating)  # what a command's info may hold
DEFAULT_TIMEOUT_S = 600.0  # `bench run --timeout`: a run's wall time [s], setup and steps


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
        robot: Robot name (a robot file's `name`).
        seed: The run's seed.
        robot_file: The robot file the robot is read from, if it is not a registered one.
        method_ref: How a method from outside the package is found in any process
            (`registry.MethodEntry.ref`); None for a registered one or an entry point's,
            found by its name.
    """

    method: str
    settings: Any
    scenario: Scenario
    robot: str
    seed: int = 0
    robot_file: str | None = None
    method_ref: str | None = None

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled for a worker: an outside method's settings travel as a dict and are
        made again there, after its class is loaded (a file's module exists in no other
        process until then)."""
        if self.method_ref is None:
            reduced = super().__reduce__()
            assert isinstance(reduced, tuple)  # object's is a tuple for a dataclass
            return reduced
        args = (self.method_ref, settings_dict(self.settings), self.scenario, self.robot)
        return (_outside_spec, (*args, self.seed, self.robot_file))

    @cached_property
    def settings_json(self) -> str:
        return settings_json(self.settings)

    @cached_property
    def run_id(self) -> str:
        return run_id(self.method, self.settings_json, self.scenario.name, self.robot, self.seed)


def _outside_spec(
    ref: str,
    settings: dict[str, Any],
    scenario: Scenario,
    robot: str,
    seed: int,
    robot_file: str | None,
) -> RunSpec:
    """A `RunSpec` of an outside method, unpickled (`RunSpec.__reduce__`)."""
    name = get_entry(ref).name
    return RunSpec(name, make_settings(ref, settings), scenario, robot, seed, robot_file, ref)


def method_key(ref: str) -> tuple[str, str | None]:
    """(name, ref) of `--method REF`: its name, and the reference a worker finds an
    outside method by (None for a registered one)."""
    entry = get_entry(ref)
    return entry.name, entry.ref


def run(
    method_name: str,
    scenario: Scenario,
    *,
    settings: Any | None = None,
    overrides: dict[str, Any] | None = None,
    robot_name: str | None = None,
    seed: int = 0,
    timeout_s: float | None = None,
) -> RunResult:
    """Run one method on one scenario, with `settings` (an object) or `overrides` (a
    dict, coerced here) or the method's own, for at most `timeout_s` [s] (see `execute`).
    `BenchError` only for the user's mistakes (unknown names, bad settings); everything
    the method does wrong becomes the row."""
    if settings is None:
        settings = make_settings(method_name, overrides)
    method, ref = method_key(method_name)
    name, robot_file = robot_key(robot_name or scenario.robot)
    spec = RunSpec(method, settings, scenario, name, seed, robot_file, ref)
    return execute(spec, timeout_s=timeout_s)


def robot_key(ref: str) -> tuple[str, str | None]:
    """(name, file) of `--robot REF`: a registered name (file None), or a robot file's
    path, read and checked here (`RobotError`, one line, if it does not load)."""
    if not is_robot_file(ref):
        return get_spec(ref).name, None
    path = str(Path(ref).resolve())  # a worker elsewhere in the tree reads the same file
    return load_robot(path).name, path


def execute(
    spec: RunSpec, *, timeout_s: float | None = None, context: rows.Context | None = None
) -> RunResult:
    """Make the run `spec` (its method made from the registry), ending it as `timeout`
    past `timeout_s` [s] of wall time (setup and steps; `None`: no limit); its row is
    made as `context` says (`row.Context`: the runs beside it, the `--traces` policy).

    Raises `KeyboardInterrupt`, and makes no row, if the user interrupts it, whatever
    the method or its libraries turn the interrupt into (see `interrupts`)."""
    with interrupts.guarded():
        try:
            method = method_class(spec.method_ref or spec.method)(spec.settings)
            robot = load_robot(spec.robot_file or spec.robot)
            scenario = scenario_for_robot(spec.scenario, robot.name)
            s = initial_state(scenario, robot)
            with interrupts.TimeLimit(timeout_s) as limit:
                return _loop(spec, method, scenario, robot, s, limit, context)
        except BaseException as exc:
            if interrupts.cause(exc) == interrupts.INTERRUPT:
                interrupts.raise_as_interrupt(exc)
            raise


def unfinished(
    spec: RunSpec, status: str, message: str, context: rows.Context | None = None
) -> RunResult:
    """The row of a run its worker process could not finish: it died (`crashed`) or was
    killed, stuck past the time limit in native code (`timeout`).  What the harness knows
    of it is its start: the trace holds row 0 only."""
    robot = load_robot(spec.robot_file or spec.robot)
    scenario = scenario_for_robot(spec.scenario, robot.name)
    rec = Record(scenario.steps, robot, initial_state(scenario, robot))
    trace = rec.trace(robot, scenario)
    outcome = rows.Outcome(status, message, np.nan, np.nan)
    return RunResult(row=_row(spec, scenario, robot, outcome, trace, context), trace=trace)


@dataclass(frozen=True)
class _End:
    """How a run ended: its status, why ("" if it ran to the end) and the step it
    diverged at (NaN if it did not)."""

    status: str = "ok"
    message: str = ""
    diverged_step: float = np.nan


def _loop(
    spec: RunSpec,
    method: Method,
    sc: Scenario,
    robot: Robot,
    s0: np.ndarray,
    limit: interrupts.TimeLimit,
    context: rows.Context | None,
) -> RunResult:
    rec = Record(sc.steps, robot, s0)
    # RunTimedOut here: the alarm in the instant after method code returned
    t0 = time.perf_counter_ns()
    try:
        end = _reset(method, robot, sc.task(spec.seed), s0, limit)
    except interrupts.RunTimedOut:
        end = _timeout(limit, None, sc.steps)
    setup_ms = (time.perf_counter_ns() - t0) / 1e6
    if end is None:
        # the objects made so far (the harness's, earlier runs' in a worker) frozen out of
        # the collector: a collection inside a step scans what this run made, as in a
        # controller's own process, not a campaign's heap (docs/runs_csv.md#real-time)
        gc.freeze()
        try:
            end = _steps(spec.seed, method, sc, robot, rec, limit)
        except interrupts.RunTimedOut:
            end = _timeout(limit, rec.done, sc.steps)
        finally:
            gc.unfreeze()
    trace = rec.trace(robot, sc)
    outcome = rows.Outcome(end.status, end.message, end.diverged_step, setup_ms)
    return RunResult(row=_row(spec, sc, robot, outcome, trace, context), trace=trace)


def _reset(
    method: Method, robot: Robot, task: Task, s0: np.ndarray, limit: interrupts.TimeLimit
) -> _End | None:
    """`method.reset`; how the run ended if it failed there (None if it did not)."""
    interrupts.enter_method()
    try:
        method.reset(robot, task, s0.copy())
    except BaseException as exc:
        interrupts.leave_method()
        return _ended_by(exc, limit, None, 0)
    interrupts.leave_method()
    return None


def _steps(
    seed: int, method: Method, sc: Scenario, robot: Robot, rec: Record, limit: interrupts.TimeLimit
) -> _End:
    """Step the method and the plant to the end of the scenario, or to how it ended.

    The harness's own work a step (outside the timed window) is Python floats and one
    row written into the record's preallocated array: the plant's step
    (`Plant.advance`), the end-effector position (one Pinocchio call), the divergence
    check against the reference computed for every row at once (`Record.trace`'s, the
    same values); `python -m tests.harness_speed --per-step` measures it."""
    plant = make_plant(robot.limits, sc.plant, seed)  # `Plant` itself without [plant]
    advance, ee_position = plant.advance, robot.ee_position
    n, dt, nu, ns = sc.steps, sc.dt, robot.nu, robot.n_state
    bound = sc.success.diverge_error_m
    noise = sc.noise
    rng = np.random.default_rng(seed)
    sigma = np.concatenate(
        [[noise.base_xy_m] * 2, [noise.heading_rad], [noise.joints] * robot.n_arm]
    )
    # drawn at once: the generator fills the array as it would the steps' draws one by one
    W = sigma * rng.standard_normal((n, ns)) if noise.active else None
    R = rec.reference(sc).tolist()  # p_ref at every row's time, the trace's too
    S, T_NS, C_NS = rec.S, rec.T_NS, rec.C_NS
    s = S[0].tolist()
    cpu_ns, wall_ns = time.thread_time_ns, time.perf_counter_ns
    isfinite, sqrt = math.isfinite, math.sqrt
    for k in range(n):
        if limit.expired():
            return _timeout(limit, k, n)
        measured = S[k] + W[k] if W is not None else S[k].copy()
        obs = _observation(k, k * dt, measured)
        interrupts.enter_method()  # where the alarm may raise
        try:
            c = cpu_ns()  # outside the wall-time window: its own cost is not the step's
            a = wall_ns()
            cmd = method.step(obs)
            T_NS[k + 1] = wall_ns() - a
            C_NS[k + 1] = cpu_ns() - c
        except BaseException as exc:
            interrupts.leave_method()
            return _ended_by(exc, limit, k, n)
        interrupts.leave_method()
        if interrupts.interrupted():  # a library swallowed it and the method went on
            raise KeyboardInterrupt
        u, problem = _command_input(cmd, nu)
        if problem:
            return _End("error", f"step {k}: {problem}")
        if not all(map(isfinite, u)):
            return _End("diverged", f"step {k}: non-finite command", k)
        s, u_applied, input_saturated, joint_clamped = advance(s, u, dt)
        p = ee_position(s).tolist()
        saturated = True in input_saturated or True in joint_clamped  # PlantStep.saturated
        rec.add([*s, *p, *u, *u_applied], saturated, cmd.info)
        r = R[k + 1]  # the trace's error_m: the reference after the step
        dx, dy, dz = p[0] - r[0], p[1] - r[1], p[2] - r[2]
        err = sqrt(dx * dx + dy * dy + dz * dz)  # metrics.tracking_error, the same sum
        if not isfinite(err) or err > bound:
            message = f"step {k}: tracking error {err:.3g} m exceeds the bound {bound} m"
            return _End("diverged", message, k)
    return _End()


def _observation(k: int, t: float, state: np.ndarray) -> Observation:
    """`Observation(k, t, state)`, made without the frozen dataclass's `__init__` (three
    `object.__setattr__` calls: two thirds of its cost); the same object."""
    obs = object.__new__(Observation)
    fields = obs.__dict__
    fields["k"], fields["t"], fields["state"] = k, t, state
    return obs


def _ended_by(exc: BaseException, limit: interrupts.TimeLimit, k: int | None, n: int) -> _End:
    """The end of a run whose method raised `exc` in `reset` (k None) or at step k; a
    user's interrupt, however wrapped, is raised as KeyboardInterrupt instead."""
    why = interrupts.cause(exc)
    if why == interrupts.INTERRUPT:
        interrupts.raise_as_interrupt(exc)
    if why == interrupts.TIMEOUT:
        return _timeout(limit, k, n)
    if not isinstance(exc, Exception):  # SystemExit and the like are not a method's row
        raise exc
    where = "" if k is None else f"step {k}: "
    status, message = failures.failure(exc)
    diverged = k if status == "diverged" and k is not None else np.nan
    return _End(status, where + message, diverged)


def _timeout(limit: interrupts.TimeLimit, k: int | None, n: int) -> _End:
    when = "during setup" if k is None else f"at step {k} of {n}"
    return _End("timeout", f"{when}: past the time limit of {limit.seconds:g} s (--timeout)")


def _command_input(cmd: object, nu: int) -> tuple[list[float], str]:
    """A method's return value as the input u (Python floats), and what is wrong with it
    ("" if nothing; u is then not to be used)."""
    none: list[float] = []
    if not isinstance(cmd, Command):
        return none, f"step returned {type(cmd).__name__}, expected methods.base.Command"
    try:
        u = np.asarray(cmd.u, dtype=float)
    except (TypeError, ValueError) as exc:
        return none, f"command u is not numeric: {exc}"
    if u.shape != (nu,):
        return none, f"command has shape {u.shape}, expected ({nu},)"
    if not isinstance(cmd.info, dict):
        return none, "command info must be a dict of scalars"
    for v in cmd.info.values():
        if not isinstance(v, _SCALARS):
            return none, "command info must be a dict of scalars"
    return u.tolist(), ""


def _row(
    spec: RunSpec,
    sc: Scenario,
    robot: Robot,
    outcome: rows.Outcome,
    trace: pd.DataFrame,
    context: rows.Context | None,
) -> dict[str, Any]:
    who = rows.Identity(
        spec.run_id, spec.method, spec.settings_json, sc.name, robot.name, int(spec.seed)
    )
    origin = method_origin(spec.method_ref or spec.method).text()
    where = rows.Origins(origin, robot.spec.sha256)
    return rows.build_row(who, outcome, sc, trace, context, where)


__all__ = ["RunResult", "run", "BenchError"]
