"""The compiled common steps of `pinv_nullspace` (`pinv_data`) and `qp_ik` (`qp_ik.data`)
against their own formulas, written again here with numpy and Pinocchio.

The other tests compare these steps with the Python path on the shipped scenarios, so a
change to a compiled step alone could pass them; here each output of the compiled
function, as the method's `reset` builds it, is checked against the formula it stands
for, on states chosen to reach its branches: the arm stretched straight down (an exact
singularity: the end-effector cannot move vertically) and near it on either side of
sigma_min, joints within their limit bands and less than a period from their limits,
task velocities beyond the input bounds, obstacles within and beyond each method's
attention (and one at the end-effector itself, which both skip), on the differential-
drive paper_mm, its holonomic variant and TIAGo.

    pinv_nullspace  u = W (J_w^+ xd + (I - J_w^+ J_w) z),  J_w = J W,  W = diag(w)^-1/2
                    with w the input weights, J_w^+ = J_w^T (J_w J_w^T + (lambda^2 +
                    1e-12) I)^-1 (here from J_w's SVD), lambda^2 = damping^2 (1 - (s_min
                    / sigma_min)^2) below sigma_min (s_min: J_w's smallest singular
                    value, here the SVD's, there Smith's closed form), z = W^-1 [0, qdot_2]
                    the posture and limit pull
    qp_ik           H = J^T J + diag(P_u) and f = q_u - J^T xd from the QP's cost
                    1/2 |J u - xd|^2 + 1/2 reg sum w_i u_i^2 + 1/2 w_posture
                    |u_arm - qdot_2|^2 (slack substituted); u_free its minimiser, where
                    the cost's gradient, computed term by term, vanishes

Each comparison is relative (1e-9 of the expected value's largest entry; the compiled
values are measured within 5e-3 of that) and each flag is checked only where its margin
is far above rounding, so no last bit decides a test.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest

from mmbench.bench.scenario.model import initial_state, load_scenario
from mmbench.methods.common import codegen
from mmbench.methods.registry import make_method
from mmbench.methods.task import TaskObstacle
from mmbench.robots.model import Robot, load_robot

RTOL = 1e-9  # of the largest entry of the expected value
MARGIN = 1e-4  # a flag is checked only this far (or further) from its threshold
OBSTACLE_RADIUS = 0.15  # [m]
# from the end-effector towards the two obstacles' centres
DIRECTIONS = (np.array([0.6, 0.0, 0.8]), np.array([-0.48, 0.6, 0.64]))
HALF_PI = np.pi / 2


@dataclass(frozen=True)
class Case:
    """A state and task for both steps, and what the formulas make of it (asserted too,
    so a case cannot drift away from what it is there for).

    Attributes:
        id: The test id.
        scenario: The shipped scenario giving the robot, dt and the base's pose.
        arm: The arm's joint positions (None: the scenario's start).
        offset: p_ref - p [m].
        ff: The reference's secant [m/s].
        dist: The distances [m] from p of the two obstacles' centres (0: at p).
        damped: pinv_nullspace's damping: "no" (s_min >= sigma_min), "partly" or
            "fully" (s_min = 0).
        inside: Whether pinv_nullspace's u and qp_ik's u_free are within the bounds.
        far: Whether pinv_nullspace and qp_ik see no obstacle within its attention.
        range_binds: A joint is less than a period at its rate limit from its limit:
            its rate bound is the joint range's.
        repulsion: A joint is within its limit band: the repulsion acts.
        overrides: Settings of both methods other than their defaults.
    """

    id: str
    scenario: str
    arm: tuple[float, ...] | None
    offset: tuple[float, float, float]
    ff: tuple[float, float, float]
    dist: tuple[float, float]
    damped: str
    inside: tuple[bool, bool]
    far: tuple[bool, bool]
    range_binds: bool = False
    repulsion: bool = False
    overrides: tuple[tuple[str, float], ...] = ()


CASES = (
    # paper_mm, differential drive
    Case(
        "diff_home",
        "line",
        None,
        (0.01, -0.02, 0.005),
        (0.1, 0.05, 0.02),
        (0.6, 0.9),
        "no",
        (True, True),
        (True, True),
    ),
    Case(
        "diff_posture_obstacle_near",
        "line",
        (0.8, 0.3, -1.6),
        (0.004, 0.01, -0.003),
        (-0.05, 0.08, 0.0),
        (0.3, 0.9),
        "no",
        (True, True),
        (False, False),
    ),
    Case(
        "diff_stretched_down_singular",
        "line",
        (0.3, HALF_PI, 0.0),
        (0.01, 0.01, 0.01),
        (0.05, -0.1, 0.05),
        (0.0, 0.37),
        "fully",
        (True, True),
        (True, False),
    ),
    Case(
        "diff_near_singular",
        "line",
        (0.3, HALF_PI - 0.012, 0.0),
        (-0.01, 0.005, 0.01),
        (0.02, 0.04, 0.05),
        (0.37, 0.0),
        "partly",
        (False, False),
        (True, False),
    ),
    # just above sigma_min: undamped, where damping from a higher threshold would act
    Case(
        "diff_near_singular_undamped",
        "line",
        (0.3, HALF_PI - 0.045, 0.0),
        (0.002, 0.0, 0.0),
        (0.02, -0.03, 0.0),
        (0.6, 0.9),
        "no",
        (True, True),
        (True, True),
    ),
    Case(
        "diff_fast",
        "line",
        (0.2, 0.5, -0.6),
        (0.3, 0.2, -0.1),
        (0.5, 0.5, 0.0),
        (0.6, 0.0),
        "no",
        (False, False),
        (True, True),
    ),
    Case(
        "diff_joint_limits",
        "line",
        (3.1406, -1.5658, 2.61),
        (0.002, -0.003, 0.002),
        (0.02, 0.0, 0.01),
        (0.9, 0.6),
        "no",
        (False, False),
        (True, True),
        range_binds=True,
        repulsion=True,
    ),
    # only the joint range keeps u out: theta3 is 1 mrad from its limit, the task
    # drives it at 0.6 rad/s (no posture or limit pull to turn it round)
    Case(
        "diff_joint_range_alone",
        "line",
        (0.2, 0.9273, 2.617),
        (0.0, 0.0, 0.0),
        (0.065, 0.098, 0.276),
        (0.6, 0.9),
        "no",
        (False, False),
        (True, True),
        range_binds=True,
        overrides=(("k_posture", 0.0), ("k_limits", 0.0)),
    ),
    # paper_mm_holonomic
    Case(
        "holo_home_obstacle_near",
        "line_holonomic",
        None,
        (0.01, 0.02, -0.01),
        (0.1, -0.05, 0.03),
        (0.9, 0.3),
        "no",
        (True, True),
        (False, False),
    ),
    Case(
        "holo_stretched_down_singular",
        "line_holonomic",
        (-0.4, HALF_PI, 0.0),
        (0.01, -0.01, 0.01),
        (0.0, 0.1, 0.05),
        (0.6, 0.9),
        "fully",
        (True, True),
        (True, True),
    ),
    Case(
        "holo_near_singular",
        "line_holonomic",
        (0.5, HALF_PI + 0.01, 0.0),
        (0.005, 0.005, -0.01),
        (0.03, 0.0, -0.04),
        (0.0, 0.9),
        "partly",
        (True, False),
        (True, True),
    ),
    Case(
        "holo_fast",
        "line_holonomic",
        (0.2, 0.5, -0.6),
        (-0.3, 0.3, 0.2),
        (0.0, 0.5, 0.3),
        (0.37, 0.6),
        "no",
        (False, False),
        (True, False),
    ),
    # TIAGo, differential drive with a torso and a 7-joint arm
    Case(
        "tiago_near_home",
        "tiago_line",
        (0.15, 0.3, -1.2, -0.2, 1.94, -1.57, 1.1, 0.0),
        (0.002, 0.001, 0.001),
        (0.05, 0.02, 0.0),
        (0.6, 0.9),
        "no",
        (True, True),
        (True, True),
    ),
    Case(
        "tiago_start",
        "tiago_line",
        None,
        (0.01, 0.005, 0.01),
        (0.3, 0.15, 0.02),
        (0.6, 0.9),
        "no",
        (False, False),
        (True, True),
        repulsion=True,
    ),
    Case(
        "tiago_joint_limits_obstacle_near",
        "tiago_line",
        (0.349, 0.2, -1.3, -0.3, 2.35, -1.5, 1.3, 0.1),
        (0.01, 0.0, 0.01),
        (0.2, 0.1, 0.0),
        (0.25, 0.9),
        "no",
        (False, False),
        (False, False),
        range_binds=True,
        repulsion=True,
    ),
)


@dataclass(frozen=True)
class Setup:
    """A case made concrete: the method reset on a task with the case's obstacles, the
    state and the step's inputs."""

    method: object
    robot: Robot
    dt: float
    s: np.ndarray
    p_ref: np.ndarray
    ff: np.ndarray
    centres: np.ndarray
    r_d: np.ndarray  # the obstacles' detection radii R_o + R_E [m]


