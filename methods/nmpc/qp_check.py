"""The QP-solution check of the real-time SQP: did sqpmethod's step solve its QP?

sqpmethod reports the same status after a real-time step whatever its QP did (a QP that
stopped early or returned a wrong step, error_on_fail off), and the shifted warm start
is feasible, so feasibility alone accepts a step that did nothing or went the wrong way.
`build_qp_kkt` builds the test of the QP's own optimality conditions at the warm start
(x0, lam0), where sqpmethod built it.  The returned point is x1 = x0 + t d,
lam1 = lam0 + t (lam_QP - lam0) for the QP's solution (d, lam_QP) and a line-search step
t in (0, 1], so the QP's stationarity residual at (x1 - x0, lam1) is exactly (1 - t) s0,
s0 the warm start's own, and the linearised dynamics defects are (1 - t) those of x0.
t is fitted by least squares; a point that fits neither is not a QP solution.
Multipliers must also have the right signs, and the step must have moved.  One Function
call (~40 us); `Nmpc._qp_solved` applies it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import casadi as ca
import numpy as np

from mmbench.methods.base import Array

__all__ = ["build_qp_kkt"]


@dataclass(frozen=True)
class _Returned:
    """Symbols of the warm start's multipliers and of the point the solver returned."""

    x1: ca.SX
    lx0: ca.SX
    lx1: ca.SX
    lg0: ca.SX
    lg1: ca.SX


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


def _qp_feasibility(
    x: ca.SX,
    g: ca.SX,
    v: ca.SX,
    jg_v: ca.SX,
    t_ls: ca.SX,
    ret: _Returned,
    rows: tuple[np.ndarray, np.ndarray],
    lbx: Array,
    ubx: Array,
) -> ca.SX:
    """Largest violation of the QP's feasibility and complementarity at its own
    solution (d, lam_QP), undoing the line search (a multiplier on an inactive row can
    fake stationarity).  v: The step x1 - x; jg_v: J_g v.  `rows`: dynamics and
    obstacle rows of g."""
    ig_dyn, ig_obs = rows
    t_q = ca.fmax(t_ls, 1e-3)
    x_q, g_q = x + v / t_q, g + jg_v / t_q
    lx_q, lg_q = ret.lx0 + (ret.lx1 - ret.lx0) / t_q, ret.lg0 + (ret.lg1 - ret.lg0) / t_q
    dyn_rows, obs_rows = ig_dyn.ravel().tolist(), ig_obs.ravel().tolist()
    parts = [ca.fabs(g_q[dyn_rows])]
    if obs_rows:
        parts += [-g_q[obs_rows], ca.fmin(ca.fmax(-lg_q[obs_rows], 0.0), ca.fabs(g_q[obs_rows]))]
    lo, hi = np.flatnonzero(np.isfinite(lbx)).tolist(), np.flatnonzero(np.isfinite(ubx)).tolist()
    # the QP's solution within the bounds (a line search can bring a step that left
    # them back inside)
    parts += [cast(ca.SX, lbx[lo] - x_q[lo]), x_q[hi] - ubx[hi]]
    parts += [ca.fmin(ca.fmax(-lx_q[lo], 0.0), ca.fabs(x_q[lo] - lbx[lo]))]
    parts += [ca.fmin(ca.fmax(lx_q[hi], 0.0), ca.fabs(ubx[hi] - x_q[hi]))]
    return ca.mmax(ca.vertcat(*parts))


def build_qp_kkt(
    nlp: dict[str, ca.SX],
    r: ca.SX,
    rows: tuple[np.ndarray, np.ndarray],
    lbx: Array,
    ubx: Array,
    hess_reg: float,
) -> ca.Function:
    """The test that a returned point (x, lam_x, lam_g) came from a solution of the SQP
    step's QP at the warm start x0: Function (x0, p, lam_x0, lam_g0, x, lam_x, lam_g) ->
    (dual, primal, step, t).

    nlp: {"x", "p", "f", "g"} of the OCP.  r: Its least-squares residual (f = r^T r / 2
    + a linear slack term).  rows: Dynamics and obstacle rows of g, (N, n_state) and
    (N, n_obstacles).  lbx, ubx: Bounds of x.  hess_reg: The Hessian's identity term.
    """
    x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
    n_x, n_g = x.numel(), g.numel()
    # with step v = x1 - x and the returned multipliers, the QP's stationarity residual
    # r1 (Gauss-Newton H v by two directional derivatives, no matrix) and the warm
    # start's own s0
    x1 = ca.SX.sym("x1", n_x)
    lx0_s, lx1_s = ca.SX.sym("lx0", n_x), ca.SX.sym("lx1", n_x)
    lg0_s, lg1_s = ca.SX.sym("lg0", n_g), ca.SX.sym("lg1", n_g)
    ret = _Returned(x1=x1, lx0=lx0_s, lx1=lx1_s, lg0=lg0_s, lg1=lg1_s)
    v = x1 - x
    # shared sweeps: one forward (r and g along v), one reverse with both multipliers
    fwd = ca.jtimes(ca.vertcat(r, g), x, v)
    jr_v, jg_v = fwd[: r.numel()], fwd[r.numel() :]
    seeds = ca.horzcat(ca.vertcat(1.0, lg0_s), ca.vertcat(1.0, lg1_s))
    grad_l = ca.jtimes(ca.vertcat(f, g), x, seeds, True)
    hv = ca.jtimes(r, x, jr_v, True) + hess_reg * v
    r1 = hv + grad_l[:, 1] + lx1_s
    s0 = grad_l[:, 0] + lx0_s
    # the line-search step t that fits r1 = (1 - t) s0 best (least squares, in [0, 1])
    ss = ca.dot(s0, s0)
    t_ls = ca.if_else(ss > 0.0, ca.fmin(ca.fmax(1.0 - ca.dot(r1, s0) / ss, 0.0), 1.0), 1.0)
    dual = ca.fmax(
        ca.norm_inf(r1 - (1.0 - t_ls) * s0), _wrong_sign(lx1_s, lg1_s, rows[1], lbx, ubx)
    ) / ca.fmax(ca.norm_inf(s0), 1.0)
    primal = _qp_feasibility(x, g, v, jg_v, t_ls, ret, rows, lbx, ubx)
    return ca.Function(
        "qp_kkt",
        [x, p, lx0_s, lg0_s, x1, lx1_s, lg1_s],
        [dual, primal, ca.norm_inf(v), t_ls],
        ["x0", "p", "lam_x0", "lam_g0", "x", "lam_x", "lam_g"],
        ["dual", "primal", "step", "t"],
        {"cse": True},  # the sweeps share much of the kinematics
    )
