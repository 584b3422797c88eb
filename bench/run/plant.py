"""The one kinematic simulator every method runs on.

Differential-drive base (no sideways slip) or omnidirectional base (body-frame vx, vy,
omega) integrated exactly over dt for a constant input (an arc, not an Euler step), arm
joints integrated exactly (constant rate), inputs saturated to the robot's limits and arm
positions clamped to their limits.  Every saturation is recorded: a value the clip moved
by more than `bench.tolerances.saturation_tolerance` (1e-9 of its limit), so a command on
its bound to the last bits is not counted.  The plant decides nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mmbench.bench.tolerances import changed, saturation_tolerance
from mmbench.robots.kinematics import base_motion
from mmbench.robots.model import Limits

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PlantStep:
    """Result of one plant step.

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


def arm_step(
    lim: Limits,
    s: Array,
    base: Array,
    u_sat: Array,
    input_saturated: npt.NDArray[np.bool_],
    dt: float,
    q_tol: Array,
) -> PlantStep:
    """The step with the base at `base`: the arm integrated exactly at its (saturated)
    rates and clamped to its range, the rate a clamped joint actually got recorded; a
    joint counts as clamped when the clamp moved it by more than `q_tol`."""
    nb = lim.n_base
    arm = s[3:] + u_sat[nb:] * dt
    arm_c = arm.clip(lim.q_lower, lim.q_upper)
    moved = arm_c - arm
    joint_clamped = np.abs(moved) > q_tol  # tolerances.changed, the difference kept
    if moved.any():
        # the joint stopped at its limit: the rate actually applied is smaller
        u_sat = u_sat.copy()
        u_sat[nb:] = (arm_c - s[3:]) / dt
    return PlantStep(np.concatenate([base, arm_c]), u_sat, input_saturated, joint_clamped)


class Plant:
    """Kinematic plant with the limits of one robot."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        # how far a clip may move a value before it counts (bench.tolerances)
        self.u_tol = saturation_tolerance(limits.u_lower, limits.u_upper)
        self.q_tol = saturation_tolerance(limits.q_lower, limits.q_upper)

    def step(self, s: Array, u: Array, dt: float) -> PlantStep:
        lim = self.limits
        u = np.asarray(u, dtype=float)
        # the ndarray method: np.clip's values, without its wrapper's cost per call
        u_sat = u.clip(lim.u_lower, lim.u_upper)
        input_saturated = changed(u, u_sat, self.u_tol)
        base = base_motion(lim.base, s, u_sat, dt)
        return arm_step(lim, s, base, u_sat, input_saturated, dt, self.q_tol)
