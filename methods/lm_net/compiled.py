"""The corrected rule's training loop without an obstacle in reach, compiled to C.

`LmRule.train` in Python costs ~6 us an iteration (forward, backward, the diagonal step,
the reach check, the cost and the accept/reject, each a few dozen float operations and
calls).  Where no obstacle is within the step's reach (`near` is empty) and the step is
the diagonal one of the corrected rule, the whole loop is one CasADi function: one
iteration built from the same `OperationNet` (made with CasADi's cos, sin and acos),
repeated `iterations` times by `mapaccum`, compiled (`compiled_kinematics`), so a step
makes one call.

It computes what the Python loop computes, in the same operations: the diagonal step
(`LmRule._plain_step`), the reach limit (`ReachLimit.within` / `limit`, written without
branches), the cost (`objective.cost`, the obstacles' terms switched by `if_else`) and
the corrected accept/reject.  A trial step that Python would reject by an exception (a
division by zero on the arccos fold) gives NaN or inf here, which no comparison accepts:
rejected as well.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import casadi as ca

from mmbench.methods.common.codegen import Codegen
from mmbench.methods.common.compiled_kinematics import BufferedCall, compile_or_interpret
from mmbench.methods.lm_net.control import ReachLimit
from mmbench.methods.lm_net.network import Nodes, OperationNet, Weights
from mmbench.methods.lm_net.settings import LmNetSettings

__all__ = ["CompiledTraining"]

CASADI_MATH = SimpleNamespace(cos=ca.cos, sin=ca.sin, acos=ca.acos)
N_STATE = 5 + 14 + 2  # w, the nodes, E, mu


def _within(reach: ReachLimit, q, w, c, sn, d) -> ca.SX:
    """`ReachLimit.within` as a 0/1 expression."""
    r = reach.reach
    bx = (w[3] - 1.0 + d[3]) * q[3]
    by = (w[4] - 1.0 + d[4]) * q[4]
    across = c * by - sn * bx
    tests = [
        ca.fabs((w[0] - 1.0 + d[0]) * q[0] - across / reach.d) <= r[0],
        ca.fabs((w[1] - 1.0 + d[1]) * q[1]) <= r[1],
        ca.fabs((w[2] - 1.0 + d[2]) * q[2]) <= r[2],
        ca.fabs(c * bx + sn * by) <= r[3],
        ca.fabs(across) <= r[4],
    ]
    ok = tests[0]
    for t in tests[1:]:
        ok = ca.logic_and(ok, t)
    return ok


def _limited(reach: ReachLimit, q, w, c, sn, delta) -> list[ca.SX]:
    """`ReachLimit.limit` without branches."""
    a = [(w[k] - 1.0) * q[k] for k in range(5)]
    b = [delta[k] * q[k] for k in range(5)]
    across_a, across_b = -sn * a[3] + c * a[4], -sn * b[3] + c * b[4]
    inv_d = 1.0 / reach.d
    pairs = [
        (a[0] - inv_d * across_a, b[0] - inv_d * across_b),
        (a[1], b[1]),
        (a[2], b[2]),
        (c * a[3] + sn * a[4], c * b[3] + sn * b[4]),
        (across_a, across_b),
    ]
    s = ca.SX(1.0)
    for (ak, bk), rk in zip(pairs, reach.reach, strict=True):
        binds = ca.logic_and(ca.fabs(ak + bk) > rk, bk != 0.0)
        cand = ca.fmax(0.0, (rk - ca.copysign(ak, bk)) / ca.fabs(bk))
        s = ca.if_else(binds, ca.fmin(s, cand), s)
    return [ca.if_else(s >= 1.0, x, s * x) for x in delta]


def _cost(n, r, obs: ca.SX, m: int, alpha: float) -> ca.SX:
    """`objective.cost` with the obstacles' terms switched by `if_else`."""
    ex, ey, ez = n[8] - r[0], n[9] - r[1], n[10] - r[2]
    e = ex * ex + ey * ey + ez * ez
    for o in range(m):
        ox, oy, oz, r_d, beta, shift = (obs[6 * o + i] for i in range(6))
        dx, dy, dz = n[8] - ox, n[9] - oy, n[10] - oz
        dist = ca.sqrt(dx * dx + dy * dy + dz * dz)
        e = e + ca.if_else(dist < r_d, alpha * (ca.exp(-beta * dist) - shift), 0.0)
    return e


