"""`build_condensed`: the OCP by single shooting with move blocking, its Gauss-Newton QP
condensed to a few dozen dense variables (the real-time iteration of `nmpc`).

The same horizon, time grid, model, cost and constraints as `ocp.build_ocp`, with two
changes that shrink the QP from ~250 sparse variables to ~30 dense ones:

- **single shooting**: the states are the rollout of the inputs from the measured state
  (s_{k+1} = F(s_k, u_k, h_k)), not decision variables, so the dynamics hold exactly and
  need no rows;
- **move blocking**: the N inputs take `blocks` values, u_k = v_{b(k)}.  The first
  interval (the one the plant applies) is a block of its own; the others are grouped in
  blocks that grow along the horizon (`block_lengths`).

Decision vector z = [vec(V) (nu x blocks, column-major), slacks (one per obstacle)].  The
QP of a real-time iteration at z, in the step dz:

    min 1/2 dz^T H dz + f^T dz,  H = J_r^T J_r + hess_reg I,  f = J_r^T r + w_slack e_slack
    s.t.  z_lo - z <= dz <= z_hi - z                 (input bounds, slacks >= 0)
          |dz_v| <= trust region x input range       (first block; later blocks)
          g_lo - g(z) <= J_g dz <= g_hi - g(z)       (joint limits, obstacle rows)

The joints integrate their rates exactly, so within a block each joint moves
monotonically: its limits are rows at the block ends only.  Every obstacle row
(|p(s_k) - c|^2 - R_d^2) / (2 R_d) + slack_o >= 0 holds at every node k = 1..N; a
slack is shared by the nodes of its obstacle (an exact L-infinity penalty: zero whenever
the hard rows can be met).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import casadi as ca
import numpy as np

from mmbench.methods.base import Array
from mmbench.methods.nmpc.ocp import (
    Params,
    obstacle_at,
    obstacle_row,
    residuals,
    shared_parts,
)
from mmbench.methods.nmpc.settings import RtiSettings
from mmbench.methods.task import Task
from mmbench.robots.model import Robot

__all__ = ["INF", "Condensed", "block_lengths", "build_condensed", "block_shift"]

INF = 1e30  # DAQP's infinity


@dataclass(frozen=True)
class Condensed:
    """The condensed real-time QP and the layout of its vectors.

    Attributes:
        qp: Function (z, p) -> (H (n x n), f, At (n x m: A^T, so that its column-major
            buffer is A row-major), lb, ub (n + m: simple bounds, then rows, relative to
            z).
        plan: Function (z, p) -> (S (n_state x N: the states of nodes 1..N), viol1 and
            viol: the largest violation of a row of node 1 (the next plant state) and of
            any row [m, rad]).
        n, m: Variables and rows of the QP.
        block: The block of each interval, shape (N,).
        iv: Indices of v_b in z, shape (blocks, nu).  isl: of the slacks, shape (n_obs,).
        tau: Node time offsets [s], as in `Ocp`.
        z_lo, z_hi: Bounds of z.
    """

    qp: ca.Function
    plan: ca.Function
    n: int
    m: int
    block: np.ndarray
    iv: np.ndarray
    isl: np.ndarray
    tau: Array
    z_lo: Array
    z_hi: Array


def block_lengths(N: int, nb: int) -> np.ndarray:
    """Intervals per block: the first interval alone, the other N - 1 in nb - 1 blocks
    whose lengths grow in proportion to 1, 2, ..., nb - 1 (largest remainders rounded
    up, each >= 1, nondecreasing)."""
    nb = min(nb, N)
    if nb == 1:
        return np.array([N])
    rest = N - 1
    ideal = np.arange(1, nb) / (nb * (nb - 1) / 2) * rest
    lengths = np.maximum(np.floor(ideal).astype(int), 1)
    for i in np.argsort(np.floor(ideal) - ideal)[: max(rest - lengths.sum(), 0)]:
        lengths[i] += 1  # the largest remainders, up
    while lengths.sum() > rest:  # the minimum of 1 took too many: off the longest
        lengths[np.argmax(lengths)] -= 1
    return np.concatenate([[1], np.sort(lengths)])


def block_shift(tau: Array, block: np.ndarray, dt: float) -> np.ndarray:
    """Old block behind each new one after a shift by one period dt: the block in
    effect at the new block's midpoint on the old time axis (the last past the horizon)."""
    nb = int(block.max()) + 1
    N = len(block)
    first = np.searchsorted(block, np.arange(nb), side="left")
    last = np.searchsorted(block, np.arange(nb), side="right")
    mid = dt + 0.5 * (tau[first] + tau[last])
    j = np.clip(np.searchsorted(tau, mid, side="right") - 1, 0, N - 1)
    return block[j]


def _rows(
    robot: Robot,
    par: Params,
    block: np.ndarray,
    S: list[ca.SX],
    ee: list[ca.SX],
    SL: ca.SX,
    tau: Array,
) -> tuple[ca.SX, Array, Array, int]:
    """g with its bounds: the joint limits at each block's end, then each obstacle's row at
    every node (with the obstacle's slack); and how many of the rows are node 1's (first)."""
    lim = robot.limits
    finite = np.flatnonzero(np.isfinite(lim.q_upper - lim.q_lower))
    N, no = len(block), SL.numel()
    g: list[ca.SX] = []
    g_lo: list[Array] = []
    g_hi: list[Array] = []
    for k in range(N):
        if finite.size and (k == N - 1 or block[k + 1] != block[k]):  # a block's end
            g.append(S[k][3:][finite.tolist()])
            g_lo.append(lim.q_lower[finite])
            g_hi.append(lim.q_upper[finite])
        for o in range(no):
            # node k + 1, tau[k + 1] ahead: the obstacle where its velocity takes it
            g.append(obstacle_row(ee[k], *obstacle_at(par, o, float(tau[k + 1]))) + SL[o])
            g_lo.append(np.zeros(1))
            g_hi.append(np.full(1, INF))
        if k == 0:
            n1 = sum(len(b) for b in g_lo)
    if not g:  # DAQP's Python API needs a row: one of zeros, never active
        g, g_lo, g_hi = [ca.SX.zeros(1)], [np.full(1, -INF)], [np.full(1, INF)]
    return ca.vertcat(*g), np.concatenate(g_lo), np.concatenate(g_hi), n1


def _step_bounds(
    st: RtiSettings, robot: Robot, z: ca.SX, z_lo: Array, z_hi: Array, nb: int
) -> tuple[ca.SX, ca.SX]:
    """Bounds of the step dz: z's own bounds, within the trust regions of the first block
    (`trust_region_first`) and of the later ones (`trust_region`), fractions of each
    input's range."""
    nu = robot.nu
    step_lo, step_hi = cast(ca.SX, z_lo - z), cast(ca.SX, ca.fmin(z_hi - z, INF))
    span = robot.limits.u_upper - robot.limits.u_lower
    parts = (
        (slice(0, nu), st.trust_region_first, 1),
        (slice(nu, nu * nb), st.trust_region, nb - 1),
    )
    for part, fraction, count in parts:
        if fraction > 0 and count > 0:
            reach = fraction * np.tile(span, count)
            step_lo[part] = ca.fmax(step_lo[part], -reach)
            step_hi[part] = ca.fmin(step_hi[part], reach)
    return step_lo, step_hi


def build_condensed(robot: Robot, task: Task, st: RtiSettings) -> Condensed:
    """The condensed QP of `robot` on `task` with settings `st` (see the module docstring)."""
    N, nx, nu, no, h, tau, model, par = shared_parts(robot, task, st)
    lengths = block_lengths(N, st.blocks)
    nb = len(lengths)
    block = np.repeat(np.arange(nb), lengths)
    V = ca.SX.sym("v", nu, nb)
    SL = ca.SX.sym("sl", no)
    z = ca.vertcat(ca.vec(V), SL)
    n = z.numel()
    lim = robot.limits
    U = [V[:, int(block[k])] for k in range(N)]
    S: list[ca.SX] = []
    s_k = par.s0
    for k in range(N):  # single shooting: the states are the rollout
        s_k = model.F(s_k, U[k], h[k])
        S.append(s_k)
    ee = [model.ee(s) for s in S]
    r = residuals(robot, st, h, par, U, S, ee, SL if no else None)
    gg, glo, ghi, n1 = _rows(robot, par, block, S, ee, SL, tau)
    m = gg.numel()
    Jr = ca.jacobian(r, z)
    H = ca.mtimes(Jr.T, Jr) + st.hess_reg * ca.SX.eye(n)
    e_sl = np.concatenate([np.zeros(nu * nb), np.ones(no)])
    f = ca.mtimes(Jr.T, r) + st.w_slack * e_sl
    Jg = ca.jacobian(gg, z)
    z_lo = np.concatenate([np.tile(lim.u_lower, nb), np.zeros(no)])
    z_hi = np.concatenate([np.tile(lim.u_upper, nb), np.full(no, INF)])
    step_lo, step_hi = _step_bounds(st, robot, z, z_lo, z_hi, nb)
    lb = ca.vertcat(step_lo, glo - gg)
    ub = ca.vertcat(step_hi, ca.fmin(ghi - gg, INF))
    qp = ca.Function(
        "nmpc_rti_qp",
        [z, par.p],
        [ca.densify(H), ca.densify(f), ca.densify(Jg.T), ca.densify(lb), ca.densify(ub)],
        ["z", "p"],
        ["H", "f", "At", "lb", "ub"],
    )
    # the largest violation of a row, of node 1's and of any (the bounds of z are kept
    # by clipping)
    g1, lo1, hi1 = gg[:n1], glo[:n1], ghi[:n1]
    viol1 = ca.mmax(ca.vertcat(0.0, lo1 - g1, g1 - hi1)) if n1 else ca.SX(0.0)
    viol = ca.mmax(ca.vertcat(0.0, glo - gg, gg - ghi))
    plan = ca.Function(
        "nmpc_rti_plan",
        [z, par.p],
        [ca.horzcat(*S), viol1, viol],
        ["z", "p"],
        ["S", "viol1", "viol"],
    )
    iv = np.arange(nu * nb).reshape(nb, nu)
    return Condensed(
        qp=qp,
        plan=plan,
        n=n,
        m=m,
        block=block,
        iv=iv,
        isl=nu * nb + np.arange(no),
        tau=tau,
        z_lo=z_lo,
        z_hi=z_hi,
    )
