"""One rule maps a method's failure to a run's status, for `bench run` and `bench perf`."""

import pytest

from mmbench.bench.run import failures
from mmbench.bench.store.runs_file import STATUSES
from mmbench.methods.errors import MethodFailure


@pytest.mark.parametrize("status", ["diverged", "solver_failure", "error"])
def test_a_method_may_claim_diverged_solver_failure_or_error(status):
    assert failures.failure(MethodFailure(status, "why")) == (status, "why")


@pytest.mark.parametrize("status", ["timeout", "ok", "exploded"])
def test_timeout_ok_and_unknown_statuses_are_errors_with_the_message_kept(status):
    """`timeout` is the harness's verdict on the wall clock, never a method's."""
    assert failures.failure(MethodFailure(status, "why")) == ("error", "why")


def test_any_other_exception_is_an_error_naming_it_and_where():
    try:
        raise RuntimeError("boom")
    except RuntimeError as exc:
        status, message = failures.failure(exc)
    assert status == "error" and message.startswith("RuntimeError: boom at test_failures.py:")


def test_every_status_a_method_may_claim_is_a_runs_csv_status_but_not_timeout():
    assert set(failures.METHOD_STATUSES) < set(STATUSES)
    assert "timeout" not in failures.METHOD_STATUSES and "ok" not in failures.METHOD_STATUSES
