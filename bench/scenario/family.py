"""Scenario family files (TOML) -> frozen, validated `Family` objects.

A family is a scenario template plus distributions for its parameters;
`bench.scenario.expand` turns a family and a seed into one ordinary `Scenario`.  The
grammar (docs/families.md has it whole, with the shipped families' tables):

```toml
[family]
name = "mixed_paths"             # required, [a-z0-9_]{1,64}, the file's stem when shipped
description = "one line"         # required
robot = "paper_mm"               # required: a name from `bench list`, a robot file
                                 # (relative to this file), or { choice = [...] } of them
redraws = 100                    # optional: draws tried per seed before giving up

[template]                       # optional: copied into every instance as they are
timing = "uniform"               # the path's timing: uniform | min_jerk
safety = { ee_radius = 0.1 }     # the scenario's [safety] table
success = { final_error_m = 0.005 }   # the scenario's [success] table

[draw.trajectory]                # optional; absent: a line at [template]'s timing
kind = { choice = ["line", "circle", "waypoints"] }   # or a string (default "line")
timing = { choice = ["uniform", "min_jerk"] }         # or a string (not with the template's)
[draw.start]                     # a line's or waypoint path's start [m], world frame
x = { uniform = [0.5, 1.5] }
y = { uniform = [0.5, 1.5] }
z = 0.2                          # a number is a fixed value
[draw.line]                      # a line from its start (or [draw.end] with x, y, z)
heading = { uniform = [-3.14159, 3.14159] }   # [rad] of its horizontal direction
length = { uniform = [3.0, 4.5] }             # [m] horizontal length
rise = { uniform = [-0.1, 0.3] }              # [m] end height - start height
[draw.circle]                    # a counter-clockwise horizontal circle
x = 2.0                          # its centre [m] (z: its height)
y = 2.0
z = 0.3
radius = { uniform = [1.0, 1.2] }             # [m]
start_angle = { uniform = [-3.14159, 3.14159] }  # optional [rad], default 0
turns = { uniform = [0.5, 0.6] }              # optional, default 1
[draw.waypoints]                 # a waypoint path from [draw.start]
segments = { int = [2, 3] }      # straight pieces
heading = { uniform = [-3.14159, 3.14159] }   # [rad] of the first piece
turn = { uniform = [-1.2, 1.2] }              # [rad] at each corner
length = { uniform = [1.2, 1.6] }             # [m] each piece's, horizontal
rise = { uniform = [-0.1, 0.1] }              # [m] each piece's
[draw.motion]                    # required
speed = { uniform = [0.45, 0.6] }   # [m/s]: duration = path length / speed, whole dt
dt = 0.01                        # [s]
[draw.obstacles]                 # optional: spheres near the path
count = { int = [1, 4] }         # how many
along = { uniform = [0.25, 0.85] }   # centre's point, fraction of the path's length
offset = { uniform = [-0.15, 0.15] } # [m] horizontal, left of the direction of motion
height = { uniform = [-0.05, 0.05] } # [m] above that point
radius = { uniform = [0.1, 0.2] }    # R_o [m]
speed = { uniform = [0.1, 0.3] }     # optional [m/s]: the sphere moves, and is at the
course = { choice = [1.5708, -1.5708] }  # point above at t = along x duration;
                                     # course [rad] from the path's direction, + = left
[draw.noise]                     # optional: the scenario's [noise] (absent keys: 0)
joints = { choice = [0.0005, 0.001, 0.002] }
[draw.plant]                     # optional: the scenario's [plant] (absent keys: the model's)
delay_steps = { int = [0, 2] }   # integers, as substeps
slip_std = { uniform = [0.0, 0.03] }  # and base_speed_scale, yaw_rate_scale
[draw.safety]                    # optional (not with template.safety)
ee_radius = { uniform = [0.08, 0.12] }  # R_E [m]
```
A number's distribution is a number (fixed), or a table with exactly one of `uniform =
[lo, hi]`, `int = [lo, hi]` (inclusive) or `choice = [v, ...]`; a string's is a string
or `choice = [s, ...]` (`bench.scenario.dists`).  A kind's path tables are required
when it can be drawn, and a path table no drawn kind uses is refused.  Every key is
checked like a scenario's: an unknown key, a wrong type or a value out of its range
(`bench.limits`) is a `ScenarioError` naming the file, the key and the value.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from mmbench.bench.errors import ScenarioError, UsageError
from mmbench.bench.limits import (
    DEFAULT_REDRAWS,
    FAMILY_BOUNDS,
    MAX_DESCRIPTION_CHARS,
    MAX_SCENARIO_BYTES,
    SCENARIO_BOUNDS,
    Bound,
)
from mmbench.bench.scenario.checker import Checker, load_toml, read_text_file
from mmbench.bench.scenario.dists import Dist, Pick, one_of, parse_dist, parse_pick, parse_value
from mmbench.bench.scenario.model import _ee_radius, _success, display_path
from mmbench.bench.scenario.robot_ref import robot_ref
from mmbench.bench.scenario.trajectory import TIMINGS, TRAJECTORY_KINDS

FAMILY_DIR = Path(__file__).resolve().parent / "families"

# [draw.TABLE] -> its keys -> the name of each key's bound (FAMILY_BOUNDS or
# SCENARIO_BOUNDS); the order is the order of the draws (docs/families.md).  The
# [draw.trajectory] table (strings: the kind and timing) is `TRAJECTORY_KEYS`.
DRAW_TABLES: dict[str, dict[str, str]] = {
    "start": {"x": "coordinate", "y": "coordinate", "z": "coordinate"},
    "end": {"x": "coordinate", "y": "coordinate", "z": "coordinate"},
    "line": {"heading": "angle", "length": "length", "rise": "coordinate"},
    "circle": {
        "x": "coordinate",
        "y": "coordinate",
        "z": "coordinate",
        "radius": "radius",
        "start_angle": "angle",
        "turns": "turns",
    },
    "waypoints": {
        "segments": "segments",
        "heading": "angle",
        "turn": "angle",
        "length": "length",
        "rise": "coordinate",
    },
    "motion": {"speed": "speed", "dt": "dt"},
    "obstacles": {
        "count": "count",
        "along": "along",
        "offset": "offset",
        "height": "offset",
        "radius": "radius",
        "speed": "obstacle_speed",
        "course": "angle",
    },
    "noise": {"base_xy_m": "noise", "heading_rad": "noise", "joints": "noise"},
    "plant": {
        k: f"plant.{k}"
        for k in ("delay_steps", "base_speed_scale", "yaw_rate_scale", "slip_std", "substeps")
    },
    "safety": {"ee_radius": "ee_radius"},
}
TRAJECTORY_KEYS: dict[str, tuple[str, ...]] = {"kind": TRAJECTORY_KINDS, "timing": TIMINGS}
# the [draw.*] tables of each trajectory kind's path (the other tables serve every kind)
KIND_TABLES: dict[str, tuple[str, ...]] = {
    "line": ("start", "end", "line"),
    "circle": ("circle",),
    "waypoints": ("start", "waypoints"),
}
PATH_TABLES = frozenset(t for tables in KIND_TABLES.values() for t in tables)
_OPTIONAL_KEYS = {
    "noise": set(DRAW_TABLES["noise"]),
    "obstacles": {"speed", "course"},
    "circle": {"start_angle", "turns"},
    "plant": set(DRAW_TABLES["plant"]),
}
_INTEGER_KEYS = {
    ("obstacles", "count"),
    ("waypoints", "segments"),
    ("plant", "delay_steps"),
    ("plant", "substeps"),
}


def _bound(name: str) -> Bound:
    return FAMILY_BOUNDS.get(name) or SCENARIO_BOUNDS[name]


@dataclass(frozen=True)
class Family:
    """A validated family file.

    Attributes:
        name: The family's name: every instance's `name`, and the rows' `scenario`.
        description: One line, every instance's too.
        robot: The robot: a name or a robot file as the file gives it (relative to
            `folder`), fixed or a choice.
        redraws: Draws tried per seed before `bench.scenario.expand` gives up.
        kind: The trajectory's kind (`trajectory.TRAJECTORY_KINDS`): "line" unless
            [draw.trajectory] draws it.
        timing: The trajectory's timing (`trajectory.TIMINGS`), [template]'s or drawn.
        template: The scenario tables copied as they are (`safety`, `success`).
        draws: [draw.TABLE] -> key -> its distribution, in `DRAW_TABLES` order.
        source: The file, as errors and rows name it.
        sha256: Of the file's text.
        folder: The folder a robot file's relative path starts from: the family file's.
    """

    name: str
    description: str
    robot: Pick
    redraws: int
    kind: Pick
    timing: Pick
    template: MappingProxyType
    draws: MappingProxyType
    source: str
    sha256: str
    folder: Path


def _table_draws(c: Checker, table: str, raw: object) -> dict[str, Dist]:
    """One [draw.TABLE]: each key's distribution, in `DRAW_TABLES` order."""
    keys = DRAW_TABLES[table]
    t = c.table(raw, f"draw.{table}")
    required = set(keys) - _OPTIONAL_KEYS.get(table, set())
    c.keys(t, f"draw.{table}.", set(keys), required)
    if table == "obstacles" and "course" in t and "speed" not in t:
        raise c.fail("draw.obstacles.course", t["course"], "needs draw.obstacles.speed")
    return {
        k: parse_dist(c, t[k], f"draw.{table}.{k}", _bound(b), (table, k) in _INTEGER_KEYS)
        for k, b in keys.items()
        if k in t
    }


