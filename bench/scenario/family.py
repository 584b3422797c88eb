"""Scenario family files (TOML) -> frozen, validated `Family` objects.

A family is a scenario template plus distributions for its parameters; `bench.
family_expand` turns a family and a seed into one ordinary `Scenario`.  The grammar
(docs/families.md has it with the shipped families' tables):

```toml
[family]
name = "obstacle_field"          # required, [a-z0-9_]{1,64}, the file's stem when shipped
description = "one line"         # required
robot = "paper_mm"               # required: a name from `bench list`
redraws = 100                    # optional: draws tried per seed before giving up

[template]                       # optional: copied into every instance as they are
timing = "uniform"               # the line's timing: uniform | min_jerk
safety = { ee_radius = 0.1 }     # the scenario's [safety] table
success = { final_error_m = 0.005 }   # the scenario's [success] table

[draw.start]                     # required: the line's start [m], world frame
x = { uniform = [0.5, 1.5] }
y = { uniform = [0.5, 1.5] }
z = 0.2                          # a number is a fixed value
[draw.line]                      # the line from its start (or [draw.end] with x, y, z)
heading = { uniform = [-3.14159, 3.14159] }   # [rad] of its horizontal direction
length = { uniform = [3.0, 4.5] }             # [m] horizontal length
rise = { uniform = [-0.1, 0.3] }              # [m] end height - start height
[draw.motion]                    # required
speed = { uniform = [0.45, 0.6] }   # [m/s]: duration = length / speed, up to a whole dt
dt = 0.01                        # [s]
[draw.obstacles]                 # optional: spheres near the line
count = { int = [1, 4] }         # how many
along = { uniform = [0.25, 0.85] }   # centre's point on the line, fraction from the start
offset = { uniform = [-0.15, 0.15] } # [m] horizontal, left of the direction of motion
height = { uniform = [-0.05, 0.05] } # [m] above that point
radius = { uniform = [0.1, 0.2] }    # R_o [m]
speed = { uniform = [0.1, 0.3] }     # optional [m/s]: the sphere moves, and is at the
course = { choice = [1.5708, -1.5708] }  # point above when the reference passes it;
                                     # course [rad] from the line's direction, + = left
[draw.noise]                     # optional: the scenario's [noise] (absent keys: 0)
joints = { choice = [0.0005, 0.001, 0.002] }
```
A distribution is a number (fixed), or a table with exactly one of `uniform = [lo,
hi]`, `int = [lo, hi]` (inclusive) or `choice = [v, ...]`.  Every key is checked like a
scenario's: an unknown key, a wrong type or a value out of its range (`bench.limits`)
is a `ScenarioError` naming the file, the key and the value.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from mmbench.bench.errors import ScenarioError, UsageError
from mmbench.bench.limits import (
    DEFAULT_REDRAWS,
    FAMILY_BOUNDS,
    MAX_CHOICES,
    MAX_DESCRIPTION_CHARS,
    MAX_SCENARIO_BYTES,
    SCENARIO_BOUNDS,
    Bound,
)
from mmbench.bench.scenario.checker import Checker, load_toml, read_text_file
from mmbench.bench.scenario.model import _ee_radius, _success, display_path
from mmbench.bench.scenario.trajectory import TIMINGS

FAMILY_DIR = Path(__file__).resolve().parent / "families"

# [draw.TABLE] -> its keys -> the name of each key's bound (FAMILY_BOUNDS or
# SCENARIO_BOUNDS); the order is the order of the draws (docs/families.md)
DRAW_TABLES: dict[str, dict[str, str]] = {
    "start": {"x": "coordinate", "y": "coordinate", "z": "coordinate"},
    "end": {"x": "coordinate", "y": "coordinate", "z": "coordinate"},
    "line": {"heading": "angle", "length": "length", "rise": "coordinate"},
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
}
_OPTIONAL_KEYS = {"noise": set(DRAW_TABLES["noise"]), "obstacles": {"speed", "course"}}
_INTEGER_KEYS = {("obstacles", "count")}
_DIST_KINDS = ("uniform", "int", "choice")


def _bound(name: str) -> Bound:
    return FAMILY_BOUNDS.get(name) or SCENARIO_BOUNDS[name]


@dataclass(frozen=True)
class Dist:
    """One parameter's distribution.

    Attributes:
        kind: "value" (fixed), "uniform" (continuous on [lo, hi]), "int" (integers
            lo..hi, both included) or "choice" (one of the values, equally likely).
        values: The value; lo, hi; or the choices.
    """

    kind: str
    values: tuple[float, ...]

    def draw(self, rng: np.random.Generator) -> float:
        """One value; a fixed value draws nothing from `rng`."""
        if self.kind == "value":
            return self.values[0]
        if self.kind == "uniform":
            lo, hi = self.values
            return float(rng.uniform(lo, hi))
        if self.kind == "int":
            lo, hi = self.values
            return float(rng.integers(int(lo), int(hi), endpoint=True))
        return self.values[int(rng.integers(len(self.values)))]

    def describe(self) -> str:
        """As docs/families.md shows it, e.g. "uniform [0.5, 1.5]"."""
        if self.kind == "value":
            return f"{self.values[0]:g}"
        if self.kind == "choice":
            return "one of " + ", ".join(f"{v:g}" for v in self.values)
        return f"{self.kind} [{self.values[0]:g}, {self.values[1]:g}]"


@dataclass(frozen=True)
class Family:
    """A validated family file.

    Attributes:
        name: The family's name: every instance's `name`, and the rows' `scenario`.
        description: One line, every instance's too.
        robot: Robot name.
        redraws: Draws tried per seed before `bench.family_expand` gives up.
        timing: The line's timing (`bench.trajectory.TIMINGS`).
        template: The scenario tables copied as they are (`safety`, `success`).
        draws: [draw.TABLE] -> key -> its distribution, in `DRAW_TABLES` order.
        source: The file, as errors and rows name it.
        sha256: Of the file's text.
    """

    name: str
    description: str
    robot: str
    redraws: int
    timing: str
    template: MappingProxyType
    draws: MappingProxyType
    source: str
    sha256: str


def _dist(c: Checker, raw: object, key: str, bound: Bound, integer: bool) -> Dist:
    kinds = ", ".join(f"{k} = [...]" for k in _DIST_KINDS)
    allowed = f"must be a number or a table with one of {kinds}"
    if not isinstance(raw, dict):
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise c.fail(key, raw, allowed)
        return Dist("value", (_value(c, raw, key, bound, integer),))
    if len(raw) != 1 or next(iter(raw)) not in _DIST_KINDS:
        raise c.fail(key, raw, allowed)
    kind, args = next(iter(raw.items()))
    if kind == "choice":
        items = c.items(args, f"{key}.choice", 1, MAX_CHOICES, "numbers")
        return Dist(
            kind,
            tuple(_value(c, v, f"{key}.choice[{i}]", bound, integer) for i, v in enumerate(items)),
        )
    pair = c.items(args, f"{key}.{kind}", 2, 2, "numbers, [lo, hi]")
    lo, hi = (_value(c, v, f"{key}.{kind}[{i}]", bound, kind == "int") for i, v in enumerate(pair))
    if lo > hi:
        raise c.fail(f"{key}.{kind}", args, "needs lo <= hi")
    if integer and kind == "uniform":
        raise c.fail(key, raw, "must be an integer, int = [lo, hi] or choice = [...] of integers")
    return Dist(kind, (lo, hi))


def _value(c: Checker, v: object, key: str, bound: Bound, integer: bool) -> float:
    if integer and (isinstance(v, bool) or not isinstance(v, int)):
        raise c.fail(key, v, "must be an integer")
    return c.number(v, key, bound)


def _draws(c: Checker, raw: object) -> dict[str, dict[str, Dist]]:
    draw = c.table(raw, "draw")
    c.keys(draw, "draw.", set(DRAW_TABLES), {"start", "motion"})
    if ("end" in draw) == ("line" in draw):
        raise c.fail("draw", sorted(draw), "needs exactly one of [draw.end] and [draw.line]")
    out: dict[str, dict[str, Dist]] = {}
    for table, keys in DRAW_TABLES.items():  # in the documented order, whatever the file's
        if table not in draw:
            continue
        t = c.table(draw[table], f"draw.{table}")
        required = set(keys) - _OPTIONAL_KEYS.get(table, set())
        c.keys(t, f"draw.{table}.", set(keys), required)
        out[table] = {
            k: _dist(c, t[k], f"draw.{table}.{k}", _bound(b), (table, k) in _INTEGER_KEYS)
            for k, b in keys.items()
            if k in t
        }
        if table == "obstacles" and "course" in t and "speed" not in t:
            raise c.fail("draw.obstacles.course", t["course"], "needs draw.obstacles.speed")
    return out


def _template(c: Checker, raw: object) -> tuple[str, dict[str, Any]]:
    """`[template]`: the timing, and the scenario tables checked as a scenario's are."""
    t = c.table(raw, "template")
    c.keys(t, "template.", {"timing", "safety", "success"}, set())
    timing = t.get("timing", "uniform")
    if timing not in TIMINGS:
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


