"""`runs.meta.json`: the provenance of `runs.csv` and `perf.csv` (environments keyed by
each row's `env_id`, and who wrote each file last).  The only module that reads or
writes it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mmbench.bench.errors import ResultsError
from mmbench.bench.provenance import environment, environment_id, git_state, now_utc

META_FILE = "runs.meta.json"
LATEST_RUNS = "latest"  # the entry saying who wrote runs.csv last
LATEST_PERF = "latest_perf"  # ... and perf.csv


def read_meta(folder: Path) -> dict[str, Any] | None:
    """The file's contents, None if there is none; `ResultsError` if it is not a JSON object."""
    path = Path(folder) / META_FILE
    if not path.exists():
        return None
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResultsError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(meta, dict):
        raise ResultsError(f"{path}: expected a JSON object")
    return meta


def latest(meta: dict[str, Any] | None, entry: str = LATEST_RUNS) -> dict[str, Any]:
    """Who wrote last (commit, dirty, date, env_id); {} when unknown."""
    value = (meta or {}).get(entry, {})
    return value if isinstance(value, dict) else {}


def environments(meta: dict[str, Any] | None) -> dict[str, dict[str, Any]]:
    """env_id -> environment (python, platform, cpu, cpu_count, packages)."""
    value = (meta or {}).get("environments", {})
    return value if isinstance(value, dict) else {}


def write_meta(out_dir: Path, entry: str = LATEST_RUNS) -> None:
    """Record this process's environment in `runs.meta.json`; `entry` names the entry
    saying who wrote last (`LATEST_RUNS` for runs.csv, `LATEST_PERF` for perf.csv).
    An unreadable file is replaced."""
    meta_path = Path(out_dir) / META_FILE
    try:
        meta = read_meta(out_dir) or {}
    except ResultsError:
        meta = {}
    env = environment()
    commit, dirty = git_state()
    envs = environments(meta)
    envs[environment_id(env)] = env
    meta["about"] = (
        "provenance of runs.csv and perf.csv: each row's env_id keys an entry of environments"
    )
    meta[entry] = {
        "commit": commit,
        "dirty": dirty,
        "date": now_utc(),
        "env_id": environment_id(env),
    }
    meta["environments"] = envs
    meta_path.write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
