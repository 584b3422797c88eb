"""A family and a seed -> one ordinary, validated `Scenario`: the same on every machine.

The generator is numpy's `Generator(PCG64(SeedSequence([key, seed])))`, `key` the first
16 bytes of sha256(family name) as an integer (never Python's `hash()`, which differs
from process to process).  It draws the robot first, once per seed (`draw_robot`); then
each draw takes, in this order: the trajectory's kind and timing; the drawn kind's path
tables in `family.DRAW_TABLES` order (a line: start x, y, z, then heading, length, rise
or end x, y, z; a circle: x, y, z, radius, start_angle, turns; waypoints: start x, y, z,
then segments, heading and each piece's turn (from the second), length and rise);
speed, dt; the noise; the plant; the safety; last the obstacle count, then along,
offset, height, radius (and speed, course when given) of each obstacle.  A fixed value
takes nothing from the generator, so a family of a line (no [draw.trajectory]) draws
what it always drew.  An obstacle is at a fraction `along` of the path's length (a
line's point is p0 + along (p1 - p0), as it always was), moved `offset` to the left of
the motion there; a moving one (`speed`) is at that point at t = along x duration, when
a uniform-timed reference passes it, and moves horizontally at `course` [rad] from the
path's direction (+: to the left) all the while: the instance's `center` is its
position at t = 0, and `velocity`.  Every written number is rounded (coordinates, radii,
angles and turns to 1e-4, dt to 0.1 ms, noise and the plant's numbers to 1e-6), and the
lengths are summed in pure Python, so a last-bit difference of a machine's cos or sin
cannot change the text.

The draw is written as scenario TOML and parsed by the ordinary scenario parser (a
robot file relative to the family file), so the instance is exactly that text (its
`sha256` is the rows' `scenario_sha256`, and `bench scenario` prints it).  A draw is
rejected when:
  - the text does not validate (a derived value out of a scenario range);
  - the start, the end or a waypoint's height is out of the robot's reach from its home
    posture (`bench.scenario.initial_state` refuses it; a circle keeps its height);
  - an obstacle's centre is within R_d = R_o + R_E of the start (at t = 0; the scenario
    parser refuses it) or the end (at t = duration);
  - two obstacles overlap at t = 0 (centres closer than the sum of their radii).
A rejected draw is followed by a whole new draw (the robot stays) from the same
generator, up to the family's `redraws` (default 100) draws in all; then a
`ScenarioError` names the family, the seed and the last reason.  Accepted instances
therefore follow the distributions conditioned on being valid.
"""

from __future__ import annotations

import bisect
import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np

from mmbench.bench.errors import ScenarioError
from mmbench.bench.limits import MAX_STEPS_CEILING
from mmbench.bench.scenario.family import KIND_TABLES, PATH_TABLES, Family
from mmbench.bench.scenario.model import Scenario, initial_state, parse_scenario
from mmbench.bench.scenario.trajectory import Circle, Line, Path, Reference, Waypoints

_PLANT_INTEGERS = ("delay_steps", "substeps")
Point = tuple[float, float, float]


def family_rng(name: str, seed: int) -> np.random.Generator:
    """The generator of `name`'s instance `seed`: the same stream on every machine."""
    key = int.from_bytes(hashlib.sha256(name.encode()).digest()[:16], "big")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([key, int(seed)])))


def _r(x: float, digits: int = 4) -> float:
    return round(float(x), digits) + 0.0  # + 0.0: never "-0.0" in the text


def draw_robot(fam: Family, rng: np.random.Generator) -> str:
    """The robot of one seed, as the family writes it: drawn first, once per seed."""
    return fam.robot.draw(rng)


def _waypoint_draws(keys: Any, rng: np.random.Generator) -> dict[str, Any]:
    """[draw.waypoints]: the number of pieces, the first heading, then for each piece its
    turn (from the second on), length and rise."""
    segments = int(keys["segments"].draw(rng))
    heading = keys["heading"].draw(rng)
    pieces = []
    for i in range(segments):
        turn = keys["turn"].draw(rng) if i else 0.0
        pieces.append((turn, keys["length"].draw(rng), keys["rise"].draw(rng)))
    return {"heading": heading, "pieces": pieces}


