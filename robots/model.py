"""Loading a `RobotSpec` with Pinocchio, and the kinematics every method shares.

State layout (what the plant integrates and what methods observe), for a
differential-drive robot with n arm joints:

    s = [x, y, phi, q_1, ..., q_n]        (world frame; x, y [m] of the axle midpoint,
                                          phi [rad] heading, arm joints [rad] or [m])

Input layout (what methods return):

    u = [v, omega, qdot_1, ..., qdot_n]   (v [m/s] forward, omega [rad/s] yaw rate,
                                          arm joint rates [rad/s] or [m/s])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from mmbench.robots import RobotSpec, get_spec
from mmbench.robots.errors import RobotError

Array = npt.NDArray[np.float64]

BASE_TYPES = ("diff_drive",)


@dataclass(frozen=True)
class Limits:
    """Box limits of the input and of the arm positions."""

    u_lower: Array
    u_upper: Array
    q_lower: Array
    q_upper: Array


class Robot:
    """A loaded robot: Pinocchio model of the controlled joints plus the input map.

    The Pinocchio model has a planar root joint (q: x, y, cos phi, sin phi; v: body-frame
    vx, vy, wz) followed by the controlled arm joints.  `ee_jacobian` composes Pinocchio's
    frame Jacobian with the differential-drive map (vx = v, vy = 0, wz = omega), so it is
    the Jacobian of the end-effector position with respect to the plant's input.
    """

    def __init__(self, spec: RobotSpec) -> None:
        if spec.base not in BASE_TYPES:
            raise RobotError(
                f"robot {spec.name!r}: base = {spec.base!r}: allowed: {', '.join(BASE_TYPES)}"
            )
        if not spec.urdf.exists():
            raise RobotError(f"robot {spec.name!r}: URDF not found: {spec.urdf}")
        self.spec = spec
        self.name = spec.name
        try:
            full = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelPlanar())
        except Exception as exc:  # pinocchio raises plain ValueError/RuntimeError
            raise RobotError(f"robot {spec.name!r}: cannot load {spec.urdf}: {exc}") from exc
        self.model = self._reduce(full, spec)
        self.data = self.model.createData()
        if not self.model.existFrame(spec.ee_frame):
            raise RobotError(f"robot {spec.name!r}: no frame {spec.ee_frame!r} in {spec.urdf}")
        self.ee_frame_id = self.model.getFrameId(spec.ee_frame)
        self.joint_names = spec.joints
        self.n_arm = len(spec.joints)
        self.n_state = 3 + self.n_arm
        self.nu = 2 + self.n_arm
        if len(spec.home) != self.n_arm:
            raise RobotError(
                f"robot {spec.name!r}: home has {len(spec.home)} values for {self.n_arm} joints"
            )
        self.home = np.asarray(spec.home, dtype=float)
        m = self.model
        q_lo = np.array(m.lowerPositionLimit[4:], dtype=float)
        q_hi = np.array(m.upperPositionLimit[4:], dtype=float)
        rate = np.array(m.velocityLimit[3:], dtype=float)
        bl = spec.base_limits
        self.limits = Limits(
            u_lower=np.concatenate([[-bl.v_max, -bl.omega_max], -rate]),
            u_upper=np.concatenate([[bl.v_max, bl.omega_max], rate]),
            q_lower=q_lo,
            q_upper=q_hi,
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
        # Pinocchio velocity or Jacobian indexed by them is one w.r.t. u (vy = 0)
        self.u_cols = np.array([0, 2, *range(3, 3 + self.n_arm)])

    @staticmethod
    def _reduce(full: pin.Model, spec: RobotSpec) -> pin.Model:
        names = list(full.names)
        for j in spec.joints:
            if j not in names:
                raise RobotError(f"robot {spec.name!r}: no joint {j!r} in {spec.urdf}")
            jm = full.joints[full.getJointId(j)]
            if jm.nq != 1 or jm.nv != 1:
                raise RobotError(
                    f"robot {spec.name!r}: joint {j!r} has nq={jm.nq}; controlled joints "
                    "must be revolute or prismatic"
                )
        locked_values = dict(spec.locked)
        q_ref = pin.neutral(full)
        lock_ids = []
        for jid in range(2, full.njoints):
            name = names[jid]
            if name in spec.joints:
                continue
            lock_ids.append(jid)
            if name in locked_values and full.joints[jid].nq == 1:
                q_ref[full.joints[jid].idx_q] = locked_values[name]
        order_ok = [n for n in names if n in spec.joints] == list(spec.joints)
        if not order_ok:
            raise RobotError(
                f"robot {spec.name!r}: joints must be listed in the URDF's tree order "
                f"({', '.join(n for n in names if n in spec.joints)})"
            )
        if not lock_ids:
            return full
        return pin.buildReducedModel(full, lock_ids, q_ref)

    # --- state helpers -------------------------------------------------------------
    def q_pin(self, s: Array, out: Array | None = None) -> Array:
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

    def ee_position(self, s: Array) -> Array:
        """End-effector position in the world frame [m]."""
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(s))
        return self.data.oMf[self.ee_frame_id].translation.copy()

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
def load_robot(name: str) -> Robot:
    """Load a registered robot (cached: Pinocchio parsing is the slow part).

    Methods must not keep state in the shared `Robot`; those that need their own
    Pinocchio data call `Robot(spec)` or `robot.model.createData()`.
    """
    return Robot(get_spec(name))