def _trajectory(c: Checker, draw: dict, template_timing: str | None) -> tuple[Pick, Pick]:
    """[draw.trajectory]: the kind (default line) and the timing (default [template]'s,
    else uniform), each a string or a choice of them."""
    t = c.table(draw.get("trajectory", {}), "draw.trajectory")
    c.keys(t, "draw.trajectory.", set(TRAJECTORY_KEYS), set())
    if "timing" in t and template_timing is not None:
        raise c.fail(
            "draw.trajectory.timing",
            t["timing"],
            f"not with template.timing = {template_timing!r}: give the timing in one place",
        )
    kind, timing = (
        parse_pick(
            c,
            t.get(k, default),
            f"draw.trajectory.{k}",
            one_of(c, TRAJECTORY_KEYS[k]),
        )
        for k, default in (("kind", "line"), ("timing", template_timing or "uniform"))
    )
    return kind, timing


def _path_tables(c: Checker, draw: dict, kinds: set[str]) -> None:
    """The path tables the drawn kinds need are there, and no other one is."""
    used = {t for k in kinds for t in KIND_TABLES[k]}
    required = {"motion"} | (used - {"end", "line"})
    c.keys(draw, "draw.", set(DRAW_TABLES) | {"trajectory"}, required)
    for table in sorted(PATH_TABLES - used):
        if table in draw:
            raise c.fail(
                f"draw.{table}",
                draw[table],
                f"not used: draw.trajectory.kind draws {', '.join(sorted(kinds))} only",
            )
    if "line" in kinds and ("end" in draw) == ("line" in draw):
        raise c.fail("draw", sorted(draw), "needs exactly one of [draw.end] and [draw.line]")


