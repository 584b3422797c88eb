"""Loading a `RobotSpec` with Pinocchio, and the kinematics every method shares.

State layout (what the plant integrates and what methods observe), for a robot with n
arm joints, either base type:

    s = [x, y, phi, q_1, ..., q_n]        (world frame; x, y [m] of the base origin (a
                                          diff drive's axle midpoint), phi [rad] heading,
                                          arm joints [rad] or [m])

Input layout (what methods return), `n_base` base inputs then the arm rates:

    diff_drive: u = [v, omega, qdot_1, ..., qdot_n]       (v [m/s] forward, omega [rad/s])
    holonomic:  u = [vx, vy, omega, qdot_1, ..., qdot_n]  (vx, vy [m/s] in the base frame)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmbench.robots import RobotSpec, resolve_spec
from mmbench.robots.errors import RobotError
from mmbench.robots.spec import BASE_INPUTS, BASE_TYPES, base_inputs

Array = npt.NDArray[np.float64]

__all__ = ["BASE_TYPES", "Limits", "Robot", "load_robot"]


@dataclass(frozen=True)
class Limits:
    """Box limits of the input and of the arm positions; `base` is the base type, which
    sets the input's layout (module docstring)."""

    u_lower: Array
    u_upper: Array
    q_lower: Array
    q_upper: Array
    base: str = "diff_drive"

    @property
    def n_base(self) -> int:
        """Number of base inputs at the front of u."""
        return base_inputs(self.base)


