"""`lm_net` and `lm_net_paper`: the seed paper's operation network trained online.

At every control step the network of eq. (3) (`methods.operation_net`), fed with the
state q = [theta = theta1 + phi, theta2, theta3, xB, yB], is trained for a few
iterations so that its output x3 approaches the reference r(t + dt); the trained weights
then scale the inputs into the next reference state (eq. 25), which the low-level
controllers of Fig. 4 turn into commands u = [v, omega, theta1_dot, theta2_dot,
theta3_dot] for the shared plant.

`lm_net` (rule = "corrected") is the rule of docs/paper_errata.md:
- eps3 = dE/dx3 = 2 (x3 - r) (+ the obstacle term), the sign of (12) fixed;
- diagonal Levenberg-Marquardt w_k <- w_k - (J_k^T e) / ((J^T J)_kk + mu) with the
  full-chain (J^T J)_kk (or, with `full`, the 5 x 5 step (J^T J + mu I)^-1 J^T e);
- mu decreased on improvement, increased and the step rejected otherwise, mu >= mu0;
- weights reset to 1 after every transfer;
- obstacle cost alpha (exp(-beta d) - exp(-beta R_d)) inside the detection sphere
  R_d = R_o + R_E: shifted so it does not jump where the sphere is entered.
Three additions the paper does not have, each because the rule above failed without it
(README.md, "lm_net", has the figures):
- the obstacle term enters the LM step by its first-order model, switched where the
  step crosses the sphere (`_obstacle_step`): Gauss-Newton alone never sees an obstacle
  from outside, and every step into the sphere was rejected until the tracking error
  dragged the end-effector through it;
- each step is scaled to what the plant can do in one period (`_limit_reach`), so the
  reference the step is judged at is one the robot can reach;
- a deterministic tie-break round an obstacle dead on the path (`tie_break`).

`lm_net_paper` (rule = "paper") is the learning rule exactly as printed, and it fails:
- eps3 = 2 (r - x3) (6) and eps12 = -eps22 l2 - ... (12) make every update of (17)-(23)
  a step *up* the error (gradient ascent);
- (23) divides by the local j^2 + mu of (24) instead of the full-chain (J^T J)_kk, and
  its numerator j eps is twice the LM one;
- mu is increased when the error improved and decreased otherwise (section 6), with no
  step rejection and no floor, so the ascent speeds up as it goes;
- the weights are kept from one step to the next (compounding, eq. 25 read literally);
- the obstacle cost (26)-(28) is unshifted.
On the paper's own line the first step's training multiplies E_p by 1e5 and throws
theta2 out of the network's domain; the run ends as `diverged` at step 0 (a reference
that leaves the domain while the training raised E_p is the rule's divergence, and a
non-finite network is one too).

Domain: the network is the kinematics of the paper's robot only (three revolute arm
joints, a vertical one then two horizontal ones, the mount B ahead of the axle) and its
arccos folding equals the kinematics only for theta, theta2 in (0, pi).  Another robot,
or a state or reference outside that domain, ends the run with `OutOfDomain`.
The geometry (d, l1, l2, l3) is read from the robot's Pinocchio model and the network's
output is checked against `robot.ee_position` at reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmbench.methods.base import Array, Command, Method, Observation, Settings
from mmbench.methods.errors import MethodFailure, OutOfDomain
from mmbench.methods.obstacle_geometry import side_direction_xy, side_sign
from mmbench.methods.operation_net import ONES, Inputs, Nodes, OperationNet, Weights
from mmbench.methods.reference_grid import ReferenceGrid
from mmbench.methods.task import Task
from mmbench.robots.model import Robot

RULES = ("corrected", "paper")
NET_INPUTS = ("reference", "measured")
FRAMES = ("world", "local")
# theta and theta2 must stay this far inside (0, pi) [rad]: at the edges the arccos folds
# and the backward pass divides by sin(theta), sin(theta2)
DOMAIN_MARGIN = 1e-3
# network output vs robot.ee_position at reset [m]
GEOMETRY_TOL = 1e-9
_new = tuple.__new__  # NamedTuple construction without the keyword handling (hot path)


@dataclass(frozen=True)
class LmNetSettings(Settings):
    """Settings of `lm_net` / `lm_net_paper`.

    Attributes:
        rule: "corrected" (docs/paper_errata.md) or "paper" (the printed equations).
        iterations: Training iterations per control step.
        full: Take the 5 x 5 LM step instead of the diagonal one (corrected rule only).
        mu0: Initial LM damping, and its floor in the corrected rule.
        mu_inc: Damping factor on a failed iteration (corrected); on an improved one (paper).
        mu_dec: Damping factor on an improved iteration (corrected); on a failed one (paper).
        alpha: Weight of the obstacle cost inside the detection sphere.
        beta: Shape of the obstacle cost [1/m]; 0 means 1/R_o of each obstacle.
        net_input: "reference": the network's input is its own previous reference state
            (eq. 5, the paper's recursion); "measured": the measured state.
        base_kp: Feedback gain [1/s] of the base's B-point controller, capped at 1/dt.
        arm_kp: Feedback gain [1/s] of the arm's joint controllers, capped at 1/dt.
            (The feed-forward already takes the robot onto the reference when it is
            followed; the feedback only corrects what the plant did not do, and a
            deadbeat 1/dt would pass measurement noise at full gain.)
        exact_base: Invert the plant's exact arc for the base command, so B lands on its
            reference; otherwise the first-order off-axle point law alone.
        v_around: Corrected rule: least tangential speed [m/s] round an obstacle whose
            detection sphere holds the end-effector while the reference pulls it inwards
            (the deterministic tie-break of the symmetric case; 0 turns it off).
        reach_limit: Corrected rule: scale each LM step so the reference moves no further
            in one control step than the plant's rate limits allow (the step is then
            judged, accepted or rejected, at a reference the robot can reach).
        reanchor: With net_input = "reference": restart the recursion from the measured
            state when the robot is more than this many periods of full-rate motion away
            from the reference (0: never).
        frame: "world": the network in the world frame, as in the paper (theta must stay
            in (0, pi)); "local": in a frame turned and shifted at every step so that
            theta = pi/2 and B = (frame_offset, frame_offset) (see `_step_local`).
        frame_offset: B's coordinates [m] in the local frame (the authority of b1, b2).
    """

    rule: str = "corrected"
    iterations: int = 5
    full: bool = False
    mu0: float = 0.05
    mu_inc: float = 1.05
    mu_dec: float = 0.95
    alpha: float = 1.0
    beta: float = 0.0
    net_input: str = "reference"
    base_kp: float = 10.0
    arm_kp: float = 10.0
    exact_base: bool = True
    v_around: float = 0.3
    reach_limit: bool = True
    reanchor: float = 10.0
    frame: str = "world"
    frame_offset: float = 1.0

    def __post_init__(self) -> None:
        if self.rule not in RULES:
            raise ValueError(f"rule = {self.rule!r}: allowed: {', '.join(RULES)}")
        if self.net_input not in NET_INPUTS:
            raise ValueError(f"net_input = {self.net_input!r}: allowed: {', '.join(NET_INPUTS)}")
        if self.frame not in FRAMES:
            raise ValueError(f"frame = {self.frame!r}: allowed: {', '.join(FRAMES)}")
        if self.reanchor < 0:
            raise ValueError(f"reanchor = {self.reanchor} must be >= 0")
        if self.frame_offset <= 0:
            raise ValueError(f"frame_offset = {self.frame_offset} must be > 0")
        if self.iterations < 1:
            raise ValueError(f"iterations = {self.iterations} must be >= 1")
        if self.full and self.rule == "paper":
            raise ValueError("full = true is a corrected-rule option (the paper has no 5 x 5 step)")
        if self.mu0 <= 0:
            raise ValueError(f"mu0 = {self.mu0} must be > 0")
        if self.mu_inc <= 0 or self.mu_dec <= 0:
            raise ValueError("mu_inc and mu_dec must be > 0")
        if self.rule == "corrected" and not (self.mu_inc >= 1.0 >= self.mu_dec):
            raise ValueError("corrected rule: need mu_inc >= 1 >= mu_dec")
        if self.alpha < 0 or self.beta < 0 or self.v_around < 0:
            raise ValueError("alpha, beta and v_around must be >= 0")
        if self.base_kp < 0 or self.arm_kp < 0:
            raise ValueError("base_kp and arm_kp must be >= 0")


@dataclass(frozen=True)
class Geometry:
    """The paper robot's geometry as read from the Pinocchio model [m]."""

    d: float  # B ahead of the axle midpoint
    l1: float  # shoulder height above B
    l2: float  # upper arm
    l3: float  # forearm


