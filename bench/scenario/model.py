"""Scenario files (TOML) -> frozen, validated `Scenario` objects.

The format is the scenario-file contract (docs/scenarios.md); every key is checked, and
an unknown key, a wrong type or an out-of-range value is a `ScenarioError` naming the file, the key and the value.  The
limits (file size and kind, names, every number's range, the number of steps) are
`bench.limits`.
Extension beyond the contract: an optional `[success]` table with the thresholds that
decide a run's `success` column (defaults below).

Obstacles may move: `velocity = [vx, vy, vz]` [m/s] (centre + velocity t) or `path =
[[t, x, y, z], ...]` (timed waypoints, times strictly increasing from t >= 0, linear
between them, the first point held before its time and the last after; the path then
gives the centre, so `center` is not given).  The optional `[plant]` table
(`bench.plant_mismatch`) makes the simulated plant differ from the model; it is the
plant's, never the method's task's.  An obstacle whose safety sphere (R_o + R_E) holds the
start pose's end-effector at t = 0 is an error.  `robot` is a registered robot's name or a
robot file (`*.toml`, relative to the scenario file or absolute), which `Scenario.robot`
holds as its absolute path (the text, and so the digest, stay the file's).
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mmbench.bench.errors import ScenarioError, UsageError
from mmbench.bench.limits import (
    MAX_DESCRIPTION_CHARS,
    MAX_POINTS,
    MAX_SCENARIO_BYTES,
    MAX_STEPS,
    NAME_PATTERN,
    NAME_RE,
)
from mmbench.bench.limits import SCENARIO_BOUNDS as B
from mmbench.bench.scenario.checker import Checker, load_toml, read_text_file
from mmbench.bench.scenario.obstacles import Obstacle, check_start_clear, parse_obstacles
from mmbench.bench.scenario.plant_spec import PlantMismatch, parse_plant
from mmbench.bench.scenario.robot_ref import robot_name_of, robot_ref
from mmbench.bench.scenario.success import Success
from mmbench.bench.scenario.trajectory import (
    TIMINGS,
    TRAJECTORY_KINDS,
    Circle,
    Line,
    Reference,
    Waypoints,
)
from mmbench.methods.task import Task, TaskObstacle

if TYPE_CHECKING:
    from mmbench.robots.model import Robot

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


@dataclass(frozen=True)
class Noise:
    """Gaussian measurement noise on what a method observes (the plant is not changed).

    Drawn from a generator seeded by the run's seed, so a seed reproduces a run and
    several seeds measure robustness.  Standard deviations:

    Attributes:
        base_xy_m: Of the base position x, y [m].
        heading_rad: Of the heading phi [rad].
        joints: Of each arm joint [rad] or [m].
    """

    base_xy_m: float = 0.0
    heading_rad: float = 0.0
    joints: float = 0.0

    @property
    def active(self) -> bool:
        return self.base_xy_m > 0 or self.heading_rad > 0 or self.joints > 0


@dataclass(frozen=True)
class Initial:
    base: tuple[float, float, float]  # x [m], y [m], phi [rad] of the axle midpoint
    arm: tuple[float, ...]


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    robot: str  # a registered name, or a robot file's absolute path (`robot_ref`)
    duration: float
    dt: float
    reference: Reference
    obstacles: tuple[Obstacle, ...]
    ee_radius: float
    initial: Initial | None
    success: Success = field(default_factory=Success)
    noise: Noise = field(default_factory=Noise)
    plant: PlantMismatch = field(default_factory=PlantMismatch)
    source: str = ""
    sha256: str = ""

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.dt))

    def detection_radius(self, obstacle: Obstacle) -> float:
        """R_d = R_o + R_E [m]."""
        return obstacle.radius + self.ee_radius

    def task(self, seed: int = 0) -> Task:
        """The narrow task a method is given for a run of this scenario with `seed` (the
        `[plant]` table stays out of it: the plant's, not the method's)."""
        return Task(
            dt=self.dt,
            steps=self.steps,
            reference=self.reference,
            obstacles=tuple(
                TaskObstacle(o.center, o.radius, self.detection_radius(o), o.velocity, o.path)
                for o in self.obstacles
            ),
            ee_radius=self.ee_radius,
            seed=int(seed),
        )


# --- parsing, one table at a time ------------------------------------------------


def _trajectory(c: Checker, t: dict, duration: float) -> Reference:
    kind = c.string(t.get("kind"), "trajectory.kind") if "kind" in t else None
    if kind not in TRAJECTORY_KINDS:
        raise c.fail("trajectory.kind", kind, f"allowed: {', '.join(TRAJECTORY_KINDS)}")
    common = {"kind", "timing"}
    path: Line | Circle | Waypoints
    if kind == "line":
        c.keys(t, "trajectory.", common | {"start", "end"}, {"start", "end"})
        start, end = (c.vector(t[k], f"trajectory.{k}", B["coordinate"]) for k in ("start", "end"))
        path = Line(start, end)
        if path.length <= 0:
            raise c.fail("trajectory.end", t["end"], "must differ from trajectory.start")
    elif kind == "circle":
        c.keys(
            t,
            "trajectory.",
            common | {"center", "radius", "start_angle", "turns"},
            {"center", "radius"},
        )
        path = Circle(
            c.vector(t["center"], "trajectory.center", B["coordinate"]),
            c.number(t["radius"], "trajectory.radius", B["radius"]),
            c.number(t.get("start_angle", 0.0), "trajectory.start_angle", B["angle"]),
            c.number(t.get("turns", 1.0), "trajectory.turns", B["turns"]),
        )
    else:
        c.keys(t, "trajectory.", common | {"points"}, {"points"})
        pts = c.items(t["points"], "trajectory.points", 2, MAX_POINTS, "[x, y, z] points")
        points = tuple(
            c.vector(p, f"trajectory.points[{i}]", B["coordinate"]) for i, p in enumerate(pts)
        )
        path = Waypoints(points)
        if path.length <= 0:
            raise c.fail("trajectory.points", pts, "must not all coincide")
    timing = t.get("timing", "uniform")
    if timing not in TIMINGS:
        raise c.fail("trajectory.timing", timing, f"allowed: {', '.join(TIMINGS)}")
    return Reference(path=path, duration=duration, timing=timing)


def _top_level(
    c: Checker, doc: dict, max_steps: int, folder: Path | None
) -> tuple[str, str, float, float]:
    """The top-level keys: name, robot (`robot_ref`), duration [s] and dt [s] (at most
    `max_steps`)."""
    top = {"name", "description", "robot", "duration", "dt", "trajectory", "obstacles"}
    top |= {"safety", "initial", "success", "noise", "plant"}
    c.keys(doc, "", top, {"name", "robot", "duration", "dt", "trajectory"})
    name = c.name(doc["name"], "name")
    robot = robot_ref(c, doc["robot"], "robot", folder)
    duration = c.number(doc["duration"], "duration", B["duration"])
    dt = c.number(doc["dt"], "dt", B["dt"])
    c.steps(duration, dt, max_steps)
    return name, robot, duration, dt


def _ee_radius(c: Checker, doc: dict) -> float:
    """`[safety]`: the end-effector radius R_E [m]."""
    safety = c.table(doc.get("safety", {}), "safety")
    c.keys(safety, "safety.", {"ee_radius"}, set())
    return c.number(safety.get("ee_radius", 0.1), "safety.ee_radius", B["ee_radius"])


def _initial(c: Checker, doc: dict, robot: str) -> Initial | None:
    """`[initial]`, whose arm has one value per joint of the scenario's robot (a name or
    a robot file's path, `robot_ref`)."""
    from mmbench.robots import resolve_spec

    if "initial" not in doc:
        return None
    ini = c.table(doc["initial"], "initial")
    c.keys(ini, "initial.", {"base", "arm"}, {"base", "arm"})
    n_arm = len(resolve_spec(robot).joints)
    base = c.vector(ini["base"], "initial.base", B["pose"])
    return Initial(base, c.vector(ini["arm"], "initial.arm", B["joint"], n_arm))