def setup(name: str, case: Case) -> Setup:
    sc = load_scenario(case.scenario)
    robot = load_robot(sc.robot)
    s = initial_state(sc, robot)
    if case.arm is not None:
        s = robot.state(s[:3], case.arm)
    p = robot.ee_position(s)
    task = sc.task()
    centres = np.array(
        [p + d * e / np.linalg.norm(e) for d, e in zip(case.dist, DIRECTIONS, strict=True)]
    )
    r_d = OBSTACLE_RADIUS + task.ee_radius
    obstacles = tuple(TaskObstacle(tuple(c), OBSTACLE_RADIUS, r_d) for c in centres)
    task = dataclasses.replace(task, obstacles=obstacles)
    method = make_method(name, dict(case.overrides))
    method.reset(robot, task, s.copy())
    if codegen.compiler() is not None:
        assert method.data.codegen is not None  # the compiled step, not the VM's
    return Setup(
        method,
        robot,
        task.dt,
        s,
        p + np.asarray(case.offset),
        np.asarray(case.ff),
        centres,
        np.full(2, r_d),
    )


def close(actual, expected, what: str) -> None:
    """`actual` equals `expected` to RTOL of expected's largest entry."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, what
    scale = np.abs(expected).max(initial=0.0)
    err = np.abs(actual - expected).max(initial=0.0)
    assert err <= RTOL * scale, f"{what}: off by {err:.3g} (of {scale:.3g})\n{actual}\n{expected}"


def flag(value, margin: float, what: str) -> None:
    """A compiled 0/1 output is the formula's `margin > 0`, decided far above rounding."""
    assert abs(margin) > MARGIN, f"{what}: the case is {margin:.3g} from the flag's threshold"
    assert float(value[0]) == float(margin > 0), f"{what}: compiled {value[0]}, margin {margin:.3g}"


