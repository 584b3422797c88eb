"""The robot a scenario or family file names: a registered robot's name, or a robot file
(`*.toml`, `robots.spec_file`) by a path relative to that file or absolute.

`robot_ref` checks it and gives what the run stage opens from any working directory
and any worker process: the name as it is, or the file's absolute path.  The file's text
keeps the path as written, so its digest is the same on every machine.
"""

from __future__ import annotations

from pathlib import Path

from mmbench.bench.scenario.checker import Checker

__all__ = ["robot_name_of", "robot_ref"]


def robot_ref(c: Checker, raw: object, key: str, folder: Path | None) -> str:
    """The robot a file's `key` names, as the run stage opens it: a registered name as it
    is, or a robot file (`*.toml`) as its absolute path, a relative one resolved against
    `folder` (the file's folder; the working directory when None).  The file is loaded
    (its URDF too) here, so a missing or invalid one is this file's one-line error."""
    from mmbench.robots import ROBOTS, RobotError, is_robot_file, robot_names
    from mmbench.robots.model import load_robot

    ref = c.string(raw, key)
    allowed = (
        f"available: {', '.join(robot_names())}, or a robot file PATH.toml (relative to "
        "this file, or absolute)"
    )
    if not is_robot_file(ref):
        if ref not in ROBOTS:
            raise c.fail(key, ref, f"unknown robot ({allowed})")
        return ref
    path = Path(ref).expanduser()
    resolved = str((path if path.is_absolute() else (folder or Path.cwd()) / path).resolve())
    try:
        load_robot(resolved)
    except RobotError as exc:
        why = " ".join(str(exc).split())
        why = why if len(why) <= 240 else f"{why[:240]}..."
        raise c.fail(key, ref, f"not a robot: {why} ({allowed})") from None
    return resolved


def robot_name_of(ref: str) -> str:
    """The name of the robot `ref` (a registered name, or a robot file's path)."""
    from mmbench.robots import is_robot_file, resolve_spec

    return resolve_spec(ref).name if is_robot_file(ref) else ref
