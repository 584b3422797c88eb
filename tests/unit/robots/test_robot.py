"""The paper robot's URDF reproduces eq. (1)-(2); the registry is sorted and loadable."""

import numpy as np
import pytest

from mmbench.robots import ROBOTS
from mmbench.robots.model import load_robot

L1, L2, L3, D = 0.6, 0.5, 0.5, 0.3


def paper_fk(s: np.ndarray) -> np.ndarray:
    """Eq. (1) with theta = theta1 + phi (2) and B = axle + d (cos phi, sin phi), z_B = 0."""
    x, y, phi, t1, t2, t3 = s
    xb, yb = x + D * np.cos(phi), y + D * np.sin(phi)
    th = t1 + phi
    r = L2 * np.cos(t2) + L3 * np.cos(t2 + t3)
    return np.array(
        [xb + np.cos(th) * r, yb + np.sin(th) * r, L1 - L2 * np.sin(t2) - L3 * np.sin(t2 + t3)]
    )


def test_pinocchio_fk_equals_paper_eq1():
    robot = load_robot("paper_mm")
    rng = np.random.default_rng(0)
    for _ in range(200):
        s = np.concatenate(
            [rng.uniform(-5, 5, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(-2, 2, 3)]
        )
        np.testing.assert_allclose(robot.ee_position(s), paper_fk(s), atol=1e-12, rtol=0)


def test_input_jacobian_matches_finite_differences_of_the_plant():
    """J maps u = (v, omega, arm rates) to the end-effector velocity (no-slip base)."""
    from mmbench.robots.kinematics import unicycle_arc

    robot = load_robot("tiago")
    rng = np.random.default_rng(1)
    lim = robot.limits
    s = np.concatenate([[0.3, -0.2, 0.4], rng.uniform(lim.q_lower, lim.q_upper)])
    _, J = robot.ee_position_jacobian(s)
    h = 1e-6
    for i in range(robot.nu):
        u = np.zeros(robot.nu)
        u[i] = 1.0

        def moved(sign: float, u: np.ndarray = u) -> np.ndarray:
            base = unicycle_arc(*s[:3], sign * h * u[0], sign * h * u[1], 1.0)
            return robot.ee_position(np.concatenate([base, s[3:] + sign * h * u[2:]]))

        np.testing.assert_allclose((moved(1) - moved(-1)) / (2 * h), J[:, i], atol=1e-7)


def test_registry_is_sorted_and_every_urdf_exists():
    assert list(ROBOTS) == sorted(ROBOTS)
    for name, spec in ROBOTS.items():
        assert spec.name == name
        assert spec.urdf.exists(), spec.urdf


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_every_robot_loads_with_its_limits(name):
    robot = load_robot(name)
    assert robot.nu == robot.n_base + len(ROBOTS[name].joints)
    lim = robot.limits
    assert np.all(lim.u_lower < 0) and np.all(lim.u_upper > 0)
    assert np.all(lim.q_lower <= robot.home) and np.all(robot.home <= lim.q_upper)


def test_paper_robot_limits_and_start_pose():
    robot = load_robot("paper_mm")
    np.testing.assert_allclose(robot.limits.u_upper, [1.0, 2.0, 2.0, 2.0, 2.0])
    s = robot.state([0.3458, 0.1211, np.pi / 4], [0.2, 0.9273, -0.9273])
    np.testing.assert_allclose(robot.ee_position(s), [1.0, 1.0, 0.2], atol=1e-4)


def test_shared_robot_limits_are_read_only():
    robot = load_robot("paper_mm")
    with pytest.raises(ValueError):
        robot.limits.u_upper[0] = 5.0
    with pytest.raises(ValueError):
        robot.home[0] = 1.0