# --- the formulas ---------------------------------------------------------------------
def input_weights(robot: Robot, st) -> np.ndarray:
    """Per-input weights w_v (each planar base velocity), w_omega, w_arm (each joint)."""
    nb = robot.n_base
    return np.array([st.w_v] * (nb - 1) + [st.w_omega] + [st.w_arm] * robot.n_arm)


def secondary_rate(robot: Robot, st, q: np.ndarray) -> np.ndarray:
    """qdot_2 = k_posture (home - q) + k_limits (clip(q, lo_e, hi_e) - q) / edge."""
    lo, hi = robot.limits.q_lower, robot.limits.q_upper
    edge = st.limit_margin * (hi - lo)
    pen = np.clip(q, lo + edge, hi - edge) - q
    return st.k_posture * (robot.home - q) + st.k_limits * pen / edge


def task_velocity(st, dt: float, p, p_ref, ff) -> np.ndarray:
    return np.asarray(ff) + min(st.kp, 1.0 / dt) * (p_ref - p)


def far_margin(p, centres, attend) -> float:
    """Signed distance of the `far` flag from flipping: > 0 when every obstacle is at
    least `attend` away (or at p), < 0 when one is within."""
    d = np.linalg.norm(p - centres, axis=1)
    return float(np.min(np.where(d < 1e-9, np.inf, d - attend)))


@dataclass(frozen=True)
class PinvExpected:
    p: np.ndarray
    J: np.ndarray
    xd: np.ndarray
    u: np.ndarray
    smin: float  # smallest singular value of J_w
    lam2: float
    inside_margin: float  # > 0: within the bounds
    far_margin: float


