"""The paper robot as the network sees it: its geometry, its state as network inputs, and
the domain where the network equals the kinematics.

The network is the kinematics of the paper's robot only (three revolute arm joints, a
vertical one then two horizontal ones, the mount B ahead of the axle) and its arccos
folding equals the kinematics only for theta, theta2 in (0, pi).  Another robot, or a
state or reference outside that domain, ends the run with `OutOfDomain`.  The geometry
(d, l1, l2, l3) is read from the robot's Pinocchio model and the network's output is
checked against `robot.ee_position` at reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmbench.methods.errors import OutOfDomain
from mmbench.methods.lm_net.network import Inputs
from mmbench.methods.task import Array
from mmbench.robots.model import Robot

__all__ = [
    "DOMAIN_MARGIN",
    "GEOMETRY_TOL",
    "Geometry",
    "check_domain",
    "check_network_geometry",
    "domain_violation",
    "out_of_domain",
    "outside_domain",
    "network_inputs",
    "paper_geometry",
]

# theta and theta2 must stay this far inside (0, pi) [rad]: at the edges the arccos folds
# and the backward pass divides by sin(theta), sin(theta2)
DOMAIN_MARGIN = 1e-3
# network output vs robot.ee_position at reset [m]
GEOMETRY_TOL = 1e-9


@dataclass(frozen=True)
class Geometry:
    """The paper robot's geometry as read from the Pinocchio model [m]."""

    d: float  # B ahead of the axle midpoint
    l1: float  # shoulder height above B
    l2: float  # upper arm
    l3: float  # forearm


def paper_geometry(robot: Robot) -> Geometry:
    """Read d, l1, l2, l3 from the joint placements; `OutOfDomain` if the robot is not
    shaped like the paper's (vertical turret at B, then two parallel horizontal joints)."""
    m = robot.model
    why = f"robot {robot.name!r}: the operation network is the kinematics of the paper's robot"
    if robot.base != "diff_drive":
        raise OutOfDomain(
            f"a {robot.base} base (robot {robot.name!r}): the operation network is the "
            "paper's differential drive",
            quantity="base",
        )
    if robot.n_arm != 3:
        raise OutOfDomain(
            f"{why} (3 arm joints); this one has {robot.n_arm}",
            quantity="arm joints",
            value=float(robot.n_arm),
        )
    kinds = [m.joints[j].shortname() for j in range(2, m.njoints)]
    if kinds != ["JointModelRZ", "JointModelRY", "JointModelRY"]:
        raise OutOfDomain(
            f"{why} (revolute z, y, y); this one has {', '.join(kinds)}", quantity="arm joint types"
        )
    pl = [m.jointPlacements[j] for j in range(2, 5)]
    ee = m.frames[robot.ee_frame_id]
    if ee.parentJoint != 4:
        raise OutOfDomain(
            f"{why}: its end-effector frame is not on the third arm joint",
            quantity="end-effector frame",
        )
    placements = [*pl, ee.placement]
    if any(not np.allclose(p.rotation, np.eye(3), atol=1e-12) for p in placements):
        raise OutOfDomain(f"{why}: joint frames must not be rotated", quantity="joint frames")
    t = [p.translation for p in placements]
    zero = [(0, 1), (0, 2), (1, 0), (1, 1), (2, 1), (2, 2), (3, 1), (3, 2)]
    if any(abs(t[i][k]) > 1e-12 for i, k in zero):
        raise OutOfDomain(
            f"{why}: link offsets must be B = (d, 0, 0), l1 along z, l2 and l3 along x",
            quantity="link offsets",
        )
    g = Geometry(d=float(t[0][0]), l1=float(t[1][2]), l2=float(t[2][0]), l3=float(t[3][0]))
    if g.d <= 0 or g.l2 <= 0 or g.l3 <= 0:
        raise OutOfDomain(
            f"{why}: needs d, l2, l3 > 0 (got {g})",
            quantity="d, l2, l3",
            value=min(g.d, g.l2, g.l3),
        )
    return g


def network_inputs(s: Any, d: float) -> Inputs:
    """Network inputs of the measured state s = [x, y, phi, theta1, theta2, theta3]
    (world frame), for the mount B at d [m] ahead of the axle midpoint."""
    phi = float(s[2])
    return Inputs(
        float(s[3]) + phi,
        float(s[4]),
        float(s[5]),
        float(s[0]) + d * math.cos(phi),
        float(s[1]) + d * math.sin(phi),
    )


def domain_violation(q: Inputs, what: str) -> str | None:
    """Why q is outside the network's domain (theta, theta2 in (0, pi), margin
    DOMAIN_MARGIN), or None if it is inside."""
    lo, hi = DOMAIN_MARGIN, math.pi - DOMAIN_MARGIN
    if lo < q[0] < hi and lo < q[1] < hi:
        return None
    bad = outside_domain(q)
    if bad is None:
        return None
    name, value = bad
    return (
        f"{what} {name} = {value:.4f} rad is outside (0, pi), where the network's "
        "arccos folding equals the kinematics"
    )


def outside_domain(q: Inputs) -> tuple[str, float] | None:
    """(name, value [rad]) of the first of theta, theta2 outside the network's domain,
    or None if both are inside: the evidence of `domain_violation`'s message."""
    lo, hi = DOMAIN_MARGIN, math.pi - DOMAIN_MARGIN
    for name, value in (("theta = theta1 + phi", q[0]), ("theta2", q[1])):
        if not (lo < value < hi):
            return name, value
    return None


def out_of_domain(q: Inputs, why: str, step: int | None = None) -> OutOfDomain:
    """The `OutOfDomain` of q, `why` its `domain_violation`, with its evidence."""
    bad = outside_domain(q)
    quantity, value = bad if bad is not None else ("", None)
    return OutOfDomain(why, quantity=quantity, value=value, step=step)


def check_domain(q: Inputs, what: str) -> None:
    """`OutOfDomain` unless q is inside the network's domain."""
    why = domain_violation(q, what)
    if why is not None:
        raise out_of_domain(q, why)


def check_network_geometry(robot: Robot, state: Array, p_net: tuple[float, ...]) -> None:
    """`OutOfDomain` unless the network's end-effector position p_net [m] (world frame)
    equals `robot.ee_position(state)` within GEOMETRY_TOL."""
    p_robot = robot.ee_position(state)
    gap = float(np.linalg.norm(np.array(p_net) - p_robot))
    if gap > GEOMETRY_TOL:
        raise OutOfDomain(
            f"robot {robot.name!r}: the network's output differs from the robot's "
            f"end-effector position by {gap:.3g} m at the start state",
            quantity="network output - end-effector position [m]",
            value=gap,
        )
