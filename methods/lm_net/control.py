"""Fig. 4's low-level controllers and the plant's reach in one control period.

`LowLevel` turns a reference state of the network into the plant's command
u = [v, omega, theta1_dot, theta2_dot, theta3_dot]; `ReachLimit` bounds how far a
reference may move in one period so that those commands stay within the rate limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mmbench.methods.lm_net.network import Inputs, Weights
from mmbench.methods.task import Array
from mmbench.robots.model import Limits

__all__ = ["Heading", "LowLevel", "ReachLimit"]


class Heading(NamedTuple):
    """cos and sin of the base heading phi in the network's frame."""

    cos: float
    sin: float


@dataclass(frozen=True)
class ReachLimit:
    """How far each rate-limited coordinate can move in one control step.

    Attributes:
        reach: theta1 [rad] (not theta = theta1 + phi), theta2, theta3 [rad], B along and
            across the heading [m].
        theta_reach: theta [rad]: theta moves with theta1 and the heading, at most
            theta1_dot_max dt + omega_max dt.
        d: B ahead of the axle midpoint [m].
    """

    reach: tuple[float, float, float, float, float]
    theta_reach: float
    d: float

    @classmethod
    def of(cls, limits: Limits, d: float, dt: float) -> ReachLimit:
        """The reach of a plant with input limits `limits`, mount offset d [m], period dt [s]."""
        ub = limits.u_upper
        reach = tuple(
            float(x) for x in (ub[2] * dt, ub[3] * dt, ub[4] * dt, ub[0] * dt, d * ub[1] * dt)
        )
        return cls(reach, reach[0] + reach[4] / d, d)  # type: ignore[arg-type]

    def max_move(self, l2: float, l3: float) -> float:
        """How far the end-effector can move in one period [m] when the steps are
        reach-limited (B, then theta, theta2, theta3 on their lever arms l2 + l3, l3),
        with room for curvature."""
        _, r1, r2, r3, r4 = self.reach
        r0 = self.theta_reach
        return 1.5 * (math.hypot(r3, r4) + (l2 + l3) * (r0 + r1) + l3 * r2)

    def within(
        self,
        q: Inputs,
        w: Weights,
        heading: Heading,
        d0: float,
        d1: float,
        d2: float,
        d3: float,
        d4: float,
    ) -> bool:
        """Whether the reference change (w + delta - 1) q is within one step's reach
        (the bounds of `limit`)."""
        reach = self.reach
        bx = (w[3] - 1.0 + d3) * q[3]
        by = (w[4] - 1.0 + d4) * q[4]
        c, sn = heading
        across = c * by - sn * bx
        return (
            abs((w[0] - 1.0 + d0) * q[0] - across / self.d) <= reach[0]
            and abs((w[1] - 1.0 + d1) * q[1]) <= reach[1]
            and abs((w[2] - 1.0 + d2) * q[2]) <= reach[2]
            and abs(c * bx + sn * by) <= reach[3]
            and abs(across) <= reach[4]
        )

    def limit(self, q: Inputs, w: Weights, delta: list[float], heading: Heading) -> list[float]:
        """The step scaled (direction kept) so the reference moves no further in this
        control step than the plant's rate limits allow: B by at most v_max dt along the
        heading and d omega_max dt across it, |d theta_i| <= theta_i_dot_max dt (i = 2, 3),
        and |d theta - omega dt| <= theta1_dot_max dt (weights start at 1, so w - 1 is the
        step so far).

        theta = theta1 + phi, and `LowLevel` commands theta1_dot = d theta / dt - omega:
        the bound is on theta1's own motion, with omega dt = (B's move across the heading)
        / d, the first-order off-axle law `LowLevel` applies (within the omega limits,
        which the across bound keeps it in).  Like the other bounds it is on the
        feed-forward: the feedback terms of `LowLevel` (and, with `exact_base`, the
        O(dt^2) difference of the exact arc's omega) are not in it, so a robot that lags
        its reference can still saturate.
        """
        # the reference change as a + s b, for s in [0, 1]
        a = [(w[k] - 1.0) * q[k] for k in range(5)]
        b = [delta[k] * q[k] for k in range(5)]
        c, sn = heading
        across_a, across_b = -sn * a[3] + c * a[4], -sn * b[3] + c * b[4]
        inv_d = 1.0 / self.d
        pairs = [
            (a[0] - inv_d * across_a, b[0] - inv_d * across_b),  # theta1 = theta - phi
            (a[1], b[1]),
            (a[2], b[2]),
            (c * a[3] + sn * a[4], c * b[3] + sn * b[4]),
            (across_a, across_b),
        ]
        s = 1.0
        for (ak, bk), rk in zip(pairs, self.reach, strict=True):
            if abs(ak + bk) > rk and bk != 0.0:
                s = min(s, max(0.0, (rk - math.copysign(ak, bk)) / abs(bk)))
        if s >= 1.0:
            return delta
        return [s * x for x in delta]

    def far_apart(self, q: Inputs, q_meas: Inputs, periods: float) -> bool:
        """Whether q is further from q_meas than `periods` periods of motion at the rate
        limits in any coordinate (theta, theta2, theta3, B)."""
        reach = self.reach
        bx, by = q[3] - q_meas[3], q[4] - q_meas[4]
        lim_b = periods * math.hypot(reach[3], reach[4])
        return (
            abs(q[0] - q_meas[0]) > periods * self.theta_reach
            or abs(q[1] - q_meas[1]) > periods * reach[1]
            or abs(q[2] - q_meas[2]) > periods * reach[2]
            or bx * bx + by * by > lim_b * lim_b
        )


