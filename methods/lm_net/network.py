"""The paper's "network of operations" (eq. 3) and its backward pass (eq. 6-14).

The forward kinematics (1) of the paper's robot arranged as a three-layer graph.  Inputs
q = [theta, theta2, theta3, xB, yB] (theta = theta1 + phi, B the arm mount), weights
w = [w11, w22, w33, b1, b2] (all 1 at the start of every control step):

    layer 1   x11 = cos(w11 theta)            x12 = cos(w22 theta2)
              x13 = arccos(x12)               x14 = x13 + w33 theta3
    layer 2   x21 = sin(arccos(x11))          x22 = l3 cos(x14) + l2 x12
              x23 = l2 sin(x13)               x24 = l3 sin(x14)
    layer 3   x31 = x11 x22 + b1 xB           x32 = x21 x22 + b2 yB
              x33 = l1 - x23 - x24

(x31, x32, x33) is the end-effector position [m] in the world frame.  It equals the true
kinematics only while w11 theta and w22 theta2 lie in (0, pi): the arccos folds.

The backward pass propagates error signals eps_ij = dE/dx_ij from the outputs to the
inputs through the graph, including the skip links x11 -> x31 and x12 -> x22:

    eps21 = eps32 x22          eps22 = eps31 x11 + eps32 x21
    eps23 = eps24 = -eps33
    eps14 = l3 (eps24 cos x14 - eps22 sin x14)                         (14)
    eps13 = eps23 l2 cos x13 + eps14                                   (13)
    eps12 = +eps22 l2 - eps13 / sqrt(1 - x12^2)                        (12), sign fixed
    eps11 = -eps21 x11 / sqrt(1 - x11^2) + eps31 x22                   (11)

and dE/dw is the error signal of the node a weight feeds times that node's local
derivative (16): dE/dw11 = eps11 (-theta sin(w11 theta)), dE/dw22 = eps12 (-theta2
sin(w22 theta2)), dE/dw33 = eps14 theta3, dE/db1 = eps31 xB, dE/db2 = eps32 yB.
The `printed` flag reproduces the paper's sign of (12) (see `lm_net_paper`).

Plain Python floats and `math` throughout: five weights do not pay numpy's call overhead.
The same code builds CasADi expressions when the net is made with `lib` = a namespace of
CasADi's cos, sin and acos (`lm_net.compiled`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

__all__ = [
    "Inputs",
    "Weights",
    "Nodes",
    "ErrorSignals",
    "Gradient",
    "OperationNet",
    "ONES",
]


class Inputs(NamedTuple):
    """Network inputs q: theta = theta1 + phi [rad], theta2, theta3 [rad], xB, yB [m]."""

    theta: float
    theta2: float
    theta3: float
    xB: float
    yB: float


class Weights(NamedTuple):
    """Network weights W = [w11, w22, w33] and biases b1, b2 (dimensionless)."""

    w11: float
    w22: float
    w33: float
    b1: float
    b2: float


ONES = Weights(1.0, 1.0, 1.0, 1.0, 1.0)
_new = tuple.__new__


class Nodes(NamedTuple):
    """Every node output of one forward pass, plus the cos/sin the backward pass reuses."""

    x11: float
    x12: float
    x13: float
    x14: float
    x21: float
    x22: float
    x23: float
    x24: float
    x31: float
    x32: float
    x33: float
    c13: float  # cos(x13)
    c14: float  # cos(x14)
    s14: float  # sin(x14)


class ErrorSignals(NamedTuple):
    """Error signals eps_ij = dE/dx_ij of every node (eq. 6-14)."""

    eps11: float
    eps12: float
    eps13: float
    eps14: float
    eps21: float
    eps22: float
    eps23: float
    eps24: float
    eps31: float
    eps32: float
    eps33: float


class Gradient(NamedTuple):
    """dE/dw for the five weights, in the order of `Weights`."""

    w11: float
    w22: float
    w33: float
    b1: float
    b2: float


class OperationNet:
    """The graph of eq. (3) for link lengths l1 (shoulder height), l2, l3 [m].

    Args:
        l1, l2, l3: Link lengths [m].
        printed: Use the printed sign of (12) in the backward pass (the paper's error).
        lib: Where cos, sin and acos come from: `math` (floats), or CasADi's for
            symbolic inputs.
    """

    def __init__(
        self, l1: float, l2: float, l3: float, *, printed: bool = False, lib: Any = math
    ) -> None:
        self.l1 = float(l1)
        self.l2 = float(l2)
        self.l3 = float(l3)
        self.printed = printed
        self._cos, self._sin, self._acos = lib.cos, lib.sin, lib.acos
        # the sign of eps22 l2 in (12): + is dE/dx12 through x22 = ... + l2 x12
        self._sign12 = -1.0 if printed else 1.0

    # --- forward --------------------------------------------------------------------
    def forward(self, q: Inputs, w: Weights) -> Nodes:
        """Node outputs for inputs `q` and weights `w` (eq. 3)."""
        l2, l3 = self.l2, self.l3
        cos, sin, acos = self._cos, self._sin, self._acos
        x11 = cos(w[0] * q[0])
        x12 = cos(w[1] * q[1])
        x13 = acos(x12)
        x14 = x13 + w[2] * q[2]
        x21 = sin(acos(x11))
        c14 = cos(x14)
        s14 = sin(x14)
        x22 = l3 * c14 + l2 * x12
        x23 = l2 * sin(x13)
        x24 = l3 * s14
        # tuple.__new__ directly: the NamedTuple constructor's keyword handling is a third
        # of the forward pass's time
        return _new(
            Nodes,
            (
                x11,
                x12,
                x13,
                x14,
                x21,
                x22,
                x23,
                x24,
                x11 * x22 + w[3] * q[3],
                x21 * x22 + w[4] * q[4],
                self.l1 - x23 - x24,
                x12,  # cos(arccos(x12)) = x12
                c14,
                s14,
            ),
        )

    # --- backward -------------------------------------------------------------------
    def backward(self, n: Nodes, eps31: float, eps32: float, eps33: float) -> ErrorSignals:
        """Error signals of every node, given those of the outputs eps3i = dE/dx3i.

        Layer 3 -> 2 is (9) with the sum over all three outputs; layer 2 -> 1 is (10)
        with the skip links, evaluated as (11)-(14).
        """
        l2, l3 = self.l2, self.l3
        x11, _, _, _, x21, x22, x23, _, _, _, _, c13, c14, s14 = n
        eps21 = eps32 * x22
        eps22 = eps31 * x11 + eps32 * x21
        eps23 = -eps33
        eps24 = -eps33
        eps14 = l3 * (eps24 * c14 - eps22 * s14)
        eps13 = eps23 * l2 * c13 + eps14
        # sqrt(1 - x12^2) = sin(arccos(x12)) = x23 / l2 and sqrt(1 - x11^2) = x21
        eps12 = self._sign12 * eps22 * l2 - eps13 * l2 / x23
        eps11 = -eps21 * x11 / x21 + eps31 * x22
        return _new(
            ErrorSignals,
            (eps11, eps12, eps13, eps14, eps21, eps22, eps23, eps24, eps31, eps32, eps33),
        )

    def local_derivatives(self, q: Inputs, w: Weights) -> Gradient:
        """df/dw of the node each weight feeds: j11..j55 of (24), at the current weights."""
        sin = self._sin
        return Gradient(
            -q[0] * sin(w[0] * q[0]),
            -q[1] * sin(w[1] * q[1]),
            q[2],
            q[3],
            q[4],
        )

    def gradient(self, q: Inputs, w: Weights, e: ErrorSignals) -> Gradient:
        """dE/dw (16): each weight's node error signal times its local derivative, the
        j of (24) (`local_derivatives`, written out here: this is the hot path)."""
        sin = self._sin
        return _new(
            Gradient,
            (
                -e[0] * q[0] * sin(w[0] * q[0]),
                -e[1] * q[1] * sin(w[1] * q[1]),
                e[3] * q[2],
                e[8] * q[3],
                e[9] * q[4],
            ),
        )

    def jacobian(self, q: Inputs, w: Weights, n: Nodes) -> list[list[float]]:
        """J[i][k] = dx3i/dw_k (3 x 5), one backward pass per output with a unit error."""
        rows = []
        for unit in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
            rows.append(list(self.gradient(q, w, self.backward(n, *unit))))
        return rows

    def jtj_diagonal(self, q: Inputs, w: Weights, n: Nodes) -> Gradient:
        """(J^T J)_kk, the squared norm of the full-chain column of each weight (docs/paper_errata.md).

        theta^2 x22^2, theta2^2 (l2^2 + l3^2 + 2 l2 l3 cos(w33 theta3)), l3^2 theta3^2,
        xB^2, yB^2.  (docs/paper_errata.md writes cos(theta3): the same at w33 = 1.)
        """
        l2, l3 = self.l2, self.l3
        a = q[0] * n[5]
        c = l3 * q[2]
        return _new(
            Gradient,
            (
                a * a,
                q[1] * q[1] * (l2 * l2 + l3 * l3 + 2.0 * l2 * l3 * self._cos(n[3] - n[2])),
                c * c,
                q[3] * q[3],
                q[4] * q[4],
            ),
        )

    @staticmethod
    def transfer(q: Inputs, w: Weights) -> Inputs:
        """The reference state of eq. (25): each input scaled by its weight."""
        return Inputs(w[0] * q[0], w[1] * q[1], w[2] * q[2], w[3] * q[3], w[4] * q[4])
