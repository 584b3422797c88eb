"""Per-run traces (`traces/<run_id>.csv.gz`, one row per step, row 0 the start at t = 0):
their columns, how the runner's arrays become one, and reading and writing them.

The only module that knows the trace columns:

    k, t_s                      step index, time [s]
    ref_x, ref_y, ref_z         reference p_ref(t) [m], world frame
    ee_x, ee_y, ee_z            end-effector p_EE [m], world frame
    error_m                     |p_EE - p_ref| [m]
    base_x, base_y, base_phi    base pose [m, m, rad]
    q_<joint>                   arm joints [rad] or [m]
    u_<input>, applied_<input>  command and the plant's saturated command (v, omega, joints)
    saturated                   the plant saturated this step's command
    step_time_us                wall time of method.step [us] (NaN in row 0)
    info_<key>                  a method's per-step info scalars (NaN where it gave none)
    obstacle_distance_m         min over obstacles of |p_EE - c| - R_o [m] (NaN without)
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from mmbench.bench.scenario import Scenario

if TYPE_CHECKING:
    from mmbench.robots.model import Robot

TRACE_DIR = "traces"
TIME = "t_s"
STEP_TIME = "step_time_us"
ERROR = "error_m"
SATURATED = "saturated"
OBSTACLE_DISTANCE = "obstacle_distance_m"
EE = ("ee_x", "ee_y", "ee_z")
REF = ("ref_x", "ref_y", "ref_z")
BASE = ("base_x", "base_y", "base_phi")
JOINT_PREFIX = "q_"
INFO_PREFIX = "info_"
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


def obstacle_distances(ee: Array, scenario: Scenario) -> Array:
    """Per row of `ee` (n, 3) [m], min over obstacles of |p_EE - c| - R_o [m]; all NaN
    without obstacles."""
    if not scenario.obstacles:
        return np.full(len(ee), np.nan)
    d = [np.linalg.norm(ee - np.asarray(o.center), axis=1) - o.radius for o in scenario.obstacles]
    return np.min(np.vstack(d), axis=0)


def build_trace(robot: Robot, sc: Scenario, S: Array, P: Array, U: Array, UA: Array,
                SAT: npt.NDArray[np.bool_], T_NS: npt.NDArray[np.int64],
                infos: list[dict[str, float]]) -> pd.DataFrame:  # fmt: skip
    """The trace of a run from the runner's per-row arrays: states S, end-effector P,
    commands U, applied commands UA, saturation flags SAT, step times T_NS [ns] and the
    methods' info dicts (row 0 is the start: no command)."""
    k = np.arange(len(S))
    t = k * sc.dt
    R = sc.reference.position(t)
    cols: dict[str, Any] = {"k": k, TIME: t}
    for i, name in enumerate(REF):
        cols[name] = R[:, i]
    for i, name in enumerate(EE):
        cols[name] = P[:, i]
    cols[ERROR] = np.linalg.norm(P - R, axis=1)
    for i, name in enumerate(BASE):
        cols[name] = S[:, i]
    for i, j in enumerate(robot.joint_names):
        cols[f"{JOINT_PREFIX}{j}"] = S[:, 3 + i]
    u_names = ["v", "omega", *robot.joint_names]
    for i, j in enumerate(u_names):
        cols[f"u_{j}"] = U[:, i]
    for i, j in enumerate(u_names):
        cols[f"applied_{j}"] = UA[:, i]
    cols[SATURATED] = SAT
    cols[STEP_TIME] = np.where(k > 0, T_NS / 1e3, np.nan)
    trace = pd.DataFrame(cols)
    for key in sorted({key for info in infos for key in info}):
        trace[info_column(key)] = [info.get(key, np.nan) for info in infos]
    trace[OBSTACLE_DISTANCE] = obstacle_distances(trace[list(EE)].to_numpy(), sc)
    return trace


def trace_path(out_dir: Path, rid: str) -> Path:
    return Path(out_dir) / TRACE_DIR / f"{rid}.csv.gz"


def save_trace(out_dir: Path, rid: str, trace: pd.DataFrame) -> str:
    """Write the trace of run `rid`; its path relative to `out_dir` (the row's `trace`)."""
    path = trace_path(out_dir, rid)
    path.parent.mkdir(parents=True, exist_ok=True)
    trace.to_csv(path, index=False, float_format="%.9g")
    return str(path.relative_to(out_dir))


def load_trace(out_dir: Path, row: pd.Series) -> pd.DataFrame | None:
    """The trace a row names, None when it names none or the file is gone."""
    path = Path(out_dir) / str(row["trace"])
    if not str(row["trace"]) or not path.exists():
        return None
    return pd.read_csv(path)
