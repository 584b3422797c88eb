"""The plant: exact no-slip integration, saturation and clamping, each counted."""

import numpy as np
import pytest

from mmbench.bench.run.plant import Plant
from mmbench.robots.kinematics import unicycle_arc
from mmbench.robots.model import load_robot


def rk4_unicycle(pose, v, omega, dt, n=2000):
    def f(p):
        return np.array([v * np.cos(p[2]), v * np.sin(p[2]), omega])

    p = np.array(pose, dtype=float)
    h = dt / n
    for _ in range(n):
        k1 = f(p)
        k2 = f(p + h / 2 * k1)
        k3 = f(p + h / 2 * k2)
        k4 = f(p + h * k3)
        p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return p


def test_exact_arc_matches_fine_rk4():
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = rng.uniform(-1, 1, 3)
        v, omega, dt = rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(0.01, 0.5)
        np.testing.assert_allclose(
            unicycle_arc(*pose, v, omega, dt), rk4_unicycle(pose, v, omega, dt), atol=1e-9
        )
    # straight line (omega = 0) and a near-zero yaw rate are exact too
    np.testing.assert_allclose(
        unicycle_arc(0, 0, 0.3, 1.0, 0.0, 2.0), [2 * np.cos(0.3), 2 * np.sin(0.3), 0.3]
    )
    np.testing.assert_allclose(
        unicycle_arc(0, 0, 0, 1.0, 1e-12, 1.0), rk4_unicycle([0, 0, 0], 1.0, 1e-12, 1.0), atol=1e-9
    )


def test_plant_base_step_is_the_no_slip_unicycle_integrated_independently():
    """Each plant step lands where a fine RK4 integration of the no-slip unicycle
    (x' = v cos phi, y' = v sin phi, phi' = omega) takes the clipped input.  A sideways
    slip (a chord off the mid-heading, a missing sinc factor) or integrating an unclipped
    rate moves the pose by >= 1e-6 m here; RK4 over 20 sub-steps agrees to ~1e-15."""
    robot = load_robot("paper_mm")
    lim = robot.limits
    plant = Plant(lim)
    rng = np.random.default_rng(1)
    s = robot.state([0, 0, 0.2], robot.home)
    for _ in range(200):
        u = rng.uniform(-3, 3, robot.nu)
        v, omega = np.clip(u[:2], lim.u_lower[:2], lim.u_upper[:2])
        nxt = plant.step(s, u, 0.01).state
        np.testing.assert_allclose(
            nxt[:3], rk4_unicycle(s[:3], v, omega, 0.01, n=20), rtol=0, atol=1e-12
        )
        s = nxt


def test_saturation_and_clamping_are_counted():
    robot = load_robot("paper_mm")
    plant = Plant(robot.limits)
    s = robot.state([0, 0, 0], robot.home)
    ok = plant.step(s, np.array([0.5, 0.5, 0.1, 0.1, 0.1]), 0.01)
    assert not ok.saturated and not ok.input_saturated.any()
    sat = plant.step(s, np.array([5.0, -9.0, 0.1, 3.0, 0.0]), 0.01)
    assert sat.input_saturated.tolist() == [True, True, False, True, False]
    np.testing.assert_allclose(sat.u_applied[:2], [1.0, -2.0])
    near = robot.state([0, 0, 0], [0.2, robot.limits.q_upper[1] - 1e-4, -0.9])
    clamp = plant.step(near, np.array([0, 0, 0, 1.0, 0]), 0.01)
    assert clamp.joint_clamped.tolist() == [False, True, False]
    assert clamp.state[4] == robot.limits.q_upper[1]
    assert clamp.saturated
    # the rate reported as applied is the one that stopped the joint on its limit
    assert clamp.u_applied[3] == pytest.approx(1e-4 / 0.01, rel=1e-6)


