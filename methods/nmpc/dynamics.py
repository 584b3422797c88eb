"""The model's transition F(s, u, h): the plant's own discretisation, in CasADi.

The exact unicycle arc for a constant input, in a sinc form that stays smooth through
omega = 0; arm joints integrate exactly.  So a plan feasible for the model is feasible
for the plant.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["transition"]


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
