"""Robot registry: data, not code.  Add a robot by adding a `RobotSpec` to `ROBOTS`.

A spec names a URDF, the end-effector frame, the base type, the joints the toolkit
controls (the others are locked at their reference value), limits and a home posture.
Loading goes through Pinocchio in `robots.model`.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from pathlib import Path

from mmbench.robots.errors import RobotError

__all__ = ["ROBOTS", "RobotSpec", "BaseLimits", "RobotError", "robot_names", "get_spec"]

HERE = Path(__file__).resolve().parent


def _example_robot_data(relative: str) -> Path:
    """Path of a URDF inside the example-robot-data wheel (cmeel prefix)."""
    spec = importlib.util.find_spec("cmeel")
    roots: list[Path] = []
    if spec is not None and spec.origin is not None:
        roots.append(Path(spec.origin).resolve().parent.parent / "cmeel.prefix")
    import site
    import sys

    for p in [*site.getsitepackages(), *sys.path]:
        roots.append(Path(p) / "cmeel.prefix")
    for root in roots:
        candidate = root / "share" / "example-robot-data" / "robots" / relative
        if candidate.exists():
            return candidate
    return Path("example-robot-data") / relative


@dataclass(frozen=True)
class BaseLimits:
    """Differential-drive base limits: forward speed in [m/s], yaw rate in [rad/s]."""

    v_max: float = 1.0
    omega_max: float = 2.0


@dataclass(frozen=True)
class RobotSpec:
    """A robot the benchmark can run.

    Attributes:
        name: Registry key, [a-z0-9_]+.
        urdf: Path of the URDF file.
        ee_frame: Name of the end-effector frame in the URDF.
        base: Base type; "diff_drive" (planar root joint, no sideways slip).
        joints: Controlled arm joints, in order; every other joint is locked.
        home: Home arm posture [rad or m], one value per controlled joint.
        base_limits: Forward-speed and yaw-rate limits of the base.
        locked: Values for locked joints (name -> value); missing ones lock at 0 or the
            middle of their range when 0 is outside it.
        package_dirs: Where mesh `package://` paths resolve (unused for kinematics).
        description: One line for `bench list`.
    """

    name: str
    urdf: Path
    ee_frame: str
    base: str
    joints: tuple[str, ...]
    home: tuple[float, ...]
    base_limits: BaseLimits = field(default_factory=BaseLimits)
    locked: tuple[tuple[str, float], ...] = ()
    description: str = ""


ROBOTS: dict[str, RobotSpec] = {
    "paper_mm": RobotSpec(
        name="paper_mm",
        urdf=HERE / "paper_mm.urdf",
        ee_frame="ee_link",
        base="diff_drive",
        joints=("theta1", "theta2", "theta3"),
        home=(0.2, 0.9273, -0.9273),
        description="the seed paper's differential-drive platform with a 3-DOF arm",
    ),
    "tiago": RobotSpec(
        name="tiago",
        urdf=_example_robot_data("tiago_description/robots/tiago_no_hand.urdf"),
        ee_frame="arm_tool_link",
        base="diff_drive",
        joints=(
            "torso_lift_joint",
            "arm_1_joint",
            "arm_2_joint",
            "arm_3_joint",
            "arm_4_joint",
            "arm_5_joint",
            "arm_6_joint",
            "arm_7_joint",
        ),
        home=(0.15, 0.2, -1.34, -0.2, 1.94, -1.57, 1.37, 0.0),
        base_limits=BaseLimits(v_max=1.0, omega_max=1.0),
        description="PAL TIAGo (example-robot-data): diff-drive base, torso and 7-DOF arm",
    ),
}


def robot_names() -> list[str]:
    return sorted(ROBOTS)


def get_spec(name: str) -> RobotSpec:
    try:
        return ROBOTS[name]
    except KeyError:
        raise RobotError(
            f"unknown robot {name!r} (available: {', '.join(robot_names())})"
        ) from None