def _draws(
    c: Checker, raw: object, template: dict[str, Any], template_timing: str | None
) -> tuple[Pick, Pick, dict[str, dict[str, Dist]]]:
    """[draw.*]: the trajectory's kind and timing, and every table's distributions."""
    draw = c.table(raw, "draw")
    c.keys(draw, "draw.", set(DRAW_TABLES) | {"trajectory"}, {"motion"})
    kind, timing = _trajectory(c, draw, template_timing)
    _path_tables(c, draw, set(kind.values))
    if "safety" in draw and "safety" in template:
        raise c.fail(
            "draw.safety",
            draw["safety"],
            "not with template.safety: give R_E (ee_radius) in one of them",
        )
    out = {
        table: _table_draws(c, table, draw[table])
        for table in DRAW_TABLES  # in the documented order, whatever the file's
        if table in draw
    }
    return kind, timing, out


def _template(c: Checker, raw: object) -> tuple[str | None, dict[str, Any]]:
    """`[template]`: the timing (None: not given), and the scenario tables checked as a
    scenario's are."""
    t = c.table(raw, "template")
    c.keys(t, "template.", {"timing", "safety", "success"}, set())
    timing = t.get("timing")
    if timing is not None and timing not in TIMINGS:
        raise c.fail("template.timing", timing, f"allowed: {', '.join(TIMINGS)}")
    tables = {k: t[k] for k in ("safety", "success") if k in t}
    # checked by the scenario parser's own table checks, the keys shown as `template.*`
    prefixed = _Prefixed(c.path, "template.")
    _ee_radius(prefixed, tables)
    _success(prefixed, tables)
    return timing, tables


