"""Moving obstacles: the file keys and their mistakes, the motion, the clearance metric
against a hand computation, every method reading them as they are now (never ahead),
the families that draw them and the X-Y figure that draws their tracks."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mmbench.bench.errors import ScenarioError
from mmbench.bench.run import metrics
from mmbench.bench.run.plant import Plant
from mmbench.bench.run.single import run
from mmbench.bench.scenario.expand import instance_of
from mmbench.bench.scenario.family import load_family
from mmbench.bench.scenario.model import initial_state, load_scenario, parse_scenario
from mmbench.bench.store import traces
from mmbench.methods.base import Observation
from mmbench.methods.errors import MethodFailure
from mmbench.methods.registry import METHODS, availability, make_method
from mmbench.methods.task import Task
from mmbench.robots.model import load_robot
from tests.unit.scenario.test_scenario import GOOD

ROOT = Path(__file__).resolve().parents[3]

# the end-effector holds still at the start (1, 1, 0.2) (the reference moves 1 cm); the
# sphere (R_o 0.1) passes it
# 0.4 m away in x, moving +y at 0.5 m/s, level with it at t = 2 s (a step time)
STILL = GOOD.replace("duration = 2.0", "duration = 4.0").replace(
    "[2.0, 1.5, 0.3]", "[1.01, 1.0, 0.2]"
)
PASSING = (
    STILL + "[[obstacles]]\ncenter = [1.4, 0.0, 0.2]\nradius = 0.1\nvelocity = [0.0, 0.5, 0.0]\n"
)
ON_PATH = STILL + (
    "[[obstacles]]\nradius = 0.1\n"
    "path = [[1.0, 1.4, -0.5, 0.2], [3.0, 1.4, 2.5, 0.2], [3.5, 1.4, 2.5, 0.7]]\n"
)


def test_a_velocity_moves_the_centre_and_a_path_is_held_interpolated_and_held():
    sc = parse_scenario(ON_PATH, "p.toml")
    (o,) = sc.obstacles
    assert o.center == (1.4, -0.5, 0.2)  # the path's first point
    np.testing.assert_allclose(
        o.positions([0.0, 1.0, 2.0, 3.25, 9.0]),
        [[1.4, -0.5, 0.2], [1.4, -0.5, 0.2], [1.4, 1.0, 0.2], [1.4, 2.5, 0.45], [1.4, 2.5, 0.7]],
        atol=1e-15,
    )
    (now,) = sc.task().obstacles_at(2.0)  # what a method sees: position and velocity now
    np.testing.assert_allclose(now.center, [1.4, 1.0, 0.2], atol=1e-15)
    np.testing.assert_allclose(now.velocity, [0.0, 1.5, 0.0], atol=1e-15)
    np.testing.assert_array_equal(sc.task().obstacles_at(0.5)[0].velocity, 0.0)  # held
    np.testing.assert_array_equal(sc.task().obstacles_at(4.0)[0].velocity, 0.0)  # held
    (v,) = parse_scenario(PASSING, "v.toml").task().obstacles_at(3.0)
    np.testing.assert_allclose(v.center, [1.4, 1.5, 0.2], atol=1e-15)
    np.testing.assert_array_equal(v.velocity, [0.0, 0.5, 0.0])
    assert not load_scenario("obstacle").task().moving_obstacles
    assert load_scenario("obstacle_crossing").task().moving_obstacles


@pytest.mark.parametrize("text", [PASSING, ON_PATH], ids=["velocity", "path"])
def test_the_clearance_metric_uses_the_obstacle_where_it_is_at_each_step(text, fake_methods):
    """Hand computation: the end-effector stands at (1, 1, 0.2); the centre passes at
    (1.4, 1, 0.2) at t = 2 s, so the clearance is 0.4 - 0.1 = 0.3 m then, its minimum.
    Taken at the start position the obstacle would seem sqrt(0.4^2 + 1^2) - 0.1 (or 1.5) m
    away."""
    sc = parse_scenario(text, "m.toml")
    fake_methods(sleeper="Sleeper")
    res = run("sleeper", sc)
    assert res.row["status"] == "ok"
    assert res.row["min_obstacle_distance_m"] == pytest.approx(0.3, abs=1e-9)
    d = res.trace[traces.OBSTACLE_DISTANCE].to_numpy()
    t = res.trace[traces.TIME].to_numpy()
    c = sc.obstacles[0].positions(t)
    np.testing.assert_allclose(d, np.linalg.norm(c - [1.0, 1.0, 0.2], axis=1) - 0.1, atol=1e-9)
    assert int(np.argmin(d)) == 200  # t = 2 s


def test_the_distance_function_takes_each_row_at_its_time():
    """By hand, the sphere of PASSING (centre (1.4, 0.5 t, 0.2), R_o 0.1): at t = 0 from
    (1, 1, 0.2): sqrt(0.4^2 + 1) - 0.1; at t = 2 from (1.4, 1.2, 0.2): 0.2 - 0.1; at t = 2
    from (1, 1, 0.5): sqrt(0.4^2 + 0.3^2) - 0.1 = 0.4."""
    sc = parse_scenario(PASSING, "m.toml")
    ee = np.array([[1.0, 1.0, 0.2], [1.4, 1.2, 0.2], [1.0, 1.0, 0.5]])
    got = metrics.obstacle_distances(ee, sc, np.array([0.0, 2.0, 2.0]))
    np.testing.assert_allclose(got, [math.hypot(0.4, 1.0) - 0.1, 0.1, 0.4], atol=1e-12)
    with pytest.raises(ValueError, match="need the rows' times"):
        metrics.obstacle_distances(ee, sc)


BAD = [
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5]",
        "obstacles[0].velocity",
        "list of 3 numbers",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 500.0, 0.0]",
        "obstacles[0].velocity[1]",
        "in [-100, 100] m/s",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        'velocity = [0.0, "fast", 0.0]',
        "obstacles[0].velocity[1]",
        "must be a number",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5, 0.0]\npath = [[0, 1, 1, 1], [1, 2, 2, 2]]",
        "obstacles[0].velocity",
        "not allowed with path",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "path = [[0, 1, 1, 1], [1, 2, 2, 2]]",
        "obstacles[0].center",
        "not allowed with path",
    ),
    ("center = [1.4, 0.0, 0.2]\n", "", "obstacles[0].center", "required key is missing"),
    ("velocity = [0.0, 0.5, 0.0]", "speed = 0.5", "obstacles[0].speed", "unknown key"),
    (
        "center = [1.4, 0.0, 0.2]\nradius = 0.1\nvelocity = [0.0, 0.5, 0.0]",
        "radius = 0.1\npath = [[0.0, 1.4, 0.0, 0.2], [0.0, 1.4, 1.0, 0.2]]",
        "obstacles[0].path[1][0]",
        "times strictly increase",
    ),
    (
        "center = [1.4, 0.0, 0.2]\nradius = 0.1\nvelocity = [0.0, 0.5, 0.0]",
        "radius = 0.1\npath = [[2.0, 1.4, 0.0, 0.2], [1.0, 1.4, 1.0, 0.2]]",
        "obstacles[0].path[1][0]",
        "times strictly increase",
    ),
    (
        "center = [1.4, 0.0, 0.2]\nradius = 0.1\nvelocity = [0.0, 0.5, 0.0]",
        "radius = 0.1\npath = [[-1.0, 1.4, 0.0, 0.2], [1.0, 1.4, 1.0, 0.2]]",
        "obstacles[0].path[0][0]",
        "in [0, 3600] s",
    ),
    (
        "center = [1.4, 0.0, 0.2]\nradius = 0.1\nvelocity = [0.0, 0.5, 0.0]",
        "radius = 0.1\npath = [[0.0, 1.4, 0.0, 0.2]]",
        "obstacles[0].path",
        "list of 2 to 10000",
    ),
    (
        "center = [1.4, 0.0, 0.2]\nradius = 0.1\nvelocity = [0.0, 0.5, 0.0]",
        "radius = 0.1\npath = [[0.0, 1.4, 0.0], [1.0, 1.4, 1.0]]",
        "obstacles[0].path[0]",
        "list of 4 numbers",
    ),
    (
        "center = [1.4, 0.0, 0.2]\nradius = 0.1\nvelocity = [0.0, 0.5, 0.0]",
        "radius = 0.1\npath = [[0.0, 1.4, 0.0, 0.2], [1.0, 1.4, nan, 0.2]]",
        "obstacles[0].path[1][2]",
        "must be finite",
    ),
    # the start pose's end-effector (1, 1, 0.2) inside R_o + R_E = 0.2 m of the sphere at t = 0
    (
        "center = [1.4, 0.0, 0.2]",
        "center = [1.15, 1.1, 0.2]",
        "obstacles[0].center",
        "starts inside the safety sphere of the trajectory's start",
    ),
    (
        "center = [1.4, 0.0, 0.2]\nradius = 0.1\nvelocity = [0.0, 0.5, 0.0]",
        "radius = 0.1\npath = [[3.0, 1.1, 1.1, 0.2], [4.0, 1.4, 2.5, 0.2]]",
        "obstacles[0].center",
        "starts inside the safety sphere",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5, 0.0]\n[plant]\ndelay = 2",
        "plant.delay",
        "unknown key (allowed: base_speed_scale, delay_steps, slip_std, substeps, yaw_rate_scale)",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5, 0.0]\n[plant]\ndelay_steps = 1.5",
        "plant.delay_steps",
        "must be an integer",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5, 0.0]\n[plant]\ndelay_steps = -1",
        "plant.delay_steps",
        "in [0, 1000] control periods",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5, 0.0]\n[plant]\nsubsteps = 0",
        "plant.substeps",
        "in [1, 1000]",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5, 0.0]\n[plant]\nbase_speed_scale = 0",
        "plant.base_speed_scale",
        "in (0, 10]",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5, 0.0]\n[plant]\nyaw_rate_scale = inf",
        "plant.yaw_rate_scale",
        "must be finite",
    ),
    (
        "velocity = [0.0, 0.5, 0.0]",
        "velocity = [0.0, 0.5, 0.0]\n[plant]\nslip_std = -0.1",
        "plant.slip_std",
        "in [0, 10] m/s",
    ),
    ('name = "t"', 'plant = "exact"\nname = "t"', "plant", "must be a table"),
]


@pytest.mark.parametrize("old,new,key,fragment", BAD)
def test_a_bad_moving_obstacle_or_plant_table_is_one_clear_line(old, new, key, fragment):
    text = PASSING.replace(old, new)
    assert text != PASSING
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.toml")
    err = info.value
    assert err.key == key, str(err)
    msg = str(err)
    assert msg.startswith("bad.toml: ") and fragment in msg and "\n" not in msg


def test_an_obstacle_on_the_initial_pose_is_refused_and_bench_exits_2(tmp_path):
    """Also the [initial] pose's end-effector (here not the trajectory's start): from
    the command line, one line and exit 2, before any run."""
    sc = load_scenario("obstacle")
    text = (ROOT / sc.source).read_text()
    robot = load_robot("paper_mm")
    p0 = robot.ee_position(initial_state(sc, robot))
    # the base 0.5 m back in x; the sphere 0.25 m beside where that puts the end-effector,
    # 0.56 m from the trajectory's start
    moved = text.replace("base = [0.3458, 0.1211, 0.7854]", "base = [-0.1542, 0.1211, 0.7854]")
    c = p0 + np.array([-0.5, 0.25, 0.0])
    moved = moved.replace(
        "center = [3.0707, 2.9293, 0.35]",
        f"center = [{float(c[0])!r}, {float(c[1])!r}, {float(c[2])!r}]",
    )
    path = tmp_path / "bad.toml"
    path.write_text(moved)
    with pytest.raises(ScenarioError, match=r"starts inside the safety sphere of the \[initial\]"):
        parse_scenario(moved, "bad.toml")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "mmbench.bench",
            "run",
            "--method",
            "qp_ik",
            "--scenario",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "obstacles[0].center" in lines[0] and "safety sphere" in lines[0]
    assert not (tmp_path / "out" / "runs.csv").exists()


@dataclasses.dataclass(frozen=True)
class SpyTask(Task):
    """A task that records the times at which its obstacles are read."""

    reads: list = dataclasses.field(default_factory=list, compare=False)

    def obstacles_at(self, t):
        self.reads.append(float(t))
        return super().obstacles_at(t)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_reads_a_moving_obstacle_now_and_never_ahead(method):
    """At every step the method reads the obstacles at the step's time t_k (their
    position and velocity now), and at no later time: it has no prediction setting."""
    why = availability()[method]
    if why is not None:
        pytest.skip(why)
    sc = load_scenario("obstacle_crossing")
    robot = load_robot(sc.robot)
    base = sc.task()
    task = SpyTask(**{f.name: getattr(base, f.name) for f in dataclasses.fields(Task)})
    s = initial_state(sc, robot)
    m = make_method(method)
    m.reset(robot, task, s.copy())
    assert max(task.reads, default=0.0) == 0.0  # reset: the obstacles at the start only
    plant = Plant(robot.limits)
    for k in range(40):
        del task.reads[:]
        t = k * sc.dt
        try:
            u = m.step(Observation(k=k, t=t, state=s.copy())).u
        except MethodFailure:
            assert t in task.reads  # it read them before it failed
            break
        assert t in task.reads, f"{method} did not read the obstacles at step {k}"
        assert max(task.reads) <= t, f"{method} read the obstacles ahead, at {max(task.reads)}"
        s = plant.step(s, u, sc.dt).state


@pytest.mark.parametrize("method", ["qp_ik", "pinv_nullspace"])
def test_the_dampers_feed_forward_the_obstacles_velocity(method):
    """qp_ik and pinv_nullspace keep R_E against an obstacle coming head-on (their damper
    is on the distance rate relative to it); told the same positions but no velocity,
    they let it in."""
    sc = load_scenario("obstacle_head_on")
    row = run(method, sc).row
    assert row["min_obstacle_distance_m"] >= sc.ee_radius - 1e-3

    class NoVelocity(SpyTask):
        def obstacles_at(self, t):
            return tuple(
                dataclasses.replace(o, velocity=np.zeros(3)) for o in super().obstacles_at(t)
            )

    base = sc.task()
    task = NoVelocity(**{f.name: getattr(base, f.name) for f in dataclasses.fields(Task)})
    robot = load_robot(sc.robot)
    s = initial_state(sc, robot)
    m = make_method(method)
    m.reset(robot, task, s.copy())
    plant, worst = Plant(robot.limits), np.inf
    for k in range(sc.steps):
        s = plant.step(s, m.step(Observation(k=k, t=k * sc.dt, state=s.copy())).u, sc.dt).state
        c = sc.obstacles[0].positions((k + 1) * sc.dt)
        worst = min(worst, float(np.linalg.norm(robot.ee_position(s) - c)) - sc.obstacles[0].radius)
    assert worst < row["min_obstacle_distance_m"] - 1e-3


def test_a_crossing_family_instance_meets_the_reference_where_it_was_drawn():
    """The drawn point (along, offset, height) is where the sphere is when the reference
    gets there: within the offset and height bounds (0.05 m each) of it."""
    fam = load_family("crossing_obstacles")
    for seed in range(10):
        sc = instance_of(fam, seed).scenario
        (o,) = sc.obstacles
        assert o.moving and o.velocity[2] == 0.0
        t = np.linspace(0.0, sc.duration, 2001)
        gap = np.linalg.norm(o.positions(t) - sc.reference.position(t), axis=1)
        assert gap.min() <= math.hypot(0.05, 0.05) + 2e-3
        # it moves across the line: its velocity is perpendicular to the line's direction
        d = np.subtract(sc.reference.path.end, sc.reference.path.start)[:2]
        assert abs(np.dot(d / np.linalg.norm(d), o.velocity[:2])) < 1e-4


def test_the_xy_figure_draws_the_track_and_the_obstacle_at_closest_approach(fake_methods):
    from matplotlib.figure import Figure

    from mmbench.bench.report.figure_xy import xy_panel
    from mmbench.bench.report.styles import RunTrace, Style

    sc = parse_scenario(PASSING, "m.toml")
    fake_methods(sleeper="Sleeper")
    res = run("sleeper", sc)
    r = RunTrace("sleeper", "sleeper", sc.name, "ok", sc.dt, res.trace)
    ax = Figure().subplots()
    xy_panel(ax, [r], {"sleeper": Style((0.1, 0.2, 0.3, 1.0), "-", 1.0)}, sc)
    (track,) = [ln for ln in ax.lines if "track" in str(ln.get_label())]
    np.testing.assert_allclose(track.get_ydata()[[0, -1]], [0.0, 2.0])  # 4 s at 0.5 m/s
    centres = [p.center for p in ax.patches]
    np.testing.assert_allclose(centres[0], (1.4, 1.0), atol=1e-9)  # at t = 2 s
