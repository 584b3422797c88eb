"""`pinv_nullspace`: damped least squares with task priorities and null-space terms.

Jacobian: the end-effector position Jacobian in the plant's input space (Pinocchio's
frame Jacobian composed with the differential-drive map), weighted per input so the
base and the arm share the motion.

Task velocity: reference feed-forward (the secant of the reference over the next
period) plus proportional feedback.

Priorities, highest first:
1. obstacle distance, for each obstacle within `influence` of its safety sphere
   (d < d_s + influence, d_s = R_o + R_E + margin) that the tracking task would approach
   faster than a velocity damper allows (`common.obstacle_damper.VelocityDamper`, qp_ik's
   too): the distance rate is set to k_obstacle (d_s - d)
   (an approach speed that falls to 0 at the safety sphere, a push out inside it; with
   k_obstacle dt <= 1/2 the distance converges to d_s without crossing it in discrete
   time, up to the curvature of the motion over a period).  The control point is the
   end-effector itself, so the
   avoidance cannot live in the tracking task's null space; tracking lives in its instead
   and goes on tangentially around the sphere.  A deterministic tie-break (go left of the
   obstacle, seen from above) keeps a minimum tangential speed when the reference points
   straight at the obstacle (`common.obstacle_damper.top_up_along_side`).  A moving obstacle is read each step (at the step's time)
   and the rate is relative to it: its own approach speed n^T v_o is added.
2. end-effector tracking.
3. in the remaining null space: posture (arm towards home) and joint-limit avoidance.

Limits (saturation in the null space, Flacco, De Luca & Khatib 2012): an input that
would leave its bounds (its rate limit, and for an arm joint the position limit reached
within dt) is fixed at the bound and the task re-solved with the others, one input at a
time, most violating (relative to its range) first, so where the limits allow a solution
it tracks as if unconstrained.  Only when the fixed inputs leave none that can help is the command
scaled uniformly into the limits (its direction kept: the obstacle task's priority).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mmbench.methods.base import Array, Command, Method, Observation, Settings
from mmbench.methods.common.delay import DelayCompensation, check_delay_steps
from mmbench.methods.common.null_space_terms import PostureLimitPull
from mmbench.methods.common.obstacle_damper import VelocityDamper, top_up_along_side
from mmbench.methods.common.reference_grid import ReferenceGrid
from mmbench.methods.pinv_data import StepData
from mmbench.methods.task import Task
from mmbench.robots.model import Robot

BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class PinvSettings(Settings):
    """Settings of `pinv_nullspace`.

    Attributes:
        kp: Feedback gain [1/s], capped at 1/dt.
        damping: Largest damping lambda of the least squares, reached at singularity.
        sigma_min: Singular value [m] below which damping ramps in.
        w_v, w_omega, w_arm: Input weights (larger = that input moves less).
        k_obstacle: Damper gain [1/s]: allowed approach speed k_obstacle (d - d_s) outside
            the safety sphere, push-out speed inside; capped at 0.5 / dt.
        influence: How far outside the safety sphere [m] the obstacle task acts.
        margin: Extra safety distance [m] added to R_o + R_E.
        v_around: Minimum tangential speed [m/s] round an obstacle (tie-break).
        k_posture: Gain [1/s] pulling the arm towards its home posture (null space).
        k_limits: Gain [1/s] of the joint-limit repulsion (null space).
        limit_margin: Fraction of each joint's range where the repulsion acts.
        scale_to_limits: Scale the command uniformly into the input limits (last resort).
        saturate_in_nullspace: Fix an input that would leave its rate limit (or, for an
            arm joint, cross its position limit within dt) at the bound and re-solve the
            others (SNS).
        codegen: Compile the common step (`pinv_data`) to C (false, or no C compiler:
            CasADi's virtual machine, the same values, slower).
        delay_steps: The actuation delay the method assumes [control periods]: it plans
            from the state its commands in flight lead to (`common.delay`); 0 = none.
    """

    kp: float = 20.0
    damping: float = 0.05
    sigma_min: float = 0.02
    w_v: float = 1.0
    w_omega: float = 0.5
    w_arm: float = 1.0
    k_obstacle: float = 5.0
    influence: float = 0.1
    margin: float = 0.002
    v_around: float = 0.3
    k_posture: float = 1.0
    k_limits: float = 20.0  # as qp_ik: at 2/s TIAGo's arm reached three limits (4.1 mm off)
    limit_margin: float = 0.1
    scale_to_limits: bool = True
    saturate_in_nullspace: bool = True
    codegen: bool = True
    delay_steps: int = 0

    def __post_init__(self) -> None:
        check_delay_steps(self.delay_steps)
        for name in ("kp", "damping", "sigma_min", "w_v", "w_omega", "w_arm", "limit_margin"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be > 0")
        for name in ("k_obstacle", "v_around", "k_posture", "k_limits", "influence", "margin"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be >= 0")


def damping2(smin2: float, damping: float, sigma_min: float) -> float:
    """lambda^2 from the squared smallest singular value: 0 above sigma_min, rising to
    damping^2 at a singularity (Nakamura & Hanafusa)."""
    if smin2 >= sigma_min**2:
        return 0.0
    return damping**2 * (1.0 - smin2 / sigma_min**2)


def damped_pinv_nullspace(A: Array, damping: float, sigma_min: float) -> tuple[Array, Array]:
    """Damped least-squares inverse of A (m x n) and the projector onto its null space,
    from one SVD.

    The damping lambda is 0 while the smallest singular value exceeds `sigma_min` and
    rises to `damping` as it goes to 0 (Nakamura & Hanafusa); the projector
    I - V_r V_r^T drops directions whose singular value is below 1e-6 of the largest.
    """
    U, sv, Vt = np.linalg.svd(A, full_matrices=False)
    m = A.shape[0]
    smin = sv[-1] if sv.size == m else 0.0
    lam2 = damping2(smin**2, damping, sigma_min)
    inv = (Vt.T * (sv / (sv**2 + lam2 + 1e-300))) @ U.T
    Vr = Vt[sv > 1e-6 * max(sv[0], 1e-300)]
    return inv, np.eye(A.shape[1]) - Vr.T @ Vr


class PinvNullspace(Method):
    Settings = PinvSettings

    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        st = self.settings
        self.robot = robot
        self.dt = task.dt
        self._delay = DelayCompensation(st.delay_steps, robot, task.dt)
        self.kp = min(st.kp, 1.0 / task.dt)
        self.nb = nb = robot.n_base  # (v, omega) or (vx, vy, omega): w_v weighs vx and vy
        w = np.concatenate([[st.w_v] * (nb - 1), [st.w_omega], np.full(robot.n_arm, st.w_arm)])
        self.w_isqrt = 1.0 / np.sqrt(w)
        # (centre, safety distance d_s, velocity or None) of each obstacle: standing ones
        # once here, moving ones read again each step (`_obstacles_now`)
        self.obstacles: list[tuple[Array, float, Array | None]] = [
            (o.center, o.detection_radius + st.margin, None) for o in task.obstacles_at(0.0)
        ]
        self.damper = VelocityDamper(st.k_obstacle, st.influence, task.dt)
        self.task = task
        self.moving = task.moving_obstacles  # then read the obstacles each step
        lim = robot.limits
        self.pull = PostureLimitPull(
            robot.home, lim.q_lower, lim.q_upper, st.k_posture, st.k_limits, st.limit_margin
        )
        self.eye3 = np.eye(3)
        self.grid = ReferenceGrid(task)
        self._no_fixed = np.zeros(robot.nu, dtype=bool)
        self._zeros = np.zeros(robot.nu)
        # the compiled step reads these: where the obstacles are, and how near is near
        self._centres = np.array([c for c, _, _ in self.obstacles], dtype=float).reshape(-1, 3)
        attend = np.array([d_s + st.influence for _, d_s, _ in self.obstacles], dtype=float)
        self.data = StepData(
            robot,
            self.kp,
            self.dt,
            self.w_isqrt,
            st.damping,
            st.sigma_min,
            self.pull,
            st.codegen,
            self._centres,
            attend,
        )

    def step(self, obs: Observation) -> Command:
        st = self.settings
        obs = self._delay.ahead(obs)  # with a delay: the state its command will act on
        s = obs.state
        data = self.data
        p_ref, ff = self.grid.pair(obs)
        obstacles = self.obstacles
        if self.moving:
            obstacles = self._obstacles_now(obs.t)
            for o, (c, _, _) in enumerate(obstacles):
                self._centres[o] = c  # what the compiled step reads
        data.eval(s, p_ref, ff)  # p, J, the task velocity xd and the common step's u
        p, J = data.p, data.J
        # (n, rate) of every obstacle within its influence distance (none when `far`)
        near = [] if data.far[0] else self._near(p, obstacles)
        if not near and data.inside[0]:
            # no obstacle task and no bound crossed: the common step is the answer (and
            # inside the bounds it is inside the limits: no scaling)
            info = {"obstacle_active": 0.0, "scale": 1.0, "fixed": 0.0}
            return self._delay.out(Command(data.u.copy(), info))
        xd = data.xd.copy()
        # an obstacle's task is active when the motion would approach it faster than its
        # damper allows: first judged on the tracking velocity, then on the command
        active = [i for i, (n, rate) in enumerate(near) if n @ xd < rate]
        for _ in range(len(near) + 1):
            xd_a = self._tie_break(xd, [near[i][0] for i in active])
            u, u_free, fixed, rows = self._command(s, J, xd_a, near, active)
            v = J @ u  # the end-effector velocity the command gives
            late = [
                i for i, (n, rate) in enumerate(near) if i not in active and n @ v < rate - 1e-9
            ]
            if not late:
                break
            active += late
        # the damper must hold for what is applied: where the fixed inputs leave too few
        # to keep it, the prioritised solution scaled uniformly keeps its direction
        if any(n @ v < min(rate, 0.0) - 1e-9 for n, rate in near):
            u, fixed = u_free, self._no_fixed
        scale = 1.0
        if st.scale_to_limits:
            lim = self.robot.limits
            ratio = np.max(np.maximum(u / lim.u_upper, u / lim.u_lower))
            if ratio > 1.0:
                scale = 1.0 / ratio
                u = u * scale
        info = {"obstacle_active": float(rows), "scale": scale, "fixed": float(fixed.sum())}
        return self._delay.out(Command(u, info))

    def _obstacles_now(self, t: float) -> list[tuple[Array, float, Array | None]]:
        """The obstacles as they are at t [s]: centre, d_s and velocity."""
        margin = self.settings.margin
        return [
            (o.center, o.detection_radius + margin, o.velocity) for o in self.task.obstacles_at(t)
        ]

    def _near(
        self, p: Array, obstacles: list[tuple[Array, float, Array | None]]
    ) -> list[tuple[Array, float]]:
        """(n, rate) of each obstacle within `influence` of its safety sphere: the unit
        vector from its centre, and the damper's distance rate k (d_s - d), relative to a
        moving obstacle (its own approach speed n^T v_o added)."""
        out = []
        damper = self.damper
        for c, d_s, v_o in obstacles:
            near = damper.near(p, c, d_s)
            if near is not None:
                n, d = near
                rate = damper.rate(d, d_s)
                if v_o is not None:
                    rate += damper.feed_forward(n, v_o)
                out.append((n, rate))
        return out

    def _tie_break(self, xd: Array, normals: list[Array]) -> Array:
        """A minimum tangential speed round each active obstacle (go left of it, seen
        from above, when the reference points straight at it)."""
        v = self.settings.v_around
        for n in normals:
            xd = top_up_along_side(xd, n, v)
        return xd

    def _command(
        self, s: Array, J: Array, xd: Array, near: list[tuple[Array, float]], active: list[int]
    ) -> tuple[Array, Array, BoolArray, int]:
        """(u with saturation in the null space, u without, the fixed inputs, the number
        of obstacle rows)."""
        st = self.settings
        Jw = J * self.w_isqrt  # weighted coordinates: u = w_isqrt * u_w
        Jo = np.vstack([near[i][0] @ J for i in active]) if active else None
        rates = np.asarray([near[i][1] for i in active])
        z = self._secondary(s)
        fixed = self._no_fixed
        u = u_free = self._solve(Jw, xd, Jo, rates, fixed, self._zeros, z)
        lo, hi = self._bounds(s)
        if st.saturate_in_nullspace and ((u < lo).any() or (u > hi).any()):
            # Saturation in the null space (Flacco, De Luca & Khatib 2012): an input that
            # would leave its bounds is fixed at the bound and the others re-solved, so
            # the task goes on with the remaining inputs.
            fixed = fixed.copy()
            u_fix = np.zeros(self.robot.nu)
            span = self.robot.limits.u_upper - self.robot.limits.u_lower
            for _ in range(self.robot.nu):
                over = np.maximum(u - hi, lo - u) / span  # most violating, relatively
                over[fixed] = 0.0
                if over.max() <= 1e-12:
                    break
                j = int(np.argmax(over))
                fixed[j] = True
                u_fix[j] = min(max(u[j], lo[j]), hi[j])
                u = self._solve(Jw, xd - J @ u_fix, Jo, rates, fixed, u_fix, z) + u_fix
        return u, u_free, fixed, len(active)

    def _solve(
        self,
        Jw: Array,
        xd: Array,
        Jo: Array | None,
        rates: Array,
        fixed: BoolArray,
        u_fix: Array,
        z: Array,
    ) -> Array:
        """The task-priority solution on the free inputs (weighted coordinates inside)."""
        st = self.settings
        w = self.w_isqrt
        if fixed.any():
            Jw = Jw.copy()
            Jw[:, fixed] = 0.0
            z = np.where(fixed, 0.0, z)  # e_j of a fixed input lies in every null space
        if Jo is None:
            # the common step: uw = z + Jw^T (Jw Jw^T + lambda^2 I)^-1 (xd - Jw z), i.e.
            # J^+ xd + (I - J^+ J) z without forming the projector (exact for lambda = 0)
            M = Jw @ Jw.T
            smin2 = max(float(np.linalg.eigvalsh(M)[0]), 0.0)
            lam2 = damping2(smin2, st.damping, st.sigma_min)
            y = np.linalg.solve(M + (lam2 + 1e-12) * self.eye3, xd - Jw @ z)
            return (z + Jw.T @ y) * w
        Jo_w = Jo * w
        Jo_w[:, fixed] = 0.0
        Jo_p, N = damped_pinv_nullspace(Jo_w, st.damping, st.sigma_min)
        uw = Jo_p @ (rates - Jo @ u_fix)
        A = Jw @ N
        A_p, NA = damped_pinv_nullspace(A, st.damping, st.sigma_min)
        uw = uw + A_p @ (xd - Jw @ uw)
        N = N @ NA  # N projects onto null(Jo) and NA onto null(Jw N): both
        uw = uw + N @ z
        return uw * w

    def _bounds(self, s: Array) -> tuple[Array, Array]:
        """Input bounds: the rate limits, and for the arm the position limits reached over
        one period (a joint already past one may only move back)."""
        lim = self.robot.limits
        lo, hi = lim.u_lower.copy(), lim.u_upper.copy()
        q = s[3:]
        nb = self.nb
        lo[nb:] = np.maximum(lo[nb:], np.minimum((lim.q_lower - q) / self.dt, 0.0))
        hi[nb:] = np.minimum(hi[nb:], np.maximum((lim.q_upper - q) / self.dt, 0.0))
        return lo, hi

    def _secondary(self, s: Array) -> Array:
        """Null-space preference in weighted coordinates: posture pull and joint-limit
        repulsion (acting within `limit_margin` of either limit)."""
        z = np.zeros(self.robot.nu)
        self.pull.rate(s[3:], out=z[self.nb :])
        return z / self.w_isqrt