def _xyz(table: dict[str, float]) -> Point:
    """A drawn point's x, y, z, rounded as written."""
    return _r(table["x"]), _r(table["y"]), _r(table["z"])


def _path(kind: str, d: dict[str, Any]) -> tuple[Path, float]:
    """The drawn path, its numbers rounded as they are written, and its length [m]
    (pure Python: the same last bit on every machine)."""
    if kind == "circle":
        c = d["circle"]
        radius, turns = _r(c["radius"]), _r(c.get("turns", 1.0))
        circle = Circle(_xyz(c), radius, _r(c.get("start_angle", 0.0)), turns)
        return circle, 2.0 * math.pi * radius * turns
    start = _xyz(d["start"])
    if kind == "waypoints":
        points: list[Point] = [start]
        h = d["waypoints"]["heading"]
        for turn, length, rise in d["waypoints"]["pieces"]:
            h += turn
            p = points[-1]
            points.append(
                (_r(p[0] + length * math.cos(h)), _r(p[1] + length * math.sin(h)), _r(p[2] + rise))
            )
        return Waypoints(tuple(points)), sum(math.dist(a, b) for a, b in pairwise(points))
    if "end" in d:
        end = _xyz(d["end"])
    else:
        h, length, rise = (d["line"][k] for k in ("heading", "length", "rise"))
        end = (
            _r(start[0] + length * math.cos(h)),
            _r(start[1] + length * math.sin(h)),
            _r(start[2] + rise),
        )
    return Line(start, end), math.dist(start, end)


def draw(fam: Family, rng: np.random.Generator, robot: str | None = None) -> dict[str, Any]:
    """One draw of every parameter but the robot (`draw_robot`; default: the family's
    first): the trajectory's kind and timing, its path, dt, duration, the noise, plant
    and safety tables, and the obstacles, rounded as they are written."""
    kind, timing = fam.kind.draw(rng), fam.timing.draw(rng)
    d: dict[str, Any] = {}
    for table, keys in fam.draws.items():
        if table == "obstacles" or (table in PATH_TABLES and table not in KIND_TABLES[kind]):
            continue
        if table == "waypoints":
            d[table] = _waypoint_draws(keys, rng)
        else:
            d[table] = {key: dist.draw(rng) for key, dist in keys.items()}
    path, path_length = _path(kind, d)
    dt = _r(d["motion"]["dt"])
    steps = max(1, math.ceil(path_length / d["motion"]["speed"] / dt - 1e-9))
    out: dict[str, Any] = {
        "robot": fam.robot.values[0] if robot is None else robot,
        "path": path,
        "timing": timing,
        "dt": dt,
        "duration": _r(steps * dt, 9),
    }
    out["obstacles"] = _obstacles(fam, rng, path, path_length, out["duration"])
    out["noise"] = {k: _r(v, 6) for k, v in d.get("noise", {}).items()}
    out["plant"] = {
        k: int(v) if k in _PLANT_INTEGERS else _r(v, 6) for k, v in d.get("plant", {}).items()
    }
    out["safety"] = {k: _r(v) for k, v in d.get("safety", {}).items()}
    return out


def _frame(path: Path, path_length: float, along: float) -> tuple[np.ndarray, np.ndarray]:
    """The point a fraction `along` of the path's length from its start, and the
    horizontal unit vector to the left of the motion there (a vertical motion: the
    world's y).  A line's is computed as it always was: p0 + along (p1 - p0)."""
    if isinstance(path, Line):
        p0, p1 = np.array(path.start), np.array(path.end)
        point = p0 + along * (p1 - p0)
        horizontal = np.array([p1[0] - p0[0], p1[1] - p0[1]])
    else:
        s = along * path_length
        point = _point(path, s)
        horizontal = path.tangent(np.asarray(s))[:2]
    norm = float(np.hypot(*horizontal))
    left = (
        np.array([-horizontal[1], horizontal[0], 0.0]) / norm
        if norm > 1e-9
        else np.array([0.0, 1.0, 0.0])
    )
    return point, left


