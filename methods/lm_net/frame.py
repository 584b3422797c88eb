"""The step's local frame (`frame = "local"`): the network trained where theta = pi/2.

The frame is turned about z by psi = theta - pi/2 and shifted so that B sits at (c, c),
c = frame_offset: the network's inputs are then [pi/2, theta2, theta3, c, c] at every
step, theta never nears the arccos folds, and b1, b2 always have the same authority c.
Reference and obstacles go into that frame; the trained reference state and the node
outputs come back to the world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mmbench.methods.lm_net.network import ONES, Inputs, Nodes, OperationNet
from mmbench.methods.lm_net.objective import Point, Sphere

__all__ = ["LocalFrame", "local_output_in_world"]


@dataclass(frozen=True)
class LocalFrame:
    """The frame of one control step, built from the world-frame inputs by `at`.

    Attributes:
        psi: Rotation about z of the local frame from the world frame [rad].
        cp, sp: cos(psi), sin(psi).
        bx, by: B in the world frame [m].
        c0: B's coordinates in the local frame [m] (frame_offset).
    """

    psi: float
    cp: float
    sp: float
    bx: float
    by: float
    c0: float

    @classmethod
    def at(cls, q: Inputs, c0: float) -> LocalFrame:
        """The local frame of world-frame inputs q, with B at (c0, c0) [m]."""
        psi = q[0] - 0.5 * math.pi
        return cls(psi, math.cos(psi), math.sin(psi), q[3], q[4], c0)

    def inputs(self, q: Inputs) -> Inputs:
        """The network inputs in this frame: [pi/2, theta2, theta3, c0, c0]."""
        return Inputs(0.5 * math.pi, q[1], q[2], self.c0, self.c0)

    def xy(self, x: float, y: float) -> tuple[float, float]:
        """A world-frame horizontal point [m] in this frame."""
        dx, dy = x - self.bx, y - self.by
        return self.cp * dx + self.sp * dy + self.c0, -self.sp * dx + self.cp * dy + self.c0

    def point(self, p: Point) -> Point:
        """A world-frame point [m] in this frame (z is unchanged)."""
        return (*self.xy(p[0], p[1]), p[2])

    def spheres(self, obstacles: tuple[Sphere, ...]) -> tuple[Sphere, ...]:
        """World-frame obstacles in this frame."""
        return tuple(Sphere(*self.xy(o[0], o[1]), *o[2:]) for o in obstacles)

    def heading(self, phi: float) -> float:
        """The base heading phi [rad] (world frame) in this frame."""
        return phi - self.psi

    def inputs_to_world(self, ql: Inputs) -> Inputs:
        """Network inputs (a reference state) in this frame back in the world frame."""
        c0, cp, sp = self.c0, self.cp, self.sp
        ex, ey = ql[3] - c0, ql[4] - c0
        return Inputs(
            ql[0] + self.psi, ql[1], ql[2], self.bx + cp * ex - sp * ey, self.by + sp * ex + cp * ey
        )

    def nodes_to_world(self, n: Nodes) -> Nodes:
        """Node outputs with the end-effector position (x31, x32) back in the world frame."""
        c0, cp, sp = self.c0, self.cp, self.sp
        nx, ny = n.x31 - c0, n.x32 - c0
        return n._replace(x31=self.bx + cp * nx - sp * ny, x32=self.by + sp * nx + cp * ny)


def local_output_in_world(net: OperationNet, q: Inputs, c0: float) -> Point:
    """The network's end-effector position [m] at unit weights, evaluated in the local frame
    of world-frame inputs q (B at (c0, c0)) and turned back to the world frame."""
    q_loc = Inputs(0.5 * math.pi, q[1], q[2], c0, c0)
    n0 = net.forward(q_loc, ONES)
    rho = math.hypot(n0.x31 - c0, n0.x32 - c0)
    rho = math.copysign(rho, n0.x32 - c0)
    return (q[3] + rho * math.cos(q[0]), q[4] + rho * math.sin(q[0]), n0.x33)
