"""Obstacles of a scenario file: the sphere over time, its `[[obstacles]]` entry checked
key by key, and the rule that none starts on the start pose's end-effector.

An entry has `center` and `radius`, and may move: `velocity = [vx, vy, vz]` [m/s]
(centre + velocity t), or `path = [[t, x, y, z], ...]` in place of `center` (timed
waypoints, times strictly increasing from t >= 0, linear in between, the first point held
before its time and the last after: `methods.task.obstacle_motion`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from mmbench.bench.limits import MAX_OBSTACLES, MAX_POINTS
from mmbench.bench.limits import SCENARIO_BOUNDS as B
from mmbench.bench.scenario.checker import Checker
from mmbench.bench.scenario.trajectory import Reference
from mmbench.methods.task import Path4, is_moving, obstacle_motion

__all__ = ["Obstacle", "check_start_clear", "parse_obstacles"]


@dataclass(frozen=True)
class Obstacle:
    """A sphere: centre [m] in the world frame at t = 0, radius R_o [m], and its motion:
    a constant `velocity` [m/s], or a `path` of timed waypoints (t [s], x, y, z [m])
    (`methods.task.obstacle_motion`); neither: it stands still."""

    center: tuple[float, float, float]
    radius: float
    velocity: tuple[float, float, float] | None = None
    path: Path4 | None = None

    @property
    def moving(self) -> bool:
        return is_moving(self.velocity, self.path)

    def positions(self, t: np.ndarray | float) -> np.ndarray:
        """Centre [m] at times t [s]: (3,) for a scalar, (n, 3) for n times."""
        return obstacle_motion(self.center, self.velocity, self.path, t)[0]


def _path(c: Checker, raw: object, key: str) -> Path4:
    """An obstacle's `path`: 2 or more [t, x, y, z] waypoints, t >= 0 strictly increasing."""
    pts = c.items(raw, key, 2, MAX_POINTS, "[t, x, y, z] waypoints")
    out: list[tuple[float, ...]] = []
    for i, p in enumerate(pts):
        if not isinstance(p, list) or len(p) != 4:
            raise c.fail(f"{key}[{i}]", p, "must be a list of 4 numbers [t, x, y, z] (t in s)")
        t = c.number(p[0], f"{key}[{i}][0]", B["path_time"])
        if out and t <= out[-1][0]:
            raise c.fail(
                f"{key}[{i}][0]",
                p[0],
                f"must be > the previous waypoint's time "
                f"({out[-1][0]:g} s): times strictly increase",
            )
        xyz = (c.number(x, f"{key}[{i}][{j + 1}]", B["coordinate"]) for j, x in enumerate(p[1:]))
        out.append((t, *xyz))
    return cast(Path4, tuple(out))  # each of 4 numbers: checked above


def _obstacle(c: Checker, o: dict, key: str) -> Obstacle:
    """One `[[obstacles]]` entry: `center` (or a `path`), `radius`, optional `velocity`."""
    c.keys(o, f"{key}.", {"center", "radius", "velocity", "path"}, {"radius"})
    if "path" in o:
        for other in ("velocity", "center"):
            if other in o:
                raise c.fail(
                    f"{key}.{other}",
                    o[other],
                    "not allowed with path (a path gives "
                    "the centre over time; give center and velocity, or path)",
                )
    elif "center" not in o:
        raise c.fail(f"{key}.center", None, "required key is missing (or give a path)")
    path = _path(c, o["path"], f"{key}.path") if "path" in o else None
    center = (
        path[0][1:] if path is not None else c.vector(o["center"], f"{key}.center", B["coordinate"])
    )
    radius = c.number(o["radius"], f"{key}.radius", B["radius"])
    velocity = (
        c.vector(o["velocity"], f"{key}.velocity", B["velocity"]) if "velocity" in o else None
    )
    return Obstacle(center, radius, velocity, path)


def parse_obstacles(c: Checker, doc: dict) -> tuple[Obstacle, ...]:
    raw_obs = c.items(doc.get("obstacles", []), "obstacles", 0, MAX_OBSTACLES, "[[obstacles]]")
    return tuple(
        _obstacle(c, c.table(o, f"obstacles[{i}]"), f"obstacles[{i}]")
        for i, o in enumerate(raw_obs)
    )


def check_start_clear(
    c: Checker,
    reference: Reference,
    obstacles: tuple[Obstacle, ...],
    ee_radius: float,
    robot: str,
    initial: tuple[Sequence[float], Sequence[float]] | None,
) -> None:
    """No obstacle may start with the start pose's end-effector inside its safety sphere
    (|p_EE - c(0)| - R_o < R_E): the run would begin in a collision.  The start is the
    trajectory's (where a computed start pose puts the end-effector, as on another
    robot) and, with `[initial]` (`initial` = its base and arm), that pose's end-effector."""
    if not obstacles:
        return
    starts = [("the trajectory's start", reference.position(0.0))]
    if initial is not None:
        from mmbench.robots.model import load_robot

        rob = load_robot(robot)
        p = rob.ee_position(rob.state(*initial))
        starts.append(("the [initial] pose's end-effector", p))
    for i, o in enumerate(obstacles):
        for what, p in starts:
            gap = float(np.linalg.norm(np.asarray(p) - np.asarray(o.center))) - o.radius
            if gap < ee_radius:
                raise c.fail(
                    f"obstacles[{i}].center",
                    list(o.center),
                    f"starts inside the safety sphere of {what}: clearance "
                    f"{gap:.4g} m < R_E = {ee_radius:g} m",
                )