def test_a_saturated_step_integrates_the_applied_input_not_the_command():
    """The state after a clipped step is where the *applied* (saturated) rates take it."""
    robot = load_robot("paper_mm")
    plant = Plant(robot.limits)
    lim = robot.limits
    s = robot.state([0.3, -0.2, 0.4], robot.home)
    u = np.array([3.0, -5.0, 4.0, -4.0, 0.05])  # base and two joints beyond their limits
    dt = 0.01
    step = plant.step(s, u, dt)
    u_sat = np.clip(u, lim.u_lower, lim.u_upper)
    assert step.input_saturated.tolist() == [True, True, True, True, False]
    np.testing.assert_array_equal(step.u_applied, u_sat)
    np.testing.assert_allclose(step.state[3:], s[3:] + u_sat[2:] * dt, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        step.state[:3], unicycle_arc(*s[:3], u_sat[0], u_sat[1], dt), rtol=0, atol=1e-15
    )
    # and the base moved by the saturated speed: the chord is v_max dt sinc(.)
    assert np.hypot(*(step.state[:2] - s[:2])) == pytest.approx(
        lim.u_upper[0] * dt * np.sinc(0.5 * lim.u_lower[1] * dt / np.pi), rel=1e-12
    )


@pytest.mark.parametrize("robot_name", ["paper_mm", "paper_mm_holonomic", "tiago"])
def test_a_command_on_its_bound_within_the_tolerance_is_not_saturated(robot_name):
    """A QP's answer on its bound differs from it by a few ulps from one CPU to another;
    the plant clips it either way, but counts a saturation only past SAT_RTOL x the limit
    + SAT_ATOL.  Each input alone: inside the tolerance (a few ulps, and 0.9 x the
    tolerance) is not saturated, 1.1 x the tolerance past the bound is, on both sides, and
    so is 1e-7 of the limit (a tolerance that wide would hide real clipping)."""
    from mmbench.bench.tolerances import SAT_ATOL, SAT_RTOL

    robot = load_robot(robot_name)
    lim = robot.limits
    plant = Plant(lim)
    s = robot.state([0, 0, 0], robot.home)
    for i in range(robot.nu):
        for bound, sign in ((lim.u_upper[i], 1.0), (lim.u_lower[i], -1.0)):
            tol = SAT_RTOL * max(abs(lim.u_lower[i]), abs(lim.u_upper[i])) + SAT_ATOL
            real = 1e-7 * max(abs(lim.u_lower[i]), abs(lim.u_upper[i]))  # a real clip
            for past, counted in (
                (0.0, False),
                (4 * abs(np.spacing(bound)), False),
                (0.9 * tol, False),
                (1.1 * tol, True),
                (real, True),
            ):
                u = np.zeros(robot.nu)
                u[i] = bound + sign * past
                step = plant.step(s, u, 1e-6)
                assert step.input_saturated[i] == counted, (i, bound, past)
                assert step.u_applied[i] == bound
                assert not step.input_saturated[np.arange(robot.nu) != i].any()


def test_a_joint_on_its_limit_within_the_tolerance_is_not_clamped():
    """The same for an arm position: landing a few ulps past its limit is not a clamp
    (the position is still clamped), 1.1 x the tolerance past it is."""
    from mmbench.bench.tolerances import SAT_ATOL, SAT_RTOL

    robot = load_robot("paper_mm")
    lim = robot.limits
    plant = Plant(lim)
    hi = lim.q_upper[1]
    tol = SAT_RTOL * max(abs(lim.q_lower[1]), abs(hi)) + SAT_ATOL
    dt = 0.01
    q0 = hi - 1e-3
    for past, counted in ((2 * np.spacing(hi), False), (0.9 * tol, False), (1.1 * tol, True)):
        s = robot.state([0, 0, 0], [0.2, q0, -0.9])
        u = np.zeros(robot.nu)
        u[3] = (hi + past - q0) / dt  # a rate that lands `past` beyond the limit
        step = plant.step(s, u, dt)
        assert step.state[4] == hi  # clamped to the limit either way
        assert step.joint_clamped.tolist() == [False, counted, False], past
        assert step.saturated == counted


