"""The CasADi kinematics generated from the Pinocchio model equals Pinocchio's."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from mmbench.methods.common.casadi_kinematics import (
    UnsupportedJoint,
    check_state_layout,
    ee_position_function,
    frame_position,
)
from mmbench.robots import ROBOTS
from mmbench.robots.model import load_robot

TOL = 1e-10


def _random_state(robot, rng: np.random.Generator) -> np.ndarray:
    lim = robot.limits
    lo = np.maximum(lim.q_lower, -np.pi)
    hi = np.minimum(lim.q_upper, np.pi)
    base = [*rng.uniform(-10.0, 10.0, 2), rng.uniform(-4.0, 4.0)]
    return np.concatenate([base, rng.uniform(lo, hi)])


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_ee_position_equals_pinocchio(name: str) -> None:
    robot = load_robot(name)
    f = ee_position_function(robot)
    rng = np.random.default_rng(5)
    for _ in range(200):
        s = _random_state(robot, rng)
        p = np.asarray(f(s)).ravel()
        np.testing.assert_allclose(p, robot.ee_position(s), rtol=0, atol=TOL)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_ee_jacobian_equals_pinocchio(name: str) -> None:
    """The CasADi Jacobian w.r.t. the state, mapped to the input, equals Pinocchio's."""
    robot = load_robot(name)
    s_sym = ca.SX.sym("s", robot.n_state)
    p = ee_position_function(robot)(s_sym)
    jac = ca.Function("j", [s_sym], [ca.jacobian(p, s_sym)])
    rng = np.random.default_rng(6)
    for _ in range(20):
        s = _random_state(robot, rng)
        Js = np.asarray(jac(s))
        # ds/du: v drives the axle midpoint along the heading, omega the heading; a
        # holonomic base's (vx, vy) are the base frame's axes turned by the heading
        B = np.zeros((robot.n_state, robot.nu))
        c, sn, nb = np.cos(s[2]), np.sin(s[2]), robot.n_base
        if robot.base == "holonomic":
            B[:3, :3] = [[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]]
        else:
            B[0, 0], B[1, 0], B[2, 1] = c, sn, 1.0
        B[3:, nb:] = np.eye(robot.n_arm)
        _, J = robot.ee_position_jacobian(s)
        np.testing.assert_allclose(Js @ B, J, rtol=0, atol=1e-9)


def _synthetic_model() -> tuple[pin.Model, int]:
    """A chain with every supported joint type and random placements."""
    pin.seed(3)
    m = pin.Model()
    j = m.addJoint(0, pin.JointModelPlanar(), pin.SE3.Random(), "planar")
    rng = np.random.default_rng(7)
    kinds = [
        pin.JointModelRX(),
        pin.JointModelRY(),
        pin.JointModelRZ(),
        pin.JointModelRevoluteUnaligned(*(rng.normal(size=3) / 1.0)),
        pin.JointModelRUBX(),
        pin.JointModelRUBY(),
        pin.JointModelRUBZ(),
        # the bindings take no axis for this one: its default (x), read from S as any
        pin.JointModelRevoluteUnboundedUnaligned(),
        pin.JointModelPX(),
        pin.JointModelPY(),
        pin.JointModelPZ(),
        pin.JointModelPrismaticUnaligned(*rng.normal(size=3)),
    ]
    for i, jm in enumerate(kinds):
        j = m.addJoint(j, jm, pin.SE3.Random(), f"j{i}")
    fid = m.addFrame(pin.Frame("tip", j, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    return m, fid


def test_every_joint_type_equals_pinocchio() -> None:
    model, fid = _synthetic_model()
    data = model.createData()
    q_sym = ca.SX.sym("q", model.nq)
    f = ca.Function("p", [q_sym], [frame_position(model, fid, q_sym)])
    for _ in range(100):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        pin.framesForwardKinematics(model, data, q)
        p = np.asarray(f(q)).ravel()
        np.testing.assert_allclose(p, data.oMf[fid].translation, rtol=0, atol=TOL)


def test_unsupported_joint_names_the_joint() -> None:
    m = pin.Model()
    j = m.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    fid = m.addFrame(pin.Frame("tip", j, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(UnsupportedJoint, match="ball"):
        frame_position(m, fid, ca.SX.sym("q", m.nq))


def test_state_layout_is_checked() -> None:
    """q_from_state assumes [x, y, cos, sin, one coordinate per arm joint]; a model in
    another layout is refused, naming the joint, not mapped wrongly."""
    for name in sorted(ROBOTS):
        robot = load_robot(name)
        check_state_layout(robot.model, robot.n_arm)  # every registered robot fits

    m = pin.Model()
    j = m.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "base")
    j = m.addJoint(j, pin.JointModelRZ(), pin.SE3.Identity(), "shoulder")
    m.addJoint(j, pin.JointModelRUBY(), pin.SE3.Identity(), "wrist")
    with pytest.raises(UnsupportedJoint, match="wrist.*one coordinate per arm joint"):
        check_state_layout(m, 2)
    with pytest.raises(UnsupportedJoint, match="nq = 5 for 3 arm joints"):
        check_state_layout(_chain(pin.JointModelPlanar(), pin.JointModelRZ()), 3)

    fixed_root = _chain(pin.JointModelRZ(), pin.JointModelRY())
    with pytest.raises(UnsupportedJoint, match="planar base"):
        check_state_layout(fixed_root, 1)


def _chain(*joints: pin.JointModel) -> pin.Model:
    m = pin.Model()
    j = 0
    for i, jm in enumerate(joints):
        j = m.addJoint(j, jm, pin.SE3.Identity(), f"j{i}")
    return m
