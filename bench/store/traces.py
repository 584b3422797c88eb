"""Per-run traces (`traces/<run_id>.npz`, one row per step, row 0 the start at t = 0):
their columns, and reading and writing them (the runner assembles one in
`bench.run.record`, its error and clearance computed by `bench.run.metrics`).

A trace is numpy's own `.npz` (`np.savez_compressed`): one array per column, in the
column order, with its dtype and full float64 precision, written in ~13 ms where the
former gzip CSV (`.csv.gz`, still read: results/published holds them) took ~100 ms of
text formatting.  Chosen over Parquet because it needs nothing beyond numpy, so every
install reads and writes the same format; `np.load(path)` opens one anywhere.

The trace columns (this module names them all):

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
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import mmbench.bench.store.columnar_traces as columnar_traces
from mmbench.bench.store.columnar import TRACES_DIR as COLUMNAR_DIR
from mmbench.bench.store.trace_files import (
    TRACE_SUFFIX,
    read_trace_file,
    write_whole,
)

TRACE_DIR = "traces"
TIME = "t_s"
STEP_TIME = "step_time_us"
# the thread's CPU time over the same call (time.thread_time_ns): a step preempted by
# another process has a long wall time and a short CPU time
STEP_CPU = "step_cpu_us"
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
TIMING_COLUMNS = (STEP, TIME, STEP_TIME, STEP_CPU)
# what differs between two runs of the same code on the same inputs
MEASURED = (STEP_TIME, STEP_CPU)
# what the report's figures read; a trace without one of them is not drawn
FIGURE_COLUMNS = (TIME, *REF, *EE, ERROR, *BASE, STEP_TIME)


def joint_columns(trace: pd.DataFrame) -> list[str]:
    """The arm joint columns, in the robot's joint order."""
    return [c for c in trace.columns if c.startswith(JOINT_PREFIX)]


def state_columns(trace: pd.DataFrame) -> list[str]:
    """The columns of the state s = [x, y, phi, arm...], in order."""
    return [*BASE, *joint_columns(trace)]


def info_column(key: str) -> str:
    return f"{INFO_PREFIX}{key}"


def trace_file(rid: str) -> str:
    """Where `save_trace` writes the trace of run `rid`, relative to the results folder:
    the row's `trace` cell when its trace is kept."""
    return f"{TRACE_DIR}/{rid}{TRACE_SUFFIX}"


def trace_path(out_dir: Path, rid: str) -> Path:
    return Path(out_dir) / trace_file(rid)


def encode_trace(trace: pd.DataFrame) -> bytes:
    """The trace file's bytes (made where the run ran: a worker compresses its own)."""
    # Any: numpy's stub types **kwds as its allow_pickle flag too
    columns: dict[str, Any] = {
        str(c): np.ascontiguousarray(trace[c].to_numpy()) for c in trace.columns
    }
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
    write_whole(path, data)
    return trace_file(rid)


def load_columns(
    out_dir: Path, row: pd.Series, columns: tuple[str, ...]
) -> dict[str, np.ndarray] | None:
    """Only `columns` (those it has) of the trace a row names, as arrays, without the
    rest of the trace: None when it names none or it is gone.  What the report's
    step-time pools read of every run."""
    cell = str(row["trace"])
    if cell.startswith(f"{COLUMNAR_DIR}/"):
        path = Path(out_dir) / cell
        if path.exists():
            return columnar_traces.columns_of(path, str(row["run_id"]), columns)
    trace = load_trace(out_dir, row, columns)  # a pending trace, a .npz, a .csv.gz
    return None if trace is None else {str(c): trace[c].to_numpy() for c in trace.columns}


def load_trace(
    out_dir: Path, row: pd.Series, columns: tuple[str, ...] | None = None
) -> pd.DataFrame | None:
    """The trace a row names, None when it names none or the file is gone; `columns`:
    only those it has (all if None).  A trace in the columnar store
    (`traces.parquet/...`, `columnar_traces`) is read from its part."""
    cell = str(row["trace"])
    if cell.startswith(f"{COLUMNAR_DIR}/"):  # a trace of the columnar store
        return columnar_traces.load(Path(out_dir), cell, str(row["run_id"]), columns)
    path = Path(out_dir) / cell
    if not cell or not path.exists():
        return None
    if columns is not None and cell.endswith(TRACE_SUFFIX):
        with np.load(path, allow_pickle=False) as data:  # only those members are read
            return pd.DataFrame({c: data[c] for c in data.files if c in columns})
    trace = read_trace_file(path)
    return trace if columns is None else trace[[c for c in columns if c in trace.columns]]