class _Prefixed(Checker):
    """A checker whose errors name keys under `prefix` (a scenario table in a family)."""

    def __init__(self, path: str, prefix: str) -> None:
        super().__init__(path)
        self.prefix = prefix

    def fail(self, key: str, value: object, allowed: str) -> ScenarioError:
        return super().fail(self.prefix + key, value, allowed)


def _robot(c: Checker, raw: object, folder: Path) -> Pick:
    """`family.robot`: a robot name or file (relative to `folder`), or a choice of them;
    each is checked as a scenario's `robot` is (`model.robot_ref`), kept as written."""

    def check(v: object, key: str) -> str:
        robot_ref(c, v, key, folder)
        return str(v)

    return parse_pick(c, raw, "family.robot", check)


def parse_family(text: str, source: str, folder: Path | None = None) -> Family:
    """Parse and validate the TOML text of a family; `source` names it in errors, and a
    robot file it names is relative to `folder` (the family file's folder; the working
    directory when None)."""
    doc = load_toml(text, source)
    folder = (folder or Path.cwd()).resolve()
    c = Checker(source)
    c.keys(doc, "", {"family", "template", "draw"}, {"family", "draw"})
    head = c.table(doc["family"], "family")
    c.keys(
        head,
        "family.",
        {"name", "description", "robot", "redraws"},
        {"name", "description", "robot"},
    )
    name = c.name(head["name"], "family.name")
    description = c.string(head["description"], "family.description", MAX_DESCRIPTION_CHARS)
    robot = _robot(c, head["robot"], folder)
    redraws = parse_value(
        c, head.get("redraws", DEFAULT_REDRAWS), "family.redraws", FAMILY_BOUNDS["redraws"], True
    )
    template_timing, tables = _template(c, doc.get("template", {}))
    kind, timing, draws = _draws(c, doc["draw"], tables, template_timing)
    return Family(
        name=name,
        description=description,
        robot=robot,
        redraws=int(redraws),
        kind=kind,
        timing=timing,
        template=MappingProxyType(tables),
        draws=MappingProxyType({k: MappingProxyType(v) for k, v in draws.items()}),
        source=source,
        sha256=hashlib.sha256(text.encode()).hexdigest(),
        folder=folder,
    )


def family_names() -> list[str]:
    """The shipped families: bench/scenario/families/*.toml."""
    return sorted(p.stem for p in FAMILY_DIR.glob("*.toml"))


def load_family_file(path: Path) -> Family:
    """A family file (its robot files relative to its folder)."""
    what = f"a family is a path to a .toml file or one of: {', '.join(family_names())}"
    text = read_text_file(path, MAX_SCENARIO_BYTES, what)
    source = display_path(path) if path.is_absolute() else str(path)
    return parse_family(text, source, path.resolve().parent)


def is_family_file(path: Path) -> bool:
    """Whether the .toml file at `path` is a family (has a [family] table); a file that
    cannot be read or parsed is not one (loading it as a scenario says why)."""
    try:
        doc = tomllib.loads(read_text_file(path, MAX_SCENARIO_BYTES, ""))
    except (ScenarioError, tomllib.TOMLDecodeError, RecursionError, ValueError):
        return False
    return isinstance(doc.get("family"), dict)


def load_family(name_or_path: str) -> Family:
    """A shipped family by name, or a family file by path."""
    if name_or_path.endswith(".toml") or "/" in name_or_path:
        return load_family_file(Path(name_or_path))
    if name_or_path not in family_names():
        shown = name_or_path if len(name_or_path) <= 70 else f"{name_or_path[:60]}..."
        raise UsageError(
            f"unknown family {shown!r} (available: {', '.join(family_names())}, "
            "or a path to a family .toml file)"
        )
    path = FAMILY_DIR / f"{name_or_path}.toml"
    fam = load_family_file(path)
    if fam.name != name_or_path:
        raise ScenarioError(
            fam.source, "family.name", fam.name, f"must equal the file's stem {name_or_path!r}"
        )
    return fam
