"""The scenario's optional `[plant]` table: the real plant differs from the model.

Every method plans with the exact kinematic model; a `[plant]` table makes the simulated
robot differ from it, as a real one does, and no method sees the table (it never enters
the method's `Task`).  With the table absent (or every key at its default) the runner
uses the exact `run.plant.Plant` itself, so no number of an existing scenario changes.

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

from dataclasses import dataclass

from mmbench.bench.limits import SCENARIO_BOUNDS as B
from mmbench.bench.scenario.checker import Checker

__all__ = ["PlantMismatch", "parse_plant"]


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


_PLANT_INTEGERS = {"delay_steps", "substeps"}


def parse_plant(c: Checker, doc: dict) -> PlantMismatch:
    """`[plant]`: how the simulated plant differs from the model (this module)."""
    raw = c.table(doc.get("plant", {}), "plant")
    c.keys(raw, "plant.", set(PlantMismatch.__dataclass_fields__), set())
    out: dict[str, float | int] = {}
    for k, v in raw.items():
        if k in _PLANT_INTEGERS and (isinstance(v, bool) or not isinstance(v, int)):
            raise c.fail(f"plant.{k}", v, f"must be an integer; {B['plant.' + k].describe()}")
        x = c.number(v, f"plant.{k}", B[f"plant.{k}"])
        out[k] = int(x) if k in _PLANT_INTEGERS else x
    return PlantMismatch(**out)  # type: ignore[arg-type]
