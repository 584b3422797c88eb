"""qp_ik's settings: the task weights and gains, the obstacle damper's, and the solver (its
own API for OSQP and DAQP, any other through qpsolvers); checked when made."""

from __future__ import annotations

from dataclasses import dataclass

from mmbench.methods.base import Settings
from mmbench.methods.common.delay import check_delay_steps

OWN_APIS = ("osqp", "daqp")  # solvers called through their own API, not qpsolvers


def _qpsolvers_backends() -> list[str]:
    """qpsolvers' installed backends; imported only for a solver other than `OWN_APIS`,
    since qpsolvers imports every backend it finds (piqp, ...) on its import."""
    import qpsolvers

    return list(qpsolvers.available_solvers)


@dataclass(frozen=True)
class QpIkSettings(Settings):
    """Settings of `qp_ik`.

    Attributes:
        solver: "osqp" or "daqp" (their own APIs, set up once, updated each step) or
            another installed qpsolvers backend.
        kp: Feedback gain [1/s] of the task velocity, capped at 1/dt.
        reg: Weight of the input regularisation relative to tracking [(m/s)^2 per unit^2].
        w_v, w_omega, w_arm: Per-input regularisation weights (larger = that input moves less).
        w_posture: Weight of the secondary arm-rate term, posture and joint-limit repulsion
            (0 = off).
        k_posture: Gain [1/s] of the posture pull k_posture (home - q).
        k_limits: Gain [1/s] of the joint-limit repulsion, per edge of penetration.
        limit_margin: Fraction of each joint's range near either limit where it acts.
        influence: d_i - d_s [m]: how far outside the safety distance a damper acts.
        xi: Damper speed [m/s]: allowed approach speed at the influence distance.
        margin: Extra clearance [m] added to every safety distance d_s.
        correct_linearisation: Use the one-step disturbance observer on the damper rows.
        v_around: Least tangential speed [m/s] round an obstacle when heading straight
            at it: the tie-break's bias (`common.obstacle_damper.tangential_bias`; 0 =
            no tie-break).  The name is pinv_nullspace's and lm_net's (was v_tie).
        eps: OSQP's absolute and relative tolerances.
        polish: OSQP's solution polishing (an exact active-set refinement, slower).
        max_iter: OSQP's iteration limit (1 forces failures, for tests), at most 100 000
            (more would let one failing solve take seconds).
        max_failures: Consecutive failed solves that end the run as `solver_failure`.
        codegen: Compile the step's kinematic data to C (`qp_ik.data`; false, or no C
            compiler: CasADi's virtual machine, the same values, slower).
        unconstrained_first: Return the QP's unconstrained optimum, without calling the
            solver, when it meets every constraint (module docstring); false calls the
            solver every step.
        delay_steps: The actuation delay the method assumes [control periods]: it plans
            from the state its commands in flight lead to (`common.delay`); 0 = none.
    """

    solver: str = "osqp"
    kp: float = 20.0
    reg: float = 1e-4
    w_v: float = 1.0
    w_omega: float = 0.5
    w_arm: float = 1.0
    w_posture: float = 1e-3
    k_posture: float = 1.0
    k_limits: float = 20.0
    limit_margin: float = 0.1
    influence: float = 0.15
    xi: float = 0.75
    margin: float = 0.0
    correct_linearisation: bool = True
    v_around: float = 0.2
    eps: float = 1e-6
    polish: bool = False
    max_iter: int = 4000
    max_failures: int = 5
    codegen: bool = True
    unconstrained_first: bool = True
    delay_steps: int = 0

    def __post_init__(self) -> None:
        if self.solver not in OWN_APIS and self.solver not in _qpsolvers_backends():
            raise ValueError(
                f"solver = {self.solver!r}: allowed: osqp or an installed qpsolvers backend "
                f"({', '.join(sorted(_qpsolvers_backends()))})"
            )
        for name in ("kp", "reg", "w_v", "w_omega", "w_arm", "influence", "xi", "eps"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be > 0")
        for name in ("w_posture", "k_posture", "k_limits", "margin", "v_around"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be >= 0")
        if not 0.0 < self.limit_margin < 0.5:
            raise ValueError(f"limit_margin = {self.limit_margin}: must be in (0, 0.5)")
        check_delay_steps(self.delay_steps)
        if not 1 <= self.max_iter <= 100_000:
            raise ValueError(f"max_iter = {self.max_iter} must be in [1, 100000]")
        if self.max_failures < 1:
            raise ValueError("max_failures must be >= 1")
