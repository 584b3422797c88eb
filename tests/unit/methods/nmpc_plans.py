"""The plan behind an NMPC method's last command, read from its internals for the tests
(the methods keep no plan object of their own: nothing in a run reads one)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmbench.methods.base import Array
from mmbench.methods.nmpc.method import Nmpc
from mmbench.methods.nmpc.rti import NmpcRti


@dataclass(frozen=True)
class Plan:
    """A solution of the OCP at one step.

    Attributes:
        states: Node states, shape (N+1, n_state); row 0 is the measured state.
        inputs: Interval inputs, shape (N, nu).
        ee: End-effector positions at the nodes [m], shape (N+1, 3).
        slack: Obstacle slacks [m], shape (N, n_obstacles) (nmpc_ms: nodes 1..N; nmpc:
            one per obstacle, repeated at every node).
    """

    states: Array
    inputs: Array
    ee: Array
    slack: Array


def last_plan(method: Nmpc | NmpcRti) -> Plan:
    """The plan behind `method`'s last command (after a fallback: the shifted previous
    plan), on the node grid; the measured state is the one in the problem's parameters."""
    s0 = method._p[: method.nx].copy()
    if isinstance(method, NmpcRti):
        cq = method.cq
        method._plan()
        S = np.vstack([s0, method._plan.res["S"].reshape(method.N, method.nx)])
        U = method._z[cq.iv][cq.block]
        ee = np.array([method.robot.ee_position(s) for s in S])
        slack = np.tile(method._z[cq.isl], (method.N, 1))
        return Plan(states=S, inputs=U, ee=ee, slack=slack)
    ocp = method.ocp
    S = np.vstack([s0, method._x[ocp.is_]])
    return Plan(
        states=S,
        inputs=method._x[ocp.iu].copy(),
        ee=np.asarray(ocp.ee.map(len(S))(S.T)).T,
        slack=method._x[ocp.isl].copy(),
    )
