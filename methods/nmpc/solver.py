"""The NLP solvers of the two variants, their options, and the statuses they return.

- `solver = "sqp"` (`nmpc_ms`): CasADi `sqpmethod` with the `qrqp` QP solver (at most 5
  active-set iterations; the retry is `piqp_step`'s) and the Gauss-Newton Hessian of
  `Ocp.gn_hessian`, at most `max_iter` iterations per control step.
- `solver = "ipopt"` (`nmpc_ipopt`): IPOPT (exact Hessian) to convergence (tol).

Both start at the warm start given with its multipliers (see `Nmpc`).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from mmbench.methods.common.codegen import Codegen
from mmbench.methods.nmpc.ocp import Ocp
from mmbench.methods.nmpc.settings import NmpcSettings

__all__ = ["QP_OPTIONS", "STATUS_CODES", "build_solver"]

# info["status"]: index of the solver's return status in this tuple (-1: another one)
STATUS_CODES = (
    "Solve_Succeeded",
    "Solved_To_Acceptable_Level",
    "Maximum_Iterations_Exceeded",
    "Search_Direction_Becomes_Too_Small",
    "Infeasible_Problem_Detected",
    "Restoration_Failed",
    "Error_In_Step_Computation",
    "Invalid_Number_Detected",
    "QP_Failed",
    "Maximum_WallTime_Exceeded",
)

QP_OPTIONS: dict[str, dict[str, Any]] = {
    # a warm-started QP needs a few active-set changes, and each costs a factorisation
    # (0.45 ms on the paper's robot); a QP that needs more than 5 is one qrqp is
    # failing on, and the PIQP retry (`piqp_step`, ~1.5 ms) is cheaper than waiting
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False, "max_iter": 5},
}


def build_solver(
    ocp: Ocp,
    st: NmpcSettings,
    dt: float,
    codegen: Codegen | None = None,
    hess_lag: ca.Function | None = None,
) -> ca.Function:
    """The NLP solver of the variant: IPOPT, or sqpmethod with qrqp and the
    Gauss-Newton Hessian `hess_lag` (default `ocp.gn_hessian`); with `codegen`, the one
    that evaluates the problem's functions compiled to C."""
    name, plugin, opts = _solver_options(ocp, st, dt, hess_lag or ocp.gn_hessian)
    solver = ca.nlpsol(name, plugin, ocp.nlp, opts)
    if codegen is None:
        return solver
    # the generated functions depend on the Hessian (GN or exact)
    return codegen.compile_nlpsol(f"nmpc_nlp_{st.solver}", plugin, solver, opts)


def _solver_options(
    ocp: Ocp, st: NmpcSettings, dt: float, hess_lag: ca.Function
) -> tuple[str, str, dict[str, Any]]:
    # calc_lam_p off: nobody reads the parameter sensitivities, and they cost a gradient
    common: dict[str, Any] = {"print_time": False, "error_on_fail": False, "calc_lam_p": False}
    if st.solver == "ipopt":
        opts = {
            **common,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "max_iter": st.ipopt_max_iter,
                "max_wall_time": st.step_limit * dt,
                "tol": st.tol,
                # MPC warm start: start at the shifted plan with its multipliers instead
                # of IPOPT's default push into the interior, and a small barrier
                "warm_start_init_point": "yes" if st.warm_start else "no",
                "mu_init": 1e-6 if st.warm_start else 0.1,
                "warm_start_bound_push": 1e-9,
                "warm_start_mult_bound_push": 1e-9,
                "warm_start_slack_bound_push": 1e-9,
            },
        }
        return "nmpc_ipopt", "ipopt", opts
    opts = {
        **common,
        "qpsol": "qrqp",
        "qpsol_options": {**QP_OPTIONS["qrqp"], "error_on_fail": False},
        "hess_lag": hess_lag,
        "max_iter": st.max_iter,
        "tol_pr": st.tol,
        "tol_du": st.tol,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
    }
    return "nmpc_sqp_qrqp", "sqpmethod", opts
