"""Where a result came from: package versions, git commit (and whether dirty), CPU, date."""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
from datetime import UTC, datetime
from functools import cache
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SOURCE_PATHS = ("bench", "methods", "robots", "pyproject.toml")
LAYERS = ("bench", "methods", "robots")  # mmbench.<layer> is ROOT / layer, editable or wheel
PACKAGE_PREFIX = "mmbench:"  # a file shipped in the package: mmbench:robots/paper_mm.toml
_ERD_ROOT = ("share", "example-robot-data", "robots")  # robots.spec_file's erd: folder
PACKAGES = (
    "mmbench",
    "numpy",
    "pin",
    "casadi",
    "qpsolvers",
    "osqp",
    "daqp",
    "pandas",
    "matplotlib",
    "pin-pink",
)


# environment variables that choose the BLAS and SIMD kernels, hence a row's last bits
KERNEL_VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "NPY_DISABLE_CPU_FEATURES")


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=10, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


@cache
def git_state() -> tuple[str, bool]:
    """(commit, dirty) of the source tree (bench/, methods/, robots/, pyproject.toml);
    ("unknown", False) outside a git checkout."""
    commit = _git("rev-parse", "HEAD") or "unknown"
    # dirty means the code that makes the numbers differs from the commit; results
    # folders, notes and tests being rewritten do not change a run
    status = _git("status", "--porcelain", "--untracked-files=no", "--", *SOURCE_PATHS)
    return commit, bool(status)


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@cache
def environment() -> dict[str, object]:
    versions: dict[str, str | None] = {}
    for p in PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    import os

    env: dict[str, object] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "packages": versions,
    }
    # kernels forced older (as .ci/run's second machine does) change the last bits of
    # every row: recorded when set, so such rows have an environment of their own
    kernels = {k: os.environ[k] for k in KERNEL_VARIABLES if os.environ.get(k)}
    if kernels:
        env["kernels"] = kernels
    return env


def environment_id(env: dict[str, object] | None = None) -> str:
    env = env if env is not None else environment()
    return hashlib.sha1(json.dumps(env, sort_keys=True).encode()).hexdigest()[:12]


def now_utc() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def robot_files() -> dict[str, dict[str, str]]:
    """name -> the robot file (path, SHA-256) and its URDF of every robot this process
    knows: a row's `robot` names one, and a file robot is only as good as its file.

    Paths are never absolute (`portable_path`): the SHA-256 identifies the file, and the
    folder can be shared without the paths of the machine that made it."""
    from mmbench.robots import known_specs

    return {
        name: {
            "file": portable_path(spec.source) if spec.source is not None else "",
            "sha256": spec.sha256,
            "urdf": portable_path(spec.urdf),
            "urdf_sha256": _file_sha256(str(spec.urdf)),
        }
        for name, spec in sorted(known_specs().items())
    }


def method_files() -> dict[str, dict[str, str]]:
    """name -> where the code of every method this process loaded comes from (the
    distribution and version, or the file and its SHA-256; a file by `portable_path`)."""
    from mmbench.methods.registry import loaded_origins

    out = loaded_origins()
    for origin in out.values():
        if "file" in origin:
            origin["file"] = portable_path(origin["file"])
    return out


def portable_path(path: Path | str, cwd: Path | None = None) -> str:
    """How `runs.meta.json` names a file, never by an absolute path: a file shipped in
    the package as "mmbench:<layer>/<path>" (mmbench:robots/paper_mm.toml), one of
    example-robot-data's as a robot file's `urdf` names it, "erd:<path under its
    robots/>"; any other file relative to `cwd` (default: the current folder) when below
    it, else by its file name alone."""
    text = str(path)
    if not Path(text).is_absolute():
        return Path(text).as_posix()
    p = Path(text).resolve()
    for layer in LAYERS:
        folder = ROOT / layer
        if p.is_relative_to(folder):
            return f"{PACKAGE_PREFIX}{layer}/{p.relative_to(folder).as_posix()}"
    parts = p.parts
    for i in range(len(parts) - len(_ERD_ROOT)):
        if parts[i : i + len(_ERD_ROOT)] == _ERD_ROOT:
            from mmbench.robots.spec_file import ERD_PREFIX

            return ERD_PREFIX + "/".join(parts[i + len(_ERD_ROOT) :])
    here = (cwd or Path.cwd()).resolve()
    if p.is_relative_to(here) and p != here:
        return p.relative_to(here).as_posix()
    return p.name


def portable_robots(robots: dict[str, object]) -> dict[str, object]:
    """`robots` (a `runs.meta.json` entry) with every absolute path of an older file's
    entries made portable (`portable_path`); the other values as they are."""
    out: dict[str, object] = {}
    for name, entry in robots.items():
        if isinstance(entry, dict):
            entry = {
                k: portable_path(v)
                if k in ("file", "urdf") and isinstance(v, str) and Path(v).is_absolute()
                else v
                for k, v in entry.items()
            }
        out[name] = entry
    return out


@cache
def _file_sha256(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""
