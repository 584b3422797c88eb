"""pinv_nullspace: settings validation, and the null-space terms leaving the task alone."""

import dataclasses

import numpy as np
import pytest

from mmbench.bench.scenario import load_scenario
from mmbench.methods.base import Observation
from mmbench.methods.pinv_nullspace import PinvNullspace, PinvSettings
from mmbench.robots.model import load_robot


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
    method.task_velocity = lambda obs, p: xd  # the task under test, not feedback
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
