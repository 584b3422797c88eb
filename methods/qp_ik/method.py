"""`qp_ik`: QP differential IK in the plant's input space with hard obstacle dampers.

Decision variable z = [u, sigma]: the plant's input u = [v, omega, arm joint rates] (so the
base's no-slip constraint holds by construction: there is no sideways velocity to solve
for) and a tracking slack sigma [m/s] in the world frame.  The QP, at state s:

    minimise   1/2 |sigma|^2 + 1/2 reg sum_i w_i u_i^2 + 1/2 w_posture |qdot - qdot_2|^2
    subject to J u - sigma = xd                                     (tracking, soft via sigma)
               u_lower <= u <= u_upper, joint limits as rate bounds over dt     (hard)
               n_o^T J u >= -k (d_o - d_s,o) + c_o / dt   for every obstacle o with d_o < d_i,o

J is the end-effector position Jacobian w.r.t. u, xd the task velocity (the secant of the
reference over the next period plus proportional feedback), and qdot_2 the secondary arm
rate: k_posture (home - q) plus a joint-limit repulsion k_limits (clip(q, lo_e, hi_e) - q) /
edge that acts only within `limit_margin` of a joint's range (edge = margin x range).
Without it a redundant arm (TIAGo) rides its joints into their limits, the hard rate bounds
then freeze them and the end-effector loses directions it needs.
The slack is on tracking only; safety has none.  Without active obstacle rows and with
w_posture = 0 the answer is the damped least-squares solution
u = W^-1 J^T (J W^-1 J^T + reg I)^-1 xd.

Obstacle rows (velocity dampers, `common.obstacle_damper.VelocityDamper`, the damper
`pinv_nullspace` uses too).  d = |p - c| is the end-effector-centre distance, d_s =
R_o + R_E the safety distance, n = (p - c) / d, d_i = d_s + influence.  The rate
k = xi / influence is capped at 0.5 / dt so that the damper also holds in discrete time:
d(t + dt) - d_s >= (1 - k dt) (d - d_s) for a straight end-effector displacement J u dt,
and the linear bound errs on the safe side there because the distance to a point is convex
(|p + delta - c| >= d + n^T delta).  What can still bite is the curvature of the real
motion over one period (the base drives an arc, the arm rotates): a second-order error,
0.1 mm at dt = 0.01 s but ~25x more at dt = 0.05 s.  The correction c_o is the amount by
which last period's linear prediction of d_o overestimated the distance reached (a one-step
disturbance observer, never negative), so a persistent curvature error is cancelled instead
of accumulating into the safety margin.  Outside the safety sphere the corrected bound is
capped at 0 (hold the distance): u = 0 then meets every row, so the QP (whose tracking is
soft) is feasible whenever the end-effector is outside all safety spheres.

A moving obstacle (centre c(t), velocity v_o, read at the step's time: never ahead) is
read every step, and its damper is on the distance rate relative to it,
n^T (J u - v_o) >= the bound above: the feed-forward n^T v_o is added to the row's bound
(after the cap, so the end-effector backs off an obstacle that comes at it) and to the
observer's prediction.  A standing obstacle has v_o = 0: the rows are as before.

Tie-break: when the reference drives the end-effector straight at an obstacle, the
projection onto the damper half-space has no tangential component and the end-effector
would stop in front of it.  Inside the influence distance, while approaching, the task
velocity gets a tangential bias of (v_around - |xd_t|) along z x n (or its opposite if xd_t
already leans that way), so it fades out continuously as the natural tangential speed grows
(`common.obstacle_damper.tangential_bias`; its side is the one every IK method takes).

Unconstrained first (`unconstrained_first`).  With the slack substituted, the QP is
min 1/2 u^T H u + f^T u over u (`qp_ik.data`), and H u = -f (solved in the compiled step
data, exactly) is its optimum whenever that point meets every bound and obstacle row: the
step returns it without calling the solver, which it would have returned too, to its
tolerance.  That is the common step far from obstacles and limits; the solver is called
when a constraint is active (or the tie-break moved xd), and an OSQP call after such
steps is warm-started from the last of them.

Solving (`qp_ik.backends`).  `solver = "osqp"` and `"daqp"` call the solver's own API,
set up once in `reset` and warm- (OSQP) or hot-started (DAQP's working set) each step;
DAQP solves the problem condensed to u.  Any other name is a qpsolvers backend called
through `qpsolvers.solve_problem` on the dense problem.  A solve whose status is not
"solved" makes the step fall back to u = 0 (for this kinematic plant the one input
certain to keep every constraint: nothing moves, so no distance shrinks and no joint
leaves its range; the previous command scaled down could be the very motion that was
approaching the obstacle); `max_failures` in a row end the run with `solver_failure`.
"""

