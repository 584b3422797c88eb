"""The failures a method raises, and the error for a method name or setting that is not
valid.  They live here, in the layer that raises them; the harness maps them to a run's
status (a `MethodFailure`) or to a usage error (a `MethodConfigError`).

A failure keeps its evidence as attributes (the step it happened at when the raiser knows
it, the value that failed, the solver's status and code), so a caller or a test reads
them instead of parsing the message; the message, and str(exc), stay the row's text.
"""

from __future__ import annotations

__all__ = ["Diverged", "MethodConfigError", "MethodFailure", "OutOfDomain", "SolverFailure"]


class MethodConfigError(ValueError):
    """An unknown or unavailable method, or a setting it does not have or cannot take.

    The user's mistake, not the method's: the harness reports it in one line.
    """


class MethodFailure(Exception):
    """Raised by a method to end its run with a recorded status instead of a crash.

    Attributes:
        status: One of the `runs.csv` statuses (`error`, `diverged`, `solver_failure`).
        message: Goes into the row.
        step: The step k it was raised at, when the raiser knows it (None: during
            `reset`, or not known where it was raised; the harness knows it anyway).
    """

    def __init__(self, status: str, message: str, *, step: int | None = None) -> None:
        self.status = status
        self.message = message
        self.step = step
        super().__init__(f"{status}: {message}")


class SolverFailure(MethodFailure):
    """Persistent solver failure: ends the run with status `solver_failure`.

    Attributes:
        solver: The solver's name ("" when the method has one only).
        failures: How many solves in a row failed.
        last_status: The last failed solve's status: a `common.qp.QpStatus` value
            ("max_iter", "infeasible", ...) or the solver's own status text (CasADi's
            return_status); None when not given.
        last_code: The last failed solve's own numeric code (OSQP's status_val, DAQP's
            exit flag), NaN or None when it has none.
    """

    def __init__(
        self,
        message: str,
        *,
        solver: str = "",
        failures: int = 0,
        last_status: str | None = None,
        last_code: float | None = None,
        step: int | None = None,
    ) -> None:
        super().__init__("solver_failure", message, step=step)
        self.solver = solver
        self.failures = failures
        self.last_status = last_status
        self.last_code = last_code


class OutOfDomain(MethodFailure):
    """The method's model does not apply to this robot or state (status `error`).

    Attributes:
        quantity: What is outside the domain ("theta2", "the robot's base", ...; "" when
            not given).
        value: Its value, when it is a number (None otherwise).
    """

    def __init__(
        self,
        message: str,
        *,
        quantity: str = "",
        value: float | None = None,
        step: int | None = None,
    ) -> None:
        super().__init__("error", f"out of domain: {message}", step=step)
        self.quantity = quantity
        self.value = value


class Diverged(MethodFailure):
    """The method's own iteration ran away (status `diverged`).

    Attributes:
        quantity: What ran away (e.g. "E_p", the learning's error).
        value: Its value then (inf or NaN for a quantity no longer finite).
        start: Its value before (None when not known).
    """

    def __init__(
        self,
        message: str,
        *,
        quantity: str,
        value: float,
        start: float | None = None,
        step: int | None = None,
    ) -> None:
        super().__init__("diverged", message, step=step)
        self.quantity = quantity
        self.value = value
        self.start = start
