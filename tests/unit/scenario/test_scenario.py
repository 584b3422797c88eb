"""Scenario files: every shipped one parses; every kind of mistake is a clear error."""

import math
import tomllib

import numpy as np
import pytest

from mmbench.bench.errors import ScenarioError, UsageError
from mmbench.bench.scenario.model import (
    initial_state,
    load_scenario,
    load_scenario_file,
    parse_scenario,
    scenario_names,
)
from mmbench.robots.model import load_robot

GOOD = """
name = "t"
robot = "paper_mm"
duration = 2.0
dt = 0.01
[trajectory]
kind = "line"
start = [1.0, 1.0, 0.2]
end = [2.0, 1.5, 0.3]
"""


def test_shipped_scenarios_are_the_promised_ones():
    names = scenario_names()
    for required in ("line", "obstacle", "obstacle_centered"):
        assert required in names


@pytest.mark.parametrize("name", scenario_names())
def test_every_shipped_scenario_parses_and_starts_on_its_trajectory(name):
    sc = load_scenario(name)
    assert sc.name == name and sc.steps > 0
    robot = load_robot(sc.robot)
    s0 = initial_state(sc, robot)
    # the paper's printed start pose is rounded to 1e-4: 0.05 mm off P1
    assert np.linalg.norm(robot.ee_position(s0) - sc.reference.position(0.0)) < 1e-4


def test_obstacle_scenarios_geometry():
    assert load_scenario("obstacle").obstacles[0].center == (3.0707, 2.9293, 0.35)
    c = load_scenario("obstacle_centered")
    assert c.obstacles[0].center == (3.0, 3.0, 0.35) and c.obstacles[0].radius == 0.2
    assert c.ee_radius == 0.1 and c.detection_radius(c.obstacles[0]) == pytest.approx(0.3)


def test_computed_start_is_exactly_on_the_start_point_heading_along_the_motion():
    sc = parse_scenario(GOOD.replace("[1.0, 1.0, 0.2]", "[1.0, 1.0, 0.35]"), "t.toml")
    robot = load_robot("paper_mm")
    s0 = initial_state(sc, robot)
    np.testing.assert_allclose(robot.ee_position(s0), [1.0, 1.0, 0.35], atol=1e-9)
    assert s0[2] == pytest.approx(math.atan2(0.5, 1.0))


@pytest.mark.parametrize(
    "old,new,key,fragment",
    [
        ("dt = 0.01", "dt = 0.01\ndtt = 3", "dtt", "unknown key"),
        (
            "start = [1.0, 1.0, 0.2]",
            "start = [1.0, 1.0, 0.2]\nspeed = 2",
            "trajectory.speed",
            "unknown key",
        ),
        ("dt = 0.01", 'dt = "fast"', "dt", "must be a number"),
        ("dt = 0.01", "dt = 0.0", "dt", "in [0.0001, 1] s"),
        ("dt = 0.01", "dt = -0.01", "dt", "in [0.0001, 1] s"),
        ("duration = 2.0", "duration = 0", "duration", "in (0, 3600] s"),
        ('robot = "paper_mm"', 'robot = "r2d2"', "robot", "unknown robot"),
        ('kind = "line"', 'kind = "spline"', "trajectory.kind", "allowed: line, circle, waypoints"),
        ("duration = 2.0", "duration = nan", "duration", "must be finite"),
        ("end = [2.0, 1.5, 0.3]", "end = [2.0, inf, 0.3]", "trajectory.end[1]", "must be finite"),
        ("end = [2.0, 1.5, 0.3]", "end = [2.0, 1.5]", "trajectory.end", "list of 3 numbers"),
        ('name = "t"', 'name = "Bad Name"', "name", "[a-z0-9_]{1,64}"),
        (
            'kind = "line"',
            'kind = "line"\ntiming = "fast"',
            "trajectory.timing",
            "uniform, min_jerk",
        ),
    ],
)
def test_bad_scenario_is_a_clear_error(old, new, key, fragment):
    text = GOOD.replace(old, new)
    assert text != GOOD
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.toml")
    err = info.value
    assert err.key == key
    msg = str(err)
    assert msg.startswith("bad.toml: ") and key in msg and fragment in msg
    assert "\n" not in msg


