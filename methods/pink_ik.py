"""`pink_ik`: Pink (pin-pink) differential IK as a peer, on the same robot and plant.

Pink solves, at each step, the QP of its `solve_ik` over the displacement dq in the
Pinocchio model's tangent space (planar base: body-frame [vx, vy, wz], then the arm):

- a `FrameTask` on the end-effector frame, position cost 1, orientation cost 0, whose
  target is the reference at t + dt (Pink's task gain 1 is dead-beat: it aims to reach the
  target in one period);
- a `PostureTask` pulling the arm towards the robot's home posture (Pink leaves the root
  joint out of it), weighted like `qp_ik`'s posture term;
- limits: Pink's `ConfigurationLimit` (arm joint ranges), `VelocityLimit` (the arm's rate
  limits and the base's v_max and omega_max), and `NoSidewaysLimit` below, which forbids
  the base's body-frame sideways velocity vy (Pink's planar base would otherwise slide);
- obstacles: Pink's own `BodySphericalBarrier` between the end-effector frame and a fixed
  frame added at each obstacle's centre (a copy of the model, not the shared one), with
  d_min = R_o + R_E: a control-barrier inequality on h = |p - c|^2 - d_min^2,
  dh/dt >= -gain h / (1 + |h|).  Pink has no tie-break: on an obstacle dead on the path the
  end-effector can stall in front of it, and that is recorded, not patched.  A moving
  obstacle's frame is moved to its centre now at each step.  Pink's barrier treats the
  frame as fixed to the world (its dh/dt has no term for the frame's own motion) and
  caches h and its Jacobian keyed on q alone, so `MovingSphereBarrier` (a subclass
  through Pink's Barrier API) adds the observed velocity's term -2 (p - c)^T v_o and
  evaluates h afresh each step (`obstacle_velocity`, default on; off is Pink's stock
  barrier).

The velocity it returns is mapped to the plant's input u = [vx, wz, arm rates]; with vy
forced to 0 this mapping loses nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pink
import pinocchio as pin
import qpsolvers
from pink.barriers import BodySphericalBarrier
from pink.exceptions import NoSolutionFound
from pink.limits import ConfigurationLimit, Limit, VelocityLimit
from pink.tasks import FrameTask, PostureTask

from mmbench.methods.base import Array, Command, Method, Observation, Settings
from mmbench.methods.common.reference_grid import ReferenceGrid
from mmbench.methods.failures import FailureCounter
from mmbench.methods.task import Task
from mmbench.robots.model import Limits, Robot


@dataclass(frozen=True)
class PinkIkSettings(Settings):
    """Settings of `pink_ik`.

    Attributes:
        solver: qpsolvers backend Pink calls (DAQP: exact and the fastest on these QPs).
        damping: Pink's Tikhonov damping on dq (same role and units as `qp_ik`'s reg).
        posture_cost: Cost of the posture task (sqrt of `qp_ik`'s w_posture).
        k_posture: Rate [1/s] of the posture pull; Pink's task gain is k_posture * dt.
        barrier_gain: Gain of the obstacle barriers (5 matches `qp_ik`'s damper rate).
        obstacles: Add the obstacle barriers (false: Pink without obstacle avoidance).
        obstacle_velocity: Put each obstacle's observed velocity into its barrier
            (`MovingSphereBarrier`; false: Pink's stock `BodySphericalBarrier`, which
            takes the obstacle for standing still).
        max_failures: Consecutive failed solves that end the run as `solver_failure`.
    """

    solver: str = "daqp"
    damping: float = 1e-4
    posture_cost: float = 0.0316
    k_posture: float = 1.0
    barrier_gain: float = 5.0
    obstacles: bool = True
    obstacle_velocity: bool = True
    max_failures: int = 5

    def __post_init__(self) -> None:
        if self.solver not in qpsolvers.available_solvers:
            raise ValueError(
                f"solver = {self.solver!r}: allowed: an installed qpsolvers backend "
                f"({', '.join(sorted(qpsolvers.available_solvers))})"
            )
        for name in ("damping", "barrier_gain"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be > 0")
        for name in ("posture_cost", "k_posture"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be >= 0")
        if self.max_failures < 1:
            raise ValueError("max_failures must be >= 1")


class NoSidewaysLimit(Limit):
    """Pink limit vy = 0 for a planar root joint (body-frame sideways velocity).

    Written as the two inequalities e_vy^T dq <= 0 and -e_vy^T dq <= 0, since Pink's
    limits are inequalities G dq <= h.

    Attributes:
        index: Tangent index of vy.
    """

    def __init__(self, model: pin.Model) -> None:
        jid = model.getJointId("root_joint")
        self.index = model.joints[jid].idx_v + 1
        G = np.zeros((2, model.nv))
        G[0, self.index], G[1, self.index] = 1.0, -1.0
        self.G = G
        self.h = np.zeros(2)

    def compute_qp_inequalities(
        self, configuration: pink.Configuration, dt: float
    ) -> tuple[Array, Array]:
        return self.G, self.h


class MovingSphereBarrier(BodySphericalBarrier):
    """Pink's `BodySphericalBarrier` between the end-effector and an obstacle's frame,
    with the obstacle's own motion in its rate condition.

    With h = |p - c|^2 - d_min^2, p the end-effector and c the obstacle's centre moving at
    v_o, dh/dt = J_h q_dot - 2 (p - c)^T v_o.  Pink's condition J_h q_dot >= -gain a(h),
    a(h) = h / (1 + |h|) its class-K function, in its G dq <= h form
    -J_h dq / dt <= gain a(h), becomes -J_h dq / dt <= gain a(h) - 2 (p - c)^T v_o.
    h and J_h are evaluated afresh at each call: the parent caches them keyed on q, which
    misses a frame moved while q stays within np.allclose of the last one.

    Attributes:
        velocity: v_o [m/s], world frame, set by the method each step.
    """

    def __init__(self, frames: tuple[str, str], d_min: float, gain: float) -> None:
        super().__init__(frames, d_min=d_min, gain=gain, safe_displacement_gain=0.0)
        self.velocity = np.zeros(3)

    def compute_qp_objective(self, configuration: pink.Configuration) -> tuple[Array, Array]:
        """No safe-displacement cost (its gain is 0): Pink's zeros, without the parent's
        evaluation of h and J_h for its cache, which `compute_qp_inequalities` makes."""
        nv = configuration.model.nv
        return np.zeros((nv, nv)), np.zeros(nv)

    def compute_qp_inequalities(
        self, configuration: pink.Configuration, dt: float = 1e-3
    ) -> tuple[Array, Array]:
        p = configuration.get_transform_frame_to_world(self.frames[0]).translation
        c = configuration.get_transform_frame_to_world(self.frames[1]).translation
        d = p - c
        value = np.array([d.dot(d) - self.d_min**2])  # `compute_barrier`, its frames read once
        G = -self.compute_jacobian(configuration) / dt
        h = self.gain * self.gain_function(value) - 2.0 * float(d @ self.velocity)
        return G, h


def root_velocity_bounds(lim: Limits) -> list[float]:
    """Bounds of the planar root's body velocity (vx, vy, wz) from the input limits.

    A holonomic base's are its own.  For a differential drive vy's is a placeholder:
    Pink's VelocityLimit skips a joint unless all its coordinates are bounded, and
    NoSidewaysLimit fixes vy = 0 anyway."""
    if lim.base == "holonomic":
        return [float(x) for x in lim.u_upper[:3]]
    return [lim.u_upper[0], lim.u_upper[0], lim.u_upper[1]]


class PinkIk(Method):
    Settings = PinkIkSettings

    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        st = self.settings
        self.robot = robot
        self.dt = dt = task.dt
        model = pin.Model(robot.model)  # a copy: obstacle frames must not leak out
        frames = []
        self.obstacle_frames: list[int] = []
        for i, o in enumerate(task.obstacles_at(0.0)):
            name = f"obstacle_{i}"
            placement = pin.SE3(np.eye(3), o.center)
            fid = model.addFrame(pin.Frame(name, 0, 0, placement, pin.FrameType.OP_FRAME))
            self.obstacle_frames.append(fid)
            frames.append((name, o.detection_radius))
        self.task = task
        self.moving = task.moving_obstacles  # then their frames move each step
        self.model = model
        self.data = model.createData()
        self.q = robot.q_pin(state, out=pin.neutral(model))  # own buffer, own pin.Data
        self.configuration = pink.Configuration(model, self.data, self.q, copy_data=False)
        ee = robot.spec.ee_frame
        self.ee_frame = ee
        self.ee_id = model.getFrameId(ee)
        self.frame_task = FrameTask(ee, position_cost=1.0, orientation_cost=0.0)
        self.posture_task = PostureTask(cost=st.posture_cost, gain=min(st.k_posture * dt, 1.0))
        q_home = self.q.copy()
        q_home[4:] = robot.home
        self.posture_task.set_target(q_home)
        self.tasks = (
            [self.frame_task] if st.posture_cost == 0 else [self.frame_task, self.posture_task]
        )

        lim = robot.limits
        jv = model.joints[model.getJointId("root_joint")].idx_v
        vel = np.array(model.velocityLimit, dtype=float)
        vel[jv : jv + 3] = root_velocity_bounds(lim)
        vel[jv + 3 :] = lim.u_upper[lim.n_base :]
        self.limits = [
            ConfigurationLimit(model, config_limit_gain=1.0),
            VelocityLimit(model, velocity_limit=vel),
        ]
        if lim.base == "diff_drive":
            self.limits.append(NoSidewaysLimit(model))
        self.barriers: list[BodySphericalBarrier] = []
        if st.obstacles:
            self.barriers = [
                MovingSphereBarrier((ee, name), d_min=d_s, gain=st.barrier_gain)
                if st.obstacle_velocity
                else BodySphericalBarrier(
                    (ee, name), d_min=d_s, gain=st.barrier_gain, safe_displacement_gain=0.0
                )
                for name, d_s in frames
            ]
        self.u_cols = robot.u_cols  # the obstacle frames add no joints
        self.u_lo, self.u_hi = lim.u_lower, lim.u_upper
        self.failures = FailureCounter(st.max_failures, f"pink/{st.solver}")
        self.grid = ReferenceGrid(task)  # as qp_ik: the comparison is then of the IK

    def step(self, obs: Observation) -> Command:
        st = self.settings
        self.robot.q_pin(obs.state, out=self.q)
        if self.moving:
            self._move_obstacle_frames(obs.t)
        conf = self.configuration
        conf.update(self.q)
        # the target keeps the frame's current orientation: with orientation cost 0 that
        # part is free anyway, and it makes the log's translation exactly R^T (p_ref - p)
        T = self.data.oMf[self.ee_id]
        self.frame_task.set_target(pin.SE3(T.rotation, self.grid.ahead(obs)))
        try:
            # safety_break=False: a state beyond a joint limit (the plant clamps onto the
            # limit, so only a state from outside a run, or rounding, gets there) is not an
            # error; ConfigurationLimit's q_min - q <= dq <= q_max - q then asks for the way
            # back in, and when that exceeds one period's rate limit the QP is infeasible:
            # NoSolutionFound, a counted fallback below
            v = pink.solve_ik(
                conf,
                self.tasks,
                self.dt,
                solver=st.solver,
                damping=st.damping,
                limits=self.limits,
                barriers=self.barriers or None,
                safety_break=False,
            )
        except NoSolutionFound as exc:
            self.failures.failed(str(exc))
            return Command(np.zeros(self.robot.nu), {"fallback": 1.0})
        self.failures.succeeded()
        u = np.minimum(np.maximum(v[self.u_cols], self.u_lo), self.u_hi)
        return Command(u, {"fallback": 0.0, "vy": float(v[self.u_cols[0] + 1])})

    def _move_obstacle_frames(self, t: float) -> None:
        """Place each obstacle's frame at its centre now, at t [s] (before the update
        that computes the frames' placements), and give its barrier the velocity now."""
        for i, now in enumerate(self.task.obstacles_at(t)):
            self.model.frames[self.obstacle_frames[i]].placement.translation = now.center
            if self.barriers and isinstance(self.barriers[i], MovingSphereBarrier):
                self.barriers[i].velocity = now.velocity
