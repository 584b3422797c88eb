"""The documented limits on every input of the `bench` command, as data.

A value outside them is a user's mistake, reported in one line (exit 2) before any run
starts: never an overflow, a hang, a memory error or a silently wrong row.  They are
generous for real use; each says why it is where it is.

Scenario files (checked by `bench.checker` as `bench.scenario` parses them):

| what | allowed |
|---|---|
| the file | a regular file of at most 1 MiB (not a FIFO, device or folder), UTF-8 TOML |
| `name` | `[a-z0-9_]{1,64}` (it names files of the report and keys the rows) |
| `robot` | a robot name from `bench list`, or a robot file `*.toml` (relative to the scenario file, or absolute) |
| `description` | one line of at most 300 characters |
| `duration` | (0, 3600] s |
| `dt` | [1e-4, 1] s |
| steps, duration / dt | at most 200 000 (`bench run --max-steps N`, N <= 10 000 000) |
| every coordinate of a point or centre, `initial.base` | [-1000, 1000] m (phi: rad) |
| `trajectory.radius`, `obstacles[i].radius` | (0, 100] m |
| `safety.ee_radius` | [0, 100] m |
| `trajectory.start_angle`, `initial.arm[i]` | [-1000, 1000] rad (or m) |
| `trajectory.turns` | (0, 1000] |
| `trajectory.points` | 2 to 10 000 points |
| `obstacles` | at most 100 |
| `[success]` thresholds | [0, 1000] m (`diverge_error_m` > 0; `min_obstacle_distance_m` [-1000, 1000] m; `settle_s` [0, 3600] s) |
| `[noise]` standard deviations | [0, 10] m or rad |
| `obstacles[i].velocity` | [-100, 100] m/s a component |
| `obstacles[i].path` | 2 to 10 000 [t, x, y, z] points, t in [0, 3600] s strictly increasing |
| `[plant]` `delay_steps` | integers in [0, 1000] |
| `[plant]` `base_speed_scale`, `yaw_rate_scale` | (0, 10] |
| `[plant]` `slip_std` | [0, 10] m/s |
| `[plant]` `substeps` | integers in [1, 1000] |

Family files (`bench.scenario.family`; the same file rules and name pattern): a
distribution is a number (fixed), `uniform = [lo, hi]`, `int = [lo, hi]` or `choice =
[...]` (1 to 1000 values; a key of strings: a string, or `choice = [...]` of strings),
every value within its key's range below (`FAMILY_BOUNDS`, or the scenario one of the
same name); `family.redraws` in [1, 10 000] (default 100).

| key | allowed |
|---|---|
| `draw.start.*`, `draw.end.*`, `draw.line.rise` | [-1000, 1000] m |
| `draw.line.heading` | [-1000, 1000] rad |
| `draw.line.length` | (0, 1000] m |
| `draw.motion.speed` | (0, 100] m/s |
| `draw.motion.dt` | [1e-4, 1] s |
| `draw.obstacles.count` | integers in [0, 100] |
| `draw.obstacles.along` | [0, 1] (fraction of the path's length from its start) |
| `draw.obstacles.offset`, `.height` | [-100, 100] m |
| `draw.obstacles.radius` | (0, 100] m |
| `draw.obstacles.speed` | [0, 100] m/s (optional: the obstacle moves) |
| `draw.obstacles.course` | [-1000, 1000] rad from the path's direction (optional) |
| `draw.noise.*` | [0, 10] m or rad |
| `draw.trajectory.kind` | `line`, `circle`, `waypoints` (a string or a `choice` of them) |
| `draw.trajectory.timing` | `uniform`, `min_jerk` (a string or a `choice` of them) |
| `draw.circle.x`, `.y`, `.z` | [-1000, 1000] m (the centre; z its height) |
| `draw.circle.radius` | (0, 100] m |
| `draw.circle.start_angle` | [-1000, 1000] rad (optional, default 0) |
| `draw.circle.turns` | (0, 1000] (optional, default 1) |
| `draw.waypoints.segments` | integers in [1, 1000] (straight pieces after the start) |
| `draw.waypoints.heading`, `.turn` | [-1000, 1000] rad (first direction; change at each corner) |
| `draw.waypoints.length` | (0, 1000] m (of each piece, horizontal) |
| `draw.waypoints.rise` | [-1000, 1000] m (of each piece) |
| `draw.plant.*` | the `[plant]` ranges above (`delay_steps`, `substeps`: integers) |
| `draw.safety.ee_radius` | [0, 100] m (not with `template.safety`) |
| `family.robot` | a robot name, or a robot file `*.toml` (relative to the family file, or absolute); or a `choice` of 1 to 1000 of them |

Command line: `--seed` values in [0, 2**32 - 1] (what every seeded generator takes,
and within the int64 `seed` column), at most 10 000 of them per call; `--set` keys and
values of at most 200 characters; each method's settings have their own ranges (see
its settings class); `--grid KEY=V1,V2,...`: at most 100 values a key and 1000
settings a method (the product of its keys' values).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

__all__ = [
    "DEFAULT_REDRAWS",
    "FAMILY_BOUNDS",
    "MAX_CHOICES",
    "MAX_DESCRIPTION_CHARS",
    "MAX_GRID_POINTS",
    "MAX_GRID_VALUES",
    "MAX_OBSTACLES",
    "MAX_POINTS",
    "MAX_REDRAWS",
    "MAX_SCENARIO_BYTES",
    "MAX_SEGMENTS",
    "MAX_SEED",
    "MAX_SEEDS",
    "MAX_SET_CHARS",
    "MAX_STEPS",
    "MAX_STEPS_CEILING",
    "NAME_PATTERN",
    "NAME_RE",
    "SCENARIO_BOUNDS",
    "Bound",
    "clip",
]


@dataclass(frozen=True)
class Bound:
    """A closed range [lo, hi] of a number, or (lo, hi] with `lo_open`.

    Attributes:
        lo: Smallest allowed value (excluded when `lo_open`).
        hi: Largest allowed value.
        lo_open: Whether `lo` itself is refused (a quantity that must be > lo).
        unit: Shown after the range in messages, e.g. "s" or "m".
    """

    lo: float
    hi: float
    lo_open: bool = False
    unit: str = ""

    def allows(self, x: float) -> bool:
        return math.isfinite(x) and (self.lo < x if self.lo_open else self.lo <= x) and x <= self.hi

    def describe(self) -> str:
        """E.g. "must be a finite number in (0, 3600] s"."""
        unit = f" {self.unit}" if self.unit else ""
        return f"must be a finite number in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]{unit}"


NAME_PATTERN = "[a-z0-9_]{1,64}"
# \A and \Z: `$` would also match before a trailing newline ("t\n")
NAME_RE = re.compile(rf"\A{NAME_PATTERN}\Z")

MAX_SCENARIO_BYTES = 1 << 20
MAX_DESCRIPTION_CHARS = 300
MAX_POINTS = 10_000
MAX_OBSTACLES = 100  # every method's per-step work grows with them (a QP row each)

# duration / dt; each step is a method call and a trace row (~200 bytes)
MAX_STEPS = 200_000
MAX_STEPS_CEILING = 10_000_000

SCENARIO_BOUNDS: dict[str, Bound] = {
    "duration": Bound(0.0, 3600.0, lo_open=True, unit="s"),
    "dt": Bound(1e-4, 1.0, unit="s"),
    "coordinate": Bound(-1000.0, 1000.0, unit="m"),
    "radius": Bound(0.0, 100.0, lo_open=True, unit="m"),
    "ee_radius": Bound(0.0, 100.0, unit="m"),
    "angle": Bound(-1000.0, 1000.0, unit="rad"),
    "pose": Bound(-1000.0, 1000.0, unit="m (x, y) or rad (phi)"),
    "joint": Bound(-1000.0, 1000.0, unit="rad or m"),
    "turns": Bound(0.0, 1000.0, lo_open=True),
    "threshold": Bound(0.0, 1000.0, unit="m"),
    "diverge": Bound(0.0, 1000.0, lo_open=True, unit="m"),
    "distance": Bound(-1000.0, 1000.0, unit="m"),
    "noise": Bound(0.0, 10.0, unit="m or rad"),
    "velocity": Bound(-100.0, 100.0, unit="m/s"),
    "path_time": Bound(0.0, 3600.0, unit="s"),
    "settle": Bound(0.0, 3600.0, unit="s"),
    "plant.delay_steps": Bound(0.0, 1000.0, unit="control periods"),
    "plant.base_speed_scale": Bound(0.0, 10.0, lo_open=True),
    "plant.yaw_rate_scale": Bound(0.0, 10.0, lo_open=True),
    "plant.slip_std": Bound(0.0, 10.0, unit="m/s"),
    "plant.substeps": Bound(1.0, 1000.0),
}

# family files: draws tried per seed (a family whose draws are rarely valid is a
# mistake to fix, not to wait for), and values of one `choice`
DEFAULT_REDRAWS = 100
MAX_REDRAWS = 10_000
MAX_CHOICES = 1000
MAX_SEGMENTS = 1000  # pieces of a drawn waypoint path (each drawn: a loop of draws)

FAMILY_BOUNDS: dict[str, Bound] = {
    "length": Bound(0.0, 1000.0, lo_open=True, unit="m"),
    "speed": Bound(0.0, 100.0, lo_open=True, unit="m/s"),
    "count": Bound(0.0, float(MAX_OBSTACLES)),
    "along": Bound(0.0, 1.0),
    "offset": Bound(-100.0, 100.0, unit="m"),
    "redraws": Bound(1.0, float(MAX_REDRAWS)),
    "obstacle_speed": Bound(0.0, 100.0, unit="m/s"),
    "segments": Bound(1.0, float(MAX_SEGMENTS)),
}

MAX_GRID_VALUES = 100  # values of one --grid key
MAX_GRID_POINTS = 1000  # settings of one method: the product of its --grid keys' values

MAX_SEED = 2**32 - 1
MAX_SEEDS = 10_000
MAX_SET_CHARS = 200
MAX_JOBS = 256  # --jobs: worker processes (or LocalCluster workers) of one bench run

_SHOWN_CHARS = 60


def clip(value: object) -> object:
    """`value` as a message shows it: itself, or when its repr is long, a stand-in whose
    repr is the start of it and its length (a 5000-character name stays one short line)."""
    try:
        text = repr(value)
    except (RecursionError, ValueError):  # a very deep list; an int past str()'s digit limit
        text = f"<{type(value).__name__}>"
    if len(text) <= _SHOWN_CHARS:
        return value
    return _Clipped(f"{text[:_SHOWN_CHARS]}... ({len(text)} characters)")


class _Clipped:
    def __init__(self, shown: str) -> None:
        self.shown = shown

    def __repr__(self) -> str:
        return self.shown
