"""The QP interface (`methods.common.qp`) and the failures' evidence (`methods.errors`):
one status for every solver, the solver's own code beside it; a failure's attributes
beside its unchanged message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmbench.bench.scenario.model import load_scenario
from mmbench.methods.common.qp import (
    QP_STATUSES,
    QpResult,
    QpStatus,
    daqp_status,
    osqp_status,
    piqp_status,
)
from mmbench.methods.errors import Diverged, MethodFailure, OutOfDomain, SolverFailure
from mmbench.methods.failures import FailureCounter
from mmbench.methods.lm_net import Inputs, check_domain
from mmbench.methods.qp_ik.backends import DaqpBackend, OsqpBackend, QpsolversBackend
from mmbench.methods.registry import make_method
from tests.helpers import drive


def test_every_solvers_codes_map_to_the_common_statuses():
    import osqp
    import piqp

    S = osqp.SolverStatus
    assert osqp_status(S.OSQP_SOLVED) is QpStatus.SOLVED
    assert osqp_status(S.OSQP_SOLVED_INACCURATE) is QpStatus.INACCURATE  # not solved
    assert osqp_status(S.OSQP_MAX_ITER_REACHED) is QpStatus.MAX_ITER
    assert osqp_status(S.OSQP_PRIMAL_INFEASIBLE) is QpStatus.INFEASIBLE
    assert osqp_status(S.OSQP_DUAL_INFEASIBLE) is QpStatus.UNBOUNDED
    assert osqp_status(S.OSQP_TIME_LIMIT_REACHED) is QpStatus.TIME_LIMIT
    assert osqp_status(S.OSQP_UNSOLVED) is QpStatus.FAILED
    assert daqp_status(1.0) is daqp_status(2.0) is QpStatus.SOLVED  # optimal, soft optimal
    assert daqp_status(-1.0) is QpStatus.INFEASIBLE
    assert daqp_status(-4.0) is QpStatus.MAX_ITER
    assert daqp_status(-7.0) is QpStatus.TIME_LIMIT
    assert daqp_status(math.nan) is daqp_status(-99.0) is QpStatus.FAILED
    assert piqp_status(piqp.PIQP_SOLVED) is QpStatus.SOLVED
    assert piqp_status(piqp.PIQP_MAX_ITER_REACHED) is QpStatus.MAX_ITER
    assert piqp_status(piqp.PIQP_UNSOLVED) is QpStatus.FAILED
    # a trace records the index in QP_STATUSES: 0 is solved, every failure > 0
    assert QpStatus.SOLVED.code == 0.0
    assert [s.code for s in QpStatus] == [float(i) for i in range(len(QP_STATUSES))]
    assert QpResult(None, QpStatus.MAX_ITER, 7.0, 4000.0).solved is False


@pytest.mark.parametrize("solver", ["osqp", "daqp", "piqp"])
def test_every_backend_takes_the_problem_and_returns_the_same_answer(solver):
    """Next to an obstacle (a row in force): the three ways of calling a solver solve
    the one IkProblem to the same z, each with status solved and its own code."""
    sc = load_scenario("obstacle_centered")
    method = make_method("qp_ik", {"unconstrained_first": False})
    for _k, _cmd in drive(method, sc, 460):
        if method.n_active:
            break
    assert method.n_active, "no obstacle row in force"
    problem = method.problem
    want = method._backend.solve(problem)  # OSQP, as the run solves it
    backends = {
        "osqp": lambda: OsqpBackend(problem, 1e-9, True, 4000),
        "daqp": lambda: DaqpBackend(problem),
        "piqp": lambda: QpsolversBackend(problem, "piqp"),  # through qpsolvers
    }
    res = backends[solver]().solve(problem)
    assert res.solved and res.status is QpStatus.SOLVED and res.x is not None
    assert res.code > 0  # OSQP's 1, DAQP's 1 or 2, qpsolvers' found
    np.testing.assert_allclose(res.x, want.x, atol=1e-5)


def test_a_persistent_solver_failure_carries_its_evidence():
    sc = load_scenario("line")
    over = {"max_iter": 1, "max_failures": 3, "unconstrained_first": False}
    method = make_method("qp_ik", over)
    with pytest.raises(SolverFailure) as err:
        for _k, cmd in drive(method, sc, 10):
            assert cmd.info["qp_status"] == QpStatus.MAX_ITER.code
            assert cmd.info["solver_code"] == 7.0  # OSQP_MAX_ITER_REACHED
    exc = err.value
    assert exc.message == "osqp: 3 consecutive failed solves (last status 7)"
    assert str(exc) == "solver_failure: " + exc.message  # the row's text, as before
    assert (exc.solver, exc.failures, exc.step) == ("osqp", 3, 2)
    assert (exc.last_status, exc.last_code) == ("max_iter", 7.0)


def test_failure_counter_and_failures_keep_messages_and_add_attributes():
    c = FailureCounter(2, "daqp")
    c.failed("exit flag -4", status="max_iter", code=-4.0, step=7)
    with pytest.raises(SolverFailure) as err:
        c.failed("exit flag -4", status="max_iter", code=-4.0, step=8)
    assert str(err.value) == "solver_failure: daqp: 2 consecutive failed solves (exit flag -4)"
    assert (err.value.step, err.value.last_code) == (8, -4.0)
    base = MethodFailure("error", "why")
    assert (str(base), base.status, base.message, base.step) == ("error: why", "error", "why", None)
    d = Diverged("E_p ran away", quantity="E_p", value=3.0, start=1.0, step=5)
    assert (str(d), d.status, d.quantity) == ("diverged: E_p ran away", "diverged", "E_p")
    assert (d.value, d.start, d.step) == (3.0, 1.0, 5)


def test_out_of_domain_names_the_quantity_and_its_value():
    with pytest.raises(OutOfDomain) as err:
        check_domain(Inputs(1.0, 3.5, -1.0, 1.0, 1.0), "the test's")
    exc = err.value
    assert exc.message.startswith("out of domain: the test's theta2 = 3.5000 rad is outside")
    assert (exc.quantity, exc.value, exc.status) == ("theta2", 3.5, "error")
