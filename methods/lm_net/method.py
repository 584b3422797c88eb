"""`LmNet`, the Method: the network's recursion, trained by `LmRule`, driven by `LowLevel`."""

from __future__ import annotations

import math

from mmbench.methods.base import Array, Command, Method, Observation
from mmbench.methods.common.reference_grid import ReferenceGrid
from mmbench.methods.errors import Diverged
from mmbench.methods.lm_net.control import Heading, LowLevel, ReachLimit
from mmbench.methods.lm_net.frame import LocalFrame, local_output_in_world
from mmbench.methods.lm_net.geometry import (
    check_domain,
    check_network_geometry,
    domain_violation,
    network_inputs,
    out_of_domain,
    paper_geometry,
)
from mmbench.methods.lm_net.learning import LmRule, Training
from mmbench.methods.lm_net.network import ONES, Inputs, OperationNet
from mmbench.methods.lm_net.objective import Point, spheres
from mmbench.methods.lm_net.settings import LmNetSettings
from mmbench.methods.task import Task
from mmbench.robots.model import Robot

__all__ = ["LmNet"]


class LmNet(Method):
    """The operation network trained by Levenberg-Marquardt, plus Fig. 4's controllers."""

    Settings = LmNetSettings
    base_types = ("diff_drive",)  # the paper's unicycle model: OutOfDomain on a holonomic base

    def reset(self, robot: Robot, task: Task, state: Array) -> None:
        st = self.settings
        self.geometry = g = paper_geometry(robot)
        self.net = OperationNet(g.l1, g.l2, g.l3, printed=st.paper)
        self.paper = st.paper
        self._local = st.frame == "local"
        self.dt = task.dt
        self.reach = ReachLimit.of(robot.limits, g.d, task.dt)
        self.control = LowLevel.of(robot.limits, g.d, task.dt, st.base_kp, st.arm_kp, st.exact_base)
        # the obstacles in the world frame, as plain floats
        self.obstacles = spheres(task.obstacles_at(0.0), st.beta, self.paper)
        self.task = task
        self.moving = task.moving_obstacles  # then read them each step, where they are now
        self.rule = LmRule(
            self.net, st, self.reach, self.reach.max_move(g.l2, g.l3), task.dt, len(self.obstacles)
        )
        self.grid = ReferenceGrid(task)  # the reference at every step time, read once
        self.w = ONES
        q0 = network_inputs(state, g.d)
        if not self._local:
            check_domain(q0, "the start state's")
        if self._local:
            # compare in the local frame, where theta = pi/2 is inside the domain
            p_net = local_output_in_world(self.net, q0, st.frame_offset)
        else:
            p_net = self.net.forward(q0, ONES)[8:11]
        check_network_geometry(robot, state, p_net)
        self.q_ref = q0
        self.reanchored = 0  # steps on which the recursion restarted from the measurement

    def step(self, obs: Observation) -> Command:
        st = self.settings
        s = obs.state
        r = tuple(self.grid.ahead(obs).tolist())  # plain floats for the scalar code
        if self.moving:
            self.obstacles = spheres(self.task.obstacles_at(obs.t), st.beta, self.paper)
        q_meas = network_inputs(s, self.geometry.d)
        n_anchor = self.reanchored
        q_in = q_meas if st.net_input == "measured" else self._anchored(q_meas)
        if self._local:
            q_next, (w, n, E, E_start) = self._step_local(q_in, r, float(s[2]))
        else:
            heading = Heading(math.cos(s[2]), math.sin(s[2]))
            check_domain(q_in, "the network input's")
            w, n, E, E_start = self.rule.train(q_in, r, self.w, self.obstacles, heading)
            q_next = self.net.transfer(q_in, w)
        self.w = w if self.paper else ONES  # corrected: reset to 1 after the transfer
        why = None if self._local else domain_violation(q_next, "the reference state's")
        if why is not None:
            if E > E_start:
                # the rule itself ran away (the printed one climbs the error), not the task
                raise Diverged(
                    f"the learning rule raised E_p from {E_start:.3g} to {E:.3g} m^2 and {why}",
                    quantity="E_p",
                    value=E,
                    start=E_start,
                    step=obs.k,
                )
            raise out_of_domain(q_next, why, step=obs.k)
        self.q_ref = q_next
        u = self.control.command(s, q_in, q_next, q_meas)
        info = {
            "E_p": E,
            "mu": self.rule.mu,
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
        if self.reach.far_apart(q, q_meas, m):
            self.reanchored += 1
            return q_meas
        return q

    def _step_local(self, q: Inputs, r: Point, phi: float) -> tuple[Inputs, Training]:
        """Train and transfer in the step's own frame (`frame = "local"`, see
        `frame.LocalFrame`).  Returns the reference state in the world frame and the
        training, its nodes in world coordinates."""
        frame = LocalFrame.at(q, self.settings.frame_offset)
        q_loc = frame.inputs(q)
        check_domain(q_loc, "the network input's")
        phi_loc = frame.heading(phi)
        heading = Heading(math.cos(phi_loc), math.sin(phi_loc))
        t = self.rule.train(q_loc, frame.point(r), self.w, frame.spheres(self.obstacles), heading)
        q_next = frame.inputs_to_world(self.net.transfer(q_loc, t.w))
        return q_next, t._replace(n=frame.nodes_to_world(t.n))