def _point(path: Circle | Waypoints, s: float) -> np.ndarray:
    """The path's point at arc length `s` [m] (a waypoint path's from the pure-Python
    segment lengths `_path` used)."""
    if isinstance(path, Circle):
        return path.point1(s)
    cum = [0.0]
    for a, b in pairwise(path.points):
        cum.append(cum[-1] + math.dist(a, b))
    i = min(max(bisect.bisect_right(cum, s) - 1, 0), len(cum) - 2)
    seg = cum[i + 1] - cum[i]
    frac = min(max((s - cum[i]) / seg, 0.0), 1.0) if seg > 0 else 0.0
    a, b = path.points[i], path.points[i + 1]
    return np.array([a[j] + (b[j] - a[j]) * frac for j in range(3)])


def _obstacles(
    fam: Family, rng: np.random.Generator, path: Path, path_length: float, duration: float
) -> list:
    """`count` spheres, each at a fraction `along` of the path's length, moved `offset`
    to the left of the motion there and `height` up; a moving one is there at t = along x
    duration, and its `center` is where it is at t = 0."""
    keys = fam.draws.get("obstacles")
    if keys is None:
        return []
    out = []
    for _ in range(int(keys["count"].draw(rng))):
        along, offset, height, radius = (
            keys[k].draw(rng) for k in ("along", "offset", "height", "radius")
        )
        point, left = _frame(path, path_length, along)
        c = point + offset * left + np.array([0.0, 0.0, height])
        velocity = None
        if "speed" in keys:
            speed = keys["speed"].draw(rng)
            course = keys["course"].draw(rng) if "course" in keys else math.pi / 2
            forward = np.cross(left, [0.0, 0.0, 1.0])  # the path's horizontal direction
            v = speed * (math.cos(course) * forward + math.sin(course) * left)
            velocity = tuple(_r(x, 5) for x in v)
            c = c - along * duration * np.array(velocity)  # where it is at t = 0
        out.append((tuple(_r(x) for x in c), _r(radius), velocity))
    return out


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v: tuple) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]"


def _trajectory_lines(path: Path, timing: str) -> list[str]:
    """The [trajectory] table of `path`."""
    q = json.dumps
    if isinstance(path, Line):
        keys = ['kind = "line"', f"start = {_vec(path.start)}", f"end = {_vec(path.end)}"]
    elif isinstance(path, Circle):
        keys = [
            'kind = "circle"',
            f"center = {_vec(path.center)}",
            f"radius = {_num(path.radius)}",
            f"start_angle = {_num(path.start_angle)}",
            f"turns = {_num(path.turns)}",
        ]
    else:
        points = ", ".join(_vec(p) for p in path.points)
        keys = ['kind = "waypoints"', f"points = [{points}]"]
    return ["[trajectory]", *keys, f"timing = {q(timing)}"]


def instance_text(fam: Family, seed: int, attempt: int, d: dict[str, Any]) -> str:
    """The instance as a scenario file; its first line says where it comes from."""
    q = json.dumps  # a JSON string is a TOML basic string (the description is one line)
    lines = [
        f"# instance {seed} of family {fam.name} (draw {attempt} of at most {fam.redraws}): "
        f"bench scenario {fam.name} --seed {seed}",
        f"name = {q(fam.name)}",
        f"description = {q(fam.description, ensure_ascii=False)}",
        f"robot = {q(d['robot'], ensure_ascii=False)}",
        f"duration = {_num(d['duration'])}",
        f"dt = {_num(d['dt'])}",
        "",
        *_trajectory_lines(d["path"], d["timing"]),
    ]
    for center, radius, velocity in d["obstacles"]:
        lines += ["", "[[obstacles]]", f"center = {_vec(center)}", f"radius = {_num(radius)}"]
        if velocity is not None:
            lines.append(f"velocity = {_vec(velocity)}")
    tables = {**fam.template, "noise": d["noise"], "plant": d["plant"]}
    if d["safety"]:
        tables["safety"] = d["safety"]
    for table in ("safety", "success", "noise", "plant"):
        if tables.get(table):
            lines += ["", f"[{table}]"]
            lines += [
                f"{k} = {v}" if k in _PLANT_INTEGERS else f"{k} = {_num(v)}"
                for k, v in tables[table].items()
            ]
    return "\n".join(lines) + "\n"