def test_missing_required_key_and_bad_obstacle():
    with pytest.raises(ScenarioError, match="dt = None: required key is missing"):
        parse_scenario(GOOD.replace("dt = 0.01", ""), "x.toml")
    bad = GOOD + "[[obstacles]]\ncenter = [1, 2, 3]\nradius = -1\n"
    with pytest.raises(
        ScenarioError, match=r"obstacles\[0\].radius = -1: must be a finite number in \(0, 100\] m"
    ):
        parse_scenario(bad, "x.toml")


def test_unreadable_and_invalid_toml(tmp_path):
    """A problem with the whole file reads `file: problem`, the cause kept as evidence."""
    missing = tmp_path / "missing.toml"
    with pytest.raises(ScenarioError) as info:
        load_scenario_file(missing)
    assert str(info.value).startswith(f"{missing}: cannot read: No such file or directory (")
    assert info.value.key is None and isinstance(info.value.value, FileNotFoundError)
    p = tmp_path / "broken.toml"
    p.write_text("name = \n")
    with pytest.raises(ScenarioError) as info:
        load_scenario_file(p)
    assert str(info.value).startswith(f"{p}: not valid TOML: Invalid value (at line 1")
    assert info.value.key is None and isinstance(info.value.value, tomllib.TOMLDecodeError)
    p.write_bytes(b"name = '\xff'\n")
    with pytest.raises(ScenarioError, match=r"broken.toml: not UTF-8 text$"):
        load_scenario_file(p)
    for err in ("(file)", "(TOML)"):
        assert err not in str(info.value)
    with pytest.raises(UsageError, match="unknown scenario 'nope'"):
        load_scenario("nope")


def test_trajectory_kinds_and_timings():
    circle = parse_scenario(
        GOOD.replace(
            'kind = "line"\nstart = [1.0, 1.0, 0.2]\nend = [2.0, 1.5, 0.3]',
            'kind = "circle"\ncenter = [0, 0, 0.3]\nradius = 1.0\nstart_angle = 0.5',
        ),
        "c.toml",
    )
    ref = circle.reference
    np.testing.assert_allclose(ref.position(0.0), [math.cos(0.5), math.sin(0.5), 0.3])
    np.testing.assert_allclose(ref.position(2.0), ref.position(0.0), atol=1e-12)  # one full turn
    np.testing.assert_allclose(np.linalg.norm(ref.velocity(0.7)), 2 * math.pi / 2.0)
    mj = parse_scenario(
        GOOD.replace('kind = "line"', 'kind = "line"\ntiming = "min_jerk"'), "m.toml"
    )
    np.testing.assert_allclose(mj.reference.velocity(0.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(mj.reference.position(1.0), [1.5, 1.25, 0.25])
    # finite differences of the position equal the velocity, for every kind
    for sc in (circle, mj, load_scenario("waypoints")):
        t = 0.37 * sc.duration
        fd = (sc.reference.position(t + 1e-6) - sc.reference.position(t - 1e-6)) / 2e-6
        np.testing.assert_allclose(fd, sc.reference.velocity(t), atol=1e-6)


def test_explicit_start_outside_the_joint_limits_is_an_error():
    text = GOOD + "[initial]\nbase = [0.0, 0.0, 0.0]\narm = [0.2, 9.0, 0.0]\n"
    sc = parse_scenario(text, "arm.toml")
    with pytest.raises(
        ScenarioError, match=r"arm.toml: initial.arm\[1\] = 9.0: outside joint 'theta2'"
    ):
        initial_state(sc, load_robot("paper_mm"))


def test_parsing_is_checked_in_file_order():
    """The first mistake in file order is the one reported (the parser is split by
    table; the order of the checks is part of its behaviour)."""
    text = GOOD.replace("dt = 0.01", "dt = -1") + "[safety]\nee_radius = -1\n"
    with pytest.raises(ScenarioError, match=r"dt = -1: must be a finite number in \[0.0001, 1\] s"):
        parse_scenario(text, "x.toml")
    text = GOOD + "[[obstacles]]\ncenter = [1, 2]\nradius = 0.1\n[noise]\njoints = -1\n"
    with pytest.raises(
        ScenarioError, match=r"obstacles\[0\].center = \[1, 2\]: must be a list of 3"
    ):
        parse_scenario(text, "x.toml")


def test_the_digest_is_of_the_file_text():
    import hashlib

    sc = parse_scenario(GOOD, "t.toml")
    assert sc.sha256 == hashlib.sha256(GOOD.encode()).hexdigest()
    assert parse_scenario(GOOD + "# a comment\n", "t.toml").sha256 != sc.sha256
