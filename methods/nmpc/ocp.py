"""`build_ocp`: the optimal control problem, transcribed by multiple shooting.

The decision vector is [u_0, s_1, u_1, s_2, ..., u_{N-1}, s_N, slacks], the parameter
vector [s0, p_ref(t + tau_1..N), u_prev, rate0, (c_o, v_o, R_d,o) per obstacle]: each
obstacle's centre and velocity as observed now, so that node k sees it at c_o + v_o
tau_k (constant velocity from the observation: never its future path).  Obstacles
are parameters, not constants, so every instance of a family with as many obstacles
shares one problem (and one compiled library, `common.codegen`).  Built once per run in `Nmpc.reset`:
the time grid, the model's CasADi functions, the least-squares residual of the cost,
the constraints and bounds, the Gauss-Newton Hessian, the functions behind warm starts
(`rollout`; `shift.shift_maps`) and the QP-solution check (`qp_check`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from mmbench.methods.base import Array
from mmbench.methods.common.casadi_kinematics import UnsupportedJoint, ee_position
from mmbench.methods.errors import OutOfDomain
from mmbench.methods.nmpc.dynamics import transition_for
from mmbench.methods.nmpc.qp_check import build_qp_kkt
from mmbench.methods.nmpc.settings import NmpcSettings, OcpSettings
from mmbench.methods.task import Task
from mmbench.robots.model import Robot

__all__ = [
    "Ocp",
    "Params",
    "build_ocp",
    "limit_penetration",
    "model_functions",
    "obstacle_at",
    "obstacle_row",
    "param_indices",
    "parameters",
    "residuals",
    "shared_parts",
    "time_grid",
]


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
        rollout: Function (s0, U (nu x N)) -> S (n_state x N), states of nodes 1..N.
        ee: Function (S (n_state x M)) -> P (3 x M), end-effector positions.
        g_fun: Function (x, p) -> g, the constraints.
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
    rollout: ca.Function
    ee: ca.Function
    g_fun: ca.Function
    qp_kkt: ca.Function


@dataclass(frozen=True)
class _Model:
    """The model in CasADi: ee (s -> p(s) [m]) and F ((s, u, h [s]) -> next state)."""

    ee: ca.Function
    F: ca.Function


OBSTACLE_PARAMS = 7  # per obstacle: centre (3), velocity (3), R_d


@dataclass(frozen=True)
class Params:
    """Parameter symbols; p = [s0, vec(P_ref), u_prev, rate0, vec(obs)], obs (7, n_obs):
    each obstacle's centre and velocity now, and its detection radius R_d."""

    s0: ca.SX
    P_ref: ca.SX
    u_prev: ca.SX
    rate0: ca.SX
    obs: ca.SX
    p: ca.SX


@dataclass(frozen=True)
class _Decision:
    """Decision symbols per interval (U), node (S: nodes 1..N), slack (SL), stacked into
    x, and their indices in x."""

    U: list[ca.SX]
    S: list[ca.SX]
    SL: list[ca.SX]
    x: ca.SX
    iu: np.ndarray
    is_: np.ndarray
    isl: np.ndarray


@dataclass(frozen=True)
class _Constraints:
    """g with its bounds; rows of the dynamics (N, n_state) and obstacles (N, n_obs)."""

    g: ca.SX
    lbg: Array
    ubg: Array
    ig_dyn: np.ndarray
    ig_obs: np.ndarray


def time_grid(dt: float, st: OcpSettings) -> tuple[Array, Array]:
    """Interval lengths h [s] (the first is the control period dt, the others mpc_dt)
    and node offsets tau [s]."""
    h = np.full(st.horizon, st.mpc_dt)
    h[0] = dt
    tau = np.concatenate([[0.0], np.cumsum(h)])
    return h, tau


