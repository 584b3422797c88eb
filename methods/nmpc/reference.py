"""`project_reference`: the reference points the end-effector may reach.

Reference points inside a detection sphere cannot be tracked; the OCP tracks their
projection on the sphere, with a deterministic tie-break for a reference through the
centre, a saddle a Gauss-Newton method never leaves.
"""

from __future__ import annotations

import numpy as np

from mmbench.methods.base import Array

__all__ = ["project_reference"]


def project_reference(R: Array, obstacles: list[tuple[Array, float]], tie_break: float) -> Array:
    """Reference points the end-effector may reach: those inside a detection sphere
    (centre c, radius R_d [m]) moved to its surface, radially.

    Tracking an unreachable point pulls the plan straight into the constraint; towards
    its nearest reachable point the pull is along the surface.  Radial projection is
    undefined at the centre, and a reference through the centre is a symmetric saddle a
    Gauss-Newton SQP never leaves (the QP does not see the sphere's curvature), so the
    direction is tilted towards the left of the reference's motion (seen from above) by
    max(0, tie_break R_d - |r - c|): decisive at the centre, nothing outside the core
    |r - c| < tie_break R_d (a reference passing off-centre keeps its natural side).

    R: Reference points, shape (N, 3) [m].  Returns a new (N, 3) array.
    """
    out = R
    for c, r_d in obstacles:
        v = out - c
        d = np.linalg.norm(v, axis=1)
        inside = d < r_d
        if not inside.any():
            continue
        out = out.copy()
        travel = np.diff(R, axis=0, append=R[-1:] + (R[-1:] - R[-2:-1] if len(R) > 1 else 0.0))
        left = np.stack([-travel[:, 1], travel[:, 0], np.zeros(len(R))], axis=1)
        norm = np.linalg.norm(left, axis=1)
        left = np.where(
            norm[:, None] > 1e-12, left / np.maximum(norm, 1e-300)[:, None], [1.0, 0.0, 0.0]
        )
        w = v + np.maximum(tie_break * r_d - d, 0.0)[:, None] * left
        wn = np.maximum(np.linalg.norm(w, axis=1), 1e-12)
        proj = c + r_d * w / wn[:, None]
        out[inside] = proj[inside]
    return out
