"""The QP solvers behind `qp_ik`: one class per way of calling a solver, each solving the
`IkProblem` that `QpIk.build` refills in place and returning a `common.qp.QpResult` (the
status the same for every backend, the solver's own code beside it).

- `OsqpBackend` (`solver = "osqp"`): OSQP's own API, set up once with a fixed sparsity
  (an obstacle row is always present, switched off by a lower bound of -inf); each step
  updates the values and bounds and warm-starts from the last answer.
- `DaqpBackend` (`solver = "daqp"`): DAQP's own API (`daqp.Model`: one workspace, no
  allocation per step, the working set of the last solve as the next one's hot start),
  on the problem condensed to the inputs: sigma = J u - xd is substituted, so the QP
  has nu variables, their bounds as DAQP's simple bounds, and the obstacle rows.
- `QpsolversBackend` (any other name): `qpsolvers.solve_problem` on the dense problem,
  for every other backend qpsolvers knows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from mmbench.methods.base import Array
from mmbench.methods.common.qp import (
    QpProblem,
    QpResult,
    QpStatus,
    daqp_status,
    osqp_status,
)

__all__ = ["INF", "Backend", "IkProblem", "make_backend"]

INF = 1e30  # OSQP's and DAQP's infinity
DAQP_ITER_LIMIT = 1000  # a QP of ~6 variables needs a handful of active-set changes
TRACKING_ROWS = 3  # the first rows of A: J u - sigma = xd


@dataclass(frozen=True)
class IkProblem(QpProblem):
    """`qp_ik`'s QP, z = [u (nu inputs), sigma (3: the tracking slack)], in OSQP's form
    (`QpProblem`, P diagonal) with its structure named.  The rows of A, l <= A z <= u:

        3 tracking rows      J u - sigma = xd        (l = u = xd)
        nu input-bound rows  u_lo <= u <= u_hi       (identity)
        n_obs obstacle rows  n_o^T J u >= l_o        (u = INF; l_o = -INF while off)

    With sigma substituted it is min 1/2 u^T H u + f^T u over u, H = J^T J + diag(P_u),
    f = q_u - J^T xd, under the same bounds and obstacle rows (DAQP solves that).

    Attributes (besides `QpProblem`'s):
        nu: Inputs (the first nu variables).
        n_obs: Obstacle rows (the last n_obs rows of A).
        active: (n_obs,) bool: the obstacle rows in force this step.
        J: A[0:3, :nu], a view: the end-effector position Jacobian w.r.t. u.
        xd: l[0:3], a view: the task velocity [m/s].
        H, f: The condensed problem's matrix and vector (f for this step's xd).

    `QpIk` owns the arrays and refills them every step.
    """

    nu: int
    n_obs: int
    active: npt.NDArray[np.bool_]
    J: Array
    xd: Array
    H: Array
    f: Array

    @property
    def r_obs(self) -> int:
        """The first obstacle row."""
        return TRACKING_ROWS + self.nu


class Backend(Protocol):
    def solve(self, problem: IkProblem) -> QpResult: ...

    def skipped(self, z: Array) -> None:
        """This step's answer z = [u, sigma] came without the solver (`QpIk.solve`)."""


class OsqpBackend:
    """OSQP, set up once (on the problem's sparsity, every obstacle row present), updated
    and warm-started each step."""

    def __init__(self, problem: IkProblem, eps: float, polish: bool, max_iter: int) -> None:
        import osqp

        nu, n = problem.nu, problem.A.shape[1]
        rows = problem.A.shape[0]
        t = TRACKING_ROWS
        pattern = np.zeros((rows, n), dtype=bool)
        pattern[0:t, :nu] = True
        pattern[0:t, nu:] = np.eye(t, dtype=bool)
        pattern[t : t + nu, :nu] = np.eye(nu, dtype=bool)
        pattern[t + nu :, :nu] = True
        r, c = np.nonzero(pattern)
        A_sp = sp.csc_matrix((np.ones(r.size), (r, c)), shape=(rows, n))
        A_sp.sort_indices()
        # position of each stored value in the column-major (Fortran) dense A
        cols = np.repeat(np.arange(n), np.diff(A_sp.indptr))
        self._ax_idx = cols * rows + A_sp.indices
        self._A = problem.A
        self._A_flat = problem.A.ravel(order="K")  # a view: A is Fortran-ordered
        self._Ax = np.empty(self._ax_idx.size)
        np.take(self._A_flat, self._ax_idx, out=self._Ax)
        A_sp.data[:] = self._Ax
        solver = osqp.OSQP()
        solver.setup(
            sp.csc_matrix(problem.P),  # diagonal: its pattern is the diagonal's
            problem.q,
            A_sp,
            np.zeros(rows),
            np.zeros(rows),
            eps_abs=eps,
            eps_rel=eps,
            polishing=polish,
            max_iter=max_iter,
            warm_starting=True,
            verbose=False,
            # a fixed interval: OSQP's default adapts rho on a wall-clock rule,
            # which makes iteration counts (and answers, at eps) irreproducible
            adaptive_rho_interval=25,
            check_termination=5,
            # no Ruiz equilibration: the data are O(1) in SI units already, and OSQP
            # re-runs the equilibration on every matrix update (~4 us of a ~6 us update)
            scaling=0,
        )
        # osqp >= 1.0's extension object: calling it directly skips the wrapper's per-call
        # clipping, copying and info namespace (~3 us a step)
        self._solver = solver._solver
        self._start: Array | None = None  # where to warm-start after skipped steps
        self._y = np.zeros(rows)

    def skipped(self, z: Array) -> None:
        self._start = z

    def solve(self, problem: IkProblem) -> QpResult:
        if problem.A is not self._A:  # (the same layout: the pattern is the problem's)
            self._A, self._A_flat = problem.A, problem.A.ravel(order="K")
        np.take(self._A_flat, self._ax_idx, out=self._Ax)
        solver = self._solver
        if self._start is not None:
            # the last step's optimum, no constraint active: the tracking rows' multipliers
            # are the slack itself (P x + q + A^T y = 0 in sigma's columns), the others 0
            self._y[:TRACKING_ROWS] = self._start[problem.nu :]
            solver.warm_start(self._start, self._y)
            self._start = None
        solver.update_data_vec(q=problem.q, l=problem.l, u=problem.u)
        solver.update_data_mat(P_x=None, P_i=None, A_x=self._Ax, A_i=None)
        solver.solve()
        info = solver.info
        status = osqp_status(info.status_val)
        code, iters = float(info.status_val), float(info.iter)
        if status is not QpStatus.SOLVED:
            return QpResult(None, status, code, iters)
        return QpResult(solver.solution.x, status, code, iters)