_SUCCESS_BOUND = {
    "min_obstacle_distance_m": "distance",
    "diverge_error_m": "diverge",
    "settle_s": "settle",
}


def _success(c: Checker, doc: dict) -> Success:
    succ = c.table(doc.get("success", {}), "success")
    c.keys(succ, "success.", set(Success.__dataclass_fields__), set())
    return Success(
        **{
            k: c.number(v, f"success.{k}", B[_SUCCESS_BOUND.get(k, "threshold")])
            for k, v in succ.items()
        }
    )


def _noise(c: Checker, doc: dict) -> Noise:
    raw_noise = c.table(doc.get("noise", {}), "noise")
    c.keys(raw_noise, "noise.", set(Noise.__dataclass_fields__), set())
    return Noise(**{k: c.number(v, f"noise.{k}", B["noise"]) for k, v in raw_noise.items()})


def parse_scenario(
    text: str, source: str, max_steps: int = MAX_STEPS, folder: Path | None = None
) -> Scenario:
    """Parse and validate the TOML text of a scenario; `source` names it in errors, and a
    robot file it names is relative to `folder` (the file's folder; the working
    directory when None).

    The tables are checked in file order (top level, trajectory, obstacles, safety,
    initial, success, noise, plant), so a file with several mistakes reports the first;
    then that no obstacle starts on the end-effector.  The digest is of `text` alone (a
    robot file's path is resolved, the text kept as it is).
    """
    doc = load_toml(text, source)
    c = Checker(source)
    name, robot, duration, dt = _top_level(c, doc, max_steps, folder)
    reference = _trajectory(c, c.table(doc["trajectory"], "trajectory"), duration)
    obstacles = parse_obstacles(c, doc)
    ee_radius = _ee_radius(c, doc)
    initial = _initial(c, doc, robot)
    success = _success(c, doc)
    noise = _noise(c, doc)
    plant = parse_plant(c, doc)
    description = c.string(doc.get("description", ""), "description", MAX_DESCRIPTION_CHARS)
    pose = None if initial is None else (initial.base, initial.arm)
    check_start_clear(c, reference, obstacles, ee_radius, robot, pose)
    return Scenario(
        name=name,
        description=description,
        robot=robot,
        duration=duration,
        dt=dt,
        reference=reference,
        obstacles=obstacles,
        ee_radius=ee_radius,
        initial=initial,
        success=success,
        noise=noise,
        plant=plant,
        source=source,
        sha256=hashlib.sha256(text.encode()).hexdigest(),
    )