def _ends(sc: Scenario) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Where the reference starts and ends (a line's: its points as written)."""
    path = sc.reference.path
    if isinstance(path, Line):
        return path.start, path.end
    start, end = (sc.reference.position(t) for t in (0.0, sc.duration))
    return tuple(float(x) for x in start), tuple(float(x) for x in end)


def _height_checks(sc: Scenario) -> list[tuple[str, Point, Point]]:
    """(what, point, a point before it) of every point past the start whose height must
    be in reach: a line's end, each later point of a waypoint path (its last: the end);
    a circle keeps the start's height."""
    path = sc.reference.path
    if isinstance(path, Line):
        return [("end", path.end, path.start)]
    if isinstance(path, Waypoints):
        n = len(path.points) - 1
        return [
            ("end" if i == n else f"point {i}", path.points[i], path.points[i - 1])
            for i in range(1, n + 1)
        ]
    return []


def rejection(sc: Scenario, robot: Any) -> str | None:
    """Why the instance `sc` is refused (module docstring), or None."""
    try:
        initial_state(sc, robot)
    except ScenarioError as exc:
        return f"start: {exc.allowed}"
    for what, point, before in _height_checks(sc):
        back = Reference(Line(point, before), sc.duration, sc.reference.timing)
        try:
            initial_state(dataclasses.replace(sc, reference=back), robot)
        except ScenarioError as exc:
            return f"{what}: {exc.allowed.replace('start height', f'{what} height')}"
    start, end = _ends(sc)
    ends = {"start": (np.array(start), 0.0), "end": (np.array(end), sc.duration)}
    for i, o in enumerate(sc.obstacles):
        c = np.array(o.center)
        for which, (p, t) in ends.items():
            if np.linalg.norm(o.positions(t) - p) <= sc.detection_radius(o):
                return f"obstacles[{i}] is within R_d = R_o + R_E of the {which}"
        for j, other in enumerate(sc.obstacles[:i]):
            if np.linalg.norm(c - np.array(other.center)) < o.radius + other.radius:
                return f"obstacles[{i}] overlaps obstacles[{j}]"
    return None


@dataclass(frozen=True)
class Instance:
    """Instance `seed` of a family.

    Attributes:
        text: The scenario file it is (what `bench scenario` prints).
        scenario: That text parsed.
        attempt: Which draw was accepted (1 = the first).
    """

    text: str
    scenario: Scenario
    attempt: int


def instance_of(fam: Family, seed: int) -> Instance:
    """Instance `seed` of `fam` (module docstring: the draws and the rejection rule)."""
    from mmbench.robots.model import load_robot

    rng = family_rng(fam.name, seed)
    robot = draw_robot(fam, rng)  # once per seed: every draw below is on that robot
    source = f"{fam.source} seed {seed}"
    why = ""
    for attempt in range(1, fam.redraws + 1):
        text = instance_text(fam, seed, attempt, draw(fam, rng, robot))
        try:
            # the steps limit is --max-steps's, checked by the caller: a flag must never
            # change which instance a seed is; a robot file is the family file's
            sc = parse_scenario(text, source, MAX_STEPS_CEILING, fam.folder)
        except ScenarioError as exc:
            why = str(exc).removeprefix(f"{source}: ")
            continue
        reason = rejection(sc, load_robot(sc.robot))
        if reason is None:
            return Instance(text, sc, attempt)
        why = reason
    raise ScenarioError(
        fam.source,
        None,
        seed,
        f"family {fam.name!r}, seed {seed}: no valid instance in {fam.redraws} draws "
        f"(the last: {why}); widen its distributions or raise family.redraws",
    )


def expand(fam: Family, seed: int) -> Scenario:
    """The scenario of instance `seed` of `fam`."""
    return instance_of(fam, seed).scenario
