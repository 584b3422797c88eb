"""The value a robot file becomes: `RobotSpec`, with its `BaseLimits`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["BASE_INPUTS", "BASE_TYPES", "BaseLimits", "RobotSpec", "base_inputs"]

# the base types and how many base inputs each has in u (the state's base is always
# x, y, phi): diff_drive u = [v, omega, arm...], holonomic u = [vx, vy, omega, arm...]
BASE_TYPES: dict[str, int] = {"diff_drive": 2, "holonomic": 3}
BASE_INPUTS: dict[str, tuple[str, ...]] = {
    "diff_drive": ("v", "omega"),
    "holonomic": ("vx", "vy", "omega"),
}


def base_inputs(base: str) -> int:
    """Number of base inputs at the front of u for base type `base`."""
    return BASE_TYPES[base]


@dataclass(frozen=True)
class BaseLimits:
    """Base limits, in the base frame.

    Attributes:
        v_max: Forward speed [m/s] (a holonomic base's vx).
        omega_max: Yaw rate [rad/s].
        vy_max: Sideways speed [m/s] of a holonomic base; None: v_max.  A
            differential-drive base has no sideways input.
    """

    v_max: float = 1.0
    omega_max: float = 2.0
    vy_max: float | None = None

    def bounds(self, base: str) -> tuple[float, ...]:
        """The upper bounds of the base inputs of `base` (the lower ones are their negatives)."""
        if base == "holonomic":
            vy = self.v_max if self.vy_max is None else self.vy_max
            return (self.v_max, vy, self.omega_max)
        return (self.v_max, self.omega_max)


@dataclass(frozen=True)
class RobotSpec:
    """A robot the benchmark can run: what a robot file (robots/*.toml) holds.

    Attributes:
        name: Registry key, [a-z0-9_]{1,64}; the `robot` column of its rows.
        urdf: Path of the URDF file.
        ee_frame: Name of the end-effector frame in the URDF.
        base: Base type: "diff_drive" (planar root, no sideways slip; u = v, omega) or
            "holonomic" (planar root driven by vx, vy, omega in the base frame).
        joints: Controlled arm joints, in the URDF's tree order; every other joint is locked.
        home: Home arm posture [rad or m], one value per controlled joint.
        base_limits: Speed and yaw-rate limits of the base.
        locked: Values for locked joints (name -> value); missing ones lock at 0 or the
            middle of their range when 0 is outside it.
        description: One line for `bench list`.
        source: The robot file it was read from (None: built in code, as tests do).
        sha256: SHA-256 of that file's bytes ("" without one).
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
    source: Path | None = None
    sha256: str = ""

    @property
    def where(self) -> str:
        """How an error names this robot: its file, else its name."""
        return str(self.source) if self.source is not None else f"robot {self.name!r}"
