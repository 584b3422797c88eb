"""The one kinematic simulator every method runs on.

Differential-drive base (no sideways slip) or omnidirectional base (body-frame vx, vy,
omega) integrated exactly over dt for a constant input (an arc, not an Euler step), arm
joints integrated exactly (constant rate), inputs saturated to the robot's limits and arm
positions clamped to their limits.  Every saturation is recorded: a value the clip moved
by more than `bench.tolerances.saturation_tolerance` (1e-9 of its limit), so a command on
its bound to the last bits is not counted.  The plant decides nothing.

The step is computed in Python floats (`Plant.advance`, what the runner's loop calls: a
numpy call on a vector of five costs ~10x the float operations, with the same values,
operation for operation); `Plant.step` is the same step in arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import repeat
from operator import add, lt, mul

import numpy as np
import numpy.typing as npt

from mmbench.bench.tolerances import saturation_tolerance
from mmbench.robots.kinematics import base_pose
from mmbench.robots.model import Limits

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PlantStep:
    """Result of one plant step, in arrays.

    Attributes:
        state: Next state s(k+1) = [x, y, phi, arm...].
        u_applied: The input after saturation.
        input_saturated: Per input component, whether it was clipped to a limit (by more
            than the saturation tolerance).
        joint_clamped: Per arm joint, whether its position was clamped to a limit (by more
            than the saturation tolerance).
    """

    state: Array
    u_applied: Array
    input_saturated: npt.NDArray[np.bool_]
    joint_clamped: npt.NDArray[np.bool_]

    @property
    def saturated(self) -> bool:
        return bool(self.input_saturated.any() or self.joint_clamped.any())


# `PlantStep` in Python floats and bools (`Plant.advance`): (state, u_applied,
# input_saturated, joint_clamped); a plain tuple, since a NamedTuple costs 0.5 us to make
Advance = tuple[list[float], list[float], Sequence[bool], Sequence[bool]]


class Box:
    """Box limits [lower, upper] per component, in Python floats, and how far a clip may
    move a value before it counts as saturated (`tolerances.saturation_tolerance`)."""

    def __init__(self, lower: Array, upper: Array) -> None:
        self.lower: list[float] = lower.tolist()
        self.upper: list[float] = upper.tolist()
        self.tol: list[float] = saturation_tolerance(lower, upper).tolist()
        self.unmoved = (False,) * len(self.lower)

    def clip(self, values: list[float]) -> tuple[list[float], Sequence[bool]]:
        """`values` clipped as `ndarray.clip` clips (the larger of value and lower, then
        the smaller of that and upper: the same value, and the same zero's sign, on a
        tie), and per value whether the clip moved it by more than its tolerance
        (`tolerances.changed`).  Values strictly inside are returned as they are (the
        test is two C loops; most steps clip nothing)."""
        lower, upper = self.lower, self.upper
        if all(map(lt, lower, values)) and all(map(lt, values, upper)):
            return list(values), self.unmoved
        out: list[float] = []
        moved: list[bool] = []
        for v, lo, hi, tol in zip(values, lower, upper, self.tol):  # noqa: B905 (the robot's)
            c = v if v > lo else lo
            c = c if c < hi else hi
            out.append(c)
            moved.append(abs(c - v) > tol)
        return out, moved


def arm_advance(
    s: Sequence[float],
    base: Sequence[float],
    u_sat: list[float],
    input_saturated: Sequence[bool],
    dt: float,
    q_box: Box,
    nb: int,
) -> Advance:
    """The step with the base at `base`: the arm integrated exactly at its (saturated)
    rates `u_sat[nb:]` (q + rate dt) and clamped to its range, the rate a clamped joint
    actually got recorded; a joint counts as clamped when the clamp moved it by more
    than its tolerance."""
    q = s[3:]
    arm = list(map(add, q, map(mul, u_sat[nb:], repeat(dt))))
    arm_c, joint_clamped = q_box.clip(arm)
    if arm_c != arm:
        # the joint stopped at its limit: the rate actually applied is smaller
        u_sat = u_sat[:nb] + [(c - qi) / dt for c, qi in zip(arm_c, q, strict=True)]
    return [*base, *arm_c], u_sat, input_saturated, joint_clamped


class Plant:
    """Kinematic plant with the limits of one robot."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self.u_box = Box(limits.u_lower, limits.u_upper)
        self.q_box = Box(limits.q_lower, limits.q_upper)
        self.nb = limits.n_base

    def advance(self, s: Sequence[float], u: list[float], dt: float) -> Advance:
        """The step from state `s` under the command `u` for dt [s], in Python floats."""
        u_sat, input_saturated = self.u_box.clip(u)
        base = base_pose(self.limits.base, s[0], s[1], s[2], u_sat, dt)
        return arm_advance(s, base, u_sat, input_saturated, dt, self.q_box, self.nb)

    def step(self, s: Array, u: Array, dt: float) -> PlantStep:
        """`advance` of arrays, in arrays."""
        state, u_applied, input_saturated, joint_clamped = self.advance(
            np.asarray(s, dtype=float).tolist(), np.asarray(u, dtype=float).tolist(), dt
        )
        return PlantStep(
            np.array(state),
            np.array(u_applied),
            np.array(input_saturated, dtype=bool),
            np.array(joint_clamped, dtype=bool),
        )
