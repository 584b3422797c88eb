"""`runs.csv` (one typed row per run, merged by key, schema checked on load), the
provenance file `runs.meta.json` beside it, and per-run traces under `traces/`."""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.provenance import environment, environment_id, git_state, now_utc

RUNS_FILE = "runs.csv"
META_FILE = "runs.meta.json"
TRACE_DIR = "traces"

STATUSES = ("ok", "diverged", "solver_failure", "error")
KEY = ("method", "settings", "scenario", "robot", "seed")

# DESIGN.md's contract: outside tools rely on these columns, in this order
CONTRACT_COLUMNS = ("run_id", "method", "settings", "scenario", "robot", "seed", "status",
                    "success", "steps", "dt_s", "rms_error_m", "max_error_m", "final_error_m",
                    "min_obstacle_distance_m", "step_time_median_us", "step_time_p95_us",
                    "step_time_max_us", "deadline_miss_rate", "saturation_rate")  # fmt: skip

# column -> dtype; the contract columns first, then the extensions
SCHEMA: dict[str, str] = {
    "run_id": "string",
    "method": "string",
    "settings": "string",
    "scenario": "string",
    "robot": "string",
    "seed": "int64",
    "status": "string",
    "success": "bool",
    "steps": "int64",
    "dt_s": "float64",
    "rms_error_m": "float64",
    "max_error_m": "float64",
    "final_error_m": "float64",
    "min_obstacle_distance_m": "float64",
    "step_time_median_us": "float64",
    "step_time_p95_us": "float64",
    "step_time_max_us": "float64",
    "deadline_miss_rate": "float64",
    "saturation_rate": "float64",
    # extensions
    "message": "string",
    "tail_max_error_m": "float64",
    "steps_planned": "int64",
    "diverged_step": "float64",
    "fallback_steps": "int64",
    "setup_time_ms": "float64",
    "scenario_source": "string",
    "scenario_sha256": "string",
    "trace": "string",
    "commit": "string",
    "dirty": "bool",
    "env_id": "string",
    "created_utc": "string",
}


if tuple(SCHEMA)[: len(CONTRACT_COLUMNS)] != CONTRACT_COLUMNS:
    raise ImportError("bench.results: SCHEMA must start with CONTRACT_COLUMNS")


def run_id(method: str, settings: str, scenario: str, robot: str, seed: int) -> str:
    key = json.dumps([method, settings, scenario, robot, int(seed)])
    return hashlib.sha1(key.encode()).hexdigest()[:12]


def typed(df: pd.DataFrame, source: str = "rows") -> pd.DataFrame:
    """Columns in schema order with schema dtypes; `ResultsError` if one is missing."""
    missing = [c for c in SCHEMA if c not in df.columns]
    if missing:
        raise ResultsError(f"{source}: missing columns {', '.join(missing)}")
    extra = [c for c in df.columns if c not in SCHEMA]
    out = df[list(SCHEMA) + extra].copy()
    for col, dtype in SCHEMA.items():
        try:
            if dtype == "bool":
                vals = out[col].map(
                    lambda v: (
                        v if isinstance(v, bool | np.bool_) else str(v).strip().lower() == "true"
                    )
                )
                out[col] = vals.astype(bool)
            else:
                out[col] = out[col].astype(dtype)
        except (ValueError, TypeError) as exc:
            raise ResultsError(f"{source}: column {col!r} is not {dtype}: {exc}") from None
    bad = sorted(set(out["status"]) - set(STATUSES))
    if bad:
        raise ResultsError(f"{source}: status {bad[0]!r} not one of {', '.join(STATUSES)}")
    return out