def paper_geometry(robot: Robot) -> Geometry:
    """Read d, l1, l2, l3 from the joint placements; `OutOfDomain` if the robot is not
    shaped like the paper's (vertical turret at B, then two parallel horizontal joints)."""
    m = robot.model
    why = f"robot {robot.name!r}: the operation network is the kinematics of the paper's robot"
    if robot.n_arm != 3:
        raise OutOfDomain(f"{why} (3 arm joints); this one has {robot.n_arm}")
    kinds = [m.joints[j].shortname() for j in range(2, m.njoints)]
    if kinds != ["JointModelRZ", "JointModelRY", "JointModelRY"]:
        raise OutOfDomain(f"{why} (revolute z, y, y); this one has {', '.join(kinds)}")
    pl = [m.jointPlacements[j] for j in range(2, 5)]
    ee = m.frames[robot.ee_frame_id]
    if ee.parentJoint != 4:
        raise OutOfDomain(f"{why}: its end-effector frame is not on the third arm joint")
    placements = [*pl, ee.placement]
    if any(not np.allclose(p.rotation, np.eye(3), atol=1e-12) for p in placements):
        raise OutOfDomain(f"{why}: joint frames must not be rotated")
    t = [p.translation for p in placements]
    zero = [(0, 1), (0, 2), (1, 0), (1, 1), (2, 1), (2, 2), (3, 1), (3, 2)]
    if any(abs(t[i][k]) > 1e-12 for i, k in zero):
        raise OutOfDomain(
            f"{why}: link offsets must be B = (d, 0, 0), l1 along z, l2 and l3 along x"
        )
    g = Geometry(d=float(t[0][0]), l1=float(t[1][2]), l2=float(t[2][0]), l3=float(t[3][0]))
    if g.d <= 0 or g.l2 <= 0 or g.l3 <= 0:
        raise OutOfDomain(f"{why}: needs d, l2, l3 > 0 (got {g})")
    return g


