"""The QP solvers behind `qp_ik`: one class per way of calling a solver, each solving the
dense problem `QpIk.build` fills in place and returning (z or None, status, iterations).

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

from typing import Any, Protocol

import numpy as np
import qpsolvers
import scipy.sparse as sp

from mmbench.methods.base import Array

INF = 1e30  # OSQP's and DAQP's infinity
OSQP_SOLVED = 1  # osqp.SolverStatus.OSQP_SOLVED
DAQP_ITER_LIMIT = 1000  # a QP of ~6 variables needs a handful of active-set changes

Solved = tuple[Array | None, float, float]  # (z = [u, sigma] or None, status, iterations)


class QpIk(Protocol):
    """The dense problem `qp_ik.QpIk.build` fills (rows: 3 tracking, nu input bounds, m
    obstacles; columns: u, then sigma), as the backends read it."""

    settings: Any
    nu: int
    m: int
    n: int
    rows: int
    r_obs: int
    P_diag: Array
    q_lin: Array
    A: Array
    l: Array  # noqa: E741 - the lower bounds, as QpIk names them
    u: Array
    active: np.ndarray
    _A_J: Array  # view of A[0:3, :nu]: J
    _xd_lo: Array  # view of l[0:3]: the task velocity xd
    data: Any  # qp_ik_data.StepData: H and f of the condensed problem
    xd_changed: bool  # xd is no longer data.xd (then f is recomputed)


class Backend(Protocol):
    def solve(self) -> Solved: ...

    def skipped(self, z: Array) -> None:
        """This step's answer z = [u, sigma] came without the solver (`QpIk.solve`)."""


