"""The learning rule: Levenberg-Marquardt iterations on the operation network.

`LmRule.train` runs `iterations` LM trial steps at the network's inputs q towards a
reference r, each judged on E_p (`objective.cost`) and accepted or rejected with the
damping mu updated, by the corrected rule (docs/paper_errata.md) or the printed one.
The obstacles and the heading (for the reach limit) are arguments, so the same rule
trains in the world frame and in a step's local frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from mmbench.methods.errors import Diverged
from mmbench.methods.lm_net.compiled import CompiledTraining
from mmbench.methods.lm_net.control import Heading, ReachLimit
from mmbench.methods.lm_net.network import Inputs, Nodes, OperationNet, Weights
from mmbench.methods.lm_net.objective import (
    Point,
    Sphere,
    TieBreak,
    cost,
    near_obstacles,
    output_error,
)
from mmbench.methods.lm_net.settings import LmNetSettings

__all__ = ["LmRule", "Training"]

_new = tuple.__new__  # NamedTuple construction without the keyword handling (hot path)
HInv = Callable[[list[float]], list[float]]


class Training(NamedTuple):
    """The outcome of one control step's training.

    Attributes:
        w: The trained weights.
        n: The node outputs at those weights.
        E: E_p after the iterations [m^2].
        E_start: E_p before them [m^2].
    """

    w: Weights
    n: Nodes
    E: float
    E_start: float


class LmRule:
    """The LM training of `net`, with the damping mu and the tie-break sides as its state.

    Args:
        net: The operation network.
        settings: rule, iterations, full, mu0, mu_inc, mu_dec, alpha, v_around and
            reach_limit are read.
        reach: The plant's reach in one period (`reach_limit`).
        max_move: How far the end-effector can move in one reach-limited period [m].
        dt: Control period [s].
        n_obstacles: How many obstacles the run has.
    """

    def __init__(
        self,
        net: OperationNet,
        settings: LmNetSettings,
        reach: ReachLimit,
        max_move: float,
        dt: float,
        n_obstacles: int,
    ) -> None:
        self.net = net
        self.settings = settings
        self.paper = settings.paper
        self.reach = reach
        self.max_move = max_move
        self.mu = settings.mu0
        self.tie = TieBreak(settings.v_around * dt, n_obstacles)
        self._reach_limit = settings.reach_limit
        self._plain_rule = not self.paper and not settings.full
        # the plain rule's loop as one compiled call, for the steps with no obstacle near
        self._compiled = (
            CompiledTraining(net, settings, reach, n_obstacles) if self._plain_rule else None
        )

    def train(
        self, q: Inputs, r: Point, w: Weights, obstacles: tuple[Sphere, ...], heading: Heading
    ) -> Training:
        """`iterations` LM iterations on the network at inputs q from weights w, towards
        reference r [m], with `obstacles` and `heading` in the network's frame."""
        st = self.settings
        net = self.net
        n = net.forward(q, w)
        near = obstacles
        if obstacles and not self.paper:
            r = self.tie.target(n, r, obstacles)
            near = near_obstacles(n, obstacles, self.max_move if st.reach_limit else None)
        E = E_start = cost(n, r, obstacles, st.alpha)
        if self._compiled is not None and not near:
            w, n, E, self.mu = self._compiled.train(q, w, n, E, self.mu, r, heading, obstacles)
            self._check_finite(w, E)
            return Training(w, n, E, E_start)
        for _ in range(st.iterations):
            try:
                w_new = self.proposal(q, w, n, r, near, heading)
                n_new = net.forward(q, w_new)
                E_new = cost(n_new, r, obstacles, st.alpha)
            except (ZeroDivisionError, ValueError, OverflowError):
                # a trial weight on the edge of the arccos folding: a failed step
                w_new, n_new, E_new = w, n, math.inf
            improved = E_new < E
            if self.paper:
                # section 6 as printed: no rejection; mu up on improvement, down otherwise
                w, n, E = w_new, n_new, E_new
                self.mu *= st.mu_inc if improved else st.mu_dec
            elif improved:
                w, n, E = w_new, n_new, E_new
                self.mu = max(self.mu * st.mu_dec, st.mu0)
            else:
                self.mu *= st.mu_inc
        self._check_finite(w, E)
        return Training(w, n, E, E_start)

    @staticmethod
    def _check_finite(w: Weights, E: float) -> None:
        if not math.isfinite(E) or not all(map(math.isfinite, w)):
            finite_e = math.isfinite(E)
            raise Diverged(
                f"network not finite (E_p = {E}, weights = {tuple(w)})",
                quantity="weights" if finite_e else "E_p",
                value=next(x for x in w if not math.isfinite(x)) if finite_e else E,
            )

    def proposal(
        self, q: Inputs, w: Weights, n: Nodes, r: Point, near: tuple[Sphere, ...], heading: Heading
    ) -> Weights:
        """One LM trial step from weights w (node outputs n) towards reference r, with the
        obstacles `near` in reach of this control step (the printed rule reads its
        obstacles from `near` too)."""
        if self._plain_rule and not near:
            return self._plain_step(q, w, n, r, heading)
        if self.paper:
            eps = output_error(n, r, near, self.settings.alpha, True)
            net = self.net
            g = net.gradient(q, w, net.backward(n, *eps))
            # (23): w <- w - j eps / (j^2 + mu), j the local derivative of (24)
            j = net.local_derivatives(q, w)
            mu = self.mu
            return Weights(*(w[k] - g[k] / (j[k] * j[k] + mu) for k in range(5)))
        return self._corrected_step(q, w, n, r, near, heading)

    def _plain_step(self, q: Inputs, w: Weights, n: Nodes, r: Point, heading: Heading) -> Weights:
        """The corrected diagonal step without obstacles: the hot path, written out."""
        net, mu = self.net, self.mu
        g = net.gradient(
            q,
            w,
            net.backward(n, 2.0 * (n[8] - r[0]), 2.0 * (n[9] - r[1]), 2.0 * (n[10] - r[2])),
        )
        D = net.jtj_diagonal(q, w, n)
        d0, d1, d2 = (
            -0.5 * g[0] / (D[0] + mu),
            -0.5 * g[1] / (D[1] + mu),
            -0.5 * g[2] / (D[2] + mu),
        )
        d3, d4 = -0.5 * g[3] / (D[3] + mu), -0.5 * g[4] / (D[4] + mu)
        if self._reach_limit and not self.reach.within(q, w, heading, d0, d1, d2, d3, d4):
            d0, d1, d2, d3, d4 = self.reach.limit(q, w, [d0, d1, d2, d3, d4], heading)
        return _new(Weights, (w[0] + d0, w[1] + d1, w[2] + d2, w[3] + d3, w[4] + d4))

    def _corrected_step(
        self, q: Inputs, w: Weights, n: Nodes, r: Point, near: tuple[Sphere, ...], heading: Heading
    ) -> Weights:
        """The corrected step, diagonal or 5 x 5 (`full`), with the obstacles `near`."""
        net, mu = self.net, self.mu
        reach = self.reach
        # J^T e = dE_track/dw / 2 (E_track = |e|^2, e = x3 - r): one backward pass
        g = net.gradient(
            q, w, net.backward(n, 2.0 * (n.x31 - r[0]), 2.0 * (n.x32 - r[1]), 2.0 * (n.x33 - r[2]))
        )
        h_inv: HInv
        if self.settings.full:
            J = net.jacobian(q, w, n)
            A = [[sum(J[i][a] * J[i][c] for i in range(3)) for c in range(5)] for a in range(5)]
            for a in range(5):
                A[a][a] += mu
            H = np.asarray(A)

            def h_inv(v: list[float]) -> list[float]:
                return [float(x) for x in np.linalg.solve(H, np.asarray(v))]

            delta = [-x for x in h_inv([0.5 * gk for gk in g])]
        else:
            # the full-chain (J^T J)_kk, not the local j^2 of (24)
            D = net.jtj_diagonal(q, w, n)
            h0, h1, h2, h3, h4 = D[0] + mu, D[1] + mu, D[2] + mu, D[3] + mu, D[4] + mu
            d0, d1, d2 = -0.5 * g[0] / h0, -0.5 * g[1] / h1, -0.5 * g[2] / h2
            d3, d4 = -0.5 * g[3] / h3, -0.5 * g[4] / h4
            if not near:
                if self._reach_limit and not reach.within(q, w, heading, d0, d1, d2, d3, d4):
                    d0, d1, d2, d3, d4 = reach.limit(q, w, [d0, d1, d2, d3, d4], heading)
                return Weights(w[0] + d0, w[1] + d1, w[2] + d2, w[3] + d3, w[4] + d4)
            delta = [d0, d1, d2, d3, d4]

            def h_inv(v: list[float]) -> list[float]:
                return [v[0] / h0, v[1] / h1, v[2] / h2, v[3] / h3, v[4] / h4]

        if near:
            delta = self._obstacle_step(q, w, n, delta, h_inv, near)
        if self._reach_limit and not reach.within(q, w, heading, *delta):
            delta = reach.limit(q, w, delta, heading)
        return Weights(
            w[0] + delta[0], w[1] + delta[1], w[2] + delta[2], w[3] + delta[3], w[4] + delta[4]
        )

    def _obstacle_step(
        self,
        q: Inputs,
        w: Weights,
        n: Nodes,
        delta: list[float],
        h_inv: HInv,
        near: tuple[Sphere, ...],
    ) -> list[float]:
        """The LM step of (28) with the obstacle term in it.

        Gauss-Newton models the tracking term; the obstacle term, not a squared residual,
        enters by its first-order model alpha beta exp(-beta d) (R_d - d), switched on
        where the step crosses into the detection sphere (alpha of (26)).  The model's
        minimiser is the free step `delta` if it stays outside; else the step that stops on
        the sphere (sliding along it) if the tracking pull is weaker than the obstacle
        cost's slope there; else the step with the full slope (pushed from inside).
        Obstacles (those of `near`) are taken one after the other.
        """
        nt = self.net.forward(q, Weights(*(w[k] + delta[k] for k in range(5))))
        alpha = self.settings.alpha
        for ox, oy, oz, r_d, beta, _ in near:
            dx, dy, dz = n.x31 - ox, n.x32 - oy, n.x33 - oz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            tx, ty, tz = nt.x31 - ox, nt.x32 - oy, nt.x33 - oz
            if dist >= r_d and tx * tx + ty * ty + tz * tz >= r_d * r_d:
                continue  # neither here nor after the free step inside this sphere
            if dist < 1e-12:
                continue  # no direction to push in
            # a = d(dist)/dw: the backward pass of the unit outward normal
            a = self.net.gradient(q, w, self.net.backward(n, dx / dist, dy / dist, dz / dist))
            ha = h_inv(list(a))
            aha = sum(a[k] * ha[k] for k in range(5))
            if aha <= 0.0:
                continue
            slope = alpha * beta * math.exp(-beta * min(dist, r_d))
            lam = (r_d - dist - sum(a[k] * delta[k] for k in range(5))) / aha
            lam = min(lam, 0.5 * slope)
            if lam > 0.0:
                delta = [delta[k] + lam * ha[k] for k in range(5)]
        return delta