def model_functions(robot: Robot) -> _Model:
    """p(s) from the robot's Pinocchio model, and the plant's transition."""
    s_sym = ca.SX.sym("s", robot.n_state)
    try:
        p_ee = ee_position(robot, s_sym)
    except UnsupportedJoint as exc:
        raise OutOfDomain(str(exc), quantity=f"joint {exc.joint!r} ({exc.kind})") from None
    ee_fun = ca.Function("ee", [s_sym], [p_ee])
    u_sym = ca.SX.sym("u", robot.nu)
    h_sym = ca.SX.sym("h")
    F = ca.Function("F", [s_sym, u_sym, h_sym], [transition_for(robot.base)(s_sym, u_sym, h_sym)])
    return _Model(ee=ee_fun, F=F)


def parameters(nx: int, nu: int, N: int, no: int) -> Params:
    s0 = ca.SX.sym("s0", nx)
    P_ref = ca.SX.sym("p_ref", 3, N)
    u_prev = ca.SX.sym("u_prev", nu)
    rate0 = ca.SX.sym("rate0")  # 0 at the first step: no previous command to smooth against
    obs = ca.SX.sym("obs", OBSTACLE_PARAMS, no)
    p = ca.vertcat(s0, ca.vec(P_ref), u_prev, rate0, ca.vec(obs))
    return Params(s0=s0, P_ref=P_ref, u_prev=u_prev, rate0=rate0, obs=obs, p=p)


def param_indices(nx: int, nu: int, N: int, no: int) -> tuple[int, np.ndarray]:
    """Index of rate0 in the parameter vector, and of (c_x, c_y, c_z, v_x, v_y, v_z, R_d)
    of each obstacle, shape (no, 7)."""
    i_rate0 = nx + 3 * N + nu
    k = OBSTACLE_PARAMS
    return i_rate0, (i_rate0 + 1 + np.arange(k * no)).reshape(no, k)


def obstacle_at(par: Params, o: int, t: float) -> tuple[ca.SX, ca.SX]:
    """Obstacle o's centre predicted t [s] ahead at its observed velocity, and its R_d."""
    return par.obs[:3, o] + t * par.obs[3:6, o], par.obs[6, o]


def _decision(N: int, nx: int, nu: int, no: int) -> _Decision:
    U = [ca.SX.sym(f"u{k}", nu) for k in range(N)]
    S = [ca.SX.sym(f"s{k + 1}", nx) for k in range(N)]
    SL = [ca.SX.sym(f"sl{k + 1}", no) for k in range(N)]
    x_parts: list[ca.SX] = []
    for k in range(N):
        x_parts += [U[k], S[k]]
    x_parts += SL
    x = ca.vertcat(*x_parts)
    idx = np.arange(x.numel())
    blk = nu + nx
    iu = np.array([idx[k * blk : k * blk + nu] for k in range(N)])
    is_ = np.array([idx[k * blk + nu : (k + 1) * blk] for k in range(N)])
    isl = idx[N * blk :].reshape(N, no)
    return _Decision(U=U, S=S, SL=SL, x=x, iu=iu, is_=is_, isl=isl)


def residuals(
    robot: Robot,
    st: OcpSettings,
    h: Array,
    par: Params,
    U: list[ca.SX],
    S: list[ca.SX],
    ee: list[ca.SX],
    slacks: ca.SX | None,
) -> ca.SX:
    """The least-squares residual r of the cost (f = r^T r / 2 + the slack's linear
    term): inputs U of intervals 0..N-1, states S and end-effector positions ee of nodes
    1..N, the slacks (None: no obstacle)."""
    N = st.horizon
    u_scale = 1.0 / np.maximum(np.abs(robot.limits.u_upper), 1e-9)
    res: list[ca.SX] = []
    prev_u = par.u_prev
    for k in range(N):
        wk = h[k] / st.mpc_dt  # cost as a quadrature over the interval
        res.append(np.sqrt(st.w_effort * wk) * (U[k] * u_scale))
        on = par.rate0 if k == 0 else 1.0  # rate0 is 0 or 1
        res.append(on * np.sqrt(st.w_rate) * ((U[k] - prev_u) * u_scale))
        # every node at full weight, node 1 included: its error is what the plant realises
        w_p = st.w_terminal if k == N - 1 else st.w_track
        res.append(np.sqrt(w_p) * (ee[k] - par.P_ref[:, k]))
        q = S[k][3:]
        res.append(np.sqrt(st.w_posture * wk) * (q - robot.home))
        if st.w_limits > 0.0:
            res.append(np.sqrt(st.w_limits * wk) * limit_penetration(robot, st, q))
        prev_u = U[k]
    if slacks is not None:  # obstacles
        # the quadratic term keeps the Gauss-Newton Hessian definite in the slacks (same
        # weight: a well-scaled QP); the linear term is the exact penalty
        res.append(np.sqrt(st.w_slack) * slacks)
    return ca.vertcat(*res)


