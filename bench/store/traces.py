"""Per-run traces (`traces/<run_id>.npz`, one row per step, row 0 the start at t = 0):
their columns, how the runner's arrays become one, and reading and writing them.

A trace is numpy's own `.npz` (`np.savez_compressed`): one array per column, in the
column order, with its dtype and full float64 precision, written in ~13 ms where the
former gzip CSV (`.csv.gz`, still read: results/published holds them) took ~100 ms of
text formatting.  Chosen over Parquet because it needs nothing beyond numpy, so every
install reads and writes the same format; `np.load(path)` opens one anywhere.

The only module that knows the trace columns:

    k, t_s                      step index, time [s]
    ref_x, ref_y, ref_z         reference p_ref(t) [m], world frame
    ee_x, ee_y, ee_z            end-effector p_EE [m], world frame
    error_m                     |p_EE - p_ref| [m]
    base_x, base_y, base_phi    base pose [m, m, rad]
    q_<joint>                   arm joints [rad] or [m]
    u_<input>, applied_<input>  command and the saturated one (v, omega | vx, vy, omega; joints)
    saturated                   the plant saturated this step's command
    step_time_us                wall time of method.step [us] (NaN in row 0)
    info_<key>                  a method's per-step info scalars (NaN where it gave none)
    obstacle_distance_m         min over obstacles of |p_EE - c(t)| - R_o [m] (NaN without)
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from mmbench.bench.scenario.model import Scenario

if TYPE_CHECKING:
    from mmbench.robots.model import Robot

TRACE_DIR = "traces"
TRACE_SUFFIX = ".npz"  # what `save_trace` writes; `load_trace` also reads ".csv.gz"
OLD_TRACE_SUFFIX = ".csv.gz"
TIME = "t_s"
STEP_TIME = "step_time_us"
# the first steps' times (caches, lazy set-up) are not the steady state: every step-time
# statistic (the rows', `bench perf`'s, the report's figures) leaves them out
WARMUP_STEPS = 5
ERROR = "error_m"
SATURATED = "saturated"
OBSTACLE_DISTANCE = "obstacle_distance_m"
EE = ("ee_x", "ee_y", "ee_z")
REF = ("ref_x", "ref_y", "ref_z")
BASE = ("base_x", "base_y", "base_phi")
JOINT_PREFIX = "q_"
INFO_PREFIX = "info_"
STEP = "k"
# what `bench run --traces timing` keeps of every run: enough to pool step times
TIMING_COLUMNS = (STEP, TIME, STEP_TIME)
# what the report's figures read; a trace without one of them is not drawn
FIGURE_COLUMNS = (TIME, *REF, *EE, ERROR, *BASE, STEP_TIME)

Array = npt.NDArray[np.float64]


def joint_columns(trace: pd.DataFrame) -> list[str]:
    """The arm joint columns, in the robot's joint order."""
    return [c for c in trace.columns if c.startswith(JOINT_PREFIX)]


def state_columns(trace: pd.DataFrame) -> list[str]:
    """The columns of the state s = [x, y, phi, arm...], in order."""
    return [*BASE, *joint_columns(trace)]


def info_column(key: str) -> str:
    return f"{INFO_PREFIX}{key}"


def obstacle_distances(ee: Array, scenario: Scenario, t: Array | None = None) -> Array:
    """Per row of `ee` (n, 3) [m], min over obstacles of |p_EE - c(t)| - R_o [m], a moving
    obstacle's centre taken at the row's time t [s] (n,) (needed when one moves); all NaN
    without obstacles."""
    if not scenario.obstacles:
        return np.full(len(ee), np.nan)
    d = [np.linalg.norm(ee - _centres(o, t), axis=1) - o.radius for o in scenario.obstacles]
    return np.min(np.vstack(d), axis=0)


def _centres(o: Any, t: Array | None) -> Array:
    """An obstacle's centre [m]: (3,) standing, (n, 3) at the times t of a moving one."""
    if not o.moving:
        return np.asarray(o.center)
    if t is None:
        raise ValueError("a moving obstacle's distances need the rows' times")
    return o.positions(t)


def build_trace(robot: Robot, sc: Scenario, S: Array, P: Array, U: Array, UA: Array,
                SAT: npt.NDArray[np.bool_], T_NS: npt.NDArray[np.int64],
                infos: list[dict[str, float]]) -> pd.DataFrame:  # fmt: skip
    """The trace of a run from the runner's per-row arrays: states S, end-effector P,
    commands U, applied commands UA, saturation flags SAT, step times T_NS [ns] and the
    methods' info dicts (row 0 is the start: no command)."""
    k = np.arange(len(S))
    t = k * sc.dt
    R = sc.reference.position(t)
    cols: dict[str, Any] = {STEP: k, TIME: t}
    for i, name in enumerate(REF):
        cols[name] = R[:, i]
    for i, name in enumerate(EE):
        cols[name] = P[:, i]
    cols[ERROR] = np.linalg.norm(P - R, axis=1)
    for i, name in enumerate(BASE):
        cols[name] = S[:, i]
    for i, j in enumerate(robot.joint_names):
        cols[f"{JOINT_PREFIX}{j}"] = S[:, 3 + i]
    u_names = robot.input_names  # diff drive: v, omega, joints; holonomic: vx, vy, omega, ...
    for i, j in enumerate(u_names):
        cols[f"u_{j}"] = U[:, i]
    for i, j in enumerate(u_names):
        cols[f"applied_{j}"] = UA[:, i]
    cols[SATURATED] = SAT
    cols[STEP_TIME] = np.where(k > 0, T_NS / 1e3, np.nan)
    trace = pd.DataFrame(cols)
    for key in sorted({key for info in infos for key in info}):
        trace[info_column(key)] = [info.get(key, np.nan) for info in infos]
    trace[OBSTACLE_DISTANCE] = obstacle_distances(trace[list(EE)].to_numpy(), sc, t)
    return trace


def trace_path(out_dir: Path, rid: str) -> Path:
    return Path(out_dir) / TRACE_DIR / f"{rid}{TRACE_SUFFIX}"


def encode_trace(trace: pd.DataFrame) -> bytes:
    """The trace file's bytes (made where the run ran: a worker compresses its own)."""
    columns = {str(c): np.ascontiguousarray(trace[c].to_numpy()) for c in trace.columns}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **columns)
    return buffer.getvalue()


def save_trace(out_dir: Path, rid: str, trace: pd.DataFrame | bytes) -> str:
    """Write the trace of run `rid` (a DataFrame, or `encode_trace`'s bytes of one); its
    path relative to `out_dir` (the row's `trace`).

    Written to a temporary name and renamed, so a trace file is always whole."""
    data = trace if isinstance(trace, bytes) else encode_trace(trace)
    path = trace_path(out_dir, rid)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{rid}.", suffix=TRACE_SUFFIX)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return str(path.relative_to(out_dir))


def read_trace_file(path: Path) -> pd.DataFrame:
    """A trace file as a DataFrame: `.npz` (columns in their stored order and dtypes) or
    the older gzip CSV."""
    if str(path).endswith(OLD_TRACE_SUFFIX):
        return pd.read_csv(path)
    with np.load(path, allow_pickle=False) as data:
        return pd.DataFrame({name: data[name] for name in data.files})


def load_trace(out_dir: Path, row: pd.Series) -> pd.DataFrame | None:
    """The trace a row names, None when it names none or the file is gone."""
    path = Path(out_dir) / str(row["trace"])
    if not str(row["trace"]) or not path.exists():
        return None
    return read_trace_file(path)
