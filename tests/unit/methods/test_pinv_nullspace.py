"""pinv_nullspace: settings validation, and the null-space terms leaving the task alone."""

import dataclasses

import numpy as np
import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import initial_state, load_scenario, scenario_names
from mmbench.methods.base import Observation
from mmbench.methods.pinv_nullspace import PinvNullspace, PinvSettings
from mmbench.robots.model import load_robot
from tests.helpers import task_velocity


@pytest.mark.parametrize("name", ["k_obstacle", "v_around", "k_posture", "k_limits"])
def test_negative_gains_are_rejected_naming_the_field_and_value(name):
    with pytest.raises(ValueError, match=rf"^{name} = -0\.5 must be >= 0$"):
        PinvSettings(**{name: -0.5})
    PinvSettings(**{name: 0.0})  # zero switches the term off and is allowed


def _solve_at(settings: PinvSettings, s: np.ndarray, xd: np.ndarray):
    """One step of pinv_nullspace on the obstacle-free line at state s, task velocity xd."""
    robot, sc = load_robot("paper_mm"), load_scenario("line")
    method = PinvNullspace(settings)
    method.reset(robot, sc.task(), s)
    method.grid.pair = task_velocity(robot, s, xd)  # the task under test, not feedback
    return method.step(Observation(k=0, t=0.0, state=s))


def test_null_space_terms_do_not_disturb_the_task():
    robot = load_robot("paper_mm")
    lim = robot.limits
    rng = np.random.default_rng(7)
    st = PinvSettings()
    w_isqrt = 1.0 / np.sqrt([st.w_v, st.w_omega, *[st.w_arm] * robot.n_arm])
    while True:  # a random state where the weighted Jacobian is well away from singular
        arm = rng.uniform(lim.q_lower, lim.q_upper)
        s = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-np.pi, np.pi, 1), arm])
        _, J = robot.ee_position_jacobian(s)
        if np.linalg.svd(J * w_isqrt, compute_uv=False)[-1] > 2 * st.sigma_min:
            break
    xd = rng.uniform(-0.1, 0.1, 3)
    cmd = _solve_at(st, s, xd)
    assert cmd.info == {"obstacle_active": 0.0, "scale": 1.0, "fixed": 0.0}
    np.testing.assert_allclose(J @ cmd.u, xd, rtol=0.0, atol=1e-9)
    # and the terms are there: without them the answer is another solution of J u = xd
    bare = _solve_at(dataclasses.replace(st, k_posture=0.0, k_limits=0.0), s, xd)
    np.testing.assert_allclose(J @ bare.u, xd, rtol=0.0, atol=1e-9)
    assert np.linalg.norm(cmd.u - bare.u) > 1e-2


def _inside(sc, robot, o, frac: float, bearing: float):
    """A state of `sc`'s robot whose end-effector is inside obstacle `o`'s detection
    sphere, at `frac` of R_d from its centre, approached from `bearing` [rad]."""
    s = initial_state(sc, robot)
    p = robot.ee_position(s)
    c = np.asarray(o.center)
    r_d = sc.detection_radius(o)
    dz = p[2] - c[2]
    rho = np.sqrt(max((frac * r_d) ** 2 - dz**2, 0.0))
    target = c[:2] + rho * np.array([np.cos(bearing), np.sin(bearing)])
    s = s.copy()
    s[:2] += target - p[:2]  # a base translation moves the end-effector rigidly
    return s, c, r_d


OBSTACLE_CASES = [
    (name, i, bearing)
    for name in scenario_names()
    if load_scenario(name).obstacles and load_scenario(name).robot == "paper_mm"
    for i in range(len(load_scenario(name).obstacles))
    for bearing in (0.3, 2.0, 4.0)
]


@pytest.mark.parametrize(("name", "i", "bearing"), OBSTACLE_CASES)
def test_the_obstacle_task_has_priority_over_a_task_pushing_in(name, i, bearing):
    """Inside R_d the end-effector moves out at k_obstacle (d_s - d), d_s = R_d + margin, even when
    the tracking task pushes straight in; with a wrong sign it would move in.  Relative to a
    moving obstacle: the obstacle's own approach speed n^T v_o is added."""
    sc = load_scenario(name)
    robot = load_robot(sc.robot)
    o = sc.obstacles[i]
    s, c, r_d = _inside(sc, robot, o, 0.8, bearing)
    p = robot.ee_position(s)
    n = (p - c) / np.linalg.norm(p - c)
    others = [q for j, q in enumerate(sc.obstacles) if j != i]
    if any(np.linalg.norm(p - q.center) < sc.detection_radius(q) for q in others):
        pytest.skip("inside two detection spheres here")
    st = PinvSettings(v_around=0.0, scale_to_limits=False)
    method = PinvNullspace(st)
    method.reset(robot, sc.task(), s)
    method.grid.pair = task_velocity(robot, s, -0.2 * n)  # the task pushes into the obstacle
    u = method.step(Observation(k=0, t=0.0, state=s)).u
    _, J = robot.ee_position_jacobian(s)
    d = float(np.linalg.norm(p - c))
    rate = min(st.k_obstacle, 0.5 / sc.dt) * (r_d + st.margin - d)  # the damper at d_s
    assert rate > 0.01
    rate += n @ sc.task().obstacles_at(0.0)[i].velocity  # 0 for a standing obstacle
    assert n @ (J @ u) == pytest.approx(rate, rel=1e-6)  # exactly the required rate out


def _obstacle_scenarios():
    return [
        n
        for n in scenario_names()
        if load_scenario(n).obstacles and load_scenario(n).robot == "paper_mm"
    ]


@pytest.mark.parametrize("dt", [0.01, 0.05])
@pytest.mark.parametrize("name", _obstacle_scenarios())
def test_keeps_the_safety_margin_at_both_control_periods(name, dt):
    """The damper task keeps the end-effector outside R_o + R_E (to the 1 mm the success
    rule allows) at the shipped period and at 5x coarser; before it acted only inside
    the safety sphere and let the end-effector in by up to 82 mm.  On a delayed plant
    the method is told the delay (`delay_steps`)."""
    sc = dataclasses.replace(load_scenario(name), dt=dt)
    row = run("pinv_nullspace", sc, overrides={"delay_steps": str(sc.plant.delay_steps)}).row
    assert row["status"] == "ok"
    assert row["min_obstacle_distance_m"] >= sc.ee_radius - 1e-3


def test_saturation_in_the_null_space_tracks_where_uniform_scaling_lags():
    """`line_saturating` (the reversed line, minimum-jerk timing in 10 s) needs more than
    the base's speed at its peak; the arm can make up the rest.  Fixing the saturated input
    and re-solving with the others tracks it (measured 0.0067 mm RMS); scaling the whole
    command uniformly lagged by 21.7 mm RMS (64.5 mm at worst)."""
    sc = load_scenario("line_saturating")
    sns = run("pinv_nullspace", sc).row
    uniform = run("pinv_nullspace", sc, overrides={"saturate_in_nullspace": "false"}).row
    assert sns["status"] == "ok" and sns["rms_error_m"] < 1e-4  # 15 x the measured
    assert uniform["rms_error_m"] > 100 * sns["rms_error_m"]