def obstacle_row(ee: ca.SX, c: ca.SX, r_d: ca.SX) -> ca.SX:
    """(|ee - c|^2 - R_d^2) / (2 R_d) [m], >= 0 outside the detection sphere: metres near
    the surface, so the slack's scale matches the other terms (better-conditioned QPs)."""
    d = ee - c
    return (ca.dot(d, d) - r_d**2) / (2.0 * r_d)


def limit_penetration(robot: Robot, st: OcpSettings, q: ca.SX) -> ca.SX:
    """How far each arm joint is inside the band of `limit_margin` of its range next to
    either limit, in units of that band (0 outside it): the joint-limit repulsion of the
    IK methods' secondary objective (`null_space_terms.PostureLimitPull`) as a cost."""
    lo, hi = robot.limits.q_lower, robot.limits.q_upper
    j = np.flatnonzero(np.isfinite(hi - lo))  # a joint without limits has no band
    lo, hi, qj = lo[j], hi[j], q[j.tolist()]
    edge = st.limit_margin * (hi - lo)
    pen = (qj - ca.fmin(ca.fmax(qj, lo + edge), hi - edge)) / edge
    # residual pen^2, cost pen^4: smooth through the band's edge (a cost pen^2 has a
    # kink in its second derivative there, which IPOPT's exact Hessian trips on)
    return pen * pen


def _constraints(
    model: _Model,
    h: Array,
    par: Params,
    dec: _Decision,
    ee: list[ca.SX],
) -> _Constraints:
    """Per interval: the dynamics defects (= 0), then each obstacle's row (>= 0)."""
    nx = par.s0.numel()
    g: list[ca.SX] = []
    lbg: list[float] = []
    ubg: list[float] = []
    prev_s = par.s0
    tau = np.cumsum(h)  # node k + 1's time ahead [s]: where its state dec.S[k] is
    for k in range(len(h)):
        g.append(dec.S[k] - model.F(prev_s, dec.U[k], h[k]))
        lbg += [0.0] * nx
        ubg += [0.0] * nx
        for o in range(par.obs.shape[1]):
            g.append(obstacle_row(ee[k], *obstacle_at(par, o, float(tau[k]))) + dec.SL[k][o])
            lbg.append(0.0)
            ubg.append(np.inf)
        prev_s = dec.S[k]
    gg = ca.vertcat(*g)
    rows = np.arange(gg.numel()).reshape(len(h), nx + par.obs.shape[1])
    return _Constraints(
        g=gg, lbg=np.asarray(lbg), ubg=np.asarray(ubg), ig_dyn=rows[:, :nx], ig_obs=rows[:, nx:]
    )


