"""A family and a seed -> one ordinary, validated `Scenario`: the same on every machine.

The generator is numpy's `Generator(PCG64(SeedSequence([key, seed])))`, `key` the first
16 bytes of sha256(family name) as an integer (never Python's `hash()`, which differs
from process to process).  One draw takes the parameters in `family.DRAW_TABLES` order
(start x, y, z; end x, y, z or heading, length, rise; speed, dt; the obstacle count,
then along, offset, height, radius (and speed, course when given) of each obstacle; the
noise), a fixed value taking nothing from the generator.  A moving obstacle (`speed`) is
at its drawn point at t = along x duration, when a uniform-speed reference passes that
point, and moves horizontally at `course` [rad] from the line's direction (+: to the
left) all the while: the instance's `center` is its position at t = 0, and `velocity`.  Every written number is rounded (coordinates and radii to
0.1 mm, dt to 0.1 ms, noise to 1e-6), so a last-bit difference of a machine's cos or sin
cannot change the text.

The draw is written as scenario TOML and parsed by the ordinary scenario parser, so the
instance is exactly that text (its `sha256` is the rows' `scenario_sha256`, and
`bench scenario` prints it).  A draw is rejected when:
  - the text does not validate (a derived value out of a scenario range);
  - the start or the end height is out of the robot's reach from its home posture
    (`bench.scenario.initial_state` refuses it);
  - an obstacle's centre is within R_d = R_o + R_E of the start (at t = 0; the scenario
    parser refuses it) or the end (at t = duration);
  - two obstacles overlap at t = 0 (centres closer than the sum of their radii).
A rejected draw is followed by a whole new draw from the same generator, up to the
family's `redraws` (default 100) draws in all; then a `ScenarioError` names the family,
the seed and the last reason.  Accepted instances therefore follow the distributions
conditioned on being valid.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmbench.bench.errors import ScenarioError
from mmbench.bench.limits import MAX_STEPS_CEILING
from mmbench.bench.scenario.family import Family
from mmbench.bench.scenario.model import Scenario, initial_state, parse_scenario
from mmbench.bench.scenario.trajectory import Line, Reference


def family_rng(name: str, seed: int) -> np.random.Generator:
    """The generator of `name`'s instance `seed`: the same stream on every machine."""
    key = int.from_bytes(hashlib.sha256(name.encode()).digest()[:16], "big")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([key, int(seed)])))


def _r(x: float, digits: int = 4) -> float:
    return round(float(x), digits) + 0.0  # + 0.0: never "-0.0" in the text


def draw(fam: Family, rng: np.random.Generator) -> dict[str, Any]:
    """One draw of every parameter: the instance's start, end, dt, duration, obstacles
    and noise, rounded as they are written."""
    d: dict[str, dict[str, Any]] = {table: {} for table in fam.draws}
    for table, keys in fam.draws.items():
        if table == "obstacles":
            continue
        for key, dist in keys.items():
            d[table][key] = dist.draw(rng)
    start = tuple(_r(d["start"][k]) for k in "xyz")
    if "end" in d:
        end = tuple(_r(d["end"][k]) for k in "xyz")
    else:
        h, length, rise = (d["line"][k] for k in ("heading", "length", "rise"))
        end = (
            _r(start[0] + length * math.cos(h)),
            _r(start[1] + length * math.sin(h)),
            _r(start[2] + rise),
        )
    dt = _r(d["motion"]["dt"])
    path_length = math.dist(start, end)
    steps = max(1, math.ceil(path_length / d["motion"]["speed"] / dt - 1e-9))
    out: dict[str, Any] = {"start": start, "end": end, "dt": dt, "duration": _r(steps * dt, 9)}
    out["obstacles"] = _obstacles(fam, rng, start, end, out["duration"])
    out["noise"] = {k: _r(v, 6) for k, v in d.get("noise", {}).items()}
    return out


