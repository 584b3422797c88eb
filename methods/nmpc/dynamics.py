"""The model's transition F(s, u, h): the plant's own discretisation, in CasADi.

The exact unicycle arc for a constant input (a holonomic base: the exact omnidirectional
motion), in a sinc form that stays smooth through omega = 0; arm joints integrate
exactly.  So a plan feasible for the model is feasible for the plant.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca

__all__ = ["transition", "transition_holonomic", "transition_for"]


def _sinc(x: ca.SX) -> ca.SX:
    """sin(x)/x, smooth through 0: a Taylor branch near 0 (if_else masks the 0/0)."""
    small = ca.fabs(x) < 1e-3
    x2 = x * x
    return ca.if_else(small, 1.0 - x2 / 6.0 + x2 * x2 / 120.0, ca.sin(x) / x)


def transition(s: ca.SX, u: ca.SX, h: float | ca.SX) -> ca.SX:
    """State after input u held for h [s]: the plant's exact arc and joint integration."""
    dphi = u[1] * h
    half = 0.5 * dphi
    chord = u[0] * h * _sinc(half)
    mid = s[2] + half
    return ca.vertcat(
        s[0] + chord * ca.cos(mid), s[1] + chord * ca.sin(mid), s[2] + dphi, s[3:] + u[2:] * h
    )


def transition_holonomic(s: ca.SX, u: ca.SX, h: float | ca.SX) -> ca.SX:
    """State after u = (vx, vy, omega, arm rates) held for h [s], body-frame velocity: the
    plant's exact omnidirectional motion, the chord R(mid) (vx, vy) h sinc(omega h / 2)."""
    half = 0.5 * u[2] * h
    k = h * _sinc(half)
    mid = s[2] + half
    c, sn = ca.cos(mid), ca.sin(mid)
    return ca.vertcat(
        s[0] + k * (c * u[0] - sn * u[1]),
        s[1] + k * (sn * u[0] + c * u[1]),
        s[2] + 2.0 * half,
        s[3:] + u[3:] * h,
    )


def transition_for(base: str) -> Callable[[ca.SX, ca.SX, float | ca.SX], ca.SX]:
    """The transition of base type `base` (robots.spec.BASE_TYPES)."""
    return transition_holonomic if base == "holonomic" else transition
