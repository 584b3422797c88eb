"""`NmpcRti`: the real-time iteration on the condensed, move-blocked QP (`nmpc`).

Gauss-Newton SQP iterations on the problem of `nmpc.condensed`, one per control step
and at most `max_iter` while the plan violates a row: one compiled call builds the dense
QP at the warm start (the previous plan shifted by one period), DAQP solves it
hot-started from its last working set, and the step, within the trust regions, is
taken.  Single shooting keeps every plan dynamically consistent, and
DAQP's exit flag says whether the QP was solved, so no QP-solution test is needed.
"""

from __future__ import annotations

import math

import numpy as np

from mmbench.methods.base import Array, Command, Method, Observation
from mmbench.methods.common.buffered_call import BufferedCall
from mmbench.methods.common.codegen import CompileError, codegen_for, note_once
from mmbench.methods.common.delay import DelayCompensation
from mmbench.methods.common.qp import QpResult, QpStatus, daqp_status
from mmbench.methods.failures import FailureCounter
from mmbench.methods.nmpc.condensed import INF, block_shift, build_condensed
from mmbench.methods.nmpc.params import ParamWriter
from mmbench.methods.nmpc.settings import RtiSettings
from mmbench.methods.task import ReferenceLike, Task
from mmbench.robots.model import Robot

__all__ = ["NmpcRti"]

PRIME_ITERATIONS = 30  # real-time iterations at t = 0 before step 0 (setup time)
PRIME_TOL = 1e-9  # priming stops once a step moves z by less than this (inf-norm)


