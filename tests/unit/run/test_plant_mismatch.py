"""The `[plant]` table: delay, speed scales, seeded slip and substeps, each against a
step computed by hand; the methods never see it; absent, the plant is today's."""

import dataclasses
import math

import numpy as np
import pytest

from mmbench.bench.run.plant import Plant
from mmbench.bench.run.plant_mismatch import SLIP_STREAM, MismatchedPlant, make_plant
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario, parse_scenario, scenario_names
from mmbench.bench.scenario.plant_spec import PlantMismatch
from mmbench.bench.store.traces import MEASURED
from mmbench.methods.task import Task
from mmbench.robots.model import load_robot
from tests.unit.scenario.test_scenario import GOOD

DT = 0.01


@pytest.fixture(scope="module")
def robot():
    return load_robot("paper_mm")


def test_a_delay_of_two_steps_acts_the_command_two_periods_late(robot):
    """Zero commands first (the queue's initial content), then u0, u1, ... exactly."""
    plant = MismatchedPlant(robot.limits, PlantMismatch(delay_steps=2), seed=0)
    s0 = robot.state([1.0, 2.0, 0.5], robot.home)
    cmds = [
        np.array([0.4, 0.3, 0.1, -0.2, 0.05]),
        np.array([0.2, -0.5, 0.0, 0.1, 0.0]),
        np.array([0.0, 0.0, 0.0, 0.0, 0.0]),
    ]
    s, applied = s0, []
    for u in cmds:
        ps = plant.step(s, u, DT)
        applied.append(ps.u_applied)
        s = ps.state
    np.testing.assert_array_equal(applied[0], np.zeros(5))
    np.testing.assert_array_equal(applied[1], np.zeros(5))
    np.testing.assert_array_equal(applied[2], cmds[0])
    # the robot stood still for two periods, then moved by u0 over one period, by hand:
    x, y, phi = 1.0, 2.0, 0.5
    v, w = 0.4, 0.3
    chord = 2 * v / w * math.sin(w * DT / 2)
    want = [
        x + chord * math.cos(phi + w * DT / 2),
        y + chord * math.sin(phi + w * DT / 2),
        phi + w * DT,
    ]
    np.testing.assert_allclose(s[:3], want, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s[3:], np.asarray(robot.home) + cmds[0][2:] * DT, atol=1e-15)


def test_the_speed_scales_act_on_the_saturated_command(robot):
    """Real v = 0.95 x commanded, real omega = 1.1 x; the limits (v_max 1 m/s) clip the
    command before the scale: a 2 m/s command moves the base at 0.95 m/s."""
    mm = PlantMismatch(base_speed_scale=0.95, yaw_rate_scale=1.1)
    plant = MismatchedPlant(robot.limits, mm, seed=0)
    s = robot.state([0.0, 0.0, 0.0], robot.home)
    ps = plant.step(s, np.array([0.5, 1.0, 0.0, 0.0, 0.0]), DT)
    v, w = 0.5 * 0.95, 1.0 * 1.1
    chord = 2 * v / w * math.sin(w * DT / 2)
    np.testing.assert_allclose(
        ps.state[:3],
        [chord * math.cos(w * DT / 2), chord * math.sin(w * DT / 2), w * DT],
        atol=1e-15,
    )
    assert not ps.saturated
    ps = plant.step(s, np.array([2.0, 0.0, 0.0, 0.0, 0.0]), DT)
    np.testing.assert_allclose(ps.state[:3], [0.95 * 1.0 * DT, 0.0, 0.0], atol=1e-15)
    assert ps.input_saturated[0] and ps.u_applied[0] == 1.0  # what the actuators got


def test_slip_is_a_seeded_sideways_velocity_drawn_per_substep(robot):
    """Heading phi, command (v, 0): each substep moves v h forward and vy h sideways
    (vy = slip_std z, z from the run seed's own stream); two substeps draw two."""
    seed, phi, v, std = 11, 0.7, 0.5, 0.05
    z = np.random.default_rng([seed, SLIP_STREAM]).standard_normal(4)
    s = robot.state([1.0, 1.0, phi], robot.home)
    u = np.array([v, 0.0, 0.0, 0.0, 0.0])
    one = MismatchedPlant(robot.limits, PlantMismatch(slip_std=std), seed)
    ps = one.step(s, u, DT)
    side = std * z[0]
    want = [
        1.0 + DT * (v * math.cos(phi) - side * math.sin(phi)),
        1.0 + DT * (v * math.sin(phi) + side * math.cos(phi)),
        phi,
    ]
    np.testing.assert_allclose(ps.state[:3], want, rtol=0, atol=1e-15)
    two = MismatchedPlant(robot.limits, PlantMismatch(slip_std=std, substeps=2), seed)
    ps = two.step(s, u, DT)
    side = std * (z[0] + z[1]) / 2  # the mean sideways velocity over the period
    want = [
        1.0 + DT * (v * math.cos(phi) - side * math.sin(phi)),
        1.0 + DT * (v * math.sin(phi) + side * math.cos(phi)),
        phi,
    ]
    np.testing.assert_allclose(ps.state[:3], want, rtol=0, atol=1e-15)
    # the same seed: the same slip; another seed: another
    a, b, c = (
        MismatchedPlant(robot.limits, PlantMismatch(slip_std=std), k).step(s, u, DT)
        for k in (seed, seed, seed + 1)
    )
    np.testing.assert_array_equal(a.state, b.state)
    assert not np.array_equal(a.state, c.state)


