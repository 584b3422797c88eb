"""Robot registry: data, not code.  Each robot is a TOML file in this folder
(`robots/*.toml`, format in `robots.spec_file`); add one by adding a file.

A file names a URDF, the end-effector frame, the base type, the joints the toolkit
controls (the others are locked), limits and a home posture.  `--robot PATH.toml` runs
a robot from any file.  Loading goes through Pinocchio in `robots.model`.
"""

from __future__ import annotations

from pathlib import Path

from mmbench.robots.errors import RobotError, RobotFileError
from mmbench.robots.spec import BASE_TYPES, BaseLimits, RobotSpec
from mmbench.robots.spec_file import read_robot_file

__all__ = [
    "ROBOTS",
    "BASE_TYPES",
    "RobotSpec",
    "BaseLimits",
    "RobotError",
    "RobotFileError",
    "robot_names",
    "get_spec",
    "resolve_spec",
    "is_robot_file",
    "known_specs",
]

HERE = Path(__file__).resolve().parent


def _registry() -> dict[str, RobotSpec]:
    specs: dict[str, RobotSpec] = {}
    for path in sorted(HERE.glob("*.toml")):
        spec = read_robot_file(path)
        if spec.name != path.stem:
            raise RobotFileError(
                str(path), "name", spec.name, f"must be the file's name, {path.stem!r}"
            )
        specs[spec.name] = spec
    return specs


ROBOTS: dict[str, RobotSpec] = _registry()
_FILES: dict[str, RobotSpec] = {}  # robot files read by `resolve_spec` in this process


def known_specs() -> dict[str, RobotSpec]:
    """Every robot this process knows: the registered ones and the robot files it read
    (their provenance goes into runs.meta.json)."""
    return {**ROBOTS, **{n: s for n, s in _FILES.items() if n not in ROBOTS}}


def robot_names() -> list[str]:
    return sorted(ROBOTS)


def get_spec(name: str) -> RobotSpec:
    try:
        return ROBOTS[name]
    except KeyError:
        raise RobotError(
            f"unknown robot {name!r} (available: {', '.join(robot_names())}, or a robot "
            "file PATH.toml)"
        ) from None


def is_robot_file(ref: str) -> bool:
    """Whether `--robot REF` names a file (it ends in .toml) rather than a registered robot."""
    return ref.endswith(".toml")


def resolve_spec(ref: str) -> RobotSpec:
    """The spec `--robot REF` means: a registered name, or a robot file's path.  A file
    may not take a registered robot's name unless it is that robot's own file: rows of
    two robots would share a key."""
    if not is_robot_file(ref):
        return get_spec(ref)
    spec = read_robot_file(ref)
    _FILES[spec.name] = spec
    known = ROBOTS.get(spec.name)
    if known is not None and known.source != spec.source:
        raise RobotFileError(
            str(spec.source),
            "name",
            spec.name,
            f"a registered robot's name (robots/{spec.name}.toml); choose another",
        )
    return spec
