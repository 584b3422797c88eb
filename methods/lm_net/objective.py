"""What the training minimises: E_p of (28), its output error signals, the obstacles as
the cost sees them, and the tie-break that moves the training target round an obstacle.

Every function takes the obstacles as an argument: the world-frame ones, or those of the
step's local frame (`frame.LocalFrame`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

from mmbench.methods.common.obstacle_damper import side_direction_xy, side_sign
from mmbench.methods.lm_net.network import Nodes
from mmbench.methods.task import ObstacleState

__all__ = ["Point", "Sphere", "TieBreak", "cost", "near_obstacles", "output_error", "spheres"]

Point = tuple[float, float, float]


class Sphere(NamedTuple):
    """An obstacle as the cost sees it, in plain floats.

    Attributes:
        x, y, z: Centre [m], in the network's frame.
        r_d: Detection radius R_d = R_o + R_E [m].
        beta: Shape of the cost [1/m].
        shift: exp(-beta R_d) (corrected: the cost is 0 on the sphere) or 0 (printed).
    """

    x: float
    y: float
    z: float
    r_d: float
    beta: float
    shift: float


def spheres(obstacles: Iterable[ObstacleState], beta: float, paper: bool) -> tuple[Sphere, ...]:
    """The obstacles as `Sphere`s; beta [1/m] of 0 means 1/R_o of each obstacle, and the
    printed rule (`paper`) has the unshifted cost (26)-(28)."""
    out = []
    for o in obstacles:
        r_d = o.detection_radius
        b = beta if beta > 0 else 1.0 / o.radius
        shift = 0.0 if paper else math.exp(-b * r_d)
        x, y, z = map(float, o.center)
        out.append(Sphere(x, y, z, r_d, b, shift))
    return tuple(out)


def cost(n: Nodes, r: Point, obstacles: tuple[Sphere, ...], alpha: float) -> float:
    """E_p of (28) [m^2]: squared tracking error plus the obstacle cost, weight alpha
    (shifted if corrected)."""
    ex, ey, ez = n.x31 - r[0], n.x32 - r[1], n.x33 - r[2]
    e = ex * ex + ey * ey + ez * ez
    for ox, oy, oz, r_d, beta, shift in obstacles:
        dx, dy, dz = n.x31 - ox, n.x32 - oy, n.x33 - oz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if dist < r_d:
            e += alpha * (math.exp(-beta * dist) - shift)
    return e


def output_error(
    n: Nodes, r: Point, obstacles: tuple[Sphere, ...], alpha: float, paper: bool
) -> Point:
    """Output error signals eps3i = dE/dx3i (corrected) or as printed in (6) (`paper`)."""
    sign = -1.0 if paper else 1.0
    e1 = sign * 2.0 * (n.x31 - r[0])
    e2 = sign * 2.0 * (n.x32 - r[1])
    e3 = sign * 2.0 * (n.x33 - r[2])
    for ox, oy, oz, r_d, beta, _ in obstacles:
        dx, dy, dz = n.x31 - ox, n.x32 - oy, n.x33 - oz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if 0.0 < dist < r_d:
            k = -alpha * beta * math.exp(-beta * dist) / dist
            e1 += k * dx
            e2 += k * dy
            e3 += k * dz
    return e1, e2, e3


def near_obstacles(
    n: Nodes, obstacles: tuple[Sphere, ...], max_move: float | None
) -> tuple[Sphere, ...]:
    """The obstacles this control step's LM steps can reach: all of them (`max_move` None),
    or those whose detection sphere is within `max_move` [m] of the end-effector (with
    `reach_limit`, the others cannot change any step)."""
    if max_move is None:
        return obstacles
    near = []
    for o in obstacles:
        dx, dy, dz = n.x31 - o[0], n.x32 - o[1], n.x33 - o[2]
        if math.sqrt(dx * dx + dy * dy + dz * dz) < o[3] + max_move:
            near.append(o)
    return tuple(near)


class TieBreak:
    """The side chosen round each obstacle, kept from one control step to the next.

    The side is the IK methods' (`common.obstacle_damper`); the rule is
    `pinv_nullspace`'s top-up along it, at the position level, on plain floats and with
    the side held while inside (why it is its own: that module's docstring).

    Args:
        tmin: v_around dt [m], the least tangential offset of the target; 0 turns it off.
        n_obstacles: How many obstacles the run has (their order is the task's).
    """

    def __init__(self, tmin: float, n_obstacles: int) -> None:
        self.tmin = tmin
        self.sides = [0.0] * n_obstacles  # tie-break side chosen per obstacle, 0: none yet

    def target(self, n: Nodes, r: Point, obstacles: tuple[Sphere, ...]) -> Point:
        """The training target, moved sideways when an obstacle would hold the end-effector.

        When the end-effector is in (or on) a detection sphere and the reference pulls it
        inwards with less than v_around dt of tangential offset, the cost (28) has a
        saddle: with the reference straight behind the obstacle the step slides to the
        sphere's front point and stops there.  The target is then moved along the side
        direction until its offset that way is v_around dt.  The direction is chosen when
        the sphere is entered and kept until it is left: +-b, b = e_z x n (horizontal),
        with the sign of the reference's offset along b then (the short way round), +b
        when that offset is nil (an end-effector meeting the sphere head-on passes it on
        the right of its direction of travel).
        """
        tmin = self.tmin
        if tmin <= 0.0:
            return r
        x, y, z = n.x31, n.x32, n.x33
        for i, (ox, oy, oz, r_d, _, _) in enumerate(obstacles):
            dx, dy, dz = x - ox, y - oy, z - oz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            if dist >= r_d + tmin or dist < 1e-12:
                # (the slide stops the end-effector just outside the sphere)
                self.sides[i] = 0.0
                continue
            nx, ny, nz = dx / dist, dy / dist, dz / dist
            ex, ey, ez = r[0] - x, r[1] - y, r[2] - z
            if ex * nx + ey * ny + ez * nz >= 0.0:
                continue  # the reference leads out of the sphere
            bx, by = side_direction_xy(nx, ny)
            along = ex * bx + ey * by
            side = self.sides[i]
            if side == 0.0:
                # the way the reference already leads (the short way round), else +b;
                # kept until the sphere is left, so the slide does not turn back past
                # the symmetric point
                side = self.sides[i] = side_sign(along)
            if side * along < tmin:
                shift = side * tmin - along
                r = (r[0] + shift * bx, r[1] + shift * by, r[2])
        return r