@dataclass(frozen=True)
class LowLevel:
    """Fig. 4's low-level controllers.

    Attributes:
        dt: Control period [s].
        kb: Feedback gain of the base's B-point controller [1/s].
        ka: Feedback gain of the arm's joint controllers [1/s].
        d: B ahead of the axle midpoint [m].
        omega_lo, omega_hi: The plant's limits on omega [rad/s].
        exact_base: Invert the plant's exact arc for the base command.
    """

    dt: float
    kb: float
    ka: float
    d: float
    omega_lo: float
    omega_hi: float
    exact_base: bool

    @classmethod
    def of(
        cls, limits: Limits, d: float, dt: float, base_kp: float, arm_kp: float, exact_base: bool
    ) -> LowLevel:
        """The controllers for a plant with input limits `limits`; gains [1/s] capped at 1/dt."""
        return cls(
            dt=dt,
            kb=min(base_kp, 1.0 / dt),
            ka=min(arm_kp, 1.0 / dt),
            d=d,
            omega_lo=float(limits.u_lower[1]),
            omega_hi=float(limits.u_upper[1]),
            exact_base=exact_base,
        )

    def command(self, s: Array, q_prev: Inputs, q_next: Inputs, q_meas: Inputs) -> Array:
        """Commands that take the robot from its measured state towards q_next in dt.

        Each reference coordinate: feed-forward of the reference change over dt plus
        proportional feedback on the tracking error of the previous reference.  The base
        drives B with the off-axle point law ([xB_dot, yB_dot] = R(phi) diag(1, d)
        [v, omega]); theta1 follows theta - phi with phi the heading *predicted* at the
        end of the step (phi + omega dt, omega as the plant will saturate it), so that
        theta = theta1 + phi lands on its reference.
        """
        dt, kb, ka, d = self.dt, self.kb, self.ka, self.d
        phi = float(s[2])
        bx = (q_next[3] - q_prev[3]) / dt + kb * (q_prev[3] - q_meas[3])
        by = (q_next[4] - q_prev[4]) / dt + kb * (q_prev[4] - q_meas[4])
        c, sn = math.cos(phi), math.sin(phi)
        if self.exact_base:
            v, omega = self.arc_command(
                float(s[0]), float(s[1]), phi, q_meas[3] + bx * dt, q_meas[4] + by * dt
            )
        else:
            v = c * bx + sn * by
            omega = (-sn * bx + c * by) / d
        omega_applied = min(max(omega, self.omega_lo), self.omega_hi)
        theta_rate = (q_next[0] - q_prev[0]) / dt + ka * (q_prev[0] - q_meas[0])
        return np.array(
            [
                v,
                omega,
                theta_rate - omega_applied,
                (q_next[1] - q_prev[1]) / dt + ka * (q_prev[1] - q_meas[1]),
                (q_next[2] - q_prev[2]) / dt + ka * (q_prev[2] - q_meas[2]),
            ]
        )

    def arc_command(
        self, x: float, y: float, phi: float, bx: float, by: float
    ) -> tuple[float, float]:
        """(v [m/s], omega [rad/s]) whose exact unicycle arc over dt puts B at (bx, by).

        The axle ends at A' = B' - d u(phi'), and an arc from A at heading phi ending at
        heading phi' has its chord along u((phi + phi') / 2): one scalar equation in phi',
        solved by Newton from the first-order off-axle law.
        """
        dt, d = self.dt, self.d
        c, sn = math.cos(phi), math.sin(phi)
        dx, dy = bx - x - d * c, by - y - d * sn  # B' - B
        p1 = phi + (-sn * dx + c * dy) / d  # first-order heading after the step
        for _ in range(3):  # quadratic convergence from an O(dt^2) start
            m = 0.5 * (phi + p1)
            cm, sm = math.cos(m), math.sin(m)
            ax, ay = bx - d * math.cos(p1) - x, by - d * math.sin(p1) - y  # A' - A
            f = cm * ay - sm * ax
            if abs(f) < 1e-14:
                break
            # df/dphi' with dA'/dphi' = d (sin phi', -cos phi')
            df = -0.5 * (sm * ay + cm * ax) + cm * (-d * math.cos(p1)) - sm * (d * math.sin(p1))
            if df == 0.0:
                break
            p1 -= f / df
        m = 0.5 * (phi + p1)
        ax, ay = bx - d * math.cos(p1) - x, by - d * math.sin(p1) - y
        chord = math.cos(m) * ax + math.sin(m) * ay
        omega = (p1 - phi) / dt
        half = 0.5 * (p1 - phi)
        sinc = math.sin(half) / half if abs(half) > 1e-9 else 1.0
        return chord / (dt * sinc), omega
