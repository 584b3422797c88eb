"""Warm starts on the OCP's non-uniform grid: index maps that shift a plan by one control
period (`shift_maps`), for the decision vector and the multipliers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmbench.methods.nmpc.ocp import Ocp

__all__ = ["ShiftMaps", "shift_maps"]


@dataclass(frozen=True)
class ShiftMaps:
    """Index maps that shift a plan by one control period on the (non-uniform) grid.

    Attributes:
        intervals: Old interval behind each new one, shape (N,).
        x: Map of the decision vector, for its multipliers, shape (n_x,).
        g: Map of the constraint rows, for their multipliers, shape (n_g,).
    """

    intervals: np.ndarray
    x: np.ndarray
    g: np.ndarray


def shift_maps(ocp: Ocp, dt: float) -> ShiftMaps:
    """New interval k covers [dt + tau_k, dt + tau_{k+1}] of the old plan's time axis; it
    takes the old input in effect at its midpoint (the last one past the horizon)."""
    tau = ocp.tau
    N = len(ocp.h)
    mid = dt + 0.5 * (tau[:-1] + tau[1:])
    j = np.clip(np.searchsorted(tau, mid, side="right") - 1, 0, N - 1)
    xmap = np.arange(len(ocp.lbx))
    gmap = np.arange(len(ocp.lbg))
    for k in range(N):
        xmap[ocp.iu[k]] = ocp.iu[j[k]]
        xmap[ocp.is_[k]] = ocp.is_[j[k]]
        xmap[ocp.isl[k]] = ocp.isl[j[k]]
        gmap[ocp.ig_dyn[k]] = ocp.ig_dyn[j[k]]
        gmap[ocp.ig_obs[k]] = ocp.ig_obs[j[k]]
    return ShiftMaps(intervals=j, x=xmap, g=gmap)
