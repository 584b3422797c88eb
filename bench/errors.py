"""One error hierarchy.  The CLI turns a `BenchError` into one line on stderr and exit 2."""

from __future__ import annotations


class BenchError(Exception):
    """A user's mistake or an unusable input: reported in one line, never a traceback."""


class UsageError(BenchError):
    """A bad command-line value: unknown name, bad option."""


class ScenarioError(BenchError):
    """A scenario file that cannot be read or does not validate.

    Attributes keep the evidence: the file, the key (dotted path) and the bad value.
    """

    def __init__(self, path: str, key: str, value: object, allowed: str) -> None:
        self.path = path
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(f"{path}: {key} = {value!r}: {allowed}")


class RobotError(BenchError):
    """A robot description that cannot be loaded or is not usable by the toolkit."""


class ResultsError(BenchError):
    """A results file whose schema does not match what the toolkit writes."""


class MethodFailure(Exception):
    """Raised by a method to end its run with a recorded status instead of a crash.

    `status` is one of the `runs.csv` statuses (`error`, `diverged`, `solver_failure`);
    `message` goes into the row.  Not a `BenchError`: it is the method's failure, not the
    user's, and the runner records it and carries on.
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
