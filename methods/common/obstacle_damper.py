"""The obstacle velocity damper and the tie-break round a spherical obstacle, shared by
the methods that have them.

Velocity damper (`VelocityDamper`; `qp_ik`'s obstacle rows, `pinv_nullspace`'s obstacle
task).  With d = |p - c| the end-effector-centre distance, n = (p - c) / d, d_s the
safety distance and v_o the obstacle's velocity, the distance rate relative to the
obstacle is kept at or above

    n^T (p_dot - v_o) >= -k (d - d_s),    k = min(gain, 0.5 / dt)

while d < d_s + influence (the influence distance; beyond it the damper is off).  The cap
0.5 / dt makes it hold in discrete time: d - d_s shrinks by at most half a period's
worth, so it converges to d_s without crossing it.  Each method parametrises the gain its
own way (`qp_ik`: xi / influence, the approach speed xi at the influence distance;
`pinv_nullspace`: k_obstacle itself) and adds its own refinements (`qp_ik`'s one-step
observer); the distance, the normal, the influence test, the rate and the feed-forward
n^T v_o are these.

Tie-break.  When the reference drives the end-effector straight at an obstacle,
avoidance alone leaves no tangential motion and the end-effector stops in front of it.
The IK methods then go round on a deterministic side: b = e_z x n (horizontal, left of
the outward normal n seen from above; x if n is vertical), signed by the way the motion
already leans along b, +b when it leans neither way (`side_direction`, `side_sign`,
`signed_side_direction`).  The least tangential speed they keep is one setting,
`v_around` [m/s], in every method that has it.  How the bias is added is each method's
and not the same formula, so each is its own function here or in its family:

- `tangential_bias` (`qp_ik`): only while approaching (n^T xd < 0), a bias of
  (v_around - |xd_t|) along the side, xd_t the whole tangential part of xd: it fades out
  as the natural tangential speed grows, in whatever tangential direction;
- `top_up_along_side` (`pinv_nullspace`): for each obstacle whose damper is active, the
  component along the side topped up to v_around (by v_around - max(xd_t^T b_s, 0)):
  what counts is the speed round the chosen side only;
- `lm_net.objective.TieBreak`: the same top-up at the position level (the training
  target moved by v_around dt), on plain floats, with the side kept from entering the
  sphere until leaving it (hysteresis: the target must not turn back past the symmetric
  point).

Merging them would change what each method commands, so they stay three rules over the
one geometry.  `nmpc`'s tie-break (`nmpc.reference.project_reference`, setting
`tie_break`, a fraction of R_d) is another thing again: it tilts the projection of the
reference onto the sphere towards the left of the reference's travel inside a core of
the sphere, a dimensionless radius, not a speed.
"""

from __future__ import annotations

import math

import numpy as np

from mmbench.methods.base import Array

__all__ = [
    "MIN_DISTANCE",
    "SIDE_TOL",
    "VelocityDamper",
    "side_direction",
    "side_direction_xy",
    "side_sign",
    "signed_side_direction",
    "tangential_bias",
    "top_up_along_side",
]

# offset [m or m/s] along b below which the motion counts as leaning to -b; at or above
# it (a head-on approach included) the side is +b
SIDE_TOL = 1e-9
# a distance [m] below which the end-effector is at the centre: no normal, no damper
MIN_DISTANCE = 1e-9


class VelocityDamper:
    """The damper on the distance rate to a sphere (see the module docstring).

    Args:
        gain: k [1/s] before the cap.
        influence: d_i - d_s [m]: how far outside the safety distance the damper acts.
        dt: Control period [s]; k is capped at 0.5 / dt.
    """

    def __init__(self, gain: float, influence: float, dt: float) -> None:
        self.k = min(gain, 0.5 / dt)
        self.influence = influence

    def near(self, p: Array, c: Array, d_s: float) -> tuple[Array, float] | None:
        """(n, d) of an obstacle centred at c with safety distance d_s when the point p
        is within its influence distance (and off its centre); None otherwise."""
        diff = p - c
        d = math.sqrt(diff @ diff)  # np.linalg.norm's value, ~1 us sooner
        if d < d_s + self.influence and d >= MIN_DISTANCE:
            return diff / d, d
        return None

    def rate(self, d: float, d_s: float) -> float:
        """The least distance rate [m/s] at distance d: -k (d - d_s) (an approach speed
        falling to 0 at d_s; inside the safety sphere, a push out)."""
        return -self.k * (d - d_s)

    @staticmethod
    def feed_forward(n: Array, v_o: Array) -> float:
        """n^T v_o [m/s]: a moving obstacle's own speed along n, added to the rate (the
        damper is on the distance rate relative to the obstacle)."""
        return float(n @ v_o)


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


def tangential_bias(xd: Array, n: Array, v_around: float) -> Array | None:
    """`qp_ik`'s tie-break: the bias (v_around - |xd_t|) along the signed side, to add to
    the task velocity xd [m/s] while it approaches the obstacle (n^T xd < 0) with a
    tangential part xd_t = xd - (n^T xd) n slower than v_around; None when there is none
    (not approaching, fast enough round already, or v_around = 0)."""
    xn = n @ xd
    if v_around > 0.0 and xn < 0.0:
        xt = xd - xn * n
        nt = math.sqrt(xt @ xt)
        if nt < v_around:
            return signed_side_direction(n, xt) * (v_around - nt)
    return None


def top_up_along_side(xd: Array, n: Array, v_around: float) -> Array:
    """`pinv_nullspace`'s tie-break: xd [m/s] with its speed round the obstacle along the
    signed side topped up to v_around when its tangential part is slower than that (a new
    array; xd itself when it is not)."""
    xt = xd - (n @ xd) * n
    if np.linalg.norm(xt) < v_around:
        sb = signed_side_direction(n, xt)
        return xd + sb * (v_around - max(float(xt @ sb), 0.0))
    return xd