def parse_family(text: str, source: str) -> Family:
    """Parse and validate the TOML text of a family; `source` names it in errors."""
    doc = load_toml(text, source)
    from mmbench.robots import ROBOTS, robot_names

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
    robot = c.string(head["robot"], "family.robot")
    if robot not in ROBOTS:
        raise c.fail(
            "family.robot", robot, f"unknown robot (available: {', '.join(robot_names())})"
        )
    redraws = _value(
        c, head.get("redraws", DEFAULT_REDRAWS), "family.redraws", FAMILY_BOUNDS["redraws"], True
    )
    timing, tables = _template(c, doc.get("template", {}))
    return Family(
        name=name,
        description=description,
        robot=robot,
        redraws=int(redraws),
        timing=timing,
        template=MappingProxyType(tables),
        draws=MappingProxyType({k: MappingProxyType(v) for k, v in _draws(c, doc["draw"]).items()}),
        source=source,
        sha256=hashlib.sha256(text.encode()).hexdigest(),
    )


def family_names() -> list[str]:
    """The shipped families: bench/scenario/families/*.toml."""
    return sorted(p.stem for p in FAMILY_DIR.glob("*.toml"))


def load_family_file(path: Path) -> Family:
    what = f"a family is a path to a .toml file or one of: {', '.join(family_names())}"
    text = read_text_file(path, MAX_SCENARIO_BYTES, what)
    return parse_family(text, display_path(path) if path.is_absolute() else str(path))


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
