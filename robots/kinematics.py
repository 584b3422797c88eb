"""The base's motion over one control period, exact for a constant input: a
differential-drive base along an arc (no sideways slip), an omnidirectional one with
body-frame (vx, vy) and yaw rate.  In Python floats (a numpy call on one number costs
~10x a float operation, with the same value), with array forms around them: the plant
integrates the robot with them, and a method that predicts its own future state (a delay
it knows) can too."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from mmbench.robots.model import Limits

Array = npt.NDArray[np.float64]

_EPS = float(np.finfo(np.float64).eps)


def _sinc(x: float) -> float:
    """`np.sinc(x)` of one float64 by numpy's own operations (sin(pi x) / (pi x), eps for
    0): the same value, without the array machinery that made it a third of a step
    (`math.sin` is the C library's sine, which numpy's float64 sine is too)."""
    y = math.pi * x
    if y == 0:
        y = _EPS
    return math.sin(y) / y


def unicycle_pose(
    x: float, y: float, phi: float, v: float, omega: float, dt: float
) -> tuple[float, float, float]:
    """Exact pose after moving at constant (v, omega) for dt [s] from (x, y, phi), in
    Python floats (the plant's step)."""
    dphi = omega * dt
    # sinc form: exact for all omega, no division blow-up near omega = 0
    half = 0.5 * dphi
    chord = v * dt * (_sinc(half / math.pi))
    mid = phi + half
    return (x + chord * math.cos(mid), y + chord * math.sin(mid), phi + dphi)


def omni_pose(
    x: float, y: float, phi: float, vx: float, vy: float, omega: float, dt: float
) -> tuple[float, float, float]:
    """Exact pose after moving at constant body-frame (vx, vy) [m/s] and yaw rate omega
    [rad/s] for dt [s] from (x, y, phi), in Python floats.

    The world velocity R(phi + omega t) (vx, vy) integrates to R(phi + omega dt / 2)
    (vx, vy) dt sinc(omega dt / 2): the chord of the arc, turned to its midpoint heading
    (with vy = 0 it is `unicycle_pose`)."""
    half = 0.5 * omega * dt
    k = dt * _sinc(half / math.pi)
    mid = phi + half
    c, s = math.cos(mid), math.sin(mid)
    return (x + k * (c * vx - s * vy), y + k * (s * vx + c * vy), phi + omega * dt)


def unicycle_arc(x: float, y: float, phi: float, v: float, omega: float, dt: float) -> Array:
    """`unicycle_pose` as an array."""
    return np.array(unicycle_pose(float(x), float(y), float(phi), float(v), float(omega), dt))


def omni_arc(
    x: float, y: float, phi: float, vx: float, vy: float, omega: float, dt: float
) -> Array:
    """`omni_pose` as an array."""
    args = (float(x), float(y), float(phi), float(vx), float(vy), float(omega))
    return np.array(omni_pose(*args, dt))


def base_pose(
    base: str, x: float, y: float, phi: float, u: Sequence[float], dt: float
) -> tuple[float, float, float]:
    """The base's exact pose after the base inputs at the front of `u` held for dt [s]."""
    if base == "holonomic":
        return omni_pose(x, y, phi, u[0], u[1], u[2], dt)
    return unicycle_pose(x, y, phi, u[0], u[1], dt)


def base_motion(base: str, s: Array, u: Array, dt: float) -> Array:
    """`base_pose` of a state and an input array, as an array."""
    return np.array(
        base_pose(
            base, float(s[0]), float(s[1]), float(s[2]), np.asarray(u, dtype=float).tolist(), dt
        )
    )


def nominal_step(lim: Limits, s: Array, u: Array, dt: float) -> Array:
    """The state after u held for dt [s] by the nominal robot (no `[plant]` mismatch):
    u clipped to the limits as the plant clips it, the base's exact motion, the arm
    integrated and held within its joint ranges."""
    u_sat = np.asarray(u, dtype=float).clip(lim.u_lower, lim.u_upper)
    base = base_motion(lim.base, s, u_sat, dt)
    arm = (s[3:] + u_sat[lim.n_base :] * dt).clip(lim.q_lower, lim.q_upper)
    return np.concatenate([base, arm])