def read_runs_file(out_dir: Path) -> tuple[pd.DataFrame, tuple[str, ...]]:
    """`runs.csv` as typed rows, and the extension columns it lacked.

    A file written before an extension column was added is still read, that column
    filled empty (NaN, 0, False or ""; `steps_planned` from `steps`), so old results can
    be merged into, reported and compared; a missing contract column is a `ResultsError`.
    """
    path = Path(out_dir) / RUNS_FILE
    if not path.exists():
        raise ResultsError(f"{path}: no such file (run `bench run` first)")
    try:
        df = pd.read_csv(
            path, dtype={"settings": "string", "message": "string"}, keep_default_na=True
        )
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ResultsError(f"{path}: not a readable CSV: {exc}") from None
    lacking = tuple(c for c in SCHEMA if c not in df.columns and c not in CONTRACT_COLUMNS)
    for c in lacking:
        if c == "steps_planned" and "steps" in df.columns:
            df[c] = df["steps"]
        else:
            df[c] = {"float64": np.nan, "int64": 0, "bool": False}.get(SCHEMA[c], "")
    df["message"] = df["message"].fillna("")
    return typed(df, str(path)), lacking


def load_runs(out_dir: Path) -> pd.DataFrame:
    """`runs.csv` as typed rows (schema checked; see `read_runs_file`)."""
    return read_runs_file(out_dir)[0]


def merge_rows(old: pd.DataFrame | None, new: pd.DataFrame) -> pd.DataFrame:
    """Rows of `old` whose key is not in `new`, then `new`; sorted by key for stable diffs."""
    new = typed(new)
    if old is None or old.empty:
        merged = new
    else:
        keep = old[~old["run_id"].isin(set(new["run_id"]))]
        merged = pd.concat([keep, new], ignore_index=True)
    return merged.sort_values(["scenario", "method", "robot", "seed", "settings"]).reset_index(
        drop=True
    )


def save_runs(out_dir: Path, rows: pd.DataFrame) -> Path:
    """Merge `rows` into `out_dir/runs.csv` and record provenance in `runs.meta.json`.

    The read-merge-write holds an exclusive lock, so two `bench run` into one folder do
    not lose each other's rows, and the file is replaced atomically.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / RUNS_FILE
    with open(out_dir / ".runs.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        old = load_runs(out_dir) if path.exists() else None
        merged = merge_rows(old, rows)
        fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=".runs.", suffix=".csv")
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would make runs.csv private
        with os.fdopen(fd, "w") as fh:
            merged.to_csv(fh, index=False, float_format="%.9g")
        os.replace(tmp, path)
        write_meta(out_dir)
    return path


def write_meta(out_dir: Path, latest: str = "latest") -> None:
    """Record this process's environment in `runs.meta.json`; `latest` names the entry
    saying who wrote last ("latest" for runs.csv, "latest_perf" for perf.csv)."""
    meta_path = Path(out_dir) / META_FILE
    meta: dict = {}
    if meta_path.exists():
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError:
            meta = {}
    env = environment()
    commit, dirty = git_state()
    envs = meta.get("environments", {})
    envs[environment_id(env)] = env
    meta["about"] = (
        "provenance of runs.csv and perf.csv: each row's env_id keys an entry of environments"
    )
    meta[latest] = {
        "commit": commit,
        "dirty": dirty,
        "date": now_utc(),
        "env_id": environment_id(env),
    }
    meta["environments"] = envs
    meta_path.write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")


def trace_path(out_dir: Path, rid: str) -> Path:
    return Path(out_dir) / TRACE_DIR / f"{rid}.csv.gz"


def save_trace(out_dir: Path, rid: str, trace: pd.DataFrame) -> str:
    path = trace_path(out_dir, rid)
    path.parent.mkdir(parents=True, exist_ok=True)
    trace.to_csv(path, index=False, float_format="%.9g")
    return str(path.relative_to(out_dir))


def load_trace(out_dir: Path, row: pd.Series) -> pd.DataFrame | None:
    path = Path(out_dir) / str(row["trace"])
    if not str(row["trace"]) or not path.exists():
        return None
    return pd.read_csv(path)