def domain_violation(q: Inputs, what: str) -> str | None:
    """Why q is outside the network's domain (theta, theta2 in (0, pi), margin
    DOMAIN_MARGIN), or None if it is inside."""
    lo, hi = DOMAIN_MARGIN, math.pi - DOMAIN_MARGIN
    if lo < q[0] < hi and lo < q[1] < hi:
        return None
    for name, value in (("theta = theta1 + phi", q[0]), ("theta2", q[1])):
        if not (lo < value < hi):
            return (
                f"{what} {name} = {value:.4f} rad is outside (0, pi), where the network's "
                "arccos folding equals the kinematics"
            )
    return None


def check_domain(q: Inputs, what: str) -> None:
    """`OutOfDomain` unless q is inside the network's domain."""
    why = domain_violation(q, what)
    if why is not None:
        raise OutOfDomain(why)


class LmNet(Method):
    """The operation network trained by Levenberg-Marquardt, plus Fig. 4's controllers."""

    Settings = LmNetSettings

    # --- setup ----------------------------------------------------------------------
    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        st = self.settings
        self.geometry = g = paper_geometry(robot)
        self.net = OperationNet(g.l1, g.l2, g.l3, printed=st.rule == "paper")
        self.paper = st.rule == "paper"
        self._reach_limit = st.reach_limit
        self._local = st.frame == "local"
        self.dt = task.dt
        lim = robot.limits
        self.omega_lo, self.omega_hi = float(lim.u_lower[1]), float(lim.u_upper[1])
        dt = task.dt
        ub = lim.u_upper
        # how far each rate-limited coordinate can move in one control step (see
        # _limit_reach): theta1 (not theta = theta1 + phi), theta2, theta3, B along and
        # across the heading
        self.reach = tuple(float(x) for x in (ub[2] * dt, ub[3] * dt, ub[4] * dt, ub[0] * dt,
                                               g.d * ub[1] * dt))  # fmt: skip
        # theta moves with theta1 and the heading: at most theta1_dot_max dt + omega_max dt
        self._theta_reach = self.reach[0] + self.reach[4] / g.d
        self._cos_phi, self._sin_phi = math.cos(state[2]), math.sin(state[2])
        self.kb = min(st.base_kp, 1.0 / task.dt)
        self.ka = min(st.arm_kp, 1.0 / task.dt)
        # obstacles as plain floats: (ox, oy, oz, R_d, beta, shift)
        obs = []
        for o in task.obstacles_at(0.0):
            r_d = o.detection_radius
            beta = st.beta if st.beta > 0 else 1.0 / o.radius
            shift = 0.0 if self.paper else math.exp(-beta * r_d)
            obs.append((*map(float, o.center), r_d, beta, shift))
        self.obstacles = tuple(obs)
        self._plain_rule = not self.paper and not st.full
        self._plain = self._plain_rule and not obs
        self._near = self.obstacles
        # how far the end-effector can move in one period when the steps are reach-limited
        # (B, then theta, theta2, theta3 on their lever arms), with room for curvature
        _, r1, r2, r3, r4 = self.reach
        r0 = self._theta_reach
        self._max_move = 1.5 * (math.hypot(r3, r4) + (g.l2 + g.l3) * (r0 + r1) + g.l3 * r2)
        self._side = [0.0] * len(obs)  # tie-break side chosen per obstacle, 0: none yet
        self.grid = ReferenceGrid(task)  # the reference at every step time, read once
        self.mu = st.mu0
        self.w = ONES
        q0 = self._inputs(state)
        if not self._local:
            check_domain(q0, "the start state's")
        p_robot = robot.ee_position(state)
        if self._local:
            # compare in the local frame, where theta = pi/2 is inside the domain
            q_loc = Inputs(0.5 * math.pi, q0[1], q0[2], st.frame_offset, st.frame_offset)
            n0 = self.net.forward(q_loc, ONES)
            rho = math.hypot(n0.x31 - st.frame_offset, n0.x32 - st.frame_offset)
            rho = math.copysign(rho, n0.x32 - st.frame_offset)
            p_net = (q0[3] + rho * math.cos(q0[0]), q0[4] + rho * math.sin(q0[0]), n0.x33)
        else:
            p_net = self.net.forward(q0, ONES)[8:11]
        gap = float(np.linalg.norm(np.array(p_net) - p_robot))
        if gap > GEOMETRY_TOL:
            raise OutOfDomain(
                f"robot {robot.name!r}: the network's output differs from the robot's "
                f"end-effector position by {gap:.3g} m at the start state"
            )
        self.q_ref = q0
        self.reanchored = 0  # steps on which the recursion restarted from the measurement

    def _inputs(self, s: Any) -> Inputs:
        """Network inputs of the measured state s = [x, y, phi, theta1, theta2, theta3]."""
        phi = float(s[2])
        d = self.geometry.d
        return Inputs(
            float(s[3]) + phi,
            float(s[4]),
            float(s[5]),
            float(s[0]) + d * math.cos(phi),
            float(s[1]) + d * math.sin(phi),
        )

    # --- cost ---------------------------------------------------------------------------
    def cost(self, n: Nodes, r: tuple[float, float, float]) -> float:
        """E_p of (28): squared tracking error plus the obstacle cost (shifted if corrected)."""
        ex, ey, ez = n.x31 - r[0], n.x32 - r[1], n.x33 - r[2]
        e = ex * ex + ey * ey + ez * ez
        for ox, oy, oz, r_d, beta, shift in self.obstacles:
            dx, dy, dz = n.x31 - ox, n.x32 - oy, n.x33 - oz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            if dist < r_d:
                e += self.settings.alpha * (math.exp(-beta * dist) - shift)
        return e

    def output_error(self, n: Nodes, r: tuple[float, float, float]) -> tuple[float, float, float]:
        """Output error signals eps3i = dE/dx3i (corrected) or as printed in (6)."""
        sign = -1.0 if self.paper else 1.0
        e1 = sign * 2.0 * (n.x31 - r[0])
        e2 = sign * 2.0 * (n.x32 - r[1])
        e3 = sign * 2.0 * (n.x33 - r[2])
        for ox, oy, oz, r_d, beta, _ in self.obstacles:
            dx, dy, dz = n.x31 - ox, n.x32 - oy, n.x33 - oz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            if 0.0 < dist < r_d:
                k = -self.settings.alpha * beta * math.exp(-beta * dist) / dist
                e1 += k * dx
                e2 += k * dy
                e3 += k * dz
        return e1, e2, e3

    def _near_obstacles(self, n: Nodes) -> tuple:
        """The obstacles this control step's LM steps can reach: all of them, or with
        `reach_limit` those whose detection sphere is within `_max_move` of the
        end-effector (the others cannot change any step)."""
        if not self.settings.reach_limit:
            return self.obstacles
        near = []
        for o in self.obstacles:
            dx, dy, dz = n.x31 - o[0], n.x32 - o[1], n.x33 - o[2]
            if math.sqrt(dx * dx + dy * dy + dz * dz) < o[3] + self._max_move:
                near.append(o)
        return tuple(near)

    def tie_break(self, n: Nodes, r: tuple[float, float, float]) -> tuple[float, float, float]:
        """The training target, moved sideways when an obstacle would hold the end-effector.

        When the end-effector is in (or on) a detection sphere and the reference pulls it
        inwards with less than v_around dt of tangential offset, the cost (28) has a
        saddle: with the reference straight behind the obstacle the step slides to the
        sphere's front point and stops there.  The target is then moved along the side
        direction until its offset that way is v_around dt.  The direction is chosen when
        the sphere is entered and kept until it is left: +-b, b = e_z x n (horizontal),
        with the sign of the reference's offset along b then (the short way round), +b
        when that offset is nil (an end-effector meeting the sphere head-on passes it on
        the right of its direction of travel).
        """
        tmin = self.settings.v_around * self.dt
        if tmin <= 0.0:
            return r
        x, y, z = n.x31, n.x32, n.x33
        for i, (ox, oy, oz, r_d, _, _) in enumerate(self.obstacles):
            dx, dy, dz = x - ox, y - oy, z - oz
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            if dist >= r_d + tmin or dist < 1e-12:
                # (the slide stops the end-effector just outside the sphere)
                self._side[i] = 0.0
                continue
            nx, ny, nz = dx / dist, dy / dist, dz / dist
            ex, ey, ez = r[0] - x, r[1] - y, r[2] - z
            if ex * nx + ey * ny + ez * nz >= 0.0:
                continue  # the reference leads out of the sphere
            bx, by = side_direction_xy(nx, ny)
            along = ex * bx + ey * by
            side = self._side[i]
            if side == 0.0:
                # the way the reference already leads (the short way round), else +b;
                # kept until the sphere is left, so the slide does not turn back past
                # the symmetric point
                side = self._side[i] = side_sign(along)
            if side * along < tmin:
                shift = side * tmin - along
                r = (r[0] + shift * bx, r[1] + shift * by, r[2])
        return r

    # --- learning -------------------------------------------------------------------
    def proposal(self, q: Inputs, w: Weights, n: Nodes, r: tuple[float, float, float]) -> Weights:
        """One LM trial step from weights w (node outputs n) towards reference r."""
        net, mu = self.net, self.mu
        if self._plain:
            # the corrected diagonal step without obstacles: the hot path, written out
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
            if self._reach_limit and not self._within_reach(q, w, d0, d1, d2, d3, d4):
                d0, d1, d2, d3, d4 = self._limit_reach(q, w, [d0, d1, d2, d3, d4])
            return _new(Weights, (w[0] + d0, w[1] + d1, w[2] + d2, w[3] + d3, w[4] + d4))
        if self.paper:
            eps = self.output_error(n, r)
            g = net.gradient(q, w, net.backward(n, *eps))
            # (23): w <- w - j eps / (j^2 + mu), j the local derivative of (24)
            j = net.local_derivatives(q, w)
            return Weights(*(w[k] - g[k] / (j[k] * j[k] + mu) for k in range(5)))
        # J^T e = dE_track/dw / 2 (E_track = |e|^2, e = x3 - r): one backward pass
        g = net.gradient(
            q, w, net.backward(n, 2.0 * (n.x31 - r[0]), 2.0 * (n.x32 - r[1]), 2.0 * (n.x33 - r[2]))
        )
        h_inv = None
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
            if not self._near:
                if self.settings.reach_limit and not self._within_reach(q, w, d0, d1, d2, d3, d4):
                    d0, d1, d2, d3, d4 = self._limit_reach(q, w, [d0, d1, d2, d3, d4])
                return Weights(w[0] + d0, w[1] + d1, w[2] + d2, w[3] + d3, w[4] + d4)
            delta = [d0, d1, d2, d3, d4]

            def h_inv(v: list[float]) -> list[float]:
                return [v[0] / h0, v[1] / h1, v[2] / h2, v[3] / h3, v[4] / h4]

        if self._near:
            delta = self._obstacle_step(q, w, n, delta, h_inv)
        if self.settings.reach_limit and not self._within_reach(q, w, *delta):
            delta = self._limit_reach(q, w, delta)
        return Weights(w[0] + delta[0], w[1] + delta[1], w[2] + delta[2], w[3] + delta[3],
                       w[4] + delta[4])  # fmt: skip

    def _within_reach(self, q: Inputs, w: Weights, d0: float, d1: float, d2: float, d3: float,
                      d4: float) -> bool:  # fmt: skip
        """Whether the reference change (w + delta - 1) q is within one step's reach
        (the bounds of `_limit_reach`)."""
        reach = self.reach
        bx = (w[3] - 1.0 + d3) * q[3]
        by = (w[4] - 1.0 + d4) * q[4]
        c, sn = self._cos_phi, self._sin_phi
        across = c * by - sn * bx
        return (
            abs((w[0] - 1.0 + d0) * q[0] - across / self.geometry.d) <= reach[0]
            and abs((w[1] - 1.0 + d1) * q[1]) <= reach[1]
            and abs((w[2] - 1.0 + d2) * q[2]) <= reach[2]
            and abs(c * bx + sn * by) <= reach[3]
            and abs(across) <= reach[4]
        )

    def _limit_reach(self, q: Inputs, w: Weights, delta: list[float]) -> list[float]:
        """The step scaled (direction kept) so the reference moves no further in this
        control step than the plant's rate limits allow: B by at most v_max dt along the
        heading and d omega_max dt across it, |d theta_i| <= theta_i_dot_max dt (i = 2, 3),
        and |d theta - omega dt| <= theta1_dot_max dt (weights start at 1, so w - 1 is the
        step so far).

        theta = theta1 + phi, and `low_level` commands theta1_dot = d theta / dt - omega:
        the bound is on theta1's own motion, with omega dt = (B's move across the heading)
        / d, the first-order off-axle law `low_level` applies (within the omega limits,
        which the across bound keeps it in).  Like the other bounds it is on the
        feed-forward: the feedback terms of `low_level` (and, with `exact_base`, the
        O(dt^2) difference of the exact arc's omega) are not in it, so a robot that lags
        its reference can still saturate.
        """
        # the reference change as a + s b, for s in [0, 1]
        a = [(w[k] - 1.0) * q[k] for k in range(5)]
        b = [delta[k] * q[k] for k in range(5)]
        c, sn = self._cos_phi, self._sin_phi
        across_a, across_b = -sn * a[3] + c * a[4], -sn * b[3] + c * b[4]
        inv_d = 1.0 / self.geometry.d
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

    def _obstacle_step(self, q: Inputs, w: Weights, n: Nodes, delta: list[float],
                       h_inv: Any) -> list[float]:  # fmt: skip
        """The LM step of (28) with the obstacle term in it.

        Gauss-Newton models the tracking term; the obstacle term, not a squared residual,
        enters by its first-order model alpha beta exp(-beta d) (R_d - d), switched on
        where the step crosses into the detection sphere (alpha of (26)).  The model's
        minimiser is the free step `delta` if it stays outside; else the step that stops on
        the sphere (sliding along it) if the tracking pull is weaker than the obstacle
        cost's slope there; else the step with the full slope (pushed from inside).
        Obstacles are taken one after the other.
        """
        nt = self.net.forward(q, Weights(*(w[k] + delta[k] for k in range(5))))
        alpha = self.settings.alpha
        for ox, oy, oz, r_d, beta, _ in self._near:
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

    def train(
        self, q: Inputs, r: tuple[float, float, float]
    ) -> tuple[Weights, Nodes, float, float]:
        """`iterations` LM iterations on the network at inputs q; returns the weights, the
        node outputs at those weights, E_p after and E_p before the iterations."""
        st = self.settings
        net = self.net
        w = self.w
        n = net.forward(q, w)
        if self.obstacles and not self.paper:
            r = self.tie_break(n, r)
            self._near = self._near_obstacles(n)
            self._plain = self._plain_rule and not self._near
        E = E_start = self.cost(n, r)
        for _ in range(st.iterations):
            try:
                w_new = self.proposal(q, w, n, r)
                n_new = net.forward(q, w_new)
                E_new = self.cost(n_new, r)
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
        if not math.isfinite(E) or not all(map(math.isfinite, w)):
            raise MethodFailure("diverged", f"network not finite (E_p = {E}, weights = {tuple(w)})")
        return w, n, E, E_start

    # --- control step ---------------------------------------------------------------
    def step(self, obs: Observation) -> Command:
        st = self.settings
        s = obs.state
        r = tuple(self.grid.ahead(obs).tolist())  # plain floats for the scalar code
        q_meas = self._inputs(s)
        n_anchor = self.reanchored
        q_in = q_meas if st.net_input == "measured" else self._anchored(q_meas)
        if self._local:
            q_next, w, n, E, E_start = self._step_local(q_in, r, float(s[2]))
        else:
            self._cos_phi, self._sin_phi = math.cos(s[2]), math.sin(s[2])
            check_domain(q_in, "the network input's")
            w, n, E, E_start = self.train(q_in, r)
            q_next = self.net.transfer(q_in, w)
        self.w = w if self.paper else ONES  # corrected: reset to 1 after the transfer
        why = None if self._local else domain_violation(q_next, "the reference state's")
        if why is not None:
            if E > E_start:
                # the rule itself ran away (the printed one climbs the error), not the task
                raise MethodFailure(
                    "diverged",
                    f"the learning rule raised E_p from {E_start:.3g} to {E:.3g} m^2 and {why}",
                )
            raise OutOfDomain(why)
        self.q_ref = q_next
        u = self.low_level(s, q_in, q_next, q_meas)
        info = {
            "E_p": E,
            "mu": self.mu,
            "w11": w[0],
            "w22": w[1],
            "w33": w[2],
            "b1": w[3],
            "b2": w[4],
            "x31": n.x31,
            "x32": n.x32,
            "x33": n.x33,
            "reanchored": float(self.reanchored != n_anchor),
        }
        return Command(u, info)

    def _anchored(self, q_meas: Inputs) -> Inputs:
        """The network's previous reference state, or the measured state if the robot is
        further from it than `reanchor` periods of motion at the rate limits in any
        coordinate: a reference the robot does not follow (held, pushed, or a replayed
        state sequence as in `bench perf`) is not propagated by eq. (5) on its own."""
        q = self.q_ref
        m = self.settings.reanchor
        if m <= 0.0:
            return q
        reach = self.reach
        bx, by = q[3] - q_meas[3], q[4] - q_meas[4]
        lim_b = m * math.hypot(reach[3], reach[4])
        if (
            abs(q[0] - q_meas[0]) > m * self._theta_reach
            or abs(q[1] - q_meas[1]) > m * reach[1]
            or abs(q[2] - q_meas[2]) > m * reach[2]
            or bx * bx + by * by > lim_b * lim_b
        ):
            self.reanchored += 1
            return q_meas
        return q

    def _step_local(self, q: Inputs, r: tuple[float, float, float], phi: float) -> tuple:
        """Train and transfer in the step's own frame (`frame = "local"`).

        The frame is turned about z by psi = theta - pi/2 and shifted so that B sits at
        (c, c), c = frame_offset: the network's inputs are then [pi/2, theta2, theta3,
        c, c] at every step, theta never nears the arccos folds, and b1, b2 always have
        the same authority c.  Reference and obstacles go into that frame; the trained
        reference state comes back to the world frame.  Returns (q_next, w, nodes in world
        coordinates, E_p, E_p at the start).
        """
        c0 = self.settings.frame_offset
        psi = q[0] - 0.5 * math.pi
        cp, sp = math.cos(psi), math.sin(psi)
        bx, by = q[3], q[4]

        def to_local(x: float, y: float) -> tuple[float, float]:
            dx, dy = x - bx, y - by
            return cp * dx + sp * dy + c0, -sp * dx + cp * dy + c0

        q_loc = Inputs(0.5 * math.pi, q[1], q[2], c0, c0)
        check_domain(q_loc, "the network input's")
        r_loc = (*to_local(r[0], r[1]), r[2])
        world = self.obstacles
        self.obstacles = tuple((*to_local(o[0], o[1]), *o[2:]) for o in world)
        self._cos_phi, self._sin_phi = math.cos(phi - psi), math.sin(phi - psi)
        try:
            w, n, E, E_start = self.train(q_loc, r_loc)
        finally:
            self.obstacles = world
        ql = self.net.transfer(q_loc, w)
        ex, ey = ql[3] - c0, ql[4] - c0
        q_next = Inputs(ql[0] + psi, ql[1], ql[2], bx + cp * ex - sp * ey, by + sp * ex + cp * ey)
        nx, ny = n.x31 - c0, n.x32 - c0
        n = n._replace(x31=bx + cp * nx - sp * ny, x32=by + sp * nx + cp * ny)
        return q_next, w, n, E, E_start

    # --- Fig. 4: low-level controllers ----------------------------------------------
    def low_level(self, s: Array, q_prev: Inputs, q_next: Inputs, q_meas: Inputs) -> Array:
        """Commands that take the robot from its measured state towards q_next in dt.

        Each reference coordinate: feed-forward of the reference change over dt plus
        proportional feedback on the tracking error of the previous reference.  The base
        drives B with the off-axle point law ([xB_dot, yB_dot] = R(phi) diag(1, d)
        [v, omega]); theta1 follows theta - phi with phi the heading *predicted* at the
        end of the step (phi + omega dt, omega as the plant will saturate it), so that
        theta = theta1 + phi lands on its reference.
        """
        dt, kb, ka, d = self.dt, self.kb, self.ka, self.geometry.d
        phi = float(s[2])
        bx = (q_next[3] - q_prev[3]) / dt + kb * (q_prev[3] - q_meas[3])
        by = (q_next[4] - q_prev[4]) / dt + kb * (q_prev[4] - q_meas[4])
        c, sn = math.cos(phi), math.sin(phi)
        if self.settings.exact_base:
            v, omega = self._arc_command(float(s[0]), float(s[1]), phi, q_meas[3] + bx * dt,
                                         q_meas[4] + by * dt)  # fmt: skip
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

    def _arc_command(
        self, x: float, y: float, phi: float, bx: float, by: float
    ) -> tuple[float, float]:
        """(v, omega) whose exact unicycle arc over dt puts B at (bx, by).

        The axle ends at A' = B' - d u(phi'), and an arc from A at heading phi ending at
        heading phi' has its chord along u((phi + phi') / 2): one scalar equation in phi',
        solved by Newton from the first-order off-axle law.
        """
        dt, d = self.dt, self.geometry.d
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