from __future__ import annotations

import math

import numpy as np

from mmbench.methods.base import Array, Command, Method, Observation
from mmbench.methods.common.delay import DelayCompensation
from mmbench.methods.common.null_space_terms import PostureLimitPull
from mmbench.methods.common.obstacle_damper import VelocityDamper, tangential_bias
from mmbench.methods.common.qp import QpResult, QpStatus
from mmbench.methods.common.reference_grid import ReferenceGrid
from mmbench.methods.failures import FailureCounter
from mmbench.methods.qp_ik.backends import INF, IkProblem, make_backend
from mmbench.methods.qp_ik.data import StepData
from mmbench.methods.qp_ik.settings import QpIkSettings
from mmbench.methods.task import Task
from mmbench.robots.model import Robot


class QpIk(Method):
    """QP differential IK; see the module docstring for the problem."""

    Settings = QpIkSettings

    # --- setup ---------------------------------------------------------------------
    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        st = self.settings
        self.robot = robot
        self.dt = dt = task.dt
        self._delay = DelayCompensation(st.delay_steps, robot, dt)
        self.kp = min(st.kp, 1.0 / dt)
        nu = self.nu = robot.nu
        centers, r_d = task.obstacle_arrays(0.0)
        m = self.m = len(r_d)
        self.n = nu + 3
        self.rows = 3 + nu + m
        self.r_obs = 3 + nu  # first obstacle row

        # obstacles: centres (m, 3), safety and influence distances
        self.centers = centers
        self.d_s = r_d + st.margin
        self.d_i = self.d_s + st.influence
        # k = xi / influence: the approach speed xi at the influence distance
        self.damper = VelocityDamper(st.xi / st.influence, st.influence, dt)
        self.d_pred = np.full(m, np.nan)  # last step's linear prediction of each distance
        self.task = task
        self.moving = task.moving_obstacles  # then read the obstacles each step
        self.v_obs = np.zeros((m, 3))
        self.pred_k = -2  # the step that made d_pred

        lim = robot.limits
        self.u_lo, self.u_hi = lim.u_lower.copy(), lim.u_upper.copy()
        self.q_lo, self.q_hi = lim.q_lower.copy(), lim.q_upper.copy()
        self.home = robot.home.copy()

        self._lay_out(robot, task)

    def _lay_out(self, robot: Robot, task: Task) -> None:
        """The dense problem, its views for the compiled step, and the backend on it."""
        st, dt, nu, n, rows, m = self.settings, self.dt, self.nu, self.n, self.rows, self.m
        # the dense problem, filled in place by `build`
        nb = robot.n_base  # base inputs: (v, omega) or (vx, vy, omega); w_v weighs vx, vy
        w = np.concatenate([[st.w_v] * (nb - 1), [st.w_omega], np.full(robot.n_arm, st.w_arm)])
        self.P_diag = np.concatenate([st.reg * w, np.ones(3)])
        self.P_diag[nb:nu] += st.w_posture
        self.q_lin = np.zeros(n)
        self.A = np.zeros((rows, n), order="F")
        self.A[0:3, nu:] = -np.eye(3)
        self.A[3 : 3 + nu, :nu] = np.eye(nu)
        self.l = np.full(rows, -INF)
        self.u = np.full(rows, INF)
        self.active = np.zeros(m, dtype=bool)
        self.n_active = 0  # active.sum(), kept by `build` (numpy's any() costs ~1 us)
        self.failures = FailureCounter(st.max_failures, st.solver)

        self.grid = ReferenceGrid(task)
        nb = nu - robot.n_arm  # base inputs
        # the base's input bounds never change; the arm's are set per step
        self.l[3 : 3 + nb], self.u[3 : 3 + nb] = self.u_lo[:nb], self.u_hi[:nb]
        self._u_box_lo = self.l[3 : 3 + nu]
        self._u_box_hi = self.u[3 : 3 + nu]
        self._A_J = self.A[0:3, :nu]
        self._xd_lo, self._xd_hi = self.l[0:3], self.u[0:3]
        self._arm_lo, self._arm_hi = self.l[3 + nb : 3 + nu], self.u[3 + nb : 3 + nu]
        self._q_lin_arm = self.q_lin[nb:nu]
        pull = PostureLimitPull(
            self.home,
            self.q_lo,
            self.q_hi,
            st.k_posture,
            st.k_limits,
            st.limit_margin,
            scale=-st.w_posture,  # q_lin's arm part is -w_posture qdot_2
        )
        # xd, the arm's rate bounds and the posture term land in the QP's own arrays
        into = {
            "xd": self._xd_lo,
            "xd_u": self._xd_hi,
            "arm_lo": self._arm_lo,
            "arm_hi": self._arm_hi,
            "q_arm": self._q_lin_arm,
        }
        self.data = StepData(
            robot, self.kp, dt, self.P_diag[:nu], pull, st.codegen, into, self.centers, self.d_i
        )
        self.xd_changed = False  # the tie-break moved xd (l[0:3]) this step
        self._z = np.zeros(n)  # [u, sigma] of an unconstrained-first step
        self.free_step = False  # this step's answer is that (`solve`)
        # its result: the optimum, found without a solver (no code, no iterations)
        self._free = QpResult(self._z, QpStatus.SOLVED, math.nan, 0.0)

        # the problem the backend solves: views of the arrays above, refilled by `build`
        self.problem = IkProblem(
            P=np.diag(self.P_diag),
            q=self.q_lin,
            A=self.A,
            l=self.l,
            u=self.u,
            nu=nu,
            n_obs=m,
            active=self.active,
            J=self._A_J,
            xd=self._xd_lo,
            H=self.data.H,
            f=self.data.f,
        )
        self._backend = make_backend(st.solver, self.problem, st.eps, st.polish, st.max_iter)

    # --- the problem ---------------------------------------------------------------
    def build(self, obs: Observation) -> Array:
        """Fill the dense QP (self.P_diag, q_lin, A, l, u) for this step; return p [m].

        The arrays are reused: valid until the next call.
        """
        st = self.settings
        nu, dt = self.nu, self.dt
        data = self.data
        p_ref, ff = self.grid.pair(obs)
        if self.moving:
            self._observe_obstacles(obs.t)  # (self.centers: the compiled step reads them)
        data.eval(obs.state, p_ref, ff)
        p, J = data.p, data.J
        xd = self._xd_lo  # data.xd: the tracking rows' lower bound, the task velocity
        self.xd_changed = False

        A, lo = self.A, self.l
        # the observer needs last step's prediction, made from the previous state
        correct = st.correct_linearisation and obs.k == self.pred_k + 1
        far = data.far[0]  # no obstacle within its influence distance: every row off
        if far and self.n_active:
            self.active[:] = False
            lo[self.r_obs :] = -INF
        self.n_active = 0
        damper = self.damper
        for o in range(0 if far else self.m):
            r = self.r_obs + o
            near = damper.near(p, self.centers[o], self.d_s[o])
            if near is None:
                self.active[o] = False
                lo[r] = -INF
                continue
            n, d = near
            row = n @ J
            A[r, :nu] = row
            bound = damper.rate(d, self.d_s[o])
            if correct and self.active[o]:
                bound += max(self.d_pred[o] - d, 0.0) / dt
                if d >= self.d_s[o]:
                    # outside the safety sphere never demand more than holding still: u = 0
                    # then stays feasible, so the QP can only be infeasible from inside one
                    bound = min(bound, 0.0)
            lo[r] = bound
            self.active[o] = True
            self.n_active += 1
            self.d_pred[o] = d  # completed with dt * row @ u after the solve
            if self.moving:
                self._relative_to_moving(o, r, n)
            bias = tangential_bias(xd, n, st.v_around)
            if bias is not None:
                xd += bias
                self.xd_changed = True

        self._A_J[:] = J
        if self.xd_changed:
            self._xd_hi[:] = xd
            # the condensed problem's f = q_u - J^T xd again, for the moved xd
            f = data.f
            np.matmul(self._A_J.T, xd, out=f)
            np.subtract(self.q_lin[:nu], f, out=f)
        return p

    def _relative_to_moving(self, o: int, r: int, n: Array) -> None:
        """Obstacle o's row r on the distance rate relative to it: its own approach speed
        n^T v_o added to the bound and taken from the predicted distance."""
        ff = self.damper.feed_forward(n, self.v_obs[o])
        self.l[r] += ff
        self.d_pred[o] -= self.dt * ff

    def _observe_obstacles(self, t: float) -> None:
        """The moving obstacles' centres and velocities now, at t [s]."""
        for o, now in enumerate(self.task.obstacles_at(t)):
            self.centers[o] = now.center
            self.v_obs[o] = now.velocity

    # --- solving -------------------------------------------------------------------
    def solve(self) -> QpResult:
        """Solve the problem `build` filled (`self.problem`).  Without a solver call (the
        unconstrained optimum, `free_step`) the result has code NaN and 0 iterations; its
        x is valid until the next call."""
        self.free_step = self.settings.unconstrained_first and self._free_is_feasible()
        if self.free_step:
            z, nu = self._z, self.nu
            z[:nu] = self.data.u_free
            np.matmul(self._A_J, z[:nu], out=z[nu:])
            z[nu:] -= self._xd_lo  # sigma = J u - xd
            self._backend.skipped(z)
            return self._free
        return self._backend.solve(self.problem)

    def _free_is_feasible(self) -> bool:
        """Whether the unconstrained optimum of this step's QP meets all its rows."""
        if self.xd_changed or not self.data.inside[0]:
            return False  # (the tie-break moved xd: u_free is another problem's)
        if self.n_active:
            rows = self.r_obs + np.flatnonzero(self.active)
            return bool((self.A[rows, : self.nu] @ self.data.u_free >= self.l[rows]).all())
        return True

    def step(self, obs: Observation) -> Command:
        obs = self._delay.ahead(obs)  # with a delay: where its command will act
        self.build(obs)
        res = self.solve()
        z = res.x
        if z is None:
            detail = f"last status {res.code:g}"
            self.failures.failed(detail, status=res.status.value, code=res.code, step=obs.k)
            u = np.zeros(self.nu)  # holds still: safe for this plant (module docstring)
            self.pred_k = -2  # no prediction to correct against after a fallback
            return self._delay.out(Command(u, self._info(res, 1.0, 0.0)))
        self.failures.succeeded()
        if self.free_step:  # the unconstrained optimum: inside the bounds already
            u = z[: self.nu].copy()
        else:
            # the solver meets the bounds to its tolerance; clip so the plant does not
            # record a 1e-7 excess as saturation
            u = np.minimum(np.maximum(z[: self.nu], self._u_box_lo), self._u_box_hi)
        n_active = float(self.n_active)
        if self.n_active:
            # complete the prediction d(t + dt) ~ d + dt n^T J u for the observer
            act = self.active
            self.d_pred[act] += self.dt * (self.A[self.r_obs :][act, : self.nu] @ u)
            self.pred_k = obs.k
        return self._delay.out(Command(u, self._info(res, 0.0, n_active)))

    @staticmethod
    def _info(res: QpResult, fallback: float, active: float) -> dict[str, float]:
        """The trace's extras: qp_status (`QpStatus.code`: 0 solved), solver_code (the
        solver's own code, NaN without a solver call), iterations, fallback, active."""
        return {
            "fallback": fallback,
            "qp_status": res.status.code,
            "solver_code": res.code,
            "iterations": res.iterations,
            "active": active,
        }
