"""CasADi forward kinematics generated from a Pinocchio model.

The PyPI `pin` wheel ships without `pinocchio.casadi`, so this module walks the model
itself: for each joint on the chain from the root to a frame it composes the joint
placement (`model.jointPlacements[j]`, numeric) with the joint's motion (symbolic in q),
exactly as Pinocchio's forward kinematics does:

    oMi[j] = oMi[parent(j)] * jointPlacements[j] * M_j(q)
    oMf    = oMi[frame.parentJoint] * frame.placement

Supported joints: planar (x, y, cos, sin), revolute about x/y/z or an unaligned axis,
unbounded revolute (cos, sin) about x/y/z or an unaligned axis, prismatic along x/y/z or
an unaligned axis.  Fixed URDF joints are frames in Pinocchio, already folded into
`frame.placement`.  Any other joint type raises `UnsupportedJoint`.

The expressions are in Pinocchio's configuration layout q; `q_from_state` maps the
toolkit's state s = [x, y, phi, arm...] to it (cos phi, sin phi for the planar root),
after `check_state_layout` confirmed the model has that layout.
Axes of unaligned joints are read from the joint's motion subspace.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from mmbench.robots.model import Robot

__all__ = [
    "UnsupportedJoint",
    "frame_position",
    "q_from_state",
    "check_state_layout",
    "ee_position",
    "ee_position_function",
]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


class UnsupportedJoint(ValueError):
    """A joint type the builder cannot express.

    Attributes:
        joint: Joint name in the model.
        kind: Pinocchio's short name of the joint model.
    """

    def __init__(self, joint: str, kind: str, where: str = "") -> None:
        self.joint = joint
        self.kind = kind
        detail = where or (
            "by the CasADi kinematics (planar, revolute, unbounded revolute and prismatic "
            "joints are)"
        )
        super().__init__(f"joint {joint!r} of type {kind} is not supported {detail}")


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _rotation(axis: np.ndarray, c: ca.SX, s: ca.SX) -> ca.SX:
    """Rotation about unit `axis` with cosine c and sine s (Rodrigues)."""
    k = _skew(axis)
    return ca.DM(np.eye(3)) + s * ca.DM(k) + (1.0 - c) * ca.DM(k @ k)


def _axis(jm: pin.JointModel, angular: bool) -> np.ndarray:
    """Unit axis of a 1-DoF joint, from its motion subspace S (6 x 1, [linear; angular]).

    Read from S rather than an `axis` attribute: the Python bindings do not expose one for
    every joint type (JointModelRevoluteUnboundedUnaligned has none).
    """
    jd = jm.createData()
    jm.calc(jd, np.array([1.0, 0.0] if jm.nq == 2 else [0.0]))
    S = np.asarray(jd.S, dtype=float).reshape(6)
    a = S[3:] if angular else S[:3]
    return a / np.linalg.norm(a)


def _joint_motion(model: pin.Model, j: int, q: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(R, p) of joint j's motion M_j(q): the child frame in the joint frame."""
    jm = model.joints[j]
    kind = jm.shortname()
    i = jm.idx_q
    zero = ca.SX.zeros(3, 1)
    eye = ca.SX.eye(3)
    name = kind.removeprefix("JointModel")
    if name == "Planar":
        c, s = q[i + 2], q[i + 3]
        R = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
        return R, ca.vertcat(q[i], q[i + 1], 0)
    if name in ("RX", "RY", "RZ"):
        return _rotation(np.array(_AXES[name[1]]), ca.cos(q[i]), ca.sin(q[i])), zero
    if name == "RevoluteUnaligned":
        return _rotation(_axis(jm, angular=True), ca.cos(q[i]), ca.sin(q[i])), zero
    if name in ("RUBX", "RUBY", "RUBZ"):
        return _rotation(np.array(_AXES[name[3]]), q[i], q[i + 1]), zero
    if name == "RevoluteUnboundedUnaligned":
        return _rotation(_axis(jm, angular=True), q[i], q[i + 1]), zero
    if name in ("PX", "PY", "PZ"):
        return eye, ca.DM(_AXES[name[1]]) * q[i]
    if name == "PrismaticUnaligned":
        return eye, ca.DM(_axis(jm, angular=False)) * q[i]
    raise UnsupportedJoint(model.names[j], kind)


def frame_position(model: pin.Model, frame_id: int, q: ca.SX) -> ca.SX:
    """World position (3x1 SX) [m] of frame `frame_id` as a function of Pinocchio's q."""
    if q.shape != (model.nq, 1):
        raise ValueError(f"q has shape {q.shape}, the model needs ({model.nq}, 1)")
    frame = model.frames[frame_id]
    chain: list[int] = []
    j = frame.parentJoint
    while j > 0:  # joint 0 is the universe: identity
        chain.append(j)
        j = model.parents[j]
    R: ca.SX = ca.SX.eye(3)
    p: ca.SX = ca.SX.zeros(3, 1)
    for j in reversed(chain):
        placement = model.jointPlacements[j]
        # parent * placement (numeric) * motion (symbolic)
        p = p + R @ ca.DM(placement.translation)
        R = R @ ca.DM(placement.rotation)
        Rj, pj = _joint_motion(model, j, q)
        p = p + R @ pj
        R = R @ Rj
    return p + R @ ca.DM(frame.placement.translation)


def check_state_layout(model: pin.Model, n_arm: int) -> None:
    """Raise `UnsupportedJoint` unless q = [x, y, cos phi, sin phi, arm...]: a planar root
    (joint 1) and `n_arm` joints of one coordinate each (an unbounded revolute joint has
    two, cos and sin, which the state's one angle per joint does not map to)."""
    root = model.joints[1] if model.njoints > 1 else None
    if root is None or root.shortname() != "JointModelPlanar":
        name = model.names[1] if root is not None else "(none)"
        kind = root.shortname() if root is not None else "no joint"
        raise UnsupportedJoint(
            name, kind, "as the root of the state [x, y, phi, arm...]: it needs a planar base"
        )
    for j in range(2, model.njoints):
        if model.joints[j].nq != 1:
            raise UnsupportedJoint(
                model.names[j],
                model.joints[j].shortname(),
                "in the state [x, y, phi, arm...]: one coordinate per arm joint",
            )
    if model.nq != 4 + n_arm:
        raise UnsupportedJoint(
            model.names[-1],
            model.joints[-1].shortname(),
            f"in the state [x, y, phi, arm...]: nq = {model.nq} for {n_arm} arm joints",
        )


def q_from_state(robot: Robot, s: ca.SX) -> ca.SX:
    """Pinocchio configuration [x, y, cos phi, sin phi, arm...] of state s (SX).

    Raises:
        UnsupportedJoint: The model's configuration is not in that layout.
    """
    check_state_layout(robot.model, robot.n_arm)
    return ca.vertcat(s[0], s[1], ca.cos(s[2]), ca.sin(s[2]), s[3:])


def ee_position(robot: Robot, s: ca.SX) -> ca.SX:
    """End-effector position (3x1 SX) [m] in the world frame of state s = [x, y, phi, arm...]."""
    return frame_position(robot.model, robot.ee_frame_id, q_from_state(robot, s))


def ee_position_function(robot: Robot) -> ca.Function:
    """CasADi Function `ee_position(s) -> p` [m] for `robot` (the state layout of robots.model)."""
    s = ca.SX.sym("s", robot.n_state)
    return ca.Function("ee_position", [s], [ee_position(robot, s)], ["s"], ["p"])
