"""Robots by path and families of any shape (issue 24, items 5 and 6): a scenario's or a
family's robot may be a robot file relative to it; a family draws the trajectory's kind
(line, circle, waypoints) and timing, the [plant] and [safety] tables and its robot,
each key checked in one line; instances stay byte-identical and reproducible."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.errors import ScenarioError
from mmbench.bench.scenario import expand as family_expand
from mmbench.bench.scenario.expand import expand, instance_of
from mmbench.bench.scenario.family import load_family, load_family_file, parse_family
from mmbench.bench.scenario.model import (
    initial_state,
    load_scenario,
    load_scenario_file,
    parse_scenario,
    scenario_for_robot,
)
from mmbench.bench.scenario.trajectory import Circle, Line, Waypoints
from mmbench.bench.store import load_runs
from mmbench.robots.model import load_robot

ROOT = Path(__file__).resolve().parents[3]
HOLONOMIC = ROOT / "robots" / "paper_mm_holonomic.toml"  # a registered robot's own file

SCENARIO = """name = "t"
robot = "{robot}"
duration = 2.0
dt = 0.01

[trajectory]
kind = "line"
start = [1.0, 1.0, 0.2]
end = [2.0, 1.5, 0.3]
{extra}"""

SHAPES = """[family]
name = "shapes"
description = "a test family of every shape"
robot = {robot}

[template]
success = {{ final_error_m = 0.005 }}

[draw.trajectory]
kind = {{ choice = ["line", "circle", "waypoints"] }}
timing = {{ choice = ["uniform", "min_jerk"] }}

[draw.start]
x = {{ uniform = [0.5, 1.5] }}
y = {{ uniform = [0.5, 1.5] }}
z = {{ uniform = [0.15, 0.45] }}

[draw.line]
heading = {{ uniform = [-3.0, 3.0] }}
length = {{ uniform = [2.0, 3.0] }}
rise = {{ uniform = [-0.1, 0.1] }}

[draw.circle]
x = {{ uniform = [1.5, 2.5] }}
y = 2.0
z = 0.3
radius = {{ uniform = [0.8, 1.0] }}
start_angle = {{ uniform = [-3.0, 3.0] }}
turns = 0.5

[draw.waypoints]
segments = {{ int = [2, 3] }}
heading = {{ uniform = [-3.0, 3.0] }}
turn = {{ uniform = [-1.0, 1.0] }}
length = {{ uniform = [1.0, 1.4] }}
rise = {{ uniform = [-0.05, 0.05] }}

[draw.motion]
speed = {{ uniform = [0.4, 0.5] }}
dt = 0.01

[draw.obstacles]
count = {{ int = [0, 2] }}
along = {{ uniform = [0.3, 0.7] }}
offset = {{ uniform = [-0.1, 0.1] }}
height = 0.0
radius = 0.1

[draw.plant]
delay_steps = {{ int = [0, 2] }}
base_speed_scale = {{ uniform = [0.95, 1.05] }}
yaw_rate_scale = {{ uniform = [0.95, 1.05] }}
slip_std = {{ uniform = [0.0, 0.03] }}
substeps = 4

