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

ROOT = Path(__file__).resolve().parent.parent
SOURCE_PATHS = ("bench", "methods", "robots", "pyproject.toml")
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
    versions = {}
    for p in PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    import os

    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "packages": versions,
    }


def environment_id(env: dict[str, object] | None = None) -> str:
    env = env if env is not None else environment()
    return hashlib.sha1(json.dumps(env, sort_keys=True).encode()).hexdigest()[:12]


def now_utc() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def robot_files() -> dict[str, dict[str, str]]:
    """name -> the robot file (path, SHA-256) and its URDF of every robot this process
    knows: a row's `robot` names one, and a file robot is only as good as its file."""
    from mmbench.robots import known_specs

    return {name: {"file": str(spec.source), "sha256": spec.sha256, "urdf": str(spec.urdf),
                   "urdf_sha256": _file_sha256(str(spec.urdf))}
            for name, spec in sorted(known_specs().items())}  # fmt: skip


@cache
def _file_sha256(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""
