"""`pinv_nullspace`: damped least squares with task priorities and null-space terms.

Jacobian: the end-effector position Jacobian in the plant's input space (Pinocchio's
frame Jacobian composed with the differential-drive map), weighted per input so the
base and the arm share the motion.

Task velocity: reference feed-forward (the secant of the reference over the next
period) plus proportional feedback.

Priorities, highest first:
1. obstacle distance, for each obstacle whose detection sphere R_d = R_o + R_E holds the
   end-effector and which the tracking task would approach: the distance rate is set to
   k_obstacle (R_d - d) >= 0.  The control point is the end-effector itself, so the
   avoidance cannot live in the tracking task's null space; tracking lives in its instead
   and goes on tangentially around the sphere.  A deterministic tie-break (go left of the
   obstacle, seen from above) keeps a minimum tangential speed when the reference points
   straight at the obstacle.
2. end-effector tracking.
3. in the remaining null space: posture (arm towards home) and joint-limit avoidance.

The command is scaled uniformly into the input limits so its direction is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmbench.methods.base import Array, Command, Method, Observation, Settings
from mmbench.methods.null_space_terms import PostureLimitPull
from mmbench.methods.obstacle_geometry import signed_side_direction
from mmbench.methods.reference_grid import ReferenceGrid
from mmbench.methods.task import Task
from mmbench.robots.model import Robot


@dataclass(frozen=True)
class PinvSettings(Settings):
    """Settings of `pinv_nullspace`.

    Attributes:
        kp: Feedback gain [1/s], capped at 1/dt.
        damping: Largest damping lambda of the least squares, reached at singularity.
        sigma_min: Singular value [m] below which damping ramps in.
        w_v, w_omega, w_arm: Input weights (larger = that input moves less).
        k_obstacle: Push-out gain [1/s] inside the detection sphere.
        v_around: Minimum tangential speed [m/s] round an obstacle (tie-break).
        k_posture: Gain [1/s] pulling the arm towards its home posture (null space).
        k_limits: Gain [1/s] of the joint-limit repulsion (null space).
        limit_margin: Fraction of each joint's range where the repulsion acts.
        scale_to_limits: Scale the command uniformly into the input limits (last resort).
        saturate_in_nullspace: Fix a joint that would cross its position limit within dt
            at the limit and re-solve the others.
    """

    kp: float = 20.0
    damping: float = 0.05
    sigma_min: float = 0.02
    w_v: float = 1.0
    w_omega: float = 0.5
    w_arm: float = 1.0
    k_obstacle: float = 5.0
    v_around: float = 0.3
    k_posture: float = 1.0
    k_limits: float = 2.0
    limit_margin: float = 0.1
    scale_to_limits: bool = True
    saturate_in_nullspace: bool = True

    def __post_init__(self) -> None:
        for name in ("kp", "damping", "sigma_min", "w_v", "w_omega", "w_arm", "limit_margin"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be > 0")
        for name in ("k_obstacle", "v_around", "k_posture", "k_limits"):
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
        self.kp = min(st.kp, 1.0 / task.dt)
        w = np.concatenate([[st.w_v, st.w_omega], np.full(robot.n_arm, st.w_arm)])
        self.w_isqrt = 1.0 / np.sqrt(w)
        self.obstacles = [(o.center, o.detection_radius) for o in task.obstacles_at(0.0)]
        lim = robot.limits
        self.pull = PostureLimitPull(
            robot.home, lim.q_lower, lim.q_upper, st.k_posture, st.k_limits, st.limit_margin
        )
        self.eye3 = np.eye(3)
        self.grid = ReferenceGrid(task)
        self._no_fixed = np.zeros(robot.nu, dtype=bool)
        self._zeros = np.zeros(robot.nu)

    def task_velocity(self, obs: Observation, p: Array) -> Array:
        """Secant feed-forward of the reference over the next period plus feedback [m/s]."""
        p_ref, ff = self.grid.pair(obs)
        return ff + self.kp * (p_ref - p)

    def step(self, obs: Observation) -> Command:
        st = self.settings
        s = obs.state
        p, J = self.robot.ee_position_jacobian(s)
        xd = self.task_velocity(obs, p)
        Jw = J * self.w_isqrt  # weighted coordinates: u = w_isqrt * u_w

        rows, rates = [], []
        for c, r_d in self.obstacles:
            diff = p - c
            d = float(np.linalg.norm(diff))
            if d >= r_d or d < 1e-9:
                continue
            n = diff / d
            rate = st.k_obstacle * (r_d - d)
            if n @ xd >= rate:
                continue  # tracking already moves away fast enough
            xt = xd - (n @ xd) * n
            if np.linalg.norm(xt) < st.v_around:
                sb = signed_side_direction(n, xt)
                xd = xd + sb * (st.v_around - max(xt @ sb, 0.0))
            rows.append(n @ J)
            rates.append(rate)

        Jo = np.vstack(rows) if rows else None
        rates_a = np.asarray(rates)
        z = self._secondary(s)
        fixed = self._no_fixed
        u = self._solve(Jw, xd, Jo, rates_a, fixed, self._zeros, z)
        q_next = s[3:] + u[2:] * self.dt
        lim = self.robot.limits
        if st.saturate_in_nullspace and (
            (q_next < lim.q_lower).any() or (q_next > lim.q_upper).any()
        ):
            # Saturation in the null space (Flacco, De Luca & Khatib 2012): a joint that
            # would cross its position limit within dt is fixed at the limit and the
            # others re-solved, so the task goes on with the remaining inputs.
            lo, hi = self._position_bounds(s)
            fixed = fixed.copy()
            u_fix = np.zeros(self.robot.nu)
            for _ in range(self.robot.n_arm):
                over = np.maximum(u - hi, lo - u)
                over[fixed] = 0.0
                if over.max() <= 1e-12:
                    break
                j = int(np.argmax(over))
                fixed[j] = True
                u_fix[j] = min(max(u[j], lo[j]), hi[j])
                u = self._solve(Jw, xd - J @ u_fix, Jo, rates_a, fixed, u_fix, z) + u_fix
        scale = 1.0
        if st.scale_to_limits:
            lim = self.robot.limits
            ratio = np.max(np.maximum(u / lim.u_upper, u / lim.u_lower))
            if ratio > 1.0:
                scale = 1.0 / ratio
                u = u * scale
        return Command(
            u, {"obstacle_active": float(len(rows)), "scale": scale, "fixed": float(fixed.sum())}
        )

    def _solve(
        self,
        Jw: Array,
        xd: Array,
        Jo: Array | None,
        rates: Array,
        fixed: Array,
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

    def _position_bounds(self, s: Array) -> tuple[Array, Array]:
        """Input bounds from the arm's position limits over one period (the base has none).

        Rate limits are left to the uniform scaling, which keeps the command's direction
        and so the obstacle task's priority; a joint at its position limit is fixed."""
        lim = self.robot.limits
        lo, hi = np.full(self.robot.nu, -np.inf), np.full(self.robot.nu, np.inf)
        q = s[3:]
        lo[2:] = np.minimum((lim.q_lower - q) / self.dt, 0.0)
        hi[2:] = np.maximum((lim.q_upper - q) / self.dt, 0.0)
        return lo, hi

    def _secondary(self, s: Array) -> Array:
        """Null-space preference in weighted coordinates: posture pull and joint-limit
        repulsion (acting within `limit_margin` of either limit)."""
        z = np.zeros(self.robot.nu)
        self.pull.rate(s[3:], out=z[2:])
        return z / self.w_isqrt