[draw.safety]
ee_radius = {{ uniform = [0.08, 0.12] }}
"""


def shapes(robot: str = '"paper_mm"') -> str:
    return SHAPES.format(robot=robot)


def robot_copy(folder: Path, name: str = "my_robot", base: Path = HOLONOMIC) -> Path:
    """A robot file of its own name in `folder`: a copy of `base`, its URDF absolute."""
    text = base.read_text()
    text = re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', text)
    text = text.replace('urdf = "paper_mm.urdf"', f'urdf = "{ROOT / "robots" / "paper_mm.urdf"}"')
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


def one_line(exc: pytest.ExceptionInfo, source: str) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"{source}: "), msg
    return msg


# --- robots by path in scenario files --------------------------------------------------


def test_a_robot_file_is_relative_to_the_scenario_file_from_any_working_directory(
    tmp_path, monkeypatch
):
    robot = robot_copy(tmp_path / "robots")
    path = tmp_path / "scenarios" / "t.toml"
    path.parent.mkdir()
    text = SCENARIO.format(robot="../robots/my_robot.toml", extra="")
    path.write_text(text)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario_file(path)
    assert sc.robot == str(robot.resolve())  # what the run stage opens, from anywhere
    assert load_robot(sc.robot).name == "my_robot" and load_robot(sc.robot).base == "holonomic"
    import hashlib

    assert sc.sha256 == hashlib.sha256(text.encode()).hexdigest()  # the text's, as written
    # an absolute path, and a registered robot's own file, are robot files too
    for ref in (str(robot), str(HOLONOMIC)):
        assert parse_scenario(SCENARIO.format(robot=ref, extra=""), "t.toml").robot == ref


@pytest.mark.parametrize(
    "robot,fragment",
    [
        ("missing.toml", r"not a robot: .*missing\.toml.*cannot read"),
        ("bad.toml", r"not a robot: .*bad\.toml: not valid TOML"),
        ("r2d2", r"unknown robot \(available: paper_mm, "),
    ],
)
def test_a_missing_or_invalid_robot_is_one_line_naming_file_key_value_and_what_is_allowed(
    tmp_path, robot, fragment
):
    (tmp_path / "bad.toml").write_text("name = [\n")
    path = tmp_path / "t.toml"
    path.write_text(SCENARIO.format(robot=robot, extra=""))
    with pytest.raises(ScenarioError) as info:
        load_scenario_file(path)
    msg = one_line(info, str(path))
    assert msg.startswith(f"{path}: robot = {robot!r}: "), msg
    assert re.search(fragment, msg), msg
    assert "a robot file PATH.toml (relative to this file, or absolute)" in msg
    assert info.value.key == "robot"


def test_initial_arm_is_checked_against_the_robot_files_joints(tmp_path):
    robot = robot_copy(tmp_path, "my_tiago", ROOT / "robots" / "tiago.toml")  # 8 joints
    extra = "\n[initial]\nbase = [0.0, 0.0, 0.0]\narm = [0.2, 0.9, -0.9]\n"
    with pytest.raises(
        ScenarioError, match=r"initial\.arm = \[0\.2, 0\.9, -0\.9\]: must be a list of 8"
    ):
        parse_scenario(SCENARIO.format(robot=str(robot), extra=extra), "t.toml")
    home = "[0.15, 0.2, -1.34, -0.2, 1.94, -1.57, 1.37, 0.0]"
    extra = f"\n[initial]\nbase = [0.0, 0.0, 0.0]\narm = {home}\n"
    sc = parse_scenario(SCENARIO.format(robot=str(robot), extra=extra), "t.toml")
    assert sc.initial is not None and len(sc.initial.arm) == 8
    # the pose belongs to that robot (by its name), so it stays on it and goes elsewhere
    assert scenario_for_robot(sc, "my_tiago") is sc
    assert scenario_for_robot(sc, "tiago").initial is None


def test_bench_run_runs_a_scenarios_robot_file_from_elsewhere_and_robot_overrides_it(
    tmp_path, monkeypatch
):
    robot_copy(tmp_path / "robots")
    path = tmp_path / "scenarios" / "t.toml"
    path.parent.mkdir()
    path.write_text(SCENARIO.format(robot="../robots/my_robot.toml", extra=""))
    monkeypatch.chdir(tmp_path / "robots")  # the relative path would miss from here
    for i, robot in enumerate((None, "paper_mm")):
        out = tmp_path / f"out{i}"
        args = ["run", "--method", "pinv_nullspace", "--scenario", str(path), "--out", str(out)]
        assert main([*args, *(["--robot", robot] if robot else [])]) == 0
        (row,) = load_runs(out).to_dict("records")
        assert row["status"] == "ok" and row["robot"] == (robot or "my_robot")


# --- the family's robot: a name, a file, or a choice -------------------------------------


def test_a_family_robot_choice_spans_a_name_and_a_file_relative_to_the_family(tmp_path):
    robot_copy(tmp_path / "robots")
    path = tmp_path / "fams" / "shapes.toml"
    path.parent.mkdir()
    path.write_text(shapes('{ choice = ["paper_mm", "../robots/my_robot.toml"] }'))
    fam = load_family_file(path)
    assert fam.robot.values == ("paper_mm", "../robots/my_robot.toml")
    seen = {}
    for seed in range(12):
        inst = instance_of(fam, seed)
        name = load_robot(inst.scenario.robot).name
        seen.setdefault(name, seed)
        # the text names the file as the family does: the same on every machine
        written = re.search(r'(?m)^robot = "(.*)"$', inst.text).group(1)
        assert written == ("paper_mm" if name == "paper_mm" else "../robots/my_robot.toml")
        assert inst.scenario == instance_of(fam, seed).scenario
    assert set(seen) == {"paper_mm", "my_robot"}
    # the robot is drawn first, once per seed, from the family's generator
    for name, seed in seen.items():
        rng = family_expand.family_rng("shapes", seed)
        raw = family_expand.draw_robot(fam, rng)
        assert (raw == "paper_mm") == (name == "paper_mm")


def test_a_family_of_a_registered_robots_own_file_expands(tmp_path):
    fam = parse_family(shapes(f'"{HOLONOMIC}"'), "shapes.toml", tmp_path)
    sc = expand(fam, 3)
    assert sc.robot == str(HOLONOMIC) and load_robot(sc.robot).name == "paper_mm_holonomic"


# --- every shape: instances, rejection, the plant and safety tables ----------------------


def test_a_family_of_every_shape_draws_each_kind_timing_plant_and_safety(tmp_path):
    fam = parse_family(shapes(), "shapes.toml", tmp_path)
    robot = load_robot("paper_mm")
    kinds, timings, delays = set(), set(), set()
    for seed in range(40):
        inst = instance_of(fam, seed)
        sc = inst.scenario
        assert parse_scenario(inst.text, "again").sha256 == sc.sha256
        path = sc.reference.path
        kinds.add(type(path))
        timings.add(sc.reference.timing)
        delays.add(sc.plant.delay_steps)
        assert 0.08 <= sc.ee_radius <= 0.12 and sc.plant.substeps == 4
        assert 0.95 <= sc.plant.base_speed_scale <= 1.05 and 0 <= sc.plant.slip_std <= 0.03
        assert re.search(r"(?m)^delay_steps = [0-2]$", inst.text)  # an integer, as parsed
        # duration from the speed along the path's length, in whole steps
        speed = sc.reference.path.length / sc.duration
        assert 0.4 - 1e-9 <= speed <= 0.5 + 0.5 * sc.dt / sc.duration
        if isinstance(path, Circle):
            assert path.turns == 0.5 and path.center[1:] == (2.0, 0.3)
        if isinstance(path, Waypoints):
            assert len(path.points) in (3, 4)
        initial_state(sc, robot)
        start, end = sc.reference.position(0.0), sc.reference.position(sc.duration)
        for i, o in enumerate(sc.obstacles):
            for p in (start, end):
                assert np.linalg.norm(np.subtract(o.center, p)) > sc.detection_radius(o)
            for other in sc.obstacles[:i]:
                assert np.linalg.norm(np.subtract(o.center, other.center)) >= 0.2
    assert kinds == {Line, Circle, Waypoints} and timings == {"uniform", "min_jerk"}
    assert delays == {0, 1, 2}


@pytest.mark.parametrize("kind", ["circle", "waypoints"])
def test_an_obstacle_sits_at_its_fraction_of_the_paths_length(tmp_path, kind):
    text = shapes().replace(
        'kind = { choice = ["line", "circle", "waypoints"] }', f'kind = "{kind}"'
    )
    text = re.sub(r"\[draw\.line\]\n(.*\n){3}", "", text) if kind != "line" else text
    if kind == "circle":
        text = re.sub(r"\[draw\.(start|waypoints)\]\n([a-z_]+ = .*\n)+", "", text)
    else:
        text = re.sub(r"\[draw\.circle\]\n([a-z_]+ = .*\n)+", "", text)
    text = (
        text.replace("count = { int = [0, 2] }", "count = 1")
        .replace("along = { uniform = [0.3, 0.7] }", "along = 0.5")
        .replace("offset = { uniform = [-0.1, 0.1] }", "offset = 0.0")
    )
    fam = parse_family(text, "shapes.toml", tmp_path)
    for seed in range(5):
        sc = expand(fam, seed)
        (o,) = sc.obstacles
        path = sc.reference.path
        np.testing.assert_allclose(o.center, path.point(np.asarray(0.5 * path.length)), atol=2e-4)


def test_waypoint_heights_out_of_reach_are_redrawn():
    """TIAGo reaches heights up to about 0.95 m: a waypoint path that climbs past it at
    any corner is refused and redrawn, and the reason names the point."""
    text = shapes('"tiago"').replace(
        'kind = { choice = ["line", "circle", "waypoints"] }', 'kind = "waypoints"'
    )
    text = re.sub(r"\[draw\.(line|circle)\]\n([a-z_]+ = .*\n)+", "", text)
    text = text.replace("z = { uniform = [0.15, 0.45] }", "z = 0.8").replace(
        "rise = { uniform = [-0.05, 0.05] }", "rise = { uniform = [-0.1, 0.15] }"
    )
    fam = parse_family(text, "shapes.toml")
    robot = load_robot("tiago")
    attempts = []
    for seed in range(10):
        inst = instance_of(fam, seed)
        attempts.append(inst.attempt)
        sc = inst.scenario
        for p in sc.reference.path.points:  # every point's height in reach
            ref = dataclasses.replace(sc.reference, path=Line(p, (p[0] + 1.0, p[1], p[2])))
            initial_state(dataclasses.replace(sc, reference=ref), robot)
    assert max(attempts) > 1
    high = parse_scenario(
        SCENARIO.format(robot="tiago", extra="").replace(
            'kind = "line"\nstart = [1.0, 1.0, 0.2]\nend = [2.0, 1.5, 0.3]',
            'kind = "waypoints"\npoints = [[1, 1, 0.8], [2, 1, 1.4], [3, 1, 0.8]]',
        ),
        "t.toml",
    )
    assert family_expand.rejection(high, robot).startswith("point 1: point 1 height 1.400 m")


def test_a_family_without_draw_trajectory_draws_what_a_fixed_line_draws(tmp_path):
    """An absent [draw.trajectory] is today's line in today's order: a fixed kind and
    timing take nothing from the generator."""
    fam = load_family("obstacle_field")
    text = (ROOT / fam.source).read_text()
    fixed = text.replace(
        "[draw.start]", '[draw.trajectory]\nkind = "line"\ntiming = "uniform"\n\n[draw.start]'
    ).replace('timing = "uniform"\nsafety', "safety")
    same = parse_family(fixed, fam.source, fam.folder)
    assert same.timing == fam.timing and same.kind == fam.kind
    for seed in range(5):
        assert instance_of(same, seed).text == instance_of(fam, seed).text


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mixed_paths", "randomised_obstacles"])
def test_a_new_familys_instance_reproduces_in_another_process(name):
    r = subprocess.run(
        [sys.executable, "-m", "mmbench.bench", "scenario", name, "--seed", "11"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd="/",
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout == instance_of(load_family(name), 11).text


# --- every new key's mistakes: one line ---------------------------------------------------

KINDS = 'kind = { choice = ["line", "circle", "waypoints"] }'
BAD = [
    # [draw.trajectory]
    (
        KINDS,
        KINDS + "\nshape = 1",
        r"draw\.trajectory\.shape = 1: unknown key \(allowed: kind, timing\)",
    ),
    (KINDS, "kind = 3", r"draw\.trajectory\.kind = 3: must be a string or a table choice"),
    (
        KINDS,
        'kind = "spiral"',
        r"draw\.trajectory\.kind = 'spiral': allowed: line, circle, waypoints",
    ),
    (
        KINDS,
        'kind = { choice = ["line", 2] }',
        r"draw\.trajectory\.kind\.choice\[1\] = 2: must be a string",
    ),
    (
        KINDS,
        "kind = { choice = [] }",
        r"draw\.trajectory\.kind\.choice = \[\]: must be a list of 1 to 1000",
    ),
    (
        KINDS,
        'kind = { uniform = ["line", "circle"] }',
        r"draw\.trajectory\.kind = .*must be a string or a table choice",
    ),
    (
        'timing = { choice = ["uniform", "min_jerk"] }',
        'timing = "fast"',
        r"draw\.trajectory\.timing = 'fast': allowed: uniform, min_jerk",
    ),
    (
        "[template]\n",
        '[template]\ntiming = "uniform"\n',
        r"draw\.trajectory\.timing = .*not with template\.timing = 'uniform'",
    ),
    # [draw.circle]
    ("turns = 0.5", "turns = 0.5\nclockwise = 1", r"draw\.circle\.clockwise = 1: unknown key"),
    (
        "radius = { uniform = [0.8, 1.0] }",
        'radius = "big"',
        r"draw\.circle\.radius = 'big': must be a number",
    ),
    (
        "radius = { uniform = [0.8, 1.0] }",
        "radius = 0.0",
        r"draw\.circle\.radius = 0\.0: must be a finite number in \(0, 100\] m",
    ),
    (
        "radius = { uniform = [0.8, 1.0] }",
        "radius = { uniform = [1.0, 0.8] }",
        r"draw\.circle\.radius\.uniform = \[1\.0, 0\.8\]: needs lo <= hi",
    ),
    (
        "turns = 0.5",
        "turns = 0",
        r"draw\.circle\.turns = 0: must be a finite number in \(0, 1000\]",
    ),
    ("y = 2.0\n", "", r"draw\.circle\.y = None: required key is missing"),
    # [draw.waypoints]
    (
        "segments = { int = [2, 3] }",
        "segments = { int = [2, 3] }\ncorners = 1",
        r"draw\.waypoints\.corners = 1: unknown key",
    ),
    (
        "segments = { int = [2, 3] }",
        "segments = { uniform = [2, 3] }",
        r"draw\.waypoints\.segments = .*must be an integer",
    ),
    (
        "segments = { int = [2, 3] }",
        "segments = 2.5",
        r"draw\.waypoints\.segments = 2\.5: must be an integer",
    ),
    (
        "segments = { int = [2, 3] }",
        "segments = 0",
        r"draw\.waypoints\.segments = 0: must be a finite number in \[1, 1000\]",
    ),
    (
        "segments = { int = [2, 3] }",
        "segments = { int = [3, 2] }",
        r"draw\.waypoints\.segments\.int = \[3, 2\]: needs lo <= hi",
    ),
    (
        "length = { uniform = [1.0, 1.4] }",
        "length = -1",
        r"draw\.waypoints\.length = -1: must be a finite number in \(0, 1000\] m",
    ),
    (
        "turn = { uniform = [-1.0, 1.0] }",
        'turn = "left"',
        r"draw\.waypoints\.turn = 'left': must be a number",
    ),
    # [draw.plant]
    (
        "substeps = 4",
        "substeps = 4\nfriction = 1",
        r"draw\.plant\.friction = 1: unknown key \(allowed: base_speed_scale, delay_steps, ",
    ),
    (
        "delay_steps = { int = [0, 2] }",
        "delay_steps = 1.5",
        r"draw\.plant\.delay_steps = 1\.5: must be an integer",
    ),
    (
        "delay_steps = { int = [0, 2] }",
        "delay_steps = { uniform = [0, 2] }",
        r"draw\.plant\.delay_steps = .*must be an integer",
    ),
    (
        "delay_steps = { int = [0, 2] }",
        "delay_steps = 1001",
        r"draw\.plant\.delay_steps = 1001: must be a finite number in \[0, 1000\]",
    ),
    (
        "base_speed_scale = { uniform = [0.95, 1.05] }",
        "base_speed_scale = 0.0",
        r"draw\.plant\.base_speed_scale = 0\.0: must be a finite number in \(0, 10\]",
    ),
    (
        "yaw_rate_scale = { uniform = [0.95, 1.05] }",
        "yaw_rate_scale = { uniform = [1.05, 0.95] }",
        r"draw\.plant\.yaw_rate_scale\.uniform = \[1\.05, 0\.95\]: needs lo <= hi",
    ),
    (
        "slip_std = { uniform = [0.0, 0.03] }",
        "slip_std = true",
        r"draw\.plant\.slip_std = True: must be a number",
    ),
    (
        "substeps = 4",
        "substeps = 0",
        r"draw\.plant\.substeps = 0: must be a finite number in \[1, 1000\]",
    ),
    # [draw.safety]
    (
        "ee_radius = { uniform = [0.08, 0.12] }",
        "ee_radius = 0.1\nR_E = 1",
        r"draw\.safety\.R_E = 1: unknown key \(allowed: ee_radius\)",
    ),
    (
        "ee_radius = { uniform = [0.08, 0.12] }",
        'ee_radius = "small"',
        r"draw\.safety\.ee_radius = 'small': must be a number",
    ),
    (
        "ee_radius = { uniform = [0.08, 0.12] }",
        "ee_radius = -0.1",
        r"draw\.safety\.ee_radius = -0\.1: must be a finite number in \[0, 100\] m",
    ),
    (
        "ee_radius = { uniform = [0.08, 0.12] }",
        "ee_radius = { uniform = [0.12, 0.08] }",
        r"draw\.safety\.ee_radius\.uniform = \[0\.12, 0\.08\]: needs lo <= hi",
    ),
    (
        "[template]\n",
        "[template]\nsafety = { ee_radius = 0.1 }\n",
        r"draw\.safety = \{'ee_radius': .*not with template\.safety",
    ),
    # the path tables and the kinds
    (KINDS, 'kind = "line"', r"draw\.circle = .*not used: draw\.trajectory\.kind draws line only"),
    ("[draw.circle]", "[draw.circles]", r"draw\.circles = .*unknown key \(allowed: circle, end, "),
    (
        "[draw.waypoints]\n",
        "[draw.ignored]\n",
        r"draw\.ignored = .*unknown key",
    ),
    # the robot
    ('robot = "paper_mm"', "robot = 3", r"family\.robot = 3: must be a string or a table choice"),
    (
        'robot = "paper_mm"',
        'robot = { choice = ["paper_mm", "nope.toml"] }',
        r"family\.robot\.choice\[1\] = 'nope\.toml': not a robot: .*cannot read",
    ),
    (
        'robot = "paper_mm"',
        'robot = { choice = ["paper_mm", "r2d2"] }',
        r"family\.robot\.choice\[1\] = 'r2d2': unknown robot",
    ),
]


@pytest.mark.parametrize(
    "old,new,fragment", BAD, ids=[f"{i}:{b[2][:40]}" for i, b in enumerate(BAD)]
)
def test_a_bad_new_key_is_one_line_naming_file_key_and_value(tmp_path, old, new, fragment):
    text = shapes()
    assert old in text
    with pytest.raises(ScenarioError) as info:
        parse_family(text.replace(old, new, 1), "fams/shapes.toml", tmp_path)
    assert re.search(fragment, one_line(info, "fams/shapes.toml")), str(info.value)


def test_a_missing_path_table_of_a_drawn_kind_is_an_error(tmp_path):
    no_circle = re.sub(r"\[draw\.circle\]\n([a-z_]+ = .*\n)+", "", shapes())
    with pytest.raises(ScenarioError, match=r"draw\.circle = None: required key is missing"):
        parse_family(no_circle, "shapes.toml", tmp_path)
    no_start = re.sub(r"\[draw\.start\]\n([a-z_]+ = .*\n)+", "", shapes())
    with pytest.raises(ScenarioError, match=r"draw\.start = None: required key is missing"):
        parse_family(no_start, "shapes.toml", tmp_path)


@pytest.mark.slow
def test_a_bad_new_key_through_the_command_exits_2(tmp_path):
    path = tmp_path / "shapes.toml"
    path.write_text(shapes().replace("turns = 0.5", "turns = -1"))
    r = subprocess.run(
        [sys.executable, "-m", "mmbench.bench", "scenario", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and r.stdout == "" and len(r.stderr.splitlines()) == 1
    assert r.stderr.startswith(f"bench: error: {path}: draw.circle.turns = -1: must be")


def test_the_circle_text_is_the_circle_drawn(tmp_path):
    text = shapes().replace(KINDS, 'kind = "circle"')
    text = re.sub(r"\[draw\.(start|line|waypoints)\]\n([a-z_]+ = .*\n)+", "", text)
    fam = parse_family(text, "shapes.toml", tmp_path)
    inst = instance_of(fam, 0)
    path = inst.scenario.reference.path
    assert isinstance(path, Circle) and 'kind = "circle"' in inst.text
    a = path.start_angle
    start = (path.center[0] + path.radius * math.cos(a), path.center[1] + path.radius * math.sin(a))
    np.testing.assert_allclose(inst.scenario.reference.position(0.0)[:2], start)
    assert load_scenario("circle").reference.path.turns == 1.0  # the shipped one: untouched
