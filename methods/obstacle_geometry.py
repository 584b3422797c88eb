"""The tie-break geometry round a spherical obstacle, shared by the methods that have one.

When the reference drives the end-effector straight at an obstacle, avoidance alone leaves
no tangential motion and the end-effector stops in front of it.  The methods with a
tie-break (`pinv_nullspace`, `qp_ik`, `lm_net`) then go round on a deterministic side:
b = e_z x n (horizontal, left of the outward normal n seen from above; x if n is
vertical), signed by the way the motion already leans along b, +b when it does not lean
either way.  How far each method pushes along that side is its own (see each module).
"""

from __future__ import annotations

import math

import numpy as np

from mmbench.methods.base import Array

# offset [m or m/s] along b below which the motion counts as leaning to -b; at or above
# it (a head-on approach included) the side is +b
SIDE_TOL = 1e-9


def side_direction(n: Array) -> Array:
    """Deterministic tie-break direction perpendicular to n: left of n seen from above."""
    b = np.cross([0.0, 0.0, 1.0], n)
    nb = np.linalg.norm(b)
    if nb < 1e-9:
        return np.array([1.0, 0.0, 0.0])
    return b / nb


def side_direction_xy(nx: float, ny: float) -> tuple[float, float]:
    """`side_direction` in plain floats (its z is 0), for pure-Python hot paths.

    Same direction; the norm is math.hypot's, so the last bit may differ from the numpy
    form's."""
    bx, by = -ny, nx
    nb = math.hypot(bx, by)
    if nb < 1e-9:
        return 1.0, 0.0
    return bx / nb, by / nb


def side_sign(along: float) -> float:
    """The side to go round: -1 if the offset along b leans that way, else +1."""
    return -1.0 if along < -SIDE_TOL else 1.0


def signed_side_direction(n: Array, xt: Array) -> Array:
    """+-b of `side_direction(n)`, signed by `side_sign` of xt's component along b.

    xt is the tangential part of the motion (perpendicular to n)."""
    b = side_direction(n)
    return side_sign(float(xt @ b)) * b
