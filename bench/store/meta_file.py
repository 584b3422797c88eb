"""`runs.meta.json`: the provenance of `runs.csv` and `perf.csv` (environments keyed by
each row's `env_id`, and who wrote each file last).  The only module that reads or
writes it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mmbench.bench.errors import ResultsError
from mmbench.bench.store.csv_rows import check_regular_file
from mmbench.bench.store.folder import write_atomically
from mmbench.bench.store.provenance import (
    environment,
    environment_id,
    git_state,
    method_files,
    now_utc,
    portable_robots,
    robot_files,
)

META_FILE = "runs.meta.json"
LATEST_RUNS = "latest"  # the entry saying who wrote runs.csv last
LATEST_PERF = "latest_perf"  # ... and perf.csv


_OBJECTS = ("environments", LATEST_RUNS, LATEST_PERF, "robots")  # top-level keys holding an object


def _check_structure(path: Path, meta: object) -> dict[str, Any]:
    """`meta` as written by `write_meta`, or `ResultsError` naming what is not."""
    if not isinstance(meta, dict):
        raise ResultsError(f"{path}: line 1: expected a JSON object, found {type(meta).__name__}")
    for key in _OBJECTS:
        if key in meta and not isinstance(meta[key], dict):
            raise ResultsError(
                f"{path}: {key}: expected an object, found {type(meta[key]).__name__}"
            )
    for env_id, env in meta.get("environments", {}).items():
        if not isinstance(env, dict):
            raise ResultsError(
                f"{path}: environments.{env_id}: expected an object, found {type(env).__name__}"
            )
        if not isinstance(env.get("packages", {}), dict):
            raise ResultsError(f"{path}: environments.{env_id}.packages: expected an object")
    return meta


def read_meta(folder: Path) -> dict[str, Any] | None:
    """The file's contents, None if there is none; `ResultsError` if it is not what
    `write_meta` writes (not a file, not UTF-8, not JSON, not an object, an entry of the
    wrong type)."""
    path = Path(folder) / META_FILE
    if not path.exists() and not path.is_symlink():
        return None
    check_regular_file(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ResultsError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ResultsError(f"{path}: not UTF-8 text") from None
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{path}: line {exc.lineno}: not valid JSON ({exc.msg})") from None
    except RecursionError:
        raise ResultsError(f"{path}: nested too deeply to be runs.meta.json") from None
    return _check_structure(path, meta)


def latest(meta: dict[str, Any] | None, entry: str = LATEST_RUNS) -> dict[str, Any]:
    """Who wrote last (commit, dirty, date, env_id); {} when unknown."""
    value = (meta or {}).get(entry, {})
    return value if isinstance(value, dict) else {}


def environments(meta: dict[str, Any] | None) -> dict[str, dict[str, Any]]:
    """env_id -> environment (python, platform, cpu, cpu_count, packages)."""
    value = (meta or {}).get("environments", {})
    return value if isinstance(value, dict) else {}


_UNREAD = object()


def write_meta(
    out_dir: Path,
    entry: str = LATEST_RUNS,
    meta: Any = _UNREAD,
    others: dict[str, dict[str, Any]] | None = None,
) -> None:
    """Record this process's environment in `runs.meta.json`; `entry` names the entry
    saying who wrote last (`LATEST_RUNS` for runs.csv, `LATEST_PERF` for perf.csv).

    `meta` is the file as the caller read it under the folder's lock (None: there was
    none), else it is read here.  An invalid file is a `ResultsError`, never reset: that
    would lose the environments of the rows already written.  The file is replaced
    atomically.  `others` (env_id -> environment) are the environments of rows made
    elsewhere (Dask workers on other hosts), recorded beside this process's own.
    """
    meta_path = Path(out_dir) / META_FILE
    meta = dict(read_meta(out_dir) or {}) if meta is _UNREAD else dict(meta or {})
    env = environment()
    commit, dirty = git_state()
    envs = dict(environments(meta))
    envs.update(others or {})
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
    # name -> file, URDF and their SHA-256; no absolute path, an older file's made portable
    meta["robots"] = {**portable_robots(meta.get("robots") or {}), **robot_files()}
    meta["methods"] = {**(meta.get("methods") or {}), **method_files()}
    write_atomically(meta_path, json.dumps(meta, indent=2, sort_keys=True) + "\n")
