"""The plant of a run whose scenario has a `[plant]` table (`scenario.plant_spec`, where
its keys are described): commands delayed, base speeds scaled, seeded sideways slip over
integration substeps.  The limits apply to the command as the actuators get it; the arm
is integrated exactly, as by `run.plant.Plant`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from mmbench.bench.run.plant import Advance, Plant, arm_advance
from mmbench.bench.scenario.plant_spec import PlantMismatch
from mmbench.robots.kinematics import omni_pose
from mmbench.robots.model import Limits

__all__ = ["SLIP_STREAM", "MismatchedPlant", "make_plant"]

# the slip generator is SeedSequence([seed, SLIP_STREAM]): a stream of its own, so slip
# never shifts the measurement noise that `default_rng(seed)` draws for the same run
SLIP_STREAM = 1


class MismatchedPlant(Plant):
    """`Plant` with a `[plant]` table: delay, speed scales, seeded slip, substeps.

    One instance is one run: it keeps the queue of delayed commands and the slip
    generator.
    """

    def __init__(self, limits: Limits, mismatch: PlantMismatch, seed: int) -> None:
        super().__init__(limits)
        self.mismatch = mismatch
        nu = len(limits.u_lower)
        self.queue: deque[list[float]] = deque([0.0] * nu for _ in range(mismatch.delay_steps))
        self.rng = np.random.default_rng([int(seed), SLIP_STREAM])

    def advance(self, s: Sequence[float], u: list[float], dt: float) -> Advance:
        mm = self.mismatch
        self.queue.append([float(v) for v in u])
        u_act = self.queue.popleft()  # the command of delay_steps periods ago
        u_sat, input_saturated = self.u_box.clip(u_act)
        # the real base: forward (and, holonomic, sideways) speed and yaw rate scaled
        if self.limits.base == "holonomic":
            vx, vy0, omega = u_sat[0], u_sat[1], u_sat[2]
        else:
            vx, vy0, omega = u_sat[0], 0.0, u_sat[1]
        vx, vy0 = vx * mm.base_speed_scale, vy0 * mm.base_speed_scale
        omega = omega * mm.yaw_rate_scale
        h = dt / mm.substeps
        pose = (float(s[0]), float(s[1]), float(s[2]))
        for _ in range(mm.substeps):
            slip = mm.slip_std * float(self.rng.standard_normal()) if mm.slip_std > 0 else 0.0
            pose = omni_pose(pose[0], pose[1], pose[2], vx, vy0 + slip, omega, h)
        return arm_advance(s, pose, u_sat, input_saturated, dt, self.q_box, self.nb)


def make_plant(limits: Limits, mismatch: PlantMismatch, seed: int) -> Plant:
    """The plant of one run: the exact `Plant` unless the table asks for a mismatch."""
    return Plant(limits) if mismatch.exact else MismatchedPlant(limits, mismatch, seed)
