"""`Plan`: one step's solution of the OCP, as arrays on the node grid."""

from __future__ import annotations

from dataclasses import dataclass

from mmbench.methods.base import Array

__all__ = ["Plan"]


@dataclass(frozen=True)
class Plan:
    """A solution of the OCP at one step.

    Attributes:
        t: Node times [s], shape (N+1,).
        states: Node states, shape (N+1, n_state); row 0 is the measured state.
        inputs: Interval inputs, shape (N, nu).
        ee: End-effector positions at the nodes [m], shape (N+1, 3).
        slack: Obstacle slacks [m], shape (N, n_obstacles), nodes 1..N.
    """

    t: Array
    states: Array
    inputs: Array
    ee: Array
    slack: Array
