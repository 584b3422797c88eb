"""The QP interface of the methods' solver backends: a problem in, a result out.

Modelled on qpsolvers' `Problem` and `Solution`, for the solvers called through their own
APIs (OSQP, DAQP, PIQP), whose status codes differ: OSQP's `status_val` 1 is solved and
7 its iteration limit, DAQP's exit flag 1 (or 2) is solved and -4 its iteration limit,
PIQP has its own enumeration, qpsolvers says only whether it found a solution.  A
`QpResult` carries a `QpStatus` that means the same for every backend, and the solver's
own code beside it (`code`) for the reader who needs the detail.

A trace column records a status as its `QpStatus.code`, the index in `QP_STATUSES`
(0: solved), never a solver's own code (that is a column of its own, e.g. qp_ik's
`info_solver_code`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

from mmbench.methods.base import Array

__all__ = [
    "QP_STATUSES",
    "QpProblem",
    "QpResult",
    "QpStatus",
    "daqp_status",
    "osqp_status",
    "piqp_status",
]


class QpStatus(enum.Enum):
    """How a QP solve ended, the same for every solver."""

    SOLVED = "solved"  # to the solver's tolerance: `QpResult.x` is the answer
    INACCURATE = "inaccurate"  # stopped within a looser tolerance (OSQP's "inaccurate")
    MAX_ITER = "max_iter"  # the iteration limit
    TIME_LIMIT = "time_limit"  # the solver's own time limit
    INFEASIBLE = "infeasible"  # primal infeasible: no point meets the constraints
    UNBOUNDED = "unbounded"  # dual infeasible: the cost has no lower bound
    NUMERICAL_ERROR = "numerical_error"  # cycling, a non-convex or degenerate problem
    FAILED = "failed"  # no answer, and no reason the solver gives

    @property
    def code(self) -> float:
        """The status as a trace records it: its index in `QP_STATUSES` (0: solved)."""
        return self._code  # type: ignore[attr-defined]  # set below, once


QP_STATUSES = tuple(s.value for s in QpStatus)
for _index, _status in enumerate(QpStatus):
    # read at every step inside the timed `method.step`: looked up once here, not there
    _status._code = float(_index)  # type: ignore[attr-defined]


@dataclass(frozen=True)
class QpProblem:
    """min 1/2 x^T P x + q^T x  subject to  l <= A x <= u  (OSQP's form; a bound of
    magnitude >= the solver's infinity, 1e30 here, is absent).

    Attributes:
        P: (n, n) symmetric positive semidefinite cost matrix.
        q: (n,) linear cost.
        A: (m, n) constraint matrix.
        l, u: (m,) lower and upper bounds of A x (equal for an equality).

    A method may refill the arrays in place between solves (its buffers); a backend set
    up on a problem reads them at every `solve`.
    """

    P: Array
    q: Array
    A: Array
    l: Array  # noqa: E741 - the lower bounds, as OSQP and qpsolvers name them
    u: Array


class QpResult(NamedTuple):
    """The outcome of one solve, immutable.  A named tuple rather than a frozen dataclass:
    one is made at every step inside the timed `method.step`, and a frozen dataclass's
    construction (0.4-0.9 us) was 5-7 % of qp_ik's step in `bench perf` (2026-12-22).

    Attributes:
        x: The solution when `status` is SOLVED, else None.
        status: How the solve ended (`QpStatus`).
        code: The solver's own status code as a float (OSQP's `status_val`, DAQP's exit
            flag, PIQP's status; qpsolvers: 1 found, 0 not); NaN when no solver ran.
        iterations: The solver's iterations (NaN when it does not say; 0 when no solver
            ran).
    """

    x: Array | None
    status: QpStatus
    code: float
    iterations: float

    @property
    def solved(self) -> bool:
        return self.status is QpStatus.SOLVED


# OSQP's status_val (osqp.SolverStatus, osqp >= 1.0)
_OSQP = {
    1: QpStatus.SOLVED,
    2: QpStatus.INACCURATE,
    3: QpStatus.INFEASIBLE,
    4: QpStatus.INFEASIBLE,  # primal infeasible, inaccurate
    5: QpStatus.UNBOUNDED,
    6: QpStatus.UNBOUNDED,  # dual infeasible, inaccurate
    7: QpStatus.MAX_ITER,
    8: QpStatus.TIME_LIMIT,
    9: QpStatus.NUMERICAL_ERROR,  # non-convex
}
# DAQP's exit flags (daqp's constants.h); every positive flag is a solution
_DAQP = {
    -1: QpStatus.INFEASIBLE,
    -2: QpStatus.NUMERICAL_ERROR,  # cycling
    -3: QpStatus.UNBOUNDED,
    -4: QpStatus.MAX_ITER,
    -5: QpStatus.NUMERICAL_ERROR,  # non-convex
    -6: QpStatus.NUMERICAL_ERROR,  # overdetermined initial working set
    -7: QpStatus.TIME_LIMIT,
}


def osqp_status(status_val: int) -> QpStatus:
    """OSQP's `info.status_val` as a `QpStatus` (an interrupt or "unsolved": FAILED)."""
    return _OSQP.get(int(status_val), QpStatus.FAILED)


def daqp_status(exitflag: float) -> QpStatus:
    """DAQP's exit flag as a `QpStatus`: any positive flag (1 optimal, 2 soft optimal)
    is SOLVED."""
    if exitflag > 0:
        return QpStatus.SOLVED
    if math.isnan(exitflag):
        return QpStatus.FAILED
    return _DAQP.get(int(exitflag), QpStatus.FAILED)


def piqp_status(status: object) -> QpStatus:
    """PIQP's `solve()` status (a `piqp.Status`) as a `QpStatus`."""
    import piqp

    return {
        piqp.PIQP_SOLVED: QpStatus.SOLVED,
        piqp.PIQP_MAX_ITER_REACHED: QpStatus.MAX_ITER,
        piqp.PIQP_PRIMAL_INFEASIBLE: QpStatus.INFEASIBLE,
        piqp.PIQP_DUAL_INFEASIBLE: QpStatus.UNBOUNDED,
        piqp.PIQP_NUMERICS: QpStatus.NUMERICAL_ERROR,
    }.get(status, QpStatus.FAILED)
