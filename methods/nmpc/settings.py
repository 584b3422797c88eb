"""`OcpSettings`, the problem both NMPC classes share, and the settings of each: `NmpcSettings`
(`nmpc_ms`, `nmpc_ipopt`) and `RtiSettings` (`nmpc`), checked on construction."""

from __future__ import annotations

from dataclasses import dataclass

from mmbench.methods.base import Settings
from mmbench.methods.common.delay import check_delay_steps

__all__ = ["SOLVERS", "NmpcSettings", "OcpSettings", "RtiSettings"]

SOLVERS = ("sqp", "ipopt")
# upper limits where a larger value would only make a step take minutes
MAX_HORIZON = 200
MAX_ITERATIONS = {"max_iter": 1000, "ipopt_max_iter": 10_000}
MAX_QP_ITER = 100_000  # DAQP active-set iterations of one QP


@dataclass(frozen=True)
class OcpSettings(Settings):
    """The optimal control problem, shared by `NmpcSettings` and `RtiSettings`.

    Attributes:
        horizon: Number of intervals N, 1 to 200 (the OCP grows with N; building one of
            thousands of intervals takes minutes).
        mpc_dt: MPC step h [s] of intervals 1..N-1 (interval 0 is the scenario's dt).
        w_track: Weight of the end-effector error [1/m^2] at each node.
        w_terminal: Weight of the end-effector error at the last node [1/m^2].
        w_effort: Weight of the input, normalised by its limit.
        w_rate: Weight of the input change between intervals, normalised by the limit.
        w_posture: Weight pulling the arm towards its home posture [1/rad^2].
        w_limits: Weight keeping the arm off its joint limits: the cost of a joint's
            penetration into the band of `limit_margin` of its range next to either
            limit, in units of that band (0 outside the band).  With `w_posture` this
            is the IK methods' secondary objective (home pull plus limit repulsion) as
            a cost.
        limit_margin: Fraction of each joint's range, next to either limit, where the
            repulsion acts (in (0, 0.5)).
        w_slack: Exact-penalty weight of the obstacle slack [1/m] (and w_slack/2 [1/m^2] on
            its square, which keeps the Gauss-Newton Hessian definite).
        hess_reg: Multiple of the identity added to the Gauss-Newton Hessian.
        max_failures: Consecutive failed solves that end the run as solver_failure.
        project_reference: Track reference points inside a detection sphere at their
            projection on its surface (see `project_reference`).
        tie_break: Core radius, as a fraction of R_d, where that projection is tilted
            towards the left of the motion (breaks the symmetric case).
        warm_start: Start each solve from the previous plan shifted by one period
            (False: from rest, for comparison).
        step_limit: A step's wall-time limit, in control periods, behind the iteration
            limits (see each class).  The default (1 s at dt = 0.01 s) is loose enough
            that a loaded machine does not change a run's rows; `--set step_limit=1`
            asks for real time, where the rows then depend on the machine.
        codegen: Compile the problem's functions to C (CasADi's code generator and the
            system C compiler, cached on disk: `common.codegen`); False, or no compiler,
            evaluates them in CasADi's virtual machine.  The same numbers either way.
        delay_steps: The actuation delay the method assumes [control periods]: it plans
            from the state its commands in flight lead to (`common.delay`); 0 = none.
    """

    horizon: int = 20
    mpc_dt: float = 0.05
    w_track: float = 1.0e4
    w_terminal: float = 3.0e4
    w_effort: float = 1.0e-2
    w_rate: float = 1.0e-3
    w_posture: float = 3.0e-2
    w_limits: float = 0.1
    limit_margin: float = 0.1
    w_slack: float = 1.0e5
    hess_reg: float = 1.0e-6
    max_failures: int = 5
    project_reference: bool = True
    tie_break: float = 0.3
    warm_start: bool = True
    step_limit: float = 100.0
    codegen: bool = True
    delay_steps: int = 0

    def __post_init__(self) -> None:
        check_delay_steps(self.delay_steps)
        if not 1 <= self.horizon <= MAX_HORIZON:
            raise ValueError(f"horizon = {self.horizon} must be in [1, {MAX_HORIZON}]")
        if self.max_failures < 1:
            raise ValueError(f"max_failures = {self.max_failures} must be >= 1")
        for name in ("mpc_dt", "w_track", "step_limit"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be > 0")
        if not 0.0 < self.limit_margin < 0.5:
            raise ValueError(f"limit_margin = {self.limit_margin} must be in (0, 0.5)")
        for name in (
            "w_terminal",
            "w_effort",
            "w_rate",
            "w_posture",
            "w_limits",
            "w_slack",
            "hess_reg",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be >= 0")


@dataclass(frozen=True)
class NmpcSettings(OcpSettings):
    """Settings of `nmpc_ms` / `nmpc_ipopt`: the problem (`OcpSettings`) and its solvers.

    Attributes:
        solver: "sqp" (real-time SQP, sqpmethod + qrqp, Gauss-Newton) or "ipopt".
        max_iter: SQP iterations per step: the real-time budget (1: real-time iteration),
            at most 1000.
        ipopt_max_iter: IPOPT's iteration limit (reaching it is a failed solve), at most
            10000.
        tol: Solver tolerance (sqpmethod's tol_pr/tol_du, IPOPT's tol).
        feas_tol: Largest violation [m, rad] of the bounds and of node 1's constraints
            in a plan that is still accepted when the SQP stops at its iteration budget.
        qp_tol: Such a plan must also solve the SQP step's QP: largest stationarity
            residual, relative to the warm start's (see `Nmpc._qp_solved`).
        backup_qp: When the SQP step with qrqp is rejected, retry it with PIQP
            (`piqp_step`) before falling back (sqp only).
        piqp_first: After a step qrqp failed on and PIQP solved, this many steps start
            with PIQP, qrqp their retry (0: qrqp always first).

    `step_limit` is IPOPT's max_wall_time, and no PIQP retry starts once the first solve
    has used it up (the step falls back, counted in info timed_out and fallback).  Every
    inner solver also has an iteration limit (`solver.QP_OPTIONS`, ipopt_max_iter,
    max_iter), which bounds a step's work on any machine.
    """

    solver: str = "sqp"
    max_iter: int = 1
    ipopt_max_iter: int = 200
    tol: float = 1.0e-6
    feas_tol: float = 1.0e-4
    qp_tol: float = 1.0e-7
    backup_qp: bool = True
    piqp_first: int = 10

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"solver = {self.solver!r}: allowed: {', '.join(SOLVERS)}")
        super().__post_init__()
        for name, most in MAX_ITERATIONS.items():
            if not 0 <= getattr(self, name) <= most:
                raise ValueError(f"{name} = {getattr(self, name)} must be in [0, {most}]")
        if self.solver == "sqp" and self.max_iter < 1:
            # zero iterations return the warm start: nothing solved, every step a fallback
            raise ValueError(f"max_iter = {self.max_iter} must be >= 1 for solver = 'sqp'")
        if not 0 <= self.piqp_first <= 1000:
            raise ValueError(f"piqp_first = {self.piqp_first} must be in [0, 1000]")
        for name in ("tol", "feas_tol", "qp_tol"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be > 0")


@dataclass(frozen=True)
class RtiSettings(OcpSettings):
    """Settings of `nmpc`: the problem (`OcpSettings`), its move blocking and QP.

    Attributes:
        blocks: Distinct input values over the horizon (move blocking, `condensed`):
            the first interval alone, the rest in blocks growing along the horizon; at
            least 1, at most `horizon` (more count as `horizon`: no blocking).
        qp_max_iter: DAQP's active-set iteration limit for one QP (reaching it is a
            failed solve: the step falls back).
        max_iter: Real-time iterations per step, at most 1000: the first always, another
            while the plan's rollout violates a row (joint limit, obstacle) by more than
            `feas_tol` (a Gauss-Newton step is a linearisation: after a large one the far
            nodes can miss their rows).
        feas_tol: That tolerance [m, rad].
        trust_region: How far one iteration may move the inputs of the blocks after the
            first, as a fraction of each input's range (0: no limit).  A Gauss-Newton
            step is a linearisation; a large one on the far blocks leaves the rollout
            of the far nodes inside an obstacle.
        trust_region_first: The same for the first block, the command the plant applies
            (looser: it must react within a period).  At dt = 0.05 s a full step on it
            can leave node 1, the next plant state, inside the margin.

    `step_limit` is DAQP's time limit: a step whose first QP runs past it falls back
    (counted in fallback); a later iteration past it is dropped, its plan not kept.
    """

    blocks: int = 6
    qp_max_iter: int = 1000
    max_iter: int = 3
    feas_tol: float = 1.0e-4
    trust_region: float = 0.05
    trust_region_first: float = 0.25

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 1 <= self.blocks <= MAX_HORIZON:
            raise ValueError(f"blocks = {self.blocks} must be in [1, {MAX_HORIZON}]")
        if not 1 <= self.max_iter <= MAX_ITERATIONS["max_iter"]:
            raise ValueError(
                f"max_iter = {self.max_iter} must be in [1, {MAX_ITERATIONS['max_iter']}]"
            )
        for name in ("trust_region", "trust_region_first"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} = {getattr(self, name)} must be in [0, 1]")
        if self.feas_tol <= 0:
            raise ValueError(f"feas_tol = {self.feas_tol} must be > 0")
        if not 1 <= self.qp_max_iter <= MAX_QP_ITER:
            raise ValueError(f"qp_max_iter = {self.qp_max_iter} must be in [1, {MAX_QP_ITER}]")