def iteration_function(
    net: OperationNet, st: LmNetSettings, reach: ReachLimit, m: int
) -> ca.Function:
    """One corrected-rule iteration: (state [w, n, E, mu], params [q, r, cos, sin,
    obstacles]) -> the next state."""
    # symbolic: OperationNet's annotations are those of its numeric use (floats)
    sym: Any = OperationNet(net.l1, net.l2, net.l3, lib=CASADI_MATH)
    x = ca.SX.sym("x", N_STATE)
    p = ca.SX.sym("p", 10 + 6 * m)
    w = [x[k] for k in range(5)]
    n = [x[5 + k] for k in range(14)]
    E, mu = x[19], x[20]
    q = [p[k] for k in range(5)]
    r = [p[5], p[6], p[7]]
    c, sn = p[8], p[9]
    obs = p[10:]
    # the diagonal step of `LmRule._plain_step`
    g = sym.gradient(
        q, w, sym.backward(n, 2.0 * (n[8] - r[0]), 2.0 * (n[9] - r[1]), 2.0 * (n[10] - r[2]))
    )
    D = sym.jtj_diagonal(q, w, n)
    d = [-0.5 * g[k] / (D[k] + mu) for k in range(5)]
    if st.reach_limit:
        ok = _within(reach, q, w, c, sn, d)
        d = [
            ca.if_else(ok, dk, lk)
            for dk, lk in zip(d, _limited(reach, q, w, c, sn, d), strict=True)
        ]
    w_new = [w[k] + d[k] for k in range(5)]
    n_new = list(sym.forward(q, w_new))
    E_new = _cost(n_new, r, obs, m, st.alpha)
    better = E_new < E
    out = [
        ca.if_else(better, a, b) for a, b in zip([*w_new, *n_new, E_new], [*w, *n, E], strict=True)
    ]
    mu_next = ca.if_else(better, ca.fmax(mu * st.mu_dec, st.mu0), mu * st.mu_inc)
    return ca.Function("lm_iteration", [x, p], [ca.vertcat(*out, mu_next)])


class CompiledTraining:
    """`iterations` corrected-rule iterations as one call (see the module docstring)."""

    def __init__(self, net: OperationNet, st: LmNetSettings, reach: ReachLimit, m: int) -> None:
        it = iteration_function(net, st, reach, m)
        x0 = ca.MX.sym("x0", N_STATE)
        p = ca.MX.sym("p", 10 + 6 * m)
        xs = it.mapaccum("lm_loop", st.iterations)(x0, ca.repmat(p, 1, st.iterations))
        f = ca.Function("lm_train", [x0, p], [xs[:, -1]], ["x0", "p"], ["x"])
        self.codegen: Codegen | None
        (f,), self.codegen = compile_or_interpret("lm_net", "lm_train", [f], st.codegen)
        call = self._call = BufferedCall(f)
        self._x0, self._p, self._x = call.arg["x0"], call.arg["p"], call.res["x"]

    def train(
        self, q, w: Weights, n: Nodes, E: float, mu: float, r, heading, obstacles
    ) -> tuple[Weights, Nodes, float, float]:
        """(w, n, E, mu) after the iterations from (w, n, E, mu), towards r [m]."""
        x0, p = self._x0, self._p
        x0[0:5] = w
        x0[5:19] = n
        x0[19] = E
        x0[20] = mu
        p[0:5] = q
        p[5:8] = r
        p[8], p[9] = heading
        for o, sphere in enumerate(obstacles):
            p[10 + 6 * o : 16 + 6 * o] = sphere
        self._call()
        x = self._x.tolist()
        return (tuple.__new__(Weights, x[0:5]), tuple.__new__(Nodes, x[5:19]), x[19], x[20])
