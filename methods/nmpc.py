"""`nmpc`, `nmpc_ipopt`: nonlinear MPC in CasADi, kinematics generated from the Pinocchio model.

The optimal control problem (multiple shooting, built once per run in `reset`):

    state  s = [x, y, phi, arm...]          (robots.model's layout)
    input  u = [v, omega, arm rates...]
    min    sum_k  w_track    |p(s_k) - r_k|^2                           k = 1..N-1
             +    w_terminal |p(s_N) - r_N|^2
             +    sum_k h_k/h (w_effort |u_k / u_max|^2 + w_posture |q_k - q_home|^2)
             +    w_rate sum_k |(u_k - u_{k-1}) / u_max|^2              (u_{-1}: last command)
             +    w_slack sum (slack + slack^2 / 2)
    s.t.   s_0 = measured state,  s_{k+1} = F(s_k, u_k, h_k)
           u_min <= u_k <= u_max,  q_min <= q_k <= q_max
           (|p(s_k) - c_o|^2 - R_d^2) / (2 R_d) + slack_{k,o} >= 0,  slack >= 0
                                              every node k = 1..N, obstacle o, R_d = R_o + R_E

r_k is the reference at the node's time t + tau_k, read ahead through `Reference`.  F is
the plant's own discretisation (exact unicycle arc for a constant input, in a sinc form
that stays smooth through omega = 0; arm joints integrate exactly), so a plan feasible
for the model is feasible for the plant.  p(s) comes from `methods.casadi_kinematics`,
i.e. from the robot's Pinocchio model, for any registered robot.  The obstacle row is
|p - c|^2 >= R_d^2 divided by 2 R_d: the same set, in metres near the surface, which keeps
the QPs well scaled.

Time grid: the first interval is the scenario's control period dt, the others the MPC
step h (coarser).  The first input is what the plant applies for exactly one period, so
node 1 is the next measured state: the obstacle constraint there holds on the plant, not
only on a coarse model of it, and the tracking error at node 1 is the one the metric
measures (hence full weight at every node, not a quadrature weight).  The other N-1
intervals look (N-1) h ahead.

The slack has a linear exact-penalty weight, larger than any multiplier the tracking
term produces: it stays zero whenever the hard constraint can be met and takes only the
violation that cannot be avoided (a state inside the safety margin, where node 1 is a
period away).  Its largest value is in the trace (info slack_max).

Reference points inside a detection sphere cannot be tracked; the OCP tracks their
projection on the sphere (`project_reference`, with a deterministic tie-break for a
reference through the centre, a saddle a Gauss-Newton method never leaves).

Variants:
- `solver = "sqp"` (`nmpc`): real-time SQP, CasADi `sqpmethod` with the `qrqp` QP solver
  and a Gauss-Newton Hessian J_r^T J_r (+ hess_reg I) of the least-squares residual (the
  exact Hessian adds the concave curvature of the obstacle rows and makes the QP
  indefinite), at most `max_iter` iterations per control step (default 1: the
  real-time iteration), warm-started from the previous plan shifted by one control
  period with its multipliers.  A step is kept when it meets `_accepted`: feasible where
  the plant goes next, and the solution of its QP (`_qp_solved` checks the QP's
  optimality conditions, since sqpmethod's status does not say); qrqp now and then
  returns a wrong step without a failure status, and the same step is then retried with
  proxqp (`backup_qp`) under the same test.
- `solver = "ipopt"` (`nmpc_ipopt`): the same problem solved by IPOPT (exact Hessian) to
  convergence (tol), warm-started the same way, the accurate reference.

Numerics per step are buffer calls only: the solvers are built in `reset`, inputs and
outputs are numpy arrays bound once to CasADi's function buffers (a DM conversion costs
tens of microseconds per argument).

A failed solve falls back to the previous plan shifted by one period (info fallback = 1);
`max_failures` consecutive failures end the run as `solver_failure`.  Per-step info:
iterations, success, status (index in STATUS_CODES, -1 other), fallback, backup_qp and
qp_rejects (sqp: retries; steps `_qp_solved` rejected, 0-2), slack_max.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from mmbench.methods.base import Array, Command, Method, Observation, Settings
from mmbench.methods.casadi_kinematics import UnsupportedJoint, ee_position
from mmbench.methods.errors import OutOfDomain
from mmbench.methods.failures import FailureCounter
from mmbench.methods.task import ReferenceLike, Task
from mmbench.robots.model import Robot

__all__ = ["Nmpc", "NmpcSettings", "Ocp", "Plan", "build_ocp", "STATUS_CODES"]

SOLVERS = ("sqp", "ipopt")

# info["status"]: index of the solver's return status in this tuple (-1: another one)
STATUS_CODES = (
    "Solve_Succeeded",
    "Solved_To_Acceptable_Level",
    "Maximum_Iterations_Exceeded",
    "Search_Direction_Becomes_Too_Small",
    "Infeasible_Problem_Detected",
    "Restoration_Failed",
    "Error_In_Step_Computation",
    "Invalid_Number_Detected",
    "QP_Failed",
)


@dataclass(frozen=True)
class NmpcSettings(Settings):
    """Settings of `nmpc` / `nmpc_ipopt`.

    Attributes:
        solver: "sqp" (real-time SQP, sqpmethod + qrqp, Gauss-Newton) or "ipopt".
        horizon: Number of intervals N.
        mpc_dt: MPC step h [s] of intervals 1..N-1 (interval 0 is the scenario's dt).
        w_track: Weight of the end-effector error [1/m^2] at each node.
        w_terminal: Weight of the end-effector error at the last node [1/m^2].
        w_effort: Weight of the input, normalised by its limit.
        w_rate: Weight of the input change between intervals, normalised by the limit.
        w_posture: Weight pulling the arm towards its home posture [1/rad^2].
        w_slack: Exact-penalty weight of the obstacle slack [1/m] (and w_slack/2 [1/m^2] on
            its square, which keeps the Gauss-Newton Hessian definite).
        hess_reg: Multiple of the identity added to the Gauss-Newton Hessian.
        max_iter: SQP iterations per step: the real-time budget (1: real-time iteration).
        ipopt_max_iter: IPOPT's iteration limit (reaching it is a failed solve).
        tol: Solver tolerance (sqpmethod's tol_pr/tol_du, IPOPT's tol).
        feas_tol: Largest violation [m, rad] of the bounds and of node 1's constraints
            in a plan that is still accepted when the SQP stops at its iteration budget.
        qp_tol: Such a plan must also solve the SQP step's QP: largest stationarity
            residual, relative to the warm start's (see `Nmpc._qp_solved`).
        max_failures: Consecutive failed solves that end the run as solver_failure.
        project_reference: Track reference points inside a detection sphere at their
            projection on its surface (see `project_reference`).
        tie_break: Core radius, as a fraction of R_d, where that projection is tilted
            towards the left of the motion (breaks the symmetric case).
        warm_start: Start each solve from the previous plan shifted by one period
            (False: from rest, for comparison).
        backup_qp: When the SQP step with qrqp is rejected, retry it with proxqp
            before falling back (sqp only).
    """

    solver: str = "sqp"
    horizon: int = 20
    mpc_dt: float = 0.05
    w_track: float = 1.0e4
    w_terminal: float = 3.0e4
    w_effort: float = 1.0e-2
    w_rate: float = 1.0e-3
    w_posture: float = 1.0e-1
    w_slack: float = 1.0e5
    hess_reg: float = 1.0e-6
    max_iter: int = 1
    ipopt_max_iter: int = 200
    tol: float = 1.0e-6
    feas_tol: float = 1.0e-4
    qp_tol: float = 1.0e-4
    max_failures: int = 5
    project_reference: bool = True
    tie_break: float = 0.3
    warm_start: bool = True
    backup_qp: bool = True

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"solver = {self.solver!r}: allowed: {', '.join(SOLVERS)}")
        if self.horizon < 1:
            raise ValueError(f"horizon = {self.horizon} must be >= 1")
        for name in ("max_iter", "ipopt_max_iter"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be >= 0")
        if self.solver == "sqp" and self.max_iter < 1:
            # zero iterations return the warm start: nothing solved, every step a fallback
            raise ValueError(f"max_iter = {self.max_iter} must be >= 1 for solver = 'sqp'")
        if self.max_failures < 1:
            raise ValueError(f"max_failures = {self.max_failures} must be >= 1")
        for name in ("mpc_dt", "tol", "feas_tol", "qp_tol", "w_track"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be > 0")
        for name in ("w_terminal", "w_effort", "w_rate", "w_posture", "w_slack", "hess_reg"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be >= 0")


@dataclass(frozen=True)
class Plan:
    """A solution of the OCP at one step.

    Attributes:
        t: Node times [s], shape (N+1,).
        states: Node states, shape (N+1, n_state); row 0 is the measured state.
        inputs: Interval inputs, shape (N, nu).
        ee: End-effector positions at the nodes [m], shape (N+1, 3).
        slack: Obstacle slacks [m], shape (N, n_obstacles), nodes 1..N.
    """

    t: Array
    states: Array
    inputs: Array
    ee: Array
    slack: Array


def _sinc(x: ca.SX) -> ca.SX:
    """sin(x)/x, smooth through 0: a Taylor branch near 0 (if_else masks the 0/0)."""
    small = ca.fabs(x) < 1e-3
    x2 = x * x
    return ca.if_else(small, 1.0 - x2 / 6.0 + x2 * x2 / 120.0, ca.sin(x) / x)


def transition(s: ca.SX, u: ca.SX, h: float | ca.SX) -> ca.SX:
    """State after input u held for h [s]: the plant's exact arc and joint integration."""
    dphi = u[1] * h
    half = 0.5 * dphi
    chord = u[0] * h * _sinc(half)
    mid = s[2] + half
    return ca.vertcat(
        s[0] + chord * ca.cos(mid), s[1] + chord * ca.sin(mid), s[2] + dphi, s[3:] + u[2:] * h
    )


@dataclass(frozen=True)
class Ocp:
    """The transcribed problem: CasADi NLP, bounds and the layout of its vectors.

    Attributes:
        nlp: {"x", "p", "f", "g"} for `nlpsol`.
        gn_hessian: Function (x, p, lam_f, lam_g) -> lam_f J_r^T J_r (Gauss-Newton).
        lbx, ubx, lbg, ubg: Bounds of the decision vector and the constraints.
        iu: Indices of u_k in x, shape (N, nu).  is_: of s_{k+1}, shape (N, n_state).
        isl: Indices of the slacks, shape (N, n_obstacles).
        ig_dyn: Rows of the dynamics in g, (N, n_state).  ig_obs: obstacle rows, (N, n_obs).
        tau: Node time offsets [s], shape (N+1,).  h: Interval lengths [s], shape (N,).
        np_: Length of the parameter vector [s0, p_ref(t + tau_1..N), u_prev, rate0].
        rollout: Function (s0, U (nu x N)) -> S (n_state x N), states of nodes 1..N.
        ee: Function (S (n_state x M)) -> P (3 x M), end-effector positions.
        qp_kkt: Function (x0, p, lam_x0, lam_g0, x, lam_x, lam_g) -> (dual, primal, step,
            t): the test that a returned point (x, lam_x, lam_g) came from a solution of
            the SQP step's QP at the warm start (see `Nmpc._qp_solved`).
    """

    nlp: dict[str, ca.SX]
    gn_hessian: ca.Function
    lbx: Array
    ubx: Array
    lbg: Array
    ubg: Array
    iu: np.ndarray
    is_: np.ndarray
    isl: np.ndarray
    ig_dyn: np.ndarray
    ig_obs: np.ndarray
    tau: Array
    h: Array
    np_: int
    rollout: ca.Function
    ee: ca.Function
    qp_kkt: ca.Function


def _wrong_sign(lam_x: ca.SX, lam_g: ca.SX, ig_obs: np.ndarray, lbx: Array, ubx: Array) -> ca.SX:
    """Largest multiplier of the wrong sign (0 if none).

    CasADi's convention: negative on an active lower bound, positive on an upper one.
    The obstacle rows have only a lower bound, so lam_g > 0 there is dual infeasible; so
    is lam_x < 0 on a variable without a lower bound, > 0 without an upper bound.
    """
    parts = [ca.SX.zeros(1)]
    if ig_obs.size:
        parts.append(ca.fmax(lam_g[ig_obs.ravel().tolist()], 0.0))
    no_lo = np.flatnonzero(np.isinf(lbx)).tolist()
    no_hi = np.flatnonzero(np.isinf(ubx)).tolist()
    if no_lo:
        parts.append(ca.fmax(-lam_x[no_lo], 0.0))
    if no_hi:
        parts.append(ca.fmax(lam_x[no_hi], 0.0))
    return ca.norm_inf(ca.vertcat(*parts))


def build_ocp(robot: Robot, task: Task, st: NmpcSettings) -> Ocp:
    """Transcribe the OCP for `robot` on `task` (obstacles, dt) with settings `st`."""
    N, nx, nu = st.horizon, robot.n_state, robot.nu
    obstacles = [(o.center, o.detection_radius) for o in task.obstacles_at(0.0)]
    no = len(obstacles)
    h = np.full(N, st.mpc_dt)
    h[0] = task.dt
    tau = np.concatenate([[0.0], np.cumsum(h)])
    lim = robot.limits
    u_scale = 1.0 / np.maximum(np.abs(lim.u_upper), 1e-9)

    s_sym = ca.SX.sym("s", nx)
    try:
        p_ee = ee_position(robot, s_sym)
    except UnsupportedJoint as exc:
        raise OutOfDomain(str(exc)) from None
    ee_fun = ca.Function("ee", [s_sym], [p_ee])
    u_sym = ca.SX.sym("u", nu)
    h_sym = ca.SX.sym("h")
    F = ca.Function("F", [s_sym, u_sym, h_sym], [transition(s_sym, u_sym, h_sym)])

    # parameters
    s0 = ca.SX.sym("s0", nx)
    P_ref = ca.SX.sym("p_ref", 3, N)
    u_prev = ca.SX.sym("u_prev", nu)
    rate0 = ca.SX.sym("rate0")  # 0 at the first step: no previous command to smooth against
    p = ca.vertcat(s0, ca.vec(P_ref), u_prev, rate0)

    U = [ca.SX.sym(f"u{k}", nu) for k in range(N)]
    S = [ca.SX.sym(f"s{k + 1}", nx) for k in range(N)]
    SL = [ca.SX.sym(f"sl{k + 1}", no) for k in range(N)]
    x_parts: list[ca.SX] = []
    for k in range(N):
        x_parts += [U[k], S[k]]
    x_parts += SL
    x = ca.vertcat(*x_parts)
    n_x = x.numel()
    idx = np.arange(n_x)
    blk = nu + nx
    iu = np.array([idx[k * blk : k * blk + nu] for k in range(N)])
    is_ = np.array([idx[k * blk + nu : (k + 1) * blk] for k in range(N)])
    isl = idx[N * blk :].reshape(N, no)

    w_sqrt = np.sqrt
    res: list[ca.SX] = []
    g: list[ca.SX] = []
    lbg: list[float] = []
    ubg: list[float] = []
    home = robot.home
    prev_s, prev_u = s0, u_prev
    for k in range(N):
        wk = h[k] / st.mpc_dt  # cost as a quadrature over the interval
        res.append(w_sqrt(st.w_effort * wk) * (U[k] * u_scale))
        on = rate0 if k == 0 else 1.0  # rate0 is 0 or 1
        res.append(on * w_sqrt(st.w_rate) * ((U[k] - prev_u) * u_scale))
        g.append(S[k] - F(prev_s, U[k], h[k]))
        lbg += [0.0] * nx
        ubg += [0.0] * nx
        pk = ee_fun(S[k])
        # every node at full weight, node 1 included: its error is what the plant realises
        w_p = st.w_terminal if k == N - 1 else st.w_track
        res.append(w_sqrt(w_p) * (pk - P_ref[:, k]))
        res.append(w_sqrt(st.w_posture * wk) * (S[k][3:] - home))
        for o, (c, r_d) in enumerate(obstacles):
            d = pk - c
            # (|d|^2 - R^2) / 2R: metres near the surface, so the slack's scale matches
            # the other terms (better-conditioned QPs)
            g.append((ca.dot(d, d) - r_d**2) / (2.0 * r_d) + SL[k][o])
            lbg.append(0.0)
            ubg.append(np.inf)
        prev_s, prev_u = S[k], U[k]
    if no:
        # the quadratic term keeps the Gauss-Newton Hessian definite in the slacks (same
        # weight: a well-scaled QP); the linear term is the exact penalty
        res.append(w_sqrt(st.w_slack) * ca.vertcat(*SL))
    r = ca.vertcat(*res)
    slack_all = ca.vertcat(*SL) if no else ca.SX(0, 1)
    f = 0.5 * ca.dot(r, r) + st.w_slack * ca.sum1(slack_all)
    gg = ca.vertcat(*g)
    n_g = gg.numel()
    rows = np.arange(n_g).reshape(N, nx + no)
    ig_dyn, ig_obs = rows[:, :nx], rows[:, nx:]

    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", n_g)
    Jr = ca.jacobian(r, x)
    # + eps I (Levenberg-Marquardt): the states enter the residual only through the
    # end-effector and the arm, so J_r^T J_r is singular in them; the QP solver copes
    # better with a definite Hessian, and the converged point is unchanged
    H = lam_f * (ca.mtimes(Jr.T, Jr) + st.hess_reg * ca.SX.eye(n_x))
    gn = ca.Function("gn_hess", [x, p, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"], ["hess"])

    lbx = np.full(n_x, -np.inf)
    ubx = np.full(n_x, np.inf)
    lbx[iu] = lim.u_lower
    ubx[iu] = lim.u_upper
    lbx[is_[:, 3:]] = lim.q_lower
    ubx[is_[:, 3:]] = lim.q_upper
    lbx[isl] = 0.0

    # rollout of an input sequence from s0, for warm starts
    Us = ca.SX.sym("U", nu, N)
    s_k = s0
    cols = []
    for k in range(N):
        s_k = F(s_k, Us[:, k], h[k])
        cols.append(s_k)
    rollout = ca.Function("rollout", [s0, Us], [ca.horzcat(*cols)])
    Sm = ca.SX.sym("S", nx, 1)
    ee_map = ca.Function("ee_map", [Sm], [ee_fun(Sm)])

    # the SQP step's QP, at the warm start x (see `Nmpc._qp_solved`): with step
    # v = x1 - x and the returned multipliers, its stationarity residual r1 (Gauss-Newton
    # H v by two directional derivatives, no matrix) and the warm start's own s0
    x1 = ca.SX.sym("x1", n_x)
    lx0_s, lx1_s = ca.SX.sym("lx0", n_x), ca.SX.sym("lx1", n_x)
    lg0_s, lg1_s = ca.SX.sym("lg0", n_g), ca.SX.sym("lg1", n_g)
    v = x1 - x
    # shared sweeps: one forward (r and g along v), one reverse with both multipliers
    fwd = ca.jtimes(ca.vertcat(r, gg), x, v)
    jr_v, jg_v = fwd[: r.numel()], fwd[r.numel() :]
    seeds = ca.horzcat(ca.vertcat(1.0, lg0_s), ca.vertcat(1.0, lg1_s))
    grad_l = ca.jtimes(ca.vertcat(f, gg), x, seeds, True)
    hv = ca.jtimes(r, x, jr_v, True) + st.hess_reg * v
    r1 = hv + grad_l[:, 1] + lx1_s
    s0 = grad_l[:, 0] + lx0_s
    # the line-search step t that fits r1 = (1 - t) s0 best (least squares, in [0, 1])
    ss = ca.dot(s0, s0)
    t_ls = ca.if_else(ss > 0.0, ca.fmin(ca.fmax(1.0 - ca.dot(r1, s0) / ss, 0.0), 1.0), 1.0)
    dual = ca.fmax(
        ca.norm_inf(r1 - (1.0 - t_ls) * s0), _wrong_sign(lx1_s, lg1_s, ig_obs, lbx, ubx)
    ) / ca.fmax(ca.norm_inf(s0), 1.0)
    # the QP's own solution (d, lam_QP), undoing the line search: its feasibility and
    # complementarity (a multiplier on an inactive row can fake stationarity)
    t_q = ca.fmax(t_ls, 1e-3)
    x_q, g_q = x + v / t_q, gg + jg_v / t_q
    lx_q, lg_q = lx0_s + (lx1_s - lx0_s) / t_q, lg0_s + (lg1_s - lg0_s) / t_q
    dyn_rows, obs_rows = ig_dyn.ravel().tolist(), ig_obs.ravel().tolist()
    parts = [ca.fabs(g_q[dyn_rows])]
    if obs_rows:
        parts += [-g_q[obs_rows], ca.fmin(ca.fmax(-lg_q[obs_rows], 0.0), ca.fabs(g_q[obs_rows]))]
    lo, hi = np.flatnonzero(np.isfinite(lbx)).tolist(), np.flatnonzero(np.isfinite(ubx)).tolist()
    parts += [ca.fmin(ca.fmax(-lx_q[lo], 0.0), ca.fabs(x_q[lo] - lbx[lo]))]
    parts += [ca.fmin(ca.fmax(lx_q[hi], 0.0), ca.fabs(ubx[hi] - x_q[hi]))]
    primal = ca.mmax(ca.vertcat(*parts))

    return Ocp(
        nlp={"x": x, "p": p, "f": f, "g": gg},
        gn_hessian=gn,
        lbx=lbx,
        ubx=ubx,
        lbg=np.asarray(lbg),
        ubg=np.asarray(ubg),
        iu=iu,
        is_=is_,
        isl=isl,
        ig_dyn=ig_dyn,
        ig_obs=ig_obs,
        tau=tau,
        h=h,
        np_=p.numel(),
        rollout=rollout,
        ee=ee_map,
        qp_kkt=ca.Function(
            "qp_kkt",
            [x, p, lx0_s, lg0_s, x1, lx1_s, lg1_s],
            [dual, primal, ca.norm_inf(v), t_ls],
            ["x0", "p", "lam_x0", "lam_g0", "x", "lam_x", "lam_g"],
            ["dual", "primal", "step", "t"],
            {"cse": True},  # the sweeps share much of the kinematics
        ),
    )


QP_OPTIONS: dict[str, dict[str, Any]] = {
    # a warm-started QP needs a few active-set changes; a QP that needs hundreds is
    # one qrqp is failing on, and the proxqp retry is cheaper than waiting for it
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False, "max_iter": 100},
    "proxqp": {},
}


def _qp_options(qpsol: str, st: NmpcSettings) -> dict[str, Any]:
    """QP_OPTIONS[qpsol], proxqp's tolerance set to the SQP's (its default, ~1e-5
    absolute, would leave the retried step that far from the QP's solution)."""
    opts = dict(QP_OPTIONS[qpsol])
    if qpsol == "proxqp":
        opts["proxqp"] = {**opts.get("proxqp", {}), "eps_abs": st.tol}
    return opts


def _solver(ocp: Ocp, st: NmpcSettings, qpsol: str = "qrqp") -> ca.Function:
    """The NLP solver of the variant: IPOPT, or sqpmethod with QP solver `qpsol`."""
    # calc_lam_p off: nobody reads the parameter sensitivities, and they cost a gradient
    common: dict[str, Any] = {"print_time": False, "error_on_fail": False, "calc_lam_p": False}
    if st.solver == "ipopt":
        opts = {
            **common,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "max_iter": st.ipopt_max_iter,
                "tol": st.tol,
                # MPC warm start: start at the shifted plan with its multipliers instead
                # of IPOPT's default push into the interior, and a small barrier
                "warm_start_init_point": "yes" if st.warm_start else "no",
                "mu_init": 1e-6 if st.warm_start else 0.1,
                "warm_start_bound_push": 1e-9,
                "warm_start_mult_bound_push": 1e-9,
                "warm_start_slack_bound_push": 1e-9,
            },
        }
        return ca.nlpsol("nmpc_ipopt", "ipopt", ocp.nlp, opts)
    opts = {
        **common,
        "qpsol": qpsol,
        "qpsol_options": {**_qp_options(qpsol, st), "error_on_fail": False},
        "hess_lag": ocp.gn_hessian,
        "max_iter": st.max_iter,
        "tol_pr": st.tol,
        "tol_du": st.tol,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
    }
    return ca.nlpsol(f"nmpc_sqp_{qpsol}", "sqpmethod", ocp.nlp, opts)


def project_reference(R: Array, obstacles: list[tuple[Array, float]], tie_break: float) -> Array:
    """Reference points the end-effector may reach: those inside a detection sphere
    (centre c, radius R_d [m]) moved to its surface, radially.

    Tracking an unreachable point pulls the plan straight into the constraint; towards
    its nearest reachable point the pull is along the surface.  Radial projection is
    undefined at the centre, and a reference through the centre is a symmetric saddle a
    Gauss-Newton SQP never leaves (the QP does not see the sphere's curvature), so the
    direction is tilted towards the left of the reference's motion (seen from above) by
    max(0, tie_break R_d - |r - c|): decisive at the centre, nothing outside the core
    |r - c| < tie_break R_d (a reference passing off-centre keeps its natural side).

    R: Reference points, shape (N, 3) [m].  Returns a new (N, 3) array.
    """
    out = R
    for c, r_d in obstacles:
        v = out - c
        d = np.linalg.norm(v, axis=1)
        inside = d < r_d
        if not inside.any():
            continue
        out = out.copy()
        travel = np.diff(R, axis=0, append=R[-1:] + (R[-1:] - R[-2:-1] if len(R) > 1 else 0.0))
        left = np.stack([-travel[:, 1], travel[:, 0], np.zeros(len(R))], axis=1)
        norm = np.linalg.norm(left, axis=1)
        left = np.where(
            norm[:, None] > 1e-12, left / np.maximum(norm, 1e-300)[:, None], [1.0, 0.0, 0.0]
        )
        w = v + np.maximum(tie_break * r_d - d, 0.0)[:, None] * left
        wn = np.maximum(np.linalg.norm(w, axis=1), 1e-12)
        proj = c + r_d * w / wn[:, None]
        out[inside] = proj[inside]
    return out


def _shift_maps(ocp: Ocp, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index maps that shift a plan by one control period dt on the (non-uniform) grid.

    New interval k covers [dt + tau_k, dt + tau_{k+1}] of the old plan's time axis; it
    takes the old input in effect at its midpoint (the last one past the horizon).
    Returns (interval map (N,), map of x for the multipliers, map of g for them).
    """
    tau = ocp.tau
    N = len(ocp.h)
    mid = dt + 0.5 * (tau[:-1] + tau[1:])
    j = np.clip(np.searchsorted(tau, mid, side="right") - 1, 0, N - 1)
    xmap = np.arange(len(ocp.lbx))
    gmap = np.arange(len(ocp.lbg))
    for k in range(N):
        xmap[ocp.iu[k]] = ocp.iu[j[k]]
        xmap[ocp.is_[k]] = ocp.is_[j[k]]
        xmap[ocp.isl[k]] = ocp.isl[j[k]]
        gmap[ocp.ig_dyn[k]] = ocp.ig_dyn[j[k]]
        gmap[ocp.ig_obs[k]] = ocp.ig_obs[j[k]]
    return j, xmap, gmap


class _BufferedCall:
    """A CasADi Function called through preallocated numpy buffers.

    Converting numpy arrays to DM and back costs tens of microseconds per argument; the
    buffer interface binds memory once, so a call is only the numeric evaluation.  Write
    inputs in place (`arg[name][:] = ...`), call, read `res[name]`.  `share_args`: read
    the inputs of another call of the same names; `bind`: read these arrays as inputs.
    """

    def __init__(
        self,
        f: ca.Function,
        outputs: tuple[str, ...] | None = None,
        share_args: _BufferedCall | None = None,
        bind: dict[str, Array] | None = None,
    ) -> None:
        self.f = f
        self.buf, self._eval = f.buffer()
        self.arg: dict[str, Array] = {}
        self.res: dict[str, Array] = {}
        for i, name in enumerate(f.name_in()):
            # sharing: two solvers of the same problem read the same input arrays
            shared = share_args.arg.get(name) if share_args is not None else None
            if bind is not None and name in bind:  # e.g. another call's outputs
                shared = bind[name]
            self.arg[name] = shared if shared is not None else np.zeros(f.nnz_in(i))
            self.buf.set_arg(i, memoryview(self.arg[name]))
        for i, name in enumerate(f.name_out()):
            if outputs is None or name in outputs:
                self.res[name] = np.zeros(f.nnz_out(i))
                self.buf.set_res(i, memoryview(self.res[name]))

    def __call__(self) -> None:
        self._eval()

    def stats(self) -> dict[str, Any]:
        return self.buf.stats()


class Nmpc(Method):
    """Nonlinear MPC: real-time SQP (`nmpc`) or IPOPT to convergence (`nmpc_ipopt`)."""

    Settings = NmpcSettings

    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        st = self.settings
        self.robot = robot
        self.dt = task.dt
        self.ref = task.reference
        self.ocp = ocp = build_ocp(robot, task, st)
        self.solver = _solver(ocp, st)
        self._primary = _BufferedCall(self.solver, ("x", "f", "g", "lam_x", "lam_g"))
        for name, value in (("lbx", ocp.lbx), ("ubx", ocp.ubx), ("lbg", ocp.lbg), ("ubg", ocp.ubg)):
            self._primary.arg[name][:] = value
        # qrqp is fast but now and then returns a wrong step without saying so (caught
        # by `_accepted`); the same SQP step with proxqp is the robust second try
        self._backup = (
            _BufferedCall(
                _solver(ocp, st, "proxqp"), ("x", "f", "g", "lam_x", "lam_g"), self._primary
            )
            if st.solver == "sqp" and st.backup_qp
            else None
        )
        # the QP test of `_qp_solved`, reading each solver's own inputs and outputs
        self._qp_kkt = {
            id(call): _BufferedCall(ocp.qp_kkt, share_args=self._primary, bind=call.res)
            for call in (self._primary, self._backup)
            if call is not None
        }
        self._qp_res = (np.nan, np.nan, np.nan, np.nan)
        self._nlp = self._primary
        self._rollout = _BufferedCall(ocp.rollout)
        self.nx, self.nu, self.N = robot.n_state, robot.nu, st.horizon
        self._obstacles = [(o.center, o.detection_radius) for o in task.obstacles_at(0.0)]
        self.n_obs = len(self._obstacles)
        self._jmap, self._xmap, self._gmap = _shift_maps(ocp, task.dt)
        self._p = self._nlp.arg["p"]
        self._i_ref = slice(self.nx, self.nx + 3 * self.N)
        self._i_uprev = slice(self.nx + 3 * self.N, self.nx + 3 * self.N + self.nu)
        self._t_nodes = ocp.tau[1:].copy()
        self._u_lo, self._u_hi = robot.limits.u_lower, robot.limits.u_upper
        self._u_last = np.zeros(self.nu)
        self._failures = FailureCounter(st.max_failures)
        self._t = 0.0
        self._s0 = state.copy()
        # the plan (x with multipliers) behind the last command
        self._x = self._rest_guess(state)
        self._lam_x = np.zeros(len(ocp.lbx))
        self._lam_g = np.zeros(len(ocp.lbg))
        if st.warm_start:
            self._prime(state, task.reference)

    # --- warm starts -----------------------------------------------------------------
    def _assemble(self, s0: Array, U: Array, slack: Array | None = None) -> Array:
        """Decision vector of inputs U (N, nu) with the states rolled out from s0."""
        ocp, ro = self.ocp, self._rollout
        ro.arg["i0"][:] = s0
        ro.arg["i1"][:] = U.ravel()  # row-major (N, nu) = column-major (nu, N)
        ro()
        x = np.zeros(len(ocp.lbx))
        x[ocp.iu] = U
        x[ocp.is_] = ro.res["o0"].reshape(self.N, self.nx)
        if slack is not None:
            x[ocp.isl] = slack
        return x

    def _rest_guess(self, s0: Array) -> Array:
        return self._assemble(s0, np.zeros((self.N, self.nu)))

    def _shifted(self, s0: Array) -> tuple[Array, Array, Array]:
        """The previous plan shifted by one period, re-rolled from the measured state."""
        ocp = self.ocp
        U = self._x[ocp.iu][self._jmap]
        x = self._assemble(s0, U, self._x[ocp.isl][self._jmap])
        return x, self._lam_x[self._xmap], self._lam_g[self._gmap]

    def _prime(self, s0: Array, ref: ReferenceLike) -> None:
        """Converge the plan at t = 0 (setup time, not step time) so step 0 is warm."""
        self._set_params(s0, ref, 0.0, first=True)
        for _ in range(1 if self.settings.solver == "ipopt" else 20):
            stats = self._solve(self._x, self._lam_x, self._lam_g)
            res = self._nlp.res
            if not np.all(np.isfinite(res["x"])):
                return
            self._x = res["x"].copy()
            self._lam_x = res["lam_x"].copy()
            self._lam_g = res["lam_g"].copy()
            if stats["success"]:
                return

    # --- one step --------------------------------------------------------------------
    def _set_params(self, s0: Array, ref: ReferenceLike, t: float, first: bool) -> None:
        p = self._p
        p[: self.nx] = s0
        R = ref.position(t + self._t_nodes)
        if self._obstacles and self.settings.project_reference:
            R = project_reference(R, self._obstacles, self.settings.tie_break)
        # vec of the 3 x N matrix of reference points = row-major ravel of (N, 3)
        p[self._i_ref] = R.ravel()
        p[self._i_uprev] = self._u_last
        p[-1] = 0.0 if first else 1.0

    def _solve(self, x0: Array, lam_x0: Array, lam_g0: Array) -> dict[str, Any]:
        arg = self._nlp.arg
        arg["x0"][:] = x0
        arg["lam_x0"][:] = lam_x0
        arg["lam_g0"][:] = lam_g0
        self._nlp()
        return self._nlp.stats()

    def _g_node0(self) -> Array:
        """Obstacle constraints (|p - c|^2 - R_d^2) / 2 R_d [m] at the measured state."""
        p = self.robot.ee_position(self._p[: self.nx])
        return np.array([(np.dot(p - c, p - c) - r**2) / (2.0 * r) for c, r in self._obstacles])

    def _accepted(self, stats: dict[str, Any]) -> bool:
        """Keep the returned plan: converged, or a feasible real-time step that solved its QP."""
        res = self._nlp.res
        x = res["x"]
        if not np.all(np.isfinite(x)):
            return False
        if stats["success"]:
            return True
        if self.settings.solver != "sqp" or stats["return_status"] != "Maximum_Iterations_Exceeded":
            return False
        # the real-time budget ran out.  Far nodes may keep dynamics defects (later
        # iterations remove them); what must hold is what the plant will see next:
        # bounds, node 1's dynamics, and node 1 no deeper inside a safety margin than the
        # measured state is (outside: not inside; inside, the escape can be fast enough
        # for the linearisation to leave node 1 short of the surface).  A QP solver that
        # silently returns a wrong step fails this test or `_qp_solved` after it.
        ocp = self.ocp
        g = res["g"]
        g1 = g[ocp.ig_obs[0]] - x[ocp.isl[0]]  # without the slack
        deeper = np.maximum(-g1, 0.0) - np.maximum(-self._g_node0(), 0.0)
        viol = max(
            float(np.max(ocp.lbx - x, initial=0.0)),
            float(np.max(x - ocp.ubx, initial=0.0)),
            float(np.max(np.abs(g[ocp.ig_dyn[0]]), initial=0.0)),
            float(np.max(deeper, initial=0.0)),
        )
        if viol > self.settings.feas_tol:
            return False
        if not self._qp_solved():
            self._qp_rejects += 1
            return False
        return True

    def _qp_solved(self) -> bool:
        """The returned point is the SQP step's QP solution, up to the line search.

        sqpmethod reports the same status after a real-time step whatever its QP did
        (a QP that stopped early or returned a wrong step, error_on_fail off), and the
        shifted warm start is feasible, so feasibility alone accepts a step that did
        nothing or went the wrong way.  This checks the QP's own optimality conditions
        at the warm start (x0, lam0), where sqpmethod built it.  The returned point is
        x1 = x0 + t d, lam1 = lam0 + t (lam_QP - lam0) for the QP's solution (d,
        lam_QP) and a line-search step t in (0, 1], so the QP's stationarity residual
        at (x1 - x0, lam1) is exactly (1 - t) s0, s0 the warm start's own, and the
        linearised dynamics defects are (1 - t) those of x0.  t is fitted by least
        squares; a point that fits neither is not a QP solution.  Multipliers must also
        have the right signs, and the step must have moved.  One Function call (~40 us).
        """
        q = self._qp_kkt[id(self._nlp)]
        q()
        dual, primal, step = q.res["dual"][0], q.res["primal"][0], q.res["step"][0]
        self._qp_res = (float(dual), float(primal), float(step), float(q.res["t"][0]))
        st = self.settings
        return step > 0.0 and dual <= st.qp_tol and primal <= st.feas_tol

    def step(self, obs: Observation) -> Command:
        st = self.settings
        s = obs.state
        first = obs.k == 0
        if not st.warm_start:
            x0 = self._rest_guess(s)
            lam_x0, lam_g0 = np.zeros_like(self._lam_x), np.zeros_like(self._lam_g)
        elif first:
            x0, lam_x0, lam_g0 = self._x, self._lam_x, self._lam_g
        else:
            x0, lam_x0, lam_g0 = self._shifted(s)
        self._set_params(s, self.ref, obs.t, first)
        self._nlp = self._primary
        self._qp_rejects = 0
        stats = self._solve(x0, lam_x0, lam_g0)
        ok = self._accepted(stats)
        retried = False
        if not ok and self._backup is not None:
            self._nlp, retried = self._backup, True
            stats = self._solve(x0, lam_x0, lam_g0)
            ok = self._accepted(stats)
        if ok:
            res = self._nlp.res
            self._x = res["x"].copy()
            self._lam_x = res["lam_x"].copy()
            self._lam_g = res["lam_g"].copy()
            self._failures.succeeded()
        else:
            self._x, self._lam_x, self._lam_g = x0, lam_x0, lam_g0
            self._failures.failed(f"last status {stats['return_status']}")
        self._s0, self._t = s.copy(), obs.t
        u = np.clip(self._x[self.ocp.iu[0]], self._u_lo, self._u_hi)
        self._u_last = u
        status = stats["return_status"]
        info = {
            "iterations": float(stats["iter_count"]),
            "success": float(stats["success"]),
            "status": float(STATUS_CODES.index(status) if status in STATUS_CODES else -1),
            "fallback": 0.0 if ok else 1.0,
        }
        if self._backup is not None:
            info["backup_qp"] = float(retried)
        if st.solver == "sqp":
            info["qp_rejects"] = float(self._qp_rejects)
        if self.n_obs:
            info["slack_max"] = float(np.max(self._x[self.ocp.isl]))
        return Command(u, info)

    @property
    def last_plan(self) -> Plan:
        """The plan behind the last command (after a fallback: the shifted previous plan)."""
        ocp = self.ocp
        S = np.vstack([self._s0, self._x[ocp.is_]])
        return Plan(
            t=self._t + ocp.tau,
            states=S,
            inputs=self._x[ocp.iu].copy(),
            ee=np.asarray(ocp.ee.map(len(S))(S.T)).T,
            slack=self._x[ocp.isl].copy(),
        )