def pinv_expected(su: Setup) -> PinvExpected:
    st, robot, dt, s = su.method.settings, su.robot, su.dt, su.s
    nb, nu, q = robot.n_base, robot.nu, s[3:]
    p, J = robot.ee_position_jacobian(s)
    xd = task_velocity(st, dt, p, su.p_ref, su.ff)
    w = 1.0 / np.sqrt(input_weights(robot, st))  # u = w u_w
    Jw = J * w
    U, sv, Vt = np.linalg.svd(Jw, full_matrices=False)
    smin = sv[-1]
    lam2 = 0.0 if smin >= st.sigma_min else st.damping**2 * (1.0 - (smin / st.sigma_min) ** 2)
    Jw_pinv = (Vt.T * (sv / (sv**2 + lam2 + 1e-12))) @ U.T  # damped pseudoinverse
    N = np.eye(nu) - Jw_pinv @ Jw  # (damped) projector onto J_w's null space
    z = np.concatenate([np.zeros(nb), secondary_rate(robot, st, q)]) / w
    u = w * (Jw_pinv @ xd + N @ z)
    lim = robot.limits
    lo, hi = lim.u_lower.copy(), lim.u_upper.copy()
    lo[nb:] = np.maximum(lo[nb:], np.minimum((lim.q_lower - q) / dt, 0.0))
    hi[nb:] = np.minimum(hi[nb:], np.maximum((lim.q_upper - q) / dt, 0.0))
    inside = float(np.min(np.concatenate([u - lo, hi - u])))
    attend = su.r_d + st.margin + st.influence
    return PinvExpected(p, J, xd, u, smin, lam2, inside, far_margin(p, su.centres, attend))


@dataclass(frozen=True)
class QpExpected:
    p: np.ndarray
    J: np.ndarray
    xd: np.ndarray
    arm_lo: np.ndarray
    arm_hi: np.ndarray
    range_binds: bool  # a joint's range sets one of the arm's rate bounds
    q_arm: np.ndarray
    repulsion: np.ndarray  # the joint-limit part of qdot_2
    H: np.ndarray
    f: np.ndarray
    P_u: np.ndarray
    qdot_2: np.ndarray
    w_posture: float
    u_free: np.ndarray
    inside_margin: float  # > 0: within the bounds by INSIDE_BY = 1e-9
    far_margin: float

    def gradient(self, u: np.ndarray) -> tuple[np.ndarray, float]:
        """The cost's gradient at u, term by term (not through H and f), and the size of
        its largest term."""
        nb = len(u) - len(self.qdot_2)
        terms = [
            self.J.T @ (self.J @ u),
            -self.J.T @ self.xd,
            self.P_u * u,
            -self.w_posture * np.concatenate([np.zeros(nb), self.qdot_2]),
        ]
        return sum(terms), max(float(np.abs(t).max()) for t in terms)


def qp_expected(su: Setup) -> QpExpected:
    st, robot, dt, s = su.method.settings, su.robot, su.dt, su.s
    nb, nu, q = robot.n_base, robot.nu, s[3:]
    lim = robot.limits
    p, J = robot.ee_position_jacobian(s)
    xd = task_velocity(st, dt, p, su.p_ref, su.ff)
    range_lo, range_hi = (lim.q_lower - q) / dt, (lim.q_upper - q) / dt
    arm_lo = np.maximum(lim.u_lower[nb:], range_lo)
    arm_hi = np.minimum(lim.u_upper[nb:], range_hi)
    binds = bool((range_lo > lim.u_lower[nb:]).any() or (range_hi < lim.u_upper[nb:]).any())
    qdot_2 = secondary_rate(robot, st, q)
    repulsion = qdot_2 - st.k_posture * (robot.home - q)
    # the cost with the slack substituted, sigma = J u - xd:
    #   1/2 |J u - xd|^2 + 1/2 reg sum w_i u_i^2 + 1/2 w_posture |u_arm - qdot_2|^2
    # = 1/2 u^T (J^T J + diag(P_u)) u + (q_u - J^T xd)^T u + const
    P_u = st.reg * input_weights(robot, st)
    P_u[nb:] += st.w_posture
    q_u = np.concatenate([np.zeros(nb), -st.w_posture * qdot_2])
    H = J.T @ J + np.diag(P_u)
    f = q_u - J.T @ xd
    # its minimiser: the least-squares solution of the stacked residuals (LAPACK's SVD)
    E = np.eye(nu)[nb:]  # u -> u_arm
    A = np.vstack(
        [J, np.diag(np.sqrt(st.reg * input_weights(robot, st))), np.sqrt(st.w_posture) * E]
    )
    b = np.concatenate([xd, np.zeros(nu), np.sqrt(st.w_posture) * qdot_2])
    u_free = np.linalg.lstsq(A, b, rcond=None)[0]
    lo = np.concatenate([lim.u_lower[:nb], arm_lo])
    hi = np.concatenate([lim.u_upper[:nb], arm_hi])
    inside = float(np.min(np.concatenate([u_free - lo, hi - u_free]))) - 1e-9
    far = far_margin(p, su.centres, su.r_d + st.margin + st.influence)
    return QpExpected(
        p,
        J,
        xd,
        arm_lo,
        arm_hi,
        binds,
        q_u[nb:],
        repulsion,
        H,
        f,
        P_u,
        qdot_2,
        st.w_posture,
        u_free,
        inside,
        far,
    )


