"""`Nmpc`: the Method, solving the OCP once per control step.

`reset` builds the problem and its solvers (setup time, not step time) and primes the
plan; `step` warm-starts from the previous plan shifted by one period, solves, keeps the
plan if `_accepted` (the sqp variant retries a rejected step with PIQP), and falls back
otherwise (`_fallback_input`): to the shifted plan's first input, unless that or a
rejected solve's input leaves the end-effector less deep in the obstacles' margins after
one period, or standing still does.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from mmbench.methods.base import Array, Command, Method, Observation
from mmbench.methods.common.buffered_call import BufferedCall
from mmbench.methods.common.codegen import Codegen, CompileError, codegen_for, note_once
from mmbench.methods.common.delay import DelayCompensation
from mmbench.methods.failures import FailureCounter
from mmbench.methods.nmpc.ocp import build_ocp
from mmbench.methods.nmpc.params import ParamWriter
from mmbench.methods.nmpc.piqp_step import PiqpStep, qp_data_function
from mmbench.methods.nmpc.settings import NmpcSettings
from mmbench.methods.nmpc.shift import shift_maps
from mmbench.methods.nmpc.solver import STATUS_CODES, build_solver
from mmbench.methods.task import ReferenceLike, Task
from mmbench.robots.kinematics import nominal_step
from mmbench.robots.model import Robot

__all__ = ["Nmpc"]

_SOLVER_OUTPUTS = ("x", "f", "g", "lam_x", "lam_g")


class Nmpc(Method):
    """Nonlinear MPC: real-time SQP (`nmpc_ms`) or IPOPT to convergence (`nmpc_ipopt`)."""

    Settings = NmpcSettings

    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        st = self.settings
        self.robot = robot
        self.dt = task.dt
        self._delay = DelayCompensation(st.delay_steps, robot, task.dt)
        self.ref = task.reference
        self._task = task
        self.ocp = ocp = build_ocp(robot, task, st)
        self._timed_out = False
        try:
            self._build_solvers(codegen_for(st.codegen, "nmpc"))
        except CompileError as exc:  # the compiler failed on generated code: rare
            note_once(f"nmpc_ms/nmpc_ipopt: {exc}; running CasADi's virtual machine instead")
            self._build_solvers(None)
        self.nx, self.nu, self.N = robot.n_state, robot.nu, st.horizon
        shift = shift_maps(ocp, task.dt)
        self._jmap, self._xmap, self._gmap = shift.intervals, shift.x, shift.g
        self._p = self._nlp.arg["p"]
        self._params = ParamWriter(self._p, task, st, self.nx, self.nu, ocp.tau)
        self.n_obs = len(self._params.obstacles)
        self._u_lo, self._u_hi = robot.limits.u_lower, robot.limits.u_upper
        self._u_last = np.zeros(self.nu)
        self._failures = FailureCounter(st.max_failures)
        self._piqp_first = 0  # steps left that start with the PIQP step
        # the plan (x with multipliers) behind the last command
        self._x = self._rest_guess(state)
        self._lam_x = np.zeros(len(ocp.lbx))
        self._lam_g = np.zeros(len(ocp.lbg))
        if st.warm_start:
            self._prime(state, task.reference)

    def _build_solvers(self, cg: Codegen | None) -> None:
        """The solver calls, bound to buffers; the QP checks read their inputs and outputs.
        With `cg`, every function a step evaluates is compiled C."""
        st, ocp = self.settings, self.ocp
        aux = [ocp.gn_hessian, ocp.qp_kkt, ocp.rollout, qp_data_function(ocp), ocp.g_fun]
        if cg is not None:
            aux = cg.compile_functions("nmpc_aux", aux)
        hess, qp_kkt, rollout, qp_data, g_fun = aux
        self.solver = build_solver(ocp, st, self.dt, codegen=cg, hess_lag=hess)
        self._primary = BufferedCall(self.solver, _SOLVER_OUTPUTS)
        for name, value in (("lbx", ocp.lbx), ("ubx", ocp.ubx), ("lbg", ocp.lbg), ("ubg", ocp.ubg)):
            self._primary.arg[name][:] = value
        # qrqp is fast but now and then returns a wrong step without saying so, or runs
        # to its iteration limit (caught by `_accepted`); the same SQP step with PIQP
        # is the bounded second try
        self._backup = (
            PiqpStep(ocp, qp_data, g_fun, self._primary, st.feas_tol)
            if st.solver == "sqp" and st.backup_qp
            else None
        )
        # the QP test of `_qp_solved`, reading each solver's own inputs and outputs
        self._qp_kkt = {
            id(call): BufferedCall(qp_kkt, share_args=self._primary, bind=call.res)
            for call in (self._primary, self._backup)
            if call is not None
        }
        self._nlp: BufferedCall | PiqpStep = self._primary  # the call being tried
        self._rollout = BufferedCall(rollout)
        self.codegen = cg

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
        solvers = [c for c in (self._primary, self._backup) if c is not None]
        for _ in range(1 if self.settings.solver == "ipopt" else 20):
            # a QP solver that fails returns a point off its bounds (qrqp does, from a
            # start inside a safety margin): then the retry's, else stop priming
            for self._nlp in solvers:
                stats = self._solve(self._x, self._lam_x, self._lam_g)
                if self._within_bounds(self._nlp.res["x"]):
                    break
            else:
                self._nlp = self._primary
                return
            res = self._nlp.res
            self._nlp = self._primary
            self._x = res["x"].copy()
            self._lam_x = res["lam_x"].copy()
            self._lam_g = res["lam_g"].copy()
            if stats["success"]:
                return

    def _within_bounds(self, x: Array) -> bool:
        """x is finite and within lbx, ubx to feas_tol."""
        tol, ocp = self.settings.feas_tol, self.ocp
        return bool(
            np.all(np.isfinite(x)) and np.all(x >= ocp.lbx - tol) and np.all(x <= ocp.ubx + tol)
        )

    # --- one step --------------------------------------------------------------------
    def _set_params(self, s0: Array, ref: ReferenceLike, t: float, first: bool) -> None:
        self._params.write(s0, ref, t, self._u_last, first)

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
        return np.array(
            [(np.dot(p - c, p - c) - r**2) / (2.0 * r) for c, r in self._params.obstacles]
        )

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

        sqpmethod's status does not say whether its QP was solved, and feasibility alone
        accepts a step that did nothing or went the wrong way; this evaluates the test of
        the QP's own optimality conditions at the warm start built by
        `qp_check.build_qp_kkt` (the reasoning is there).  One Function call (~40 us).
        """
        dual, primal, step, _t = self._qp_residuals()
        st = self.settings
        return step > 0.0 and dual <= st.qp_tol and primal <= st.feas_tol

    def _qp_residuals(self) -> tuple[float, float, float, float]:
        """(dual, primal, step, t) of the QP test at the point the last solve returned
        (`qp_check.build_qp_kkt`: t is the step length it fitted)."""
        q = self._qp_kkt[id(self._nlp)]
        q()
        r = q.res
        return float(r["dual"][0]), float(r["primal"][0]), float(r["step"][0]), float(r["t"][0])

    def step(self, obs: Observation) -> Command:
        st = self.settings
        obs = self._delay.ahead(obs)  # with a delay: the state its command will act on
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
        first_call: BufferedCall | PiqpStep = self._primary
        second_call: BufferedCall | PiqpStep | None = self._backup
        if self._piqp_first and second_call is not None:
            # qrqp failed on a step just before: likely again (piqp_first is only ever
            # set with a backup)
            first_call, second_call = second_call, first_call
        self._nlp = first_call
        self._qp_rejects = 0
        t0 = time.perf_counter()
        stats = self._solve(x0, lam_x0, lam_g0)
        ok = self._accepted(stats)
        retried = False
        rejected = [] if ok else [self._nlp.res["x"][self.ocp.iu[0]].copy()]
        # a retry is no use once the step has used its time: fall back, counted
        self._timed_out = stats["return_status"] == "Maximum_WallTime_Exceeded" or (
            not ok and time.perf_counter() - t0 > st.step_limit * self.dt
        )
        if not ok and second_call is not None and not self._timed_out:
            self._nlp, retried = second_call, True
            stats = self._solve(x0, lam_x0, lam_g0)
            ok = self._accepted(stats)
            if not ok:
                rejected.append(self._nlp.res["x"][self.ocp.iu[0]].copy())
        self._order_next(ok, retried)
        if ok:
            res = self._nlp.res
            self._x = res["x"].copy()
            self._lam_x = res["lam_x"].copy()
            self._lam_g = res["lam_g"].copy()
            self._failures.succeeded()
            u = np.clip(self._x[self.ocp.iu[0]], self._u_lo, self._u_hi)
        else:
            self._x, self._lam_x, self._lam_g = x0, lam_x0, lam_g0
            status = stats["return_status"]
            self._failures.failed(f"last status {status}", status=status, step=obs.k)
            u = self._fallback_input(s, obs.t, [self._x[self.ocp.iu[0]], *rejected])
        self._u_last = u
        return self._delay.out(Command(u, self._info(stats, ok, retried)))

    def _fallback_input(self, s: Array, t: float, candidates: list[Array]) -> Array:
        """The input of a step whose solves were all rejected.

        The first candidate (the shifted plan's first input) unless another leaves the
        end-effector less deep inside the obstacles' margins one period on (the
        obstacles where their observed velocity takes them, as in the OCP): a rejected
        solve's input, standing still, or the escape (`_escape_input`).  The shifted
        plan was checked at its first node only, so its second may lead inside a margin.
        Clear of every margin, the first candidate, as without obstacles."""
        inputs = [np.clip(u, self._u_lo, self._u_hi) for u in candidates if np.all(np.isfinite(u))]
        if not self.n_obs:
            return inputs[0]
        lim, dt = self.robot.limits, self.dt
        ahead = [
            (o.center + dt * o.velocity, o.detection_radius) for o in self._task.obstacles_at(t)
        ]
        inputs += [np.zeros(self.nu), self._escape_input(s, ahead)]

        def depth(u: Array) -> float:
            p = self.robot.ee_position(nominal_step(lim, s, u, dt))
            return max(max(r - float(np.linalg.norm(p - c)), 0.0) for c, r in ahead)

        depths = [depth(u) for u in inputs]
        return inputs[int(np.argmin(depths))]  # the first of the least deep

    def _escape_input(self, s: Array, ahead: list[tuple[Array, float]]) -> Array:
        """The input that moves the end-effector away from the nearest margin fastest:
        J^T n (n the outward normal, J the end-effector's Jacobian w.r.t. u) scaled until
        its first component reaches its limit."""
        p, J = self.robot.ee_position_jacobian(s)
        c, _ = min(ahead, key=lambda o: float(np.linalg.norm(p - o[0])) - o[1])
        n = (p - c) / max(float(np.linalg.norm(p - c)), 1e-9)
        g = J.T @ n
        room = np.where(g > 0, self._u_hi, -self._u_lo)
        scale = np.min(room / np.maximum(np.abs(g), 1e-12))
        return np.clip(g * scale, self._u_lo, self._u_hi)

    def _order_next(self, ok: bool, retried: bool) -> None:
        """After a step qrqp failed on and PIQP solved, the next `piqp_first` steps
        start with PIQP (the active set keeps changing for a while next to an obstacle,
        and each failed qrqp attempt costs its 5 iterations); a PIQP-first step that is
        rejected hands the order back to qrqp."""
        if self._backup is None:
            return
        by_piqp = ok and self._nlp is self._backup
        if by_piqp and retried:
            self._piqp_first = self.settings.piqp_first
        elif by_piqp:
            self._piqp_first -= 1
        elif retried:
            self._piqp_first = 0

    def _info(self, stats: dict[str, Any], ok: bool, retried: bool) -> dict[str, float]:
        """Per-step info: iterations, success, status, fallback, backup_qp, qp_rejects,
        slack_max (see the package docstring)."""
        status = stats["return_status"]
        info = {
            "iterations": float(stats["iter_count"]),
            "success": float(stats["success"]),
            "status": float(STATUS_CODES.index(status) if status in STATUS_CODES else -1),
            "fallback": 0.0 if ok else 1.0,
            "timed_out": float(self._timed_out),
        }
        if self._backup is not None:
            info["backup_qp"] = float(retried)
            info["piqp"] = float(self._nlp is self._backup)
        if self.settings.solver == "sqp":
            info["qp_rejects"] = float(self._qp_rejects)
        if self.n_obs:
            info["slack_max"] = float(np.max(self._x[self.ocp.isl]))
        return info
