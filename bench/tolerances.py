"""The tolerance of every count and threshold in the metrics, in one place.

A count made by comparing floats (a saturated step, a step inside a detection sphere, a
criterion met) must not be flipped by the last bits of a BLAS call: another CPU, or the
same one with another OpenBLAS kernel, computes a QP's answer on its bound a few ulps
inside or outside it.  So each comparison has a tolerance wider than that noise and far
narrower than anything a person reads (docs/runs_csv.md lists them):

- **saturation**: an input (or an arm position) counts as saturated only when the plant
  changed it by more than ``SAT_RTOL`` x the limit it hit plus ``SAT_ATOL`` (1e-9 of a
  1 rad/s limit is 1 nrad/s); the plant applies the clipped value either way;
- **inside a detection sphere** (`obstacle_active_rate`): closer to the surface than
  R_E - ``DISTANCE_TOL_M`` (1 um: the optimisers hold their margin to about 0.1 um, from
  either side);
- **the success rule**: a criterion is met within ``CRITERION_RTOL`` of its bound plus
  ``CRITERION_ATOL`` (a value a last bit past 10 mm still meets "<= 10 mm").

Deadline misses compare measured step times (integer nanoseconds) with dt and have no
tolerance: a measurement is not a rounding.  `fallback_steps` counts a method's own flag.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

SAT_RTOL = 1e-9
SAT_ATOL = 1e-12
DISTANCE_TOL_M = 1e-6
CRITERION_RTOL = 1e-9
CRITERION_ATOL = 1e-12


def saturation_tolerance(lower: npt.ArrayLike, upper: npt.ArrayLike) -> np.ndarray:
    """Per component, how far the plant may move a value onto its box [lower, upper]
    before it counts as saturated: SAT_RTOL x the larger finite bound's magnitude +
    SAT_ATOL (an infinite side is never hit, so it sets nothing)."""
    lo, hi = np.abs(np.asarray(lower, dtype=float)), np.abs(np.asarray(upper, dtype=float))
    finite = np.maximum(np.where(np.isfinite(lo), lo, 0.0), np.where(np.isfinite(hi), hi, 0.0))
    return SAT_RTOL * finite + SAT_ATOL


def changed(before: np.ndarray, after: np.ndarray, tol: np.ndarray) -> npt.NDArray[np.bool_]:
    """Per component, whether clipping moved `before` to `after` by more than `tol`."""
    return np.abs(after - before) > tol


def meets(value: float, bound: float, at_least: bool) -> bool:
    """`value >= bound` (at_least) or `value <= bound`, within CRITERION_RTOL x |bound| +
    CRITERION_ATOL; a NaN never meets a bound."""
    slack = CRITERION_RTOL * abs(bound) + CRITERION_ATOL
    return value >= bound - slack if at_least else value <= bound + slack