class NmpcRti(Method):
    """Nonlinear MPC, real-time iteration on the condensed QP, DAQP hot-started."""

    Settings = RtiSettings

    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        import daqp

        st = self.settings
        self.robot, self.dt, self.ref = robot, task.dt, task.reference
        self._delay = DelayCompensation(st.delay_steps, robot, task.dt)
        self.cq = cq = build_condensed(robot, task, st)
        self.nx, self.nu, self.N = robot.n_state, robot.nu, st.horizon
        funs = [cq.qp, cq.plan]
        self.codegen = codegen_for(st.codegen, "nmpc_rti")
        if self.codegen is not None:
            try:
                funs = self.codegen.compile_functions("nmpc_rti", funs)
            except CompileError as exc:
                note_once(f"nmpc: {exc}; running CasADi's virtual machine instead")
                self.codegen = None
        self._qp = BufferedCall(funs[0])
        self._plan = BufferedCall(funs[1], share_args=self._qp)
        self._p = self._qp.arg["p"]
        self._z = self._qp.arg["z"]
        res = self._qp.res
        n, m = cq.n, cq.m
        self._H = res["H"].reshape(n, n)  # symmetric: either order
        self._A = res["At"].reshape(m, n)  # A^T column-major = A row-major
        self._lb, self._ub = res["lb"], res["ub"]
        self._f = res["f"]
        self._model = daqp.Model()
        self._model.setup(
            np.eye(n),
            np.zeros(n),
            np.zeros((m, n)),
            np.full(n + m, INF),
            np.full(n + m, -INF),
            np.zeros(n + m, dtype=np.int32),
        )
        self._model.settings = {"iter_limit": st.qp_max_iter, "time_limit": st.step_limit * task.dt}
        self._shift = block_shift(cq.tau, cq.block, task.dt)
        self._params = ParamWriter(self._p, task, st, self.nx, self.nu, cq.tau)
        self.n_obs = len(self._params.obstacles)
        self._u_lo, self._u_hi = robot.limits.u_lower, robot.limits.u_upper
        self._u_last = np.zeros(self.nu)
        self._failures = FailureCounter(st.max_failures)
        self._z[:] = 0.0
        self._iters = 0.0  # DAQP's iterations, summed by `_iterate` (reset per step)
        self._exitflag = math.nan  # DAQP's exit flag of the kept iteration (`_iterate`)
        if st.warm_start:
            self._prime(state, task.reference)

    def _prime(self, s0: Array, ref: ReferenceLike) -> None:
        """Converge the plan at t = 0 (setup time, not step time) so step 0 is warm."""
        self._params.write(s0, ref, 0.0, self._u_last, first=True)
        for _ in range(PRIME_ITERATIONS):
            self._qp()
            dz = self._iterate()
            if dz is None or float(np.max(np.abs(dz))) < PRIME_TOL:
                return

    def _iterations(self) -> bool:
        """Real-time iterations: the first always; another while the plan violates a
        row by more than feas_tol, at most max_iter.  One is kept only if it is better:
        node 1's rows (the next plant state) violated less, or, with those met, any row
        violated less; else the plan before it stays.  False: the first QP was not
        solved (z unchanged)."""
        st = self.settings
        self._n_iter, self._iters = 0, 0.0
        self._qp()
        if self._iterate() is None:
            return False
        self._n_iter = 1
        if st.max_iter == 1:
            return True
        res, tol = self._plan.res, st.feas_tol
        self._plan()
        viol1, viol = res["viol1"][0], res["viol"][0]
        while viol > tol and self._n_iter < st.max_iter:
            before, flag = self._z.copy(), self._exitflag
            self._qp()
            if self._iterate() is None:  # dropped: the kept plan's exit flag stays
                self._z[:], self._exitflag = before, flag
                break
            self._plan()
            new1, new = res["viol1"][0], res["viol"][0]
            if not (new1 < viol1 if viol1 > tol else new1 <= tol and new < viol):
                self._z[:], self._exitflag = before, flag  # no better: the plan before it
                break
            viol1, viol = new1, new
            self._n_iter += 1
        return True

    def _iterate(self) -> Array | None:
        """One real-time iteration on the QP built at z: solve, take the step, clipped
        into the bounds (None: the QP was not solved, z unchanged)."""
        res = self._solve_qp()
        self._iters += res.iterations
        self._exitflag = res.code
        dz = res.x
        if dz is None:
            return None
        self._z += dz
        np.clip(self._z, self.cq.z_lo, self.cq.z_hi, out=self._z)
        return dz

    def _solve_qp(self) -> QpResult:
        """DAQP on the QP the last `_qp` call built; a step that is not finite is a
        numerical error whatever the exit flag."""
        self._model.update(H=self._H, f=self._f, A=self._A, bupper=self._ub, blower=self._lb)
        dz, _, exitflag, info = self._model.solve()
        code, iters = float(exitflag), float(info["iterations"])
        status = daqp_status(code)
        if status is QpStatus.SOLVED and not np.all(np.isfinite(dz)):
            status = QpStatus.NUMERICAL_ERROR
        return QpResult(dz if status is QpStatus.SOLVED else None, status, code, iters)

    def step(self, obs: Observation) -> Command:
        st, cq = self.settings, self.cq
        obs = self._delay.ahead(obs)  # with a delay: the state its command will act on
        s = obs.state
        first = obs.k == 0
        z = self._z
        if not st.warm_start:
            z[:] = 0.0
        elif not first:
            V = z[cq.iv][self._shift]
            z[: cq.iv.size] = V.ravel()
        z_before = z.copy()
        self._params.write(s, self.ref, obs.t, self._u_last, first)
        ok = self._iterations()
        if ok:
            self._failures.succeeded()
        else:
            z[:] = z_before
            code = self._exitflag
            self._failures.failed(
                f"DAQP exit flag {code:.0f}", status=daqp_status(code).value, code=code, step=obs.k
            )
        u = np.clip(z[cq.iv[0]], self._u_lo, self._u_hi)
        self._u_last = u
        # iterations: real-time iterations kept; qp_iterations: DAQP's, over all of them
        info = {
            "iterations": float(self._n_iter),
            "qp_iterations": self._iters,
            "success": float(ok),
            "fallback": float(not ok),
            "exitflag": self._exitflag,
        }
        if self.n_obs:
            info["slack_max"] = float(np.max(z[cq.isl]))
        return self._delay.out(Command(u, info))
