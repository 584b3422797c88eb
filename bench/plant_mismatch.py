"""The scenario's optional `[plant]` table: the real plant differs from the model.

Every method plans with the exact kinematic model; a `[plant]` table makes the simulated
robot differ from it, as a real one does, and no method sees the table (it never enters
the method's `Task`).  With the table absent (or every key at its default) the runner
uses `bench.plant.Plant` itself, so no number of an existing scenario changes.

    delay_steps        commands act that many control periods late; the queue starts
                       with zero commands, so the robot stands still for the first ones
    base_speed_scale   the base's real forward speed is the (saturated) commanded v times
                       this: a wheel-radius error
    yaw_rate_scale     the real yaw rate is the commanded omega times this: a track-width
                       error
    slip_std           standard deviation [m/s] of a sideways (body-frame y) slip
                       velocity, drawn afresh for each integration substep and held over
                       it, from a generator seeded by the run's seed
    substeps           the base integrates over dt / substeps substeps with the command
                       held (each substep an exact arc); only slip makes the motion
                       differ from one exact arc over dt, so only with it does this count

The limits apply to the command as the actuators get it (saturation is recorded for the
delayed command, when it acts); the scales then act on the real motion.  The arm is
integrated exactly, as by `Plant`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from mmbench.bench.checker import Checker
from mmbench.bench.limits import SCENARIO_BOUNDS as B
from mmbench.bench.plant import Array, Plant, PlantStep, arm_step, omni_arc
from mmbench.bench.tolerances import changed
from mmbench.robots.model import Limits

__all__ = [
    "SLIP_STREAM",
    "MismatchedPlant",
    "PlantMismatch",
    "make_plant",
    "parse_plant",
]

# the slip generator is SeedSequence([seed, SLIP_STREAM]): a stream of its own, so slip
# never shifts the measurement noise that `default_rng(seed)` draws for the same run
SLIP_STREAM = 1


@dataclass(frozen=True)
class PlantMismatch:
    """The `[plant]` table (module docstring).

    Attributes:
        delay_steps: Control periods a command waits before it acts (>= 0).
        base_speed_scale: Real forward speed / commanded.
        yaw_rate_scale: Real yaw rate / commanded.
        slip_std: Sideways slip velocity's standard deviation [m/s].
        substeps: Integration substeps per control period (>= 1).
    """

    delay_steps: int = 0
    base_speed_scale: float = 1.0
    yaw_rate_scale: float = 1.0
    slip_std: float = 0.0
    substeps: int = 1

    @property
    def exact(self) -> bool:
        """Whether this is the model itself (the default table)."""
        return self == PlantMismatch()


class MismatchedPlant(Plant):
    """`Plant` with a `[plant]` table: delay, speed scales, seeded slip, substeps.

    One instance is one run: it keeps the queue of delayed commands and the slip
    generator.
    """

    def __init__(self, limits: Limits, mismatch: PlantMismatch, seed: int) -> None:
        super().__init__(limits)
        self.mismatch = mismatch
        nu = len(limits.u_lower)
        self.queue: deque[Array] = deque(np.zeros(nu) for _ in range(mismatch.delay_steps))
        self.rng = np.random.default_rng([int(seed), SLIP_STREAM])

    def step(self, s: Array, u: Array, dt: float) -> PlantStep:
        mm, lim = self.mismatch, self.limits
        self.queue.append(np.asarray(u, dtype=float))
        u_act = self.queue.popleft()  # the command of delay_steps periods ago
        u_sat = u_act.clip(lim.u_lower, lim.u_upper)
        input_saturated = changed(u_act, u_sat, self.u_tol)
        # the real base: forward (and, holonomic, sideways) speed and yaw rate scaled
        if lim.base == "holonomic":
            vx, vy0, omega = u_sat[0], u_sat[1], u_sat[2]
        else:
            vx, vy0, omega = u_sat[0], 0.0, u_sat[1]
        vx, vy0 = vx * mm.base_speed_scale, vy0 * mm.base_speed_scale
        omega = omega * mm.yaw_rate_scale
        h = dt / mm.substeps
        pose = np.asarray(s[:3], dtype=float)
        for _ in range(mm.substeps):
            slip = mm.slip_std * self.rng.standard_normal() if mm.slip_std > 0 else 0.0
            pose = omni_arc(pose[0], pose[1], pose[2], vx, vy0 + slip, omega, h)
        return arm_step(lim, s, pose, u_sat, input_saturated, dt, self.q_tol)


def make_plant(limits: Limits, mismatch: PlantMismatch, seed: int) -> Plant:
    """The plant of one run: the exact `Plant` unless the table asks for a mismatch."""
    return Plant(limits) if mismatch.exact else MismatchedPlant(limits, mismatch, seed)


_PLANT_INTEGERS = {"delay_steps", "substeps"}


def parse_plant(c: Checker, doc: dict) -> PlantMismatch:
    """`[plant]`: how the simulated plant differs from the model (`bench.plant_mismatch`)."""
    raw = c.table(doc.get("plant", {}), "plant")
    c.keys(raw, "plant.", set(PlantMismatch.__dataclass_fields__), set())
    out: dict[str, float | int] = {}
    for k, v in raw.items():
        if k in _PLANT_INTEGERS and (isinstance(v, bool) or not isinstance(v, int)):
            raise c.fail(f"plant.{k}", v, f"must be an integer; {B['plant.' + k].describe()}")
        x = c.number(v, f"plant.{k}", B[f"plant.{k}"])
        out[k] = int(x) if k in _PLANT_INTEGERS else x
    return PlantMismatch(**out)  # type: ignore[arg-type]
