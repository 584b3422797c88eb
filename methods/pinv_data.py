"""`pinv_nullspace`'s common step as one compiled CasADi function of (s, p_ref, ff).

The common step has no obstacle within its influence distance and a command inside the
input bounds: then the answer is the damped least-squares solution with the null-space
preference,

    u = w (z + Jw^T (Jw Jw^T + (lambda^2 + 1e-12) I)^-1 (xd - Jw z)),   Jw = J w,

with lambda^2 from the smallest eigenvalue of the 3 x 3 matrix Jw Jw^T (closed form, Smith
1961), and `inside` says whether u is within the bounds (`PinvNullspace._bounds`).  The
function also returns p and J, which the other steps (an obstacle near, a bound crossed:
the task priorities and the saturation in the null space, in Python) start from, and
`far`: no obstacle within its influence distance (`compiled_kinematics.all_far`), so a
step with `far` and `inside` needs no Python beyond the call.
"""

from __future__ import annotations

import math

import casadi as ca

from mmbench.methods.base import Array
from mmbench.methods.common.compiled_kinematics import (
    StepCall,
    all_far,
    input_jacobian,
    obstacle_symbols,
    step_symbols,
)
from mmbench.methods.common.null_space_terms import PostureLimitPull
from mmbench.robots.model import Robot

__all__ = ["StepData", "smallest_eigenvalue_3x3", "step_data_function"]


def smallest_eigenvalue_3x3(M: ca.SX) -> ca.SX:
    """Smallest eigenvalue of a symmetric 3 x 3 matrix (Smith 1961, trigonometric form)."""
    q = (M[0, 0] + M[1, 1] + M[2, 2]) / 3.0
    p1 = M[0, 1] ** 2 + M[0, 2] ** 2 + M[1, 2] ** 2
    p2 = (M[0, 0] - q) ** 2 + (M[1, 1] - q) ** 2 + (M[2, 2] - q) ** 2 + 2.0 * p1
    p = ca.sqrt(p2 / 6.0)
    safe = ca.fmax(p, 1e-300)
    B = (M - q * ca.SX.eye(3)) / safe
    r = ca.fmin(ca.fmax(ca.det(B) / 2.0, -1.0), 1.0)
    phi = ca.acos(r) / 3.0
    return ca.if_else(p > 0, q + 2.0 * p * ca.cos(phi + 2.0 * math.pi / 3.0), q)


def step_data_function(
    robot: Robot,
    kp: float,
    dt: float,
    w_isqrt: Array,
    damping: float,
    sigma_min: float,
    pull: PostureLimitPull,
    m: int,
) -> ca.Function:
    """(s, p_ref, ff, c, r) -> (p, J, xd, u, inside, far) for one robot and setting, with
    m obstacles."""
    s, p_ref, ff = step_symbols(robot)
    c, r = obstacle_symbols(m)
    p, J = input_jacobian(robot, s)
    xd = ff + (p_ref - p) * kp
    w = ca.DM(w_isqrt)
    Jw = J @ ca.diag(w)
    q = s[3:]
    nb = robot.nu - robot.n_arm
    z = ca.vertcat(ca.SX.zeros(nb), pull.expr(q)) / w
    M = Jw @ Jw.T
    smin2 = ca.fmax(smallest_eigenvalue_3x3(M), 0.0)
    lam2 = ca.if_else(smin2 >= sigma_min**2, 0.0, damping**2 * (1.0 - smin2 / sigma_min**2))
    y = ca.solve(M + (lam2 + 1e-12) * ca.SX.eye(3), xd - Jw @ z)
    u = (z + Jw.T @ y) * w
    lim = robot.limits
    zero = ca.SX.zeros(robot.n_arm)
    lo = ca.vertcat(
        ca.DM(lim.u_lower[:nb]),
        ca.fmax(ca.DM(lim.u_lower[nb:]), ca.fmin((ca.DM(lim.q_lower) - q) / dt, zero)),
    )
    hi = ca.vertcat(
        ca.DM(lim.u_upper[:nb]),
        ca.fmin(ca.DM(lim.u_upper[nb:]), ca.fmax((ca.DM(lim.q_upper) - q) / dt, zero)),
    )
    inside = ca.mmin(ca.vertcat(u - lo, hi - u)) >= 0
    return ca.Function(
        "pinv_data",
        [s, p_ref, ff, c, r],
        [p, J, xd, u, inside, all_far(p, c, r)],
        ["s", "p_ref", "ff", "c", "r"],
        ["p", "J", "xd", "u", "inside", "far"],
    )


class StepData(StepCall):
    """After `eval(s, p_ref, ff)`: `p`, `J` (3 x nu view), `xd`, `u`, `inside` and `far`
    (1-vectors) hold this step's values (overwritten next call).  `centres` ((m, 3),
    C-ordered) and `attend` (m: d_s + influence) are read at each call: the caller
    updates a moving obstacle's centre in place."""

    def __init__(
        self,
        robot: Robot,
        kp: float,
        dt: float,
        w_isqrt: Array,
        damping: float,
        sigma_min: float,
        pull: PostureLimitPull,
        codegen: bool,
        centres: Array,
        attend: Array,
    ) -> None:
        f = step_data_function(robot, kp, dt, w_isqrt, damping, sigma_min, pull, len(attend))
        super().__init__("pinv_nullspace", f, codegen, bind={"c": centres, "r": attend})
        r = self.out
        self.p, self.xd, self.u, self.inside = r["p"], r["xd"], r["u"], r["inside"]
        self.far = r["far"]
        self.J = r["J"].reshape(robot.nu, 3).T  # CasADi's dense matrices are column-major
