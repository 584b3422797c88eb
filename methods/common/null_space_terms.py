"""The secondary arm rate that redundancy resolution pulls towards: posture plus a
joint-limit repulsion, shared by `pinv_nullspace` (its null-space preference) and `qp_ik`
(its w_posture cost term).

    qdot_2 = k_posture (home - q) + k_limits (clip(q, lo_e, hi_e) - q) / edge

with edge = limit_margin x range and lo_e = q_lower + edge, hi_e = q_upper - edge: the
repulsion acts only within `limit_margin` of either limit of a joint, and grows linearly
with the penetration into that band.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import numpy.typing as npt

from mmbench.methods.base import Array


class PostureLimitPull:
    """qdot_2 [rad/s or m/s] of the arm, times a constant `scale`, computed in place.

    `scale` folds a constant factor into the gains (qp_ik's linear cost term is
    -w_posture qdot_2), so the hot path is the same seven array operations either way.
    """

    def __init__(
        self,
        home: npt.ArrayLike,
        q_lower: Array,
        q_upper: Array,
        k_posture: float,
        k_limits: float,
        limit_margin: float,
        scale: float = 1.0,
    ) -> None:
        self.home = np.array(home, dtype=float)
        edge = limit_margin * (q_upper - q_lower)
        self.lo_edge = q_lower + edge
        self.hi_edge = q_upper - edge
        self.c_posture = scale * k_posture
        self.c_limits = scale * k_limits / edge
        self._tmp = np.empty_like(self.home)

    def rate(self, q: Array, out: Array | None = None) -> Array:
        """scale x qdot_2 at arm position q, written into `out` (allocated if None)."""
        if out is None:
            out = np.empty_like(self.home)
        np.subtract(self.home, q, out=out)
        np.multiply(out, self.c_posture, out=out)
        rep = self._tmp
        np.maximum(q, self.lo_edge, out=rep)
        np.minimum(rep, self.hi_edge, out=rep)
        np.subtract(rep, q, out=rep)
        np.multiply(rep, self.c_limits, out=rep)
        np.add(out, rep, out=out)
        return out

    def expr(self, q: ca.SX) -> ca.SX:
        """`rate` as a CasADi expression of q, the same operations in the same order."""
        home, lo, hi = (ca.DM(a) for a in (self.home, self.lo_edge, self.hi_edge))
        rep = ca.fmin(ca.fmax(q, lo), hi) - q
        return (home - q) * self.c_posture + rep * ca.DM(self.c_limits)
