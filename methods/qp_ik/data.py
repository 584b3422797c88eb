"""`qp_ik`'s step data as one compiled CasADi function of (s, p_ref, ff).

Everything `QpIk.build` needs that does not depend on the obstacles' state machine:

    p, J        end-effector position [m] and its Jacobian w.r.t. u
    xd, xd_u    task velocity kp (p_ref - p) + ff [m/s] (twice: the tracking rows'
                lower and upper bounds)
    arm_lo/hi   arm-rate bounds: the rate limits and the joint ranges over dt
    q_arm       the arm part of the linear cost, -w_posture qdot_2
    H, f        the problem condensed to u (for DAQP): J^T J + diag(P_u), q_u - J^T xd
    u_free      the condensed problem's unconstrained optimum, H u = -f
    inside      whether u_free is within the input bounds (the base's rate limits,
                arm_lo and arm_hi) by INSIDE_BY: then, with no obstacle row against
                it, it is the QP's solution (`QpIk.solve`)
    far         no obstacle within its influence distance (`compiled_kinematics.all_far`,
                inputs c and r: the centres and d_i): `QpIk.build`'s obstacle loop is
                then skipped

One call replaces ~25 numpy operations and the Pinocchio call (see
`compiled_kinematics`).  The obstacle rows stay in Python: they are few, mostly
inactive, and carry the damper's observer state.
"""

from __future__ import annotations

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

__all__ = ["OUTPUTS", "StepData", "step_data_function"]

# how far inside its bounds u_free must be [input units]: a joint a rounding error from
# its limit (q + u dt past it by an ulp) is the solver's case, clipped to the bound there
INSIDE_BY = 1e-9

OUTPUTS = ("p", "J", "xd", "xd_u", "arm_lo", "arm_hi", "q_arm", "H", "f", "u_free", "inside", "far")


def step_data_function(
    robot: Robot, kp: float, dt: float, P_u: Array, pull: PostureLimitPull, m: int
) -> ca.Function:
    """The CasADi function (s, p_ref, ff, c, r) -> OUTPUTS for one robot and setting,
    with m obstacles."""
    s, p_ref, ff = step_symbols(robot)
    c, r = obstacle_symbols(m)
    p, J = input_jacobian(robot, s)
    xd = (p_ref - p) * kp + ff
    q = s[3:]
    lim = robot.limits
    q_dt = q / dt
    arm_lo = ca.fmax(ca.DM(lim.u_lower[-robot.n_arm :]), ca.DM(lim.q_lower / dt) - q_dt)
    arm_hi = ca.fmin(ca.DM(lim.u_upper[-robot.n_arm :]), ca.DM(lim.q_upper / dt) - q_dt)
    q_arm = pull.expr(q)
    nb = robot.nu - robot.n_arm
    q_u = ca.vertcat(ca.SX.zeros(nb), q_arm)
    H = J.T @ J + ca.diag(ca.DM(P_u))
    f = q_u - J.T @ xd
    u_free = ca.solve(H, -f)
    lo = ca.vertcat(ca.DM(lim.u_lower[:nb]), arm_lo)
    hi = ca.vertcat(ca.DM(lim.u_upper[:nb]), arm_hi)
    inside = ca.mmin(ca.vertcat(u_free - lo, hi - u_free)) >= INSIDE_BY
    outputs = [p, J, xd, xd, arm_lo, arm_hi, q_arm, H, f, u_free, inside, all_far(p, c, r)]
    return ca.Function(
        "qp_ik_data", [s, p_ref, ff, c, r], outputs, ["s", "p_ref", "ff", "c", "r"], list(OUTPUTS)
    )


class StepData(StepCall):
    """After `eval(s, p_ref, ff)`: `p`, `J` (3 x nu view), `xd`, `arm_lo`, `arm_hi`,
    `q_arm`, `H` (nu x nu view), `f`, `u_free`, `inside` and `far` (1-vectors) hold this
    step's values (overwritten next call); `into` names the QP's own arrays that outputs
    go straight into.  `centres` ((m, 3), C-ordered) and `attend` (m: d_i) are read at
    each call: the caller updates a moving obstacle's centre in place."""

    def __init__(
        self,
        robot: Robot,
        kp: float,
        dt: float,
        P_u: Array,
        pull: PostureLimitPull,
        codegen: bool,
        into: dict[str, Array],
        centres: Array,
        attend: Array,
    ) -> None:
        f = step_data_function(robot, kp, dt, P_u, pull, len(attend))
        super().__init__("qp_ik", f, codegen, into, bind={"c": centres, "r": attend})
        r, nu = self.out, robot.nu
        self.p, self.xd = r["p"], r["xd"]
        self.J = r["J"].reshape(nu, 3).T  # CasADi's dense matrices are column-major
        self.H = r["H"].reshape(nu, nu)  # symmetric: its own transpose, C-contiguous
        self.arm_lo, self.arm_hi, self.q_arm, self.f = r["arm_lo"], r["arm_hi"], r["q_arm"], r["f"]
        self.u_free, self.inside, self.far = r["u_free"], r["inside"], r["far"]