def _lock_at(q: Array, joint: pin.JointModel, value: float, where: str) -> None:
    """Write a locked joint's `value` [rad or m] into `q`: one coordinate, or the (cos, sin)
    of an unbounded revolute (continuous) joint."""
    if joint.nq == 1:
        q[joint.idx_q] = value
    elif joint.nq == 2 and joint.nv == 1:
        q[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
    else:
        raise RobotError(
            f"{where} = {value:g}: a joint of {joint.nq} coordinates cannot be locked at one value"
        )


class Robot:
    """A loaded robot: Pinocchio model of the controlled joints plus the input map.

    The Pinocchio model has a planar root joint (q: x, y, cos phi, sin phi; v: body-frame
    vx, vy, wz) followed by the controlled arm joints.  `ee_position_jacobian` composes
    Pinocchio's frame Jacobian with the base's input map, so it is the Jacobian of the
    end-effector position with respect to the plant's input: differential drive vx = v,
    vy = 0, wz = omega; holonomic (vx, vy, wz) = (vx, vy, omega), Pinocchio's planar
    velocity itself (its exponential is the plant's exact motion for a constant input).
    """

    def __init__(self, spec: RobotSpec) -> None:
        where = spec.where
        if spec.base not in BASE_TYPES:
            raise RobotError(f"{where}: base = {spec.base!r}: allowed: {', '.join(BASE_TYPES)}")
        if not spec.urdf.exists():
            raise RobotError(f"{where}: URDF not found: {spec.urdf}")
        self.spec = spec
        self.name = spec.name
        self.base = spec.base
        self.n_base = base_inputs(spec.base)
        try:
            full = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelPlanar())
        except Exception as exc:  # pinocchio raises plain ValueError/RuntimeError
            msg = " ".join(str(exc).split())[:200]
            raise RobotError(f"{where}: urdf: cannot load {spec.urdf}: {msg}") from exc
        self.model = self._reduce(full, spec)
        self.data = self.model.createData()
        if not self.model.existFrame(spec.ee_frame):
            raise RobotError(f"{where}: ee_frame = {spec.ee_frame!r}: no such frame in {spec.urdf}")
        self.ee_frame_id = self.model.getFrameId(spec.ee_frame)
        self.joint_names = spec.joints
        self.n_arm = len(spec.joints)
        self.n_state = 3 + self.n_arm
        self.nu = self.n_base + self.n_arm
        # u's components by name: the base's inputs, then the arm joints' rates
        self.input_names: tuple[str, ...] = (*BASE_INPUTS[spec.base], *spec.joints)
        if len(spec.home) != self.n_arm:
            raise RobotError(f"{where}: home has {len(spec.home)} values for {self.n_arm} joints")
        self.home = np.asarray(spec.home, dtype=float)
        m = self.model
        q_lo = np.array(m.lowerPositionLimit[4:], dtype=float)
        q_hi = np.array(m.upperPositionLimit[4:], dtype=float)
        rate = np.array(m.velocityLimit[3:], dtype=float)
        base_hi = np.array(spec.base_limits.bounds(spec.base), dtype=float)
        self.limits = Limits(
            u_lower=np.concatenate([-base_hi, -rate]),
            u_upper=np.concatenate([base_hi, rate]),
            q_lower=q_lo,
            q_upper=q_hi,
            base=spec.base,
        )
        for i, (q, lo, hi) in enumerate(zip(self.home, q_lo, q_hi, strict=True)):
            if not lo <= q <= hi:
                raise RobotError(
                    f"{where}: home[{i}] = {q:g}: outside joint "
                    f"{spec.joints[i]!r}'s limits [{lo:.4g}, {hi:.4g}]"
                )
        # the robot is cached and shared by every run: its limits must not be written
        for arr in (
            self.limits.u_lower,
            self.limits.u_upper,
            self.limits.q_lower,
            self.limits.q_upper,
        ):
            arr.setflags(write=False)
        self.home.setflags(write=False)
        self._q = pin.neutral(m)
        # columns of Pinocchio's velocity (vx, vy, wz, arm...) that the input drives: a
        # Pinocchio velocity or Jacobian indexed by them is one w.r.t. u (diff drive: vy = 0)
        base_cols = [0, 1, 2] if spec.base == "holonomic" else [0, 2]
        self.u_cols = np.array([*base_cols, *range(3, 3 + self.n_arm)])

    @staticmethod
    def _reduce(full: pin.Model, spec: RobotSpec) -> pin.Model:
        names = list(full.names)
        where = spec.where
        for i, j in enumerate(spec.joints):
            if j not in names:
                raise RobotError(f"{where}: joints[{i}] = {j!r}: no such joint in {spec.urdf}")
            jm = full.joints[full.getJointId(j)]
            if jm.nq != 1 or jm.nv != 1:
                raise RobotError(
                    f"{where}: joints[{i}] = {j!r}: has nq={jm.nq}; controlled joints "
                    "must be revolute or prismatic (lock a continuous one)"
                )
        for j, _ in spec.locked:
            if j not in names:
                raise RobotError(f"{where}: lock.{j}: no such joint in {spec.urdf}")
        locked_values = dict(spec.locked)
        q_ref = pin.neutral(full)
        lock_ids = []
        for jid in range(2, full.njoints):
            name = names[jid]
            if name in spec.joints:
                continue
            lock_ids.append(jid)
            if name in locked_values:
                _lock_at(q_ref, full.joints[jid], locked_values[name], f"{where}: lock.{name}")
        order_ok = [n for n in names if n in spec.joints] == list(spec.joints)
        if not order_ok:
            raise RobotError(
                f"{where}: joints must be listed in the URDF's tree order "
                f"({', '.join(n for n in names if n in spec.joints)})"
            )
        if not lock_ids:
            return full
        return pin.buildReducedModel(full, lock_ids, q_ref)

    # --- state helpers -------------------------------------------------------------
    def q_pin(self, s: Array | Sequence[float], out: Array | None = None) -> Array:
        """Pinocchio configuration of state `s`, written into `out` (shape (model.nq,)).

        Without `out` it is the robot's own buffer, overwritten by the next call; a
        method keeping its own pin.Data passes its own."""
        q = self._q if out is None else out
        q[0] = s[0]
        q[1] = s[1]
        # math, not numpy: a scalar ufunc call costs ~10x more (same values here)
        q[2] = math.cos(s[2])
        q[3] = math.sin(s[2])
        q[4:] = s[3:]
        return q

    def ee_position(self, s: Array | Sequence[float]) -> Array:
        """End-effector position in the world frame [m] (the joints' placements, then the
        end-effector frame's alone: `framesForwardKinematics`'s value, without the other
        frames)."""
        pin.forwardKinematics(self.model, self.data, self.q_pin(s))
        return pin.updateFramePlacement(self.model, self.data, self.ee_frame_id).translation.copy()

    def ee_position_jacobian(self, s: Array) -> tuple[Array, Array]:
        """End-effector position [m] and its Jacobian w.r.t. the input u, shape (3, nu)."""
        J = pin.computeFrameJacobian(
            self.model, self.data, self.q_pin(s), self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return self.data.oMf[self.ee_frame_id].translation.copy(), J[:3, self.u_cols]

    def frame_position(self, s: Array, frame: str) -> Array:
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(s))
        return self.data.oMf[self.model.getFrameId(frame)].translation.copy()

    def state(self, base: npt.ArrayLike, arm: npt.ArrayLike) -> Array:
        return np.concatenate([np.asarray(base, dtype=float), np.asarray(arm, dtype=float)])


@cache
def load_robot(ref: str) -> Robot:
    """Load a registered robot by name, or a robot file by its path (`*.toml`) (cached:
    Pinocchio parsing is the slow part).

    Methods must not keep state in the shared `Robot`; those that need their own
    Pinocchio data call `Robot(spec)` or `robot.model.createData()`.
    """
    return Robot(resolve_spec(ref))