def display_path(path: Path) -> str:
    """The path as rows and messages show it: relative to the project for shipped files."""
    root = SCENARIO_DIR.parents[2]  # the project: scenarios/ -> scenario/ -> bench/ -> root
    try:
        return str(path.resolve().relative_to(root))
    except ValueError:
        return str(path)


def load_scenario_file(path: Path, max_steps: int = MAX_STEPS) -> Scenario:
    """A scenario file: a regular file within `limits.MAX_SCENARIO_BYTES`, then parsed."""
    what = f"a scenario is a path to a .toml file or one of: {', '.join(scenario_names())}"
    text = read_text_file(path, MAX_SCENARIO_BYTES, what)
    source = display_path(path) if path.is_absolute() else str(path)
    return parse_scenario(text, source, max_steps, path.resolve().parent)


def scenario_names() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def load_scenario(name_or_path: str, max_steps: int = MAX_STEPS) -> Scenario:
    """A shipped scenario by name, or a `.toml` file by path; at most `max_steps` steps."""
    if name_or_path.endswith(".toml") or "/" in name_or_path:
        return load_scenario_file(Path(name_or_path), max_steps)
    path = SCENARIO_DIR / f"{name_or_path}.toml"
    if not NAME_RE.match(name_or_path) or not path.exists():
        shown = name_or_path if len(name_or_path) <= 70 else f"{name_or_path[:60]}..."
        raise UsageError(
            f"unknown scenario {shown!r} (available: {', '.join(scenario_names())}, "
            f"or a path to a .toml file; a name matches {NAME_PATTERN})"
        )
    sc = load_scenario_file(path, max_steps)
    if sc.name != name_or_path:
        raise ScenarioError(
            str(path), "name", sc.name, f"must equal the file's stem {name_or_path!r}"
        )
    return sc


def scenario_for_robot(scenario: Scenario, robot_name: str) -> Scenario:
    """The scenario as run on `robot_name`: an explicit start pose belongs to the
    scenario's own robot (by name, a robot file's too), so on another robot the start is
    computed."""
    if scenario.initial is None or robot_name == robot_name_of(scenario.robot):
        return scenario
    return dataclasses.replace(scenario, initial=None)


def initial_state(scenario: Scenario, robot: Robot) -> np.ndarray:
    """Start state s0 = [x, y, phi, arm...] of the robot for the scenario.

    Explicit `[initial]`, or computed: the robot's home arm posture (with the arm's
    vertical reach adjusted by damped Gauss-Newton when the home height misses the start
    point), heading along the trajectory's first horizontal direction of motion, and the
    base placed so the end-effector is exactly at the trajectory's start.
    """
    if scenario.initial is not None:
        lim = robot.limits
        given = scenario.initial.arm
        for i, (q, lo, hi) in enumerate(zip(given, lim.q_lower, lim.q_upper, strict=True)):
            if not lo <= q <= hi:
                raise ScenarioError(
                    scenario.source,
                    f"initial.arm[{i}]",
                    q,
                    f"outside joint {robot.joint_names[i]!r}'s limits [{lo:.4g}, {hi:.4g}]",
                )
        return robot.state(scenario.initial.base, scenario.initial.arm)
    p0 = scenario.reference.position(0.0)
    d = scenario.reference.initial_direction()
    if np.hypot(d[0], d[1]) < 1e-9:
        phi = 0.0
    else:
        phi = float(np.arctan2(d[1], d[0]))
    arm = robot.home.copy()
    lim = robot.limits
    for _ in range(300):  # match the start height with the arm joints alone (damped Gauss-Newton)
        s = robot.state([0.0, 0.0, phi], arm)
        p, J = robot.ee_position_jacobian(s)
        ez = p0[2] - p[2]
        if abs(ez) < 1e-12:
            break
        jz = J[2, robot.n_base :].copy()
        # joints at a limit that the step would push further out do not take part
        push = jz * ez
        jz[((arm <= lim.q_lower) & (push < 0)) | ((arm >= lim.q_upper) & (push > 0))] = 0.0
        arm = np.clip(arm + jz * ez / (jz @ jz + 1e-4), lim.q_lower, lim.q_upper)
    s = robot.state([0.0, 0.0, phi], arm)
    p = robot.ee_position(s)
    if abs(p[2] - p0[2]) > 1e-9:
        raise ScenarioError(
            scenario.source,
            "trajectory",
            [float(x) for x in p0],
            f"start height {p0[2]:.3f} m is out of robot {robot.name!r}'s reach from its "
            "home posture; give an [initial] table",
        )
    return robot.state([p0[0] - p[0], p0[1] - p[1], phi], arm)
