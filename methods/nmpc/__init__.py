"""The nmpc family: nonlinear MPC in CasADi, kinematics generated from the Pinocchio model.

`nmpc` (the family's real-time pick, `rti.NmpcRti`), `nmpc_ms` and `nmpc_ipopt` (`Nmpc`).

The optimal control problem (multiple shooting, built once per run in `reset`):

    state  s = [x, y, phi, arm...]          (robots.model's layout)
    input  u = [v, omega, arm rates...]
    min    sum_k  w_track    |p(s_k) - r_k|^2                           k = 1..N-1
             +    w_terminal |p(s_N) - r_N|^2
             +    sum_k h_k/h (w_effort |u_k / u_max|^2 + w_posture |q_k - q_home|^2
                                 + w_limits sum_j b_j(q_k)^4)
             +    w_rate sum_k |(u_k - u_{k-1}) / u_max|^2              (u_{-1}: last command)
             +    w_slack sum (slack + slack^2 / 2)
    s.t.   s_0 = measured state,  s_{k+1} = F(s_k, u_k, h_k)
           u_min <= u_k <= u_max,  q_min <= q_k <= q_max
           (|p(s_k) - c_o|^2 - R_d^2) / (2 R_d) + slack_{k,o} >= 0,  slack >= 0
                                              every node k = 1..N, obstacle o, R_d = R_o + R_E

b_j(q) is joint j's penetration into the band of `limit_margin` of its range next to
either limit, in units of the band (0 outside it): with the home pull, the IK methods'
secondary objective (home posture plus joint-limit repulsion) as a cost.
r_k is the reference at the node's time t + tau_k, read ahead through `Reference`.  F is
the plant's own discretisation (exact unicycle arc for a constant input, in a sinc form
that stays smooth through omega = 0; arm joints integrate exactly), so a plan feasible
for the model is feasible for the plant.  p(s) comes from `common.casadi_kinematics`,
i.e. from the robot's Pinocchio model, for any registered robot.  The obstacle row is
|p - c|^2 >= R_d^2 divided by 2 R_d: the same set, in metres near the surface, which keeps
the QPs well scaled.

Time grid: the first interval is the scenario's control period dt, the others the MPC
step h (coarser).  The first input is what the plant applies for exactly one period, so
node 1 is the next measured state: the obstacle constraint there holds on the plant, not
only on a coarse model of it, and the tracking error at node 1 is the one the metric
measures (hence full weight at every node, not a quadrature weight).  The other N-1
intervals look (N-1) h ahead.

The slack has a linear exact-penalty weight, larger than any multiplier the tracking
term produces: it stays zero whenever the hard constraint can be met and takes only the
violation that cannot be avoided (a state inside the safety margin, where node 1 is a
period away).  Its largest value is in the trace (info slack_max).

Reference points inside a detection sphere cannot be tracked; the OCP tracks their
projection on the sphere (`project_reference`, with a deterministic tie-break for a
reference through the centre, a saddle a Gauss-Newton method never leaves).

Variants:
- `solver = "sqp"` (`nmpc_ms`): real-time SQP, CasADi `sqpmethod` with the `qrqp` QP solver
  and a Gauss-Newton Hessian J_r^T J_r (+ hess_reg I) of the least-squares residual (the
  exact Hessian adds the concave curvature of the obstacle rows and makes the QP
  indefinite), at most `max_iter` iterations per control step (default 1: the
  real-time iteration), warm-started from the previous plan shifted by one control
  period with its multipliers.  A step is kept when it meets `_accepted`: feasible where
  the plant goes next, and the solution of its QP (`_qp_solved` checks the QP's
  optimality conditions, since sqpmethod's status does not say); qrqp now and then
  returns a wrong step without a failure status, or runs to its 5 active-set
  iterations, and the same step is then retried with PIQP (`backup_qp`, `piqp_step`:
  an interior-point method, bounded at ~1.5 ms) under the same test.
- `solver = "ipopt"` (`nmpc_ipopt`): the same problem solved by IPOPT (exact Hessian) to
  convergence (tol), warm-started the same way, the accurate reference.
- `nmpc` (`rti.NmpcRti`, `RtiSettings`): the same cost and constraints by single
  shooting with move blocking (`condensed`): a dense QP of a few dozen variables, built
  by one compiled function and solved by DAQP hot-started, one to `max_iter` real-time
  iterations per step with a trust region on the far blocks.

Numerics per step are buffer calls only: the solvers are built in `reset`, inputs and
outputs are numpy arrays bound once to CasADi's function buffers (a DM conversion costs
tens of microseconds per argument).

A step whose solves are all rejected falls back (info fallback = 1; `Nmpc._fallback_input`:
the shifted plan's input unless another leaves the end-effector less deep in a margin);
`max_failures` consecutive failures end the run as `solver_failure`.  Per-step info:
iterations, success, status (index in STATUS_CODES, -1 other), fallback, backup_qp, piqp
and qp_rejects (sqp: the step needed its second solver; PIQP solved it; solves
`_qp_solved` rejected, 0-2), slack_max.

Modules, one concept each:
- `settings`: `OcpSettings` (the problem), `NmpcSettings`, `RtiSettings`, their validation.
- `dynamics`: the transition F (`transition`).
- `ocp`: `build_ocp` (the transcription above: variables, parameters, cost residual,
  constraints, bounds, Gauss-Newton Hessian, rollout) and `shift.shift_maps` (warm starts).
- `condensed`: `build_condensed`, the single-shooting, move-blocked QP of `nmpc`.
- `params`: `ParamWriter`, one step's values in the parameter vector of either.
- `qp_check`: the QP-solution test behind `_qp_solved`.
- `piqp_step`: the real-time step solved by PIQP, the bounded retry.
- `solver`: the NLP solvers and their options (`QP_OPTIONS`), `STATUS_CODES`.
- `buffered_call`: `BufferedCall`, a CasADi Function called through numpy buffers.
- `reference`: `project_reference`.
- `casadi_kinematics`: p(s) in CasADi from the Pinocchio model.
- `method`: `Nmpc`, the Method (reset, warm starts, step).
- `rti`: `NmpcRti`, the Method of `nmpc`.
"""

from mmbench.methods.nmpc.dynamics import transition
from mmbench.methods.nmpc.method import Nmpc
from mmbench.methods.nmpc.ocp import Ocp, build_ocp
from mmbench.methods.nmpc.reference import project_reference
from mmbench.methods.nmpc.settings import SOLVERS, NmpcSettings, OcpSettings, RtiSettings
from mmbench.methods.nmpc.solver import QP_OPTIONS, STATUS_CODES

__all__ = [
    "Nmpc",
    "NmpcSettings",
    "OcpSettings",
    "Ocp",
    "QP_OPTIONS",
    "RtiSettings",
    "SOLVERS",
    "STATUS_CODES",
    "build_ocp",
    "project_reference",
    "transition",
]
