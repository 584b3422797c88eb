"""When a run counts as a success: the criteria a scenario's `[success]` table sets, and
the default rule for any scenario (see `Success`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Criterion", "Success"]


@dataclass(frozen=True)
class Criterion:
    """One condition of success: `column` of the row compared with `bound`.

    Attributes:
        column: A `runs.csv` column [m].
        bound: The threshold [m].
        at_least: True: the value must be >= bound; False: <= bound.
        label: How a person reads it, e.g. "final error".
        note: Where the bound comes from, or what the value covers, if it is not plain
            (e.g. "R_E - 1 mm").
        optional: A NaN value means nothing to judge (no step the criterion covers):
            the criterion is not applied, rather than missed.
    """

    column: str
    bound: float
    at_least: bool
    label: str
    note: str = ""
    optional: bool = False

    def describe(self, value: float | None = None) -> str:
        """E.g. "clearance >= 99 mm (R_E - 1 mm)", or with a value that misses it,
        "clearance 76.28 mm < 99 mm (R_E - 1 mm)"."""
        note = f" ({self.note})" if self.note else ""
        if value is None:
            return f"{self.label} {'>=' if self.at_least else '<='} {self.bound * 1e3:.4g} mm{note}"
        op = "<" if self.at_least else ">"
        return f"{self.label} {value * 1e3:.4g} mm {op} {self.bound * 1e3:.4g} mm{note}"


@dataclass(frozen=True)
class Success:
    """When a run counts as a success: it finished (status ok) and met every criterion.

    The default rule, for any scenario: back on the path (tail error <= tail_error_m,
    over the steps of the last 20 % where the reference is clear of every detection
    sphere from `settle_s` before to `settle_s` after: a safe detour is not a tracking
    error; with no such step, not judged), at the target (final error <= final_error_m) and, with
    obstacles, the end-effector
    never closer to an obstacle's surface than R_E minus `clearance_tolerance_m` (inside
    R_E the hand itself touches the obstacle).  A whole-run RMS counts only without
    obstacles (a detour round an obstacle is the point, not a tracking error), or where
    the scenario's `[success]` table sets `rms_error_m`.  Being real time is shown beside
    success (`real_time`), never folded into it: it depends on the machine.

    Attributes:
        tail_error_m: Largest allowed error over the steps of the last 20 % where the
            reference is clear of every detection sphere for `settle_s` either side [m].
        settle_s: How long before and after a step the reference must be outside
            every detection sphere R_d = R_o + R_E for its error to count in the tail [s].
        final_error_m: Largest allowed error at the last step [m].
        rms_error_m: Largest allowed RMS error [m]; None: 0.01 without obstacles, not
            checked with them.
        clearance_tolerance_m: How far into the safety margin R_E counts as keeping it [m].
        min_obstacle_distance_m: Smallest allowed distance to an obstacle's surface [m];
            None: R_E - clearance_tolerance_m.
        diverge_error_m: A tracking error above this ends the run as `diverged` [m].
    """

    tail_error_m: float = 0.01
    settle_s: float = 1.0
    final_error_m: float = 0.01
    rms_error_m: float | None = None
    clearance_tolerance_m: float = 0.001
    min_obstacle_distance_m: float | None = None
    diverge_error_m: float = 1.0

    def criteria(self, has_obstacles: bool, ee_radius: float) -> tuple[Criterion, ...]:
        """The conditions a run of a scenario with (or without) obstacles must meet."""
        clear = f"reference ±{self.settle_s:g} s clear of the spheres" if has_obstacles else ""
        out = [
            Criterion(
                "tail_tracked_max_error_m", self.tail_error_m, False, "tail error", clear, True
            ),
            Criterion("final_error_m", self.final_error_m, False, "final error"),
        ]
        rms = self.rms_error_m if self.rms_error_m is not None or has_obstacles else 0.01
        if rms is not None:
            out.append(Criterion("rms_error_m", rms, False, "RMS error"))
        if has_obstacles:
            least, note = self.min_obstacle_distance_m, ""
            if least is None:
                least = ee_radius - self.clearance_tolerance_m
                note = f"R_E - {self.clearance_tolerance_m * 1e3:g} mm"
            out.append(Criterion("min_obstacle_distance_m", least, True, "clearance", note))
        return tuple(out)