def _obstacles(
    fam: Family, rng: np.random.Generator, start: tuple, end: tuple, duration: float
) -> list:
    keys = fam.draws.get("obstacles")
    if keys is None:
        return []
    p0, p1 = np.array(start), np.array(end)
    horizontal = np.array([p1[0] - p0[0], p1[1] - p0[1]])
    norm = float(np.hypot(*horizontal))
    # left of the direction of motion; a vertical line has none: the world's y
    left = (
        np.array([-horizontal[1], horizontal[0], 0.0]) / norm
        if norm > 1e-9
        else np.array([0.0, 1.0, 0.0])
    )
    out = []
    for _ in range(int(keys["count"].draw(rng))):
        along, offset, height, radius = (
            keys[k].draw(rng) for k in ("along", "offset", "height", "radius")
        )
        c = p0 + along * (p1 - p0) + offset * left + np.array([0.0, 0.0, height])
        velocity = None
        if "speed" in keys:
            speed = keys["speed"].draw(rng)
            course = keys["course"].draw(rng) if "course" in keys else math.pi / 2
            forward = np.cross(left, [0.0, 0.0, 1.0])  # the line's horizontal direction
            v = speed * (math.cos(course) * forward + math.sin(course) * left)
            velocity = tuple(_r(x, 5) for x in v)
            c = c - along * duration * np.array(velocity)  # where it is at t = 0
        out.append((tuple(_r(x) for x in c), _r(radius), velocity))
    return out


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v: tuple) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]"


def instance_text(fam: Family, seed: int, attempt: int, d: dict[str, Any]) -> str:
    """The instance as a scenario file; its first line says where it comes from."""
    q = json.dumps  # a JSON string is a TOML basic string (the description is one line)
    lines = [
        f"# instance {seed} of family {fam.name} (draw {attempt} of at most {fam.redraws}): "
        f"bench scenario {fam.name} --seed {seed}",
        f"name = {q(fam.name)}",
        f"description = {q(fam.description, ensure_ascii=False)}",
        f"robot = {q(fam.robot)}",
        f"duration = {_num(d['duration'])}",
        f"dt = {_num(d['dt'])}",
        "",
        "[trajectory]",
        'kind = "line"',
        f"start = {_vec(d['start'])}",
        f"end = {_vec(d['end'])}",
        f"timing = {q(fam.timing)}",
    ]
    for center, radius, velocity in d["obstacles"]:
        lines += ["", "[[obstacles]]", f"center = {_vec(center)}", f"radius = {_num(radius)}"]
        if velocity is not None:
            lines.append(f"velocity = {_vec(velocity)}")
    tables = {**fam.template, "noise": d["noise"]}
    for table in ("safety", "success", "noise"):
        if tables.get(table):
            lines += ["", f"[{table}]"]
            lines += [f"{k} = {_num(v)}" for k, v in tables[table].items()]
    return "\n".join(lines) + "\n"


def rejection(sc: Scenario, robot: Any) -> str | None:
    """Why the instance `sc` is refused (module docstring), or None."""
    try:
        initial_state(sc, robot)
    except ScenarioError as exc:
        return f"start: {exc.allowed}"
    path = sc.reference.path
    assert isinstance(path, Line)  # an instance's text has kind = "line"
    reverse = dataclasses.replace(
        sc, reference=Reference(Line(path.end, path.start), sc.duration, sc.reference.timing)
    )
    try:
        initial_state(reverse, robot)
    except ScenarioError as exc:
        return f"end: {exc.allowed.replace('start height', 'end height')}"
    ends = {"start": (np.array(path.start), 0.0), "end": (np.array(path.end), sc.duration)}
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

    robot = load_robot(fam.robot)
    rng = family_rng(fam.name, seed)
    source = f"{fam.source} seed {seed}"
    why = ""
    for attempt in range(1, fam.redraws + 1):
        text = instance_text(fam, seed, attempt, draw(fam, rng))
        try:
            # the steps limit is --max-steps's, checked by the caller: a flag must never
            # change which instance a seed is
            sc = parse_scenario(text, source, MAX_STEPS_CEILING)
        except ScenarioError as exc:
            why = str(exc).removeprefix(f"{source}: ")
            continue
        reason = rejection(sc, robot)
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