def test_an_infinite_side_of_a_box_sets_no_tolerance():
    """A component bounded on one side only takes its tolerance from the finite side
    (an infinite one would make every clip at the finite side pass uncounted)."""
    from mmbench.bench.tolerances import SAT_ATOL, SAT_RTOL, saturation_tolerance

    tol = saturation_tolerance([-np.inf, -2.0, -np.inf], [1.0, np.inf, np.inf])
    np.testing.assert_array_equal(
        tol, [SAT_RTOL * 1.0 + SAT_ATOL, SAT_RTOL * 2.0 + SAT_ATOL, SAT_ATOL]
    )


def _numpy_step(robot, s, u, dt):
    """The plant's step in numpy arrays, as it was computed before it moved to Python
    floats (`np.sin`, `ndarray.clip`, array arithmetic): the reference the float step
    must equal to the bit."""
    lim = robot.limits
    u_sat = u.clip(lim.u_lower, lim.u_upper)
    x, y, phi = s[:3]
    if lim.base == "holonomic":
        vx, vy, omega = u_sat[:3]
        half = 0.5 * omega * dt
        y_ = np.pi * (half / np.pi)
        k = dt * (np.sin(y_) / y_ if y_ != 0 else 1.0)
        c, sn = np.cos(phi + half), np.sin(phi + half)
        base = [x + k * (c * vx - sn * vy), y + k * (sn * vx + c * vy), phi + omega * dt]
    else:
        v, omega = u_sat[:2]
        dphi = omega * dt
        half = 0.5 * dphi
        y_ = np.pi * (half / np.pi)
        sinc = np.sin(y_) / y_ if y_ != 0 else 1.0
        chord = v * dt * sinc
        base = [x + chord * np.cos(phi + half), y + chord * np.sin(phi + half), phi + dphi]
    nb = lim.n_base
    arm = s[3:] + u_sat[nb:] * dt
    arm_c = arm.clip(lim.q_lower, lim.q_upper)
    if (arm_c - arm).any():
        u_sat = u_sat.copy()
        u_sat[nb:] = (arm_c - s[3:]) / dt
    return np.concatenate([base, arm_c]), u_sat


@pytest.mark.parametrize("robot_name", ["paper_mm", "paper_mm_holonomic", "tiago"])
def test_the_float_step_is_the_array_step_to_the_bit(robot_name):
    """`Plant.advance` in Python floats gives numpy's values exactly: commands inside,
    on and past their bounds (signed zeros, ties), joints driven into their limits, a
    zero yaw rate."""
    robot = load_robot(robot_name)
    lim, plant = robot.limits, Plant(robot.limits)
    rng = np.random.default_rng(7)
    q_lo = np.where(np.isfinite(lim.q_lower), lim.q_lower, -4.0)
    q_hi = np.where(np.isfinite(lim.q_upper), lim.q_upper, 4.0)
    for i in range(3000):
        s = np.concatenate([rng.uniform(-3, 3, 3), rng.uniform(q_lo, q_hi)])
        u = rng.uniform(1.5 * lim.u_lower, 1.5 * lim.u_upper)
        pick = rng.integers(0, 4, u.size)  # some components exactly on a bound or zero
        u = np.where(pick == 1, lim.u_lower, np.where(pick == 2, lim.u_upper, u))
        u = np.where(pick == 3, -0.0 if i % 2 else 0.0, u)
        if i % 5 == 0:
            u[robot.limits.n_base - 1] = 0.0  # no yaw rate: the sinc's zero branch
        dt = 0.01 if i % 3 else 0.5  # a long step drives joints into their limits
        want_s, want_u = _numpy_step(robot, s, u, dt)
        got = plant.step(s, u, dt)
        assert got.state.tobytes() == want_s.tobytes(), (s, u)
        assert got.u_applied.tobytes() == want_u.tobytes(), (s, u)