def _gn_hessian(r: ca.SX, x: ca.SX, p: ca.SX, n_g: int, hess_reg: float) -> ca.Function:
    """sqpmethod's hess_lag: lam_f (J_r^T J_r + hess_reg I)."""
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", n_g)
    Jr = ca.jacobian(r, x)
    # + eps I (Levenberg-Marquardt): the states enter the residual only through the
    # end-effector and the arm, so J_r^T J_r is singular in them; the QP solver copes
    # better with a definite Hessian, and the converged point is unchanged
    H = lam_f * (ca.mtimes(Jr.T, Jr) + hess_reg * ca.SX.eye(x.numel()))
    return ca.Function("gn_hess", [x, p, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"], ["hess"])


def _bounds(robot: Robot, dec: _Decision) -> tuple[Array, Array]:
    """lbx, ubx: input and joint limits, slacks >= 0, base and others free."""
    lim = robot.limits
    n_x = dec.x.numel()
    lbx = np.full(n_x, -np.inf)
    ubx = np.full(n_x, np.inf)
    lbx[dec.iu] = lim.u_lower
    ubx[dec.iu] = lim.u_upper
    lbx[dec.is_[:, 3:]] = lim.q_lower
    ubx[dec.is_[:, 3:]] = lim.q_upper
    lbx[dec.isl] = 0.0
    return lbx, ubx


def _rollout(model: _Model, s0: ca.SX, h: Array, nu: int) -> ca.Function:
    """Rollout of an input sequence from s0, for warm starts."""
    N = len(h)
    Us = ca.SX.sym("U", nu, N)
    s_k = s0
    cols = []
    for k in range(N):
        s_k = model.F(s_k, Us[:, k], h[k])
        cols.append(s_k)
    return ca.Function("rollout", [s0, Us], [ca.horzcat(*cols)])


def shared_parts(
    robot: Robot, task: Task, st: OcpSettings
) -> tuple[int, int, int, int, Array, Array, _Model, Params]:
    """What every transcription starts from: N, n_state, nu, the obstacle count, the time
    grid (h, tau), the model's functions and the parameter symbols."""
    N, nx, nu = st.horizon, robot.n_state, robot.nu
    no = len(task.obstacles_at(0.0))
    h, tau = time_grid(task.dt, st)
    return N, nx, nu, no, h, tau, model_functions(robot), parameters(nx, nu, N, no)


def build_ocp(robot: Robot, task: Task, st: NmpcSettings) -> Ocp:
    """Transcribe the OCP for `robot` on `task` (obstacles, dt) with settings `st`."""
    N, nx, nu, no, h, tau, model, par = shared_parts(robot, task, st)
    dec = _decision(N, nx, nu, no)
    ee = [model.ee(s) for s in dec.S]
    slack_all = ca.vertcat(*dec.SL) if no else ca.SX(0, 1)
    r = residuals(robot, st, h, par, dec.U, dec.S, ee, slack_all if no else None)
    f = 0.5 * ca.dot(r, r) + st.w_slack * ca.sum1(slack_all)
    con = _constraints(model, h, par, dec, ee)
    gn = _gn_hessian(r, dec.x, par.p, con.g.numel(), st.hess_reg)
    lbx, ubx = _bounds(robot, dec)
    rollout = _rollout(model, par.s0, h, nu)
    Sm = ca.SX.sym("S", nx, 1)
    ee_map = ca.Function("ee_map", [Sm], [model.ee(Sm)])
    nlp = {"x": dec.x, "p": par.p, "f": f, "g": con.g}
    rows = (con.ig_dyn, con.ig_obs)
    return Ocp(
        nlp=nlp,
        gn_hessian=gn,
        lbx=lbx,
        ubx=ubx,
        lbg=con.lbg,
        ubg=con.ubg,
        iu=dec.iu,
        is_=dec.is_,
        isl=dec.isl,
        ig_dyn=con.ig_dyn,
        ig_obs=con.ig_obs,
        tau=tau,
        h=h,
        rollout=rollout,
        ee=ee_map,
        g_fun=ca.Function("nmpc_g", [dec.x, par.p], [con.g], ["x", "p"], ["g"]),
        qp_kkt=build_qp_kkt(nlp, r, rows, lbx, ubx, st.hess_reg),
    )
