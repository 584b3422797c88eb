"""The failures a method raises, and the error for a method name or setting that is not
valid.  They live here, in the layer that raises them; the harness maps them to a run's
status (a `MethodFailure`) or to a usage error (a `MethodConfigError`)."""

from __future__ import annotations

__all__ = ["MethodConfigError", "MethodFailure", "OutOfDomain", "SolverFailure"]


class MethodConfigError(ValueError):
    """An unknown or unavailable method, or a setting it does not have or cannot take.

    The user's mistake, not the method's: the harness reports it in one line.
    """


class MethodFailure(Exception):
    """Raised by a method to end its run with a recorded status instead of a crash.

    Attributes:
        status: One of the `runs.csv` statuses (`error`, `diverged`, `solver_failure`).
        message: Goes into the row.
    """

    def __init__(self, status: str, message: str) -> None:
        self.status = status
        self.message = message
        super().__init__(f"{status}: {message}")


class SolverFailure(MethodFailure):
    """Persistent solver failure: ends the run with status `solver_failure`."""

    def __init__(self, message: str) -> None:
        super().__init__("solver_failure", message)


class OutOfDomain(MethodFailure):
    """The method's model does not apply to this robot or state (status `error`)."""

    def __init__(self, message: str) -> None:
        super().__init__("error", f"out of domain: {message}")
