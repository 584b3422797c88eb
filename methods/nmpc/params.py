"""`ParamWriter`: one step's values written into the OCP's parameter vector.

Both transcriptions (`ocp.Ocp`, `condensed.Condensed`) read the same vector
p = [s0, vec(P_ref), u_prev, rate0, (c_o, v_o, R_d,o) per obstacle]; this writes it in place,
so the compiled functions bound to it see the new values without a copy.
"""

from __future__ import annotations

from mmbench.methods.base import Array
from mmbench.methods.nmpc.ocp import param_indices
from mmbench.methods.nmpc.reference import project_reference
from mmbench.methods.nmpc.settings import OcpSettings
from mmbench.methods.task import ReferenceLike, Task

__all__ = ["ParamWriter"]


class ParamWriter:
    """Writes the measured state, the reference read ahead at the nodes, the last command
    and the obstacles into `p` (the parameter buffer of the problem's functions).

    Attributes:
        obstacles: The obstacles now, [(centre, R_d)], as the last write saw them.
    """

    def __init__(self, p: Array, task: Task, st: OcpSettings, nx: int, nu: int, tau: Array) -> None:
        N = len(tau) - 1
        self.p, self._task, self._st = p, task, st
        self._nx = nx
        self._i_ref = slice(nx, nx + 3 * N)
        self._i_uprev = slice(nx + 3 * N, nx + 3 * N + nu)
        self._ip_rate0, self._ip_obs = param_indices(nx, nu, N, len(task.obstacles_at(0.0)))
        self._t_nodes = tau[1:].copy()
        self._moving = task.moving_obstacles  # then the parameters follow them each step
        self.observe_obstacles(0.0)

    def write(self, s0: Array, ref: ReferenceLike, t: float, u_last: Array, first: bool) -> None:
        p = self.p
        p[: self._nx] = s0
        if self._moving:
            self.observe_obstacles(t)
        R = ref.position(t + self._t_nodes)
        if self.obstacles and self._st.project_reference:
            R = project_reference(R, self.obstacles, self._st.tie_break)
        # vec of the 3 x N matrix of reference points = row-major ravel of (N, 3)
        p[self._i_ref] = R.ravel()
        p[self._i_uprev] = u_last
        p[self._ip_rate0] = 0.0 if first else 1.0

    def observe_obstacles(self, t: float) -> None:
        """The obstacles now, at t [s], as the OCP's parameters: their centre and
        velocity as observed now (each node of the horizon predicts the centre at
        constant velocity: `ocp.obstacle_at`) and R_d."""
        now = self._task.obstacles_at(t)
        self.obstacles = [(o.center, o.detection_radius) for o in now]
        for idx, o in zip(self._ip_obs, now, strict=True):
            self.p[idx] = [*o.center, *o.velocity, o.detection_radius]