def test_delay_scale_and_slip_together_in_one_hand_computed_step(robot):
    """delay 1, scales 1.05 and 0.9, slip 0.02 m/s: step 1 moves by u0 scaled, plus slip."""
    seed = 5
    mm = PlantMismatch(delay_steps=1, base_speed_scale=1.05, yaw_rate_scale=0.9, slip_std=0.02)
    plant = MismatchedPlant(robot.limits, mm, seed)
    z = np.random.default_rng([seed, SLIP_STREAM]).standard_normal(2)
    s = robot.state([0.0, 0.0, 0.0], robot.home)
    u0 = np.array([0.6, 0.8, 0.0, 0.0, 0.0])
    s1 = plant.step(s, u0, DT).state  # the zero command acts, with slip z[0]
    np.testing.assert_allclose(s1[:3], [0.0, DT * 0.02 * z[0], 0.0], atol=1e-15)
    s2 = plant.step(s1, np.zeros(5), DT).state  # u0 acts now
    vx, vy, w = 0.6 * 1.05, 0.02 * z[1], 0.8 * 0.9
    k = 2 / w * math.sin(w * DT / 2)  # dt sinc(w dt / 2)
    mid = w * DT / 2
    want = [
        s1[0] + k * (math.cos(mid) * vx - math.sin(mid) * vy),
        s1[1] + k * (math.sin(mid) * vx + math.cos(mid) * vy),
        w * DT,
    ]
    np.testing.assert_allclose(s2[:3], want, rtol=0, atol=1e-15)


def test_without_the_table_the_plant_is_todays(robot):
    assert type(make_plant(robot.limits, PlantMismatch(), 3)) is Plant
    assert isinstance(make_plant(robot.limits, PlantMismatch(substeps=2), 3), MismatchedPlant)
    # a table with every key at its default is the same scenario as none
    sc = parse_scenario(GOOD, "a.toml")
    same = parse_scenario(GOOD + "[plant]\ndelay_steps = 0\nbase_speed_scale = 1.0\n", "a.toml")
    assert same.plant == sc.plant and same.plant.exact


def test_a_default_table_gives_the_same_run_and_a_delay_shifts_the_applied_commands():
    """Absent [plant] and a default one: equal rows but for timing; with delay_steps = 3
    the trace's applied commands are its commands three rows later (zeros first)."""
    base = load_scenario("obstacle")
    default = dataclasses.replace(base, plant=PlantMismatch())
    a, b = run("qp_ik", base), run("qp_ik", default)
    assert a.trace.drop(columns=list(MEASURED)).equals(b.trace.drop(columns=list(MEASURED)))
    delayed = dataclasses.replace(base, plant=PlantMismatch(delay_steps=3))
    tr = run("qp_ik", delayed).trace
    cmd = tr[[c for c in tr.columns if c.startswith("u_")]].to_numpy()[1:]
    act = tr[[c for c in tr.columns if c.startswith("applied_")]].to_numpy()[1:]
    np.testing.assert_array_equal(act[:3], 0.0)
    np.testing.assert_array_equal(act[3:], np.clip(cmd[:-3], *_u_limits()))


def _u_limits():
    lim = load_robot("paper_mm").limits
    return lim.u_lower, lim.u_upper


@pytest.mark.parametrize("name", scenario_names())
def test_the_method_never_sees_the_plant_table(name):
    """The task of a scenario with its [plant] table equals the task without it."""
    sc = load_scenario(name)
    bare = dataclasses.replace(sc, plant=PlantMismatch())
    assert "plant" not in {f.name for f in dataclasses.fields(Task)}
    assert sc.task(4) == bare.task(4)


def test_a_holonomic_base_scales_both_speeds_and_slips_sideways():
    """paper_mm_holonomic: u = [vx, vy, omega, arm]; the speed scale acts on vx and vy,
    the yaw-rate scale on omega, the slip adds to vy; the arm is the exact plant's."""
    holo = load_robot("paper_mm_holonomic")
    s0 = holo.state([1.0, 2.0, 0.5], holo.home)
    u = np.array([0.4, -0.2, 0.3, 0.1, -0.2, 0.05])
    mm = PlantMismatch(base_speed_scale=0.5, yaw_rate_scale=2.0)
    got = MismatchedPlant(holo.limits, mm, seed=0).step(s0, u, DT)
    want = Plant(holo.limits).step(s0, np.array([0.2, -0.1, 0.6, 0.1, -0.2, 0.05]), DT)
    np.testing.assert_allclose(got.state, want.state, rtol=0, atol=1e-15)
    slip = MismatchedPlant(holo.limits, PlantMismatch(slip_std=0.05), seed=3).step(s0, u, DT)
    vy = 0.05 * np.random.default_rng([3, SLIP_STREAM]).standard_normal()
    u_slip = u.copy()
    u_slip[1] += vy
    np.testing.assert_allclose(
        slip.state, Plant(holo.limits).step(s0, u_slip, DT).state, rtol=0, atol=1e-15
    )
