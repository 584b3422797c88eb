"""`bench perf`: every method's step timed in one process, interleaved on the same states.

The states come from one recorded run (a driver method on the scenario), so every method
is timed on exactly the same sequence of observations, in order.  The sequence is cut
into blocks (default 50 states); in each block every method steps through those states
in turn, in an order rotated from block to block, so slow drifts of the machine are
shared out while each method runs warm, as it would in a control loop (switching method
at every state measured mostly cache misses: ~2x slower medians for everyone here).
The kinematics floor — the Pinocchio forward kinematics plus frame Jacobian that any
Jacobian-based method needs — is timed in the same loop as the row `floor`.  Ratios are
against the floor and against `pink_ik` in the same run.  This is a benchmark, not a
test: nothing asserts timings.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np
import pandas as pd
import pinocchio as pin
from tqdm import tqdm

from mmbench.bench.errors import UsageError
from mmbench.bench.run.failures import failure
from mmbench.bench.run.metrics import STEP_TIME_STATS, step_time_stats
from mmbench.bench.run.single import run, settings_json
from mmbench.bench.scenario.model import Scenario, initial_state, load_scenario, scenario_for_robot
from mmbench.bench.store import traces
from mmbench.bench.store.perf_file import PERF_FILE
from mmbench.bench.store.provenance import environment_id, git_state, now_utc
from mmbench.bench.store.schema import FLOOR, PEER
from mmbench.methods.base import Method, Observation
from mmbench.methods.registry import make_method
from mmbench.methods.task import Task
from mmbench.robots.model import Robot, load_robot

__all__ = ["FLOOR", "PEER", "PERF_FILE", "measure"]

Status = dict[str, tuple[str, str]]  # method -> (status, message)
Stepper = Callable[[Observation], object]


def record_states(driver: str, scenario: Scenario, robot: str) -> tuple[np.ndarray, np.ndarray]:
    """States and times of the driver's run: the sequence every method is timed on."""
    res = run(driver, scenario, robot_name=robot)
    if res.row["status"] != "ok":
        raise UsageError(
            f"perf: driver {driver!r} did not complete {scenario.name!r}: {res.row['message']}"
        )
    tr = res.trace
    return tr[traces.state_columns(tr)].to_numpy()[:-1], tr[traces.TIME].to_numpy()[:-1]


def floor_step(robot: Robot) -> Stepper:
    model, data, fid = robot.model, robot.data, robot.ee_frame_id

    def step(obs: Observation) -> None:
        pin.computeFrameJacobian(model, data, robot.q_pin(obs.state), fid, pin.LOCAL_WORLD_ALIGNED)

    return step


def reset_all(
    names: list[str], robot: Robot, task: Task, s0: np.ndarray
) -> tuple[dict[str, Method], Status]:
    """Each method made and reset on the task; one that fails is kept as its status."""
    methods: dict[str, Method] = {}
    status: Status = {}
    for n in names:
        m = make_method(n)
        try:
            m.reset(robot, task, s0.copy())
            methods[n] = m
            status[n] = ("ok", "")
        except Exception as exc:  # a method's failure or bug is its row
            status[n] = failure(exc)
    return methods, status


def _time_block(
    n: str, steppers: dict[str, Stepper], chunk: list[Observation], out: list[int], status: Status
) -> None:
    """Method `n` steps through `chunk`, each step timed [ns] into `out`; one that fails
    stops being timed (it leaves `steppers`) and keeps its status."""
    step = steppers[n]
    for obs in chunk:
        try:
            a = time.perf_counter_ns()
            step(Observation(obs.k, obs.t, obs.state.copy()))
            out.append(time.perf_counter_ns() - a)
        except Exception as exc:  # a method's failure or bug is its row
            st, message = failure(exc)
            status[n] = (st, f"step {obs.k}: {message}")
            del steppers[n]
            return


def time_interleaved(
    steppers: dict[str, Stepper],
    observations: list[Observation],
    repeats: int,
    block: int,
    status: Status,
    quiet: bool = False,
) -> dict[str, list[int]]:
    """Step times [ns] per method: `repeats` passes over the observations in blocks, each
    method through a block in turn, the order rotated from block to block."""
    order = list(steppers)
    steppers = dict(steppers)
    samples: dict[str, list[int]] = {n: [] for n in order}
    total = repeats * len(observations)
    # on a terminal only: in a redirected log the bar's frames are one long line of noise
    draw = not quiet and sys.stderr.isatty()
    bar = tqdm(total=total, desc="perf", unit="state", disable=not draw, file=sys.stderr)
    for r in range(repeats):
        for b, start in enumerate(range(0, len(observations), block)):
            chunk = observations[start : start + block]
            shift = (r * len(observations) // block + b) % len(order)
            for n in order[shift:] + order[:shift]:
                if n in steppers:
                    _time_block(n, steppers, chunk, samples[n], status)
            bar.update(len(chunk))
    bar.close()
    return samples


# perf.csv's columns of `metrics.step_time_stats`
PERF_TIMING_COLUMNS = (*STEP_TIME_STATS, "samples")


def step_stats(samples_ns: list[int]) -> dict[str, float]:
    """The perf.csv step-time columns [us] of one method, warm-up excluded."""
    stats = step_time_stats(np.asarray(samples_ns, dtype=float) / 1e3)
    return {c: stats[c] for c in PERF_TIMING_COLUMNS}


def perf_rows(
    names: list[str],
    samples: dict[str, list[int]],
    status: Status,
    methods: dict[str, Method],
    robot: str,
    scenario: str,
    dt: float,
) -> pd.DataFrame:
    """One perf.csv row per method, the floor first, with the ratios of the medians and
    whether the p99 fits in the control period `dt` [s]."""
    commit, dirty = git_state()
    rows = []
    for n in [FLOOR, *names]:
        st, msg = status[n]
        rows.append(
            {
                "method": n,
                "robot": robot,
                "scenario": scenario,
                **step_stats(samples.get(n, [])),
                "status": st,
                "message": msg,
                "settings": settings_json(methods[n].settings) if n in methods else "",
                "commit": commit,
                "dirty": dirty,
                "env_id": environment_id(),
                "created_utc": now_utc(),
            }
        )
    df = pd.DataFrame(rows)
    median = df["step_time_median_us"]
    df["ratio_to_floor"] = median / median[df["method"] == FLOOR].iloc[0]
    peer = median[df["method"] == PEER]
    df[f"ratio_to_{PEER}"] = median / peer.iloc[0] if len(peer) else np.nan
    df["dt_s"] = dt
    df["p99_within_period"] = df["step_time_p99_us"] <= dt * 1e6
    return df


def measure(
    names: list[str],
    robot_name: str,
    scenario_name: str,
    driver: str,
    repeats: int,
    block: int = 50,
    quiet: bool = False,
) -> pd.DataFrame:
    """Every method of `names` and the floor timed on the driver's states of the scenario."""
    robot = load_robot(robot_name)
    sc = scenario_for_robot(load_scenario(scenario_name), robot.name)
    states, times = record_states(driver, sc, robot_name)
    methods, status = reset_all(names, robot, sc.task(0), initial_state(sc, robot))
    steppers: dict[str, Stepper] = {FLOOR: floor_step(robot)}
    steppers.update({n: m.step for n, m in methods.items()})
    status[FLOOR] = ("ok", "")
    observations = [
        Observation(k=k, t=float(t), state=s)
        for k, (s, t) in enumerate(zip(states, times, strict=True))
    ]
    samples = time_interleaved(steppers, observations, repeats, block, status, quiet)
    return perf_rows(names, samples, status, methods, robot.name, sc.name, sc.dt)