# --- the tests ------------------------------------------------------------------------
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_the_compiled_pinv_step_is_its_formula(case):
    """p, J, xd, the damped least-squares u with the null-space pull, `inside` (u within
    the rate and joint-range bounds) and `far`."""
    su = setup("pinv_nullspace", case)
    want = pinv_expected(su)
    damped = "no" if want.lam2 == 0.0 else "fully" if want.smin < 1e-9 else "partly"
    assert damped == case.damped, f"the case is damped {damped}, not {case.damped}"
    if damped != "fully":  # s_min well away from sigma_min, where the damping starts
        assert abs(want.smin / su.method.settings.sigma_min - 1.0) > 0.1
    assert (want.inside_margin > 0, want.far_margin > 0) == (case.inside[0], case.far[0])
    data = su.method.data
    data.eval(su.s, su.p_ref, su.ff)
    close(data.p, want.p, "p")
    close(data.J, want.J, "J")
    close(data.xd, want.xd, "xd")
    close(data.u, want.u, "u")
    flag(data.inside, want.inside_margin, "inside")
    flag(data.far, want.far_margin, "far")


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_the_compiled_qp_ik_step_is_its_formula(case):
    """p, J, xd (twice), the arm's rate bounds, the posture term, the condensed H and f,
    the unconstrained optimum u_free (the cost's stationary point), `inside` and `far`."""
    su = setup("qp_ik", case)
    want = qp_expected(su)
    assert (want.range_binds, bool(np.abs(want.repulsion).max() > 0)) == (
        case.range_binds,
        case.repulsion,
    )
    assert (want.inside_margin > 0, want.far_margin > 0) == (case.inside[1], case.far[1])
    data = su.method.data
    data.eval(su.s, su.p_ref, su.ff)
    out = data.out
    close(data.p, want.p, "p")
    close(data.J, want.J, "J")
    close(out["xd"], want.xd, "xd")
    close(out["xd_u"], want.xd, "xd_u")
    close(out["arm_lo"], want.arm_lo, "arm_lo")
    close(out["arm_hi"], want.arm_hi, "arm_hi")
    close(out["q_arm"], want.q_arm, "q_arm")
    close(data.H, want.H, "H")
    close(out["f"], want.f, "f")
    # u_free is the cost's minimiser: its gradient there, term by term, vanishes to RTOL
    # of the largest term (a backward error: CasADi's symbolic solve is less exact than
    # LAPACK's, its forward error reaching 1e-7 of u where H's condition number is 4e4)
    grad, size = want.gradient(data.u_free)
    assert np.abs(grad).max() <= RTOL * size, f"u_free: gradient {grad} (of {size:.3g})"
    flag(data.inside, want.inside_margin, "inside")
    flag(data.far, want.far_margin, "far")


def test_the_cases_reach_every_branch():
    """Each robot kind, every damping regime, each flag both ways for both methods, an
    obstacle at p, and the joint-limit cases on two robots."""
    robots = {load_scenario(c.scenario).robot for c in CASES}
    assert robots == {"paper_mm", "paper_mm_holonomic", "tiago"}
    assert {c.damped for c in CASES} == {"no", "partly", "fully"}
    for i in (0, 1):
        assert {c.inside[i] for c in CASES} == {True, False}
        assert {c.far[i] for c in CASES} == {True, False}
    assert 0.0 in {d for c in CASES for d in c.dist}  # an obstacle at p: skipped, far
    assert len({load_scenario(c.scenario).robot for c in CASES if c.range_binds}) == 2
    assert any(c.repulsion for c in CASES)