class OsqpBackend:
    """OSQP, set up once in `reset`, updated and warm-started each step."""

    def __init__(self, ik: QpIk) -> None:
        import osqp

        st = ik.settings
        nu, rows, n = ik.nu, ik.rows, ik.n
        self.ik = ik
        pattern = np.zeros((rows, n), dtype=bool)
        pattern[0:3, :nu] = True
        pattern[0:3, nu:] = np.eye(3, dtype=bool)
        pattern[3 : 3 + nu, :nu] = np.eye(nu, dtype=bool)
        pattern[3 + nu :, :nu] = True
        r, c = np.nonzero(pattern)
        A_sp = sp.csc_matrix((np.ones(r.size), (r, c)), shape=(rows, n))
        A_sp.sort_indices()
        # position of each stored value in the column-major (Fortran) dense A
        cols = np.repeat(np.arange(n), np.diff(A_sp.indptr))
        self._ax_idx = cols * rows + A_sp.indices
        self._A_flat = ik.A.ravel(order="K")  # a view: A is Fortran-ordered
        self._Ax = np.empty(self._ax_idx.size)
        np.take(self._A_flat, self._ax_idx, out=self._Ax)
        A_sp.data[:] = self._Ax
        solver = osqp.OSQP()
        solver.setup(
            sp.diags(ik.P_diag, format="csc"),
            ik.q_lin,
            A_sp,
            np.zeros(rows),
            np.zeros(rows),
            eps_abs=st.eps,
            eps_rel=st.eps,
            polishing=st.polish,
            max_iter=st.max_iter,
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

    def solve(self) -> Solved:
        ik = self.ik
        np.take(self._A_flat, self._ax_idx, out=self._Ax)
        solver = self._solver
        if self._start is not None:
            # the last step's optimum, no constraint active: the tracking rows' multipliers
            # are the slack itself (P x + q + A^T y = 0 in sigma's columns), the others 0
            self._y[:3] = self._start[ik.nu :]
            solver.warm_start(self._start, self._y)
            self._start = None
        solver.update_data_vec(q=ik.q_lin, l=ik.l, u=ik.u)
        solver.update_data_mat(P_x=None, P_i=None, A_x=self._Ax, A_i=None)
        solver.solve()
        info = solver.info
        status = float(info.status_val)
        if info.status_val != OSQP_SOLVED:
            return None, status, float(info.iter)
        return solver.solution.x, status, float(info.iter)


class DaqpBackend:
    """DAQP's own workspace on the problem condensed to u (see the module docstring):

    min 1/2 u^T (J^T J + diag(P_u)) u + (q_u - J^T xd)^T u
    s.t. u_lo <= u <= u_hi,  l_o <= n_o^T J u  (the active obstacle rows)
    """

    def __init__(self, ik: QpIk) -> None:
        import daqp

        self.ik = ik
        nu, m = ik.nu, ik.m
        self._f = np.zeros(nu)  # f when the tie-break moved xd (else the step data's)
        # DAQP's Python API needs a row: without obstacles, one of zeros, never active
        rows = max(m, 1)
        self._A = np.zeros((rows, nu))
        self._bu = np.full(nu + rows, INF)
        self._bl = np.full(nu + rows, -INF)
        self._z = np.zeros(ik.n)
        self._model = daqp.Model()
        # set up on diag(P_u) (J = 0): each solve passes the step's H, f and bounds
        self._model.setup(np.diag(ik.P_diag[:nu]), self._f, self._A, self._bu, self._bl,
                          np.zeros(nu + rows, dtype=np.int32))  # fmt: skip
        self._model.settings = {"iter_limit": DAQP_ITER_LIMIT}

    def skipped(self, z: Array) -> None:
        pass  # the working set stays the last solve's, as good a hot start as any

    def solve(self) -> Solved:
        ik = self.ik
        nu = ik.nu
        J, xd = ik._A_J, ik._xd_lo
        H, f = ik.data.H, ik.data.f
        if ik.xd_changed:  # the tie-break moved xd: f = q_u - J^T xd again
            f = self._f
            np.matmul(J.T, xd, out=f)
            np.subtract(ik.q_lin[:nu], f, out=f)
        self._bl[:nu] = ik.l[3 : 3 + nu]
        self._bu[:nu] = ik.u[3 : 3 + nu]
        if ik.m:
            self._A[:] = ik.A[ik.r_obs :, :nu]
            self._bl[nu:] = ik.l[ik.r_obs :]
        self._model.update(H=H, f=f, A=self._A, bupper=self._bu, blower=self._bl)
        x, _, exitflag, info = self._model.solve()
        iters = float(info["iterations"])
        if exitflag <= 0:
            return None, float(exitflag), iters
        z = self._z
        z[:nu] = x
        np.matmul(J, x, out=z[nu:])
        z[nu:] -= xd
        return z, float(exitflag), iters


class QpsolversBackend:
    """Any qpsolvers backend, on the dense problem with the active obstacle rows."""

    def __init__(self, ik: QpIk) -> None:
        self.ik = ik

    def skipped(self, z: Array) -> None:
        pass

    def solve(self) -> Solved:
        ik = self.ik
        nu, m = ik.nu, ik.m
        act = ik.active
        G = h = None
        if m and act.any():
            rows = ik.r_obs + np.flatnonzero(act)
            G = -ik.A[rows]
            h = -ik.l[rows]
        lb = np.concatenate([ik.l[3 : 3 + nu], np.full(3, -np.inf)])
        ub = np.concatenate([ik.u[3 : 3 + nu], np.full(3, np.inf)])
        problem = qpsolvers.Problem(
            np.diag(ik.P_diag), ik.q_lin, G, h, ik.A[0:3], ik.l[0:3], lb, ub
        )
        sol = qpsolvers.solve_problem(problem, solver=ik.settings.solver)
        it = float(sol.extras.get("iter", np.nan)) if isinstance(sol.extras, dict) else np.nan
        if not sol.found or sol.x is None:
            return None, 0.0, it
        return sol.x, 1.0, it


# the solvers called through their own API; every other name goes through qpsolvers
DIRECT: dict[str, type] = {"osqp": OsqpBackend, "daqp": DaqpBackend}


def make_backend(ik: QpIk) -> Backend:
    return DIRECT.get(ik.settings.solver, QpsolversBackend)(ik)