class DaqpBackend:
    """DAQP's own workspace on the problem condensed to u (`IkProblem`'s H and f):

    min 1/2 u^T H u + f^T u   s.t.  u_lo <= u <= u_hi,  l_o <= n_o^T J u  (obstacle rows)
    """

    def __init__(self, problem: IkProblem) -> None:
        import daqp

        nu, m = problem.nu, problem.n_obs
        # DAQP's Python API needs a row: without obstacles, one of zeros, never active
        rows = max(m, 1)
        self._A = np.zeros((rows, nu))
        self._bu = np.full(nu + rows, INF)
        self._bl = np.full(nu + rows, -INF)
        self._z = np.zeros(problem.A.shape[1])
        self._model = daqp.Model()
        # set up on diag(P_u) (J = 0): each solve passes the step's H, f and bounds
        P_u = np.ascontiguousarray(problem.P[:nu, :nu])
        self._model.setup(
            P_u, np.zeros(nu), self._A, self._bu, self._bl, np.zeros(nu + rows, dtype=np.int32)
        )
        self._model.settings = {"iter_limit": DAQP_ITER_LIMIT}

    def skipped(self, z: Array) -> None:
        pass  # the working set stays the last solve's, as good a hot start as any

    def solve(self, problem: IkProblem) -> QpResult:
        nu, r_obs = problem.nu, problem.r_obs
        self._bl[:nu] = problem.l[TRACKING_ROWS:r_obs]
        self._bu[:nu] = problem.u[TRACKING_ROWS:r_obs]
        if problem.n_obs:
            self._A[:] = problem.A[r_obs:, :nu]
            self._bl[nu:] = problem.l[r_obs:]
        self._model.update(H=problem.H, f=problem.f, A=self._A, bupper=self._bu, blower=self._bl)
        x, _, exitflag, info = self._model.solve()
        code, iters = float(exitflag), float(info["iterations"])
        status = daqp_status(code)
        if status is not QpStatus.SOLVED:
            return QpResult(None, status, code, iters)
        z = self._z
        z[:nu] = x
        np.matmul(problem.J, x, out=z[nu:])
        z[nu:] -= problem.xd
        return QpResult(z, status, code, iters)


class QpsolversBackend:
    """Any qpsolvers backend, on the dense problem with the active obstacle rows."""

    def __init__(self, problem: IkProblem, solver: str) -> None:
        self.solver = solver

    def skipped(self, z: Array) -> None:
        pass

    def solve(self, problem: IkProblem) -> QpResult:
        r_obs, t = problem.r_obs, TRACKING_ROWS
        act = problem.active
        G = h = None
        if problem.n_obs and act.any():
            rows = r_obs + np.flatnonzero(act)
            G = -problem.A[rows]
            h = -problem.l[rows]
        lb = np.concatenate([problem.l[t:r_obs], np.full(t, -np.inf)])
        ub = np.concatenate([problem.u[t:r_obs], np.full(t, np.inf)])
        import qpsolvers  # only here: its import loads every backend it finds

        qp = qpsolvers.Problem(problem.P, problem.q, G, h, problem.A[0:t], problem.l[0:t], lb, ub)
        sol = qpsolvers.solve_problem(qp, solver=self.solver)
        it = float(sol.extras.get("iter", np.nan)) if isinstance(sol.extras, dict) else np.nan
        if not sol.found or sol.x is None:
            return QpResult(None, QpStatus.FAILED, 0.0, it)
        return QpResult(sol.x, QpStatus.SOLVED, 1.0, it)


def make_backend(
    solver: str, problem: IkProblem, eps: float, polish: bool, max_iter: int
) -> Backend:
    """The backend of `solver` (`QpIkSettings.solver`), set up on `problem`; eps, polish
    and max_iter are OSQP's."""
    if solver == "osqp":
        return OsqpBackend(problem, eps, polish, max_iter)
    if solver == "daqp":
        return DaqpBackend(problem)
    return QpsolversBackend(problem, solver)
