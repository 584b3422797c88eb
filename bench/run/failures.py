"""How a method's failure becomes the status and message of its run: one rule for
`bench run` (`single`) and `bench perf` alike.

A method ends its run early by raising `MethodFailure(status, message)` with a status it
may claim, one of `METHOD_STATUSES` (`diverged`, `solver_failure`, `error`).  `timeout`
is the harness's verdict on the wall clock (past `--timeout`), never a method's, and
`ok` is no failure: a `MethodFailure` claiming either, or a status that is not a
runs.csv status at all, ends the run as `error`, its message kept.  Any other exception
is an `error` whose message names it and where it was raised.
"""

from __future__ import annotations

import traceback

from mmbench.bench.store.runs_file import STATUSES
from mmbench.methods.errors import MethodFailure

METHOD_STATUSES = ("diverged", "solver_failure", "error")
if not set(METHOD_STATUSES) <= set(STATUSES):
    raise ImportError("bench.run.failures: a method's status must be a runs.csv status")


def failure_status(exc: MethodFailure) -> str:
    """The status of a run its method ended with `exc` (see the module's rule)."""
    return exc.status if exc.status in METHOD_STATUSES else "error"


def describe(exc: BaseException) -> str:
    """`Type: message at file:line`, where it was raised."""
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno}" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def failure(exc: Exception) -> tuple[str, str]:
    """(status, message) of a run its method ended by raising `exc`."""
    if isinstance(exc, MethodFailure):
        return failure_status(exc), exc.message
    return "error", describe(exc)
