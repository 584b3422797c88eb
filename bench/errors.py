"""One error hierarchy.  The CLI turns a `BenchError` into one line on stderr and exit 2."""

from __future__ import annotations

from mmbench.methods.errors import MethodConfigError
from mmbench.robots.errors import RobotError


class BenchError(Exception):
    """A user's mistake or an unusable input: reported in one line, never a traceback."""


class UsageError(BenchError):
    """A bad command-line value: unknown name, bad option."""


class ScenarioError(BenchError):
    """A scenario file that cannot be read or does not validate.

    Attributes keep the evidence: the file, the key (dotted path) and the bad value,
    shown as `file: key = value: allowed`.  A problem with the file as a whole (it cannot
    be read, is not UTF-8 or not TOML) has `key` None, keeps the cause in `value`, and
    is shown as `file: problem`.
    """

    def __init__(self, path: str, key: str | None, value: object, allowed: str) -> None:
        self.path = path
        self.key = key
        self.value = value
        self.allowed = allowed
        where = f"{path}: " if key is None else f"{path}: {key} = {value!r}: "
        super().__init__(where + allowed)

    @classmethod
    def file(cls, path: str, problem: str, cause: object = None) -> ScenarioError:
        """The file as a whole is unusable: `problem` says why, `cause` is the evidence."""
        return cls(path, None, cause, problem)


class ResultsError(BenchError):
    """A results file whose schema does not match what the toolkit writes."""


# The layers below raise their own errors for a user's mistake (an unknown robot or a
# robot file that does not load; an unknown method or a bad setting); the CLI reports
# these like a `BenchError`.  A method's `MethodFailure` is not here: it is the
# method's failure, not the user's, and the runner records it as the run's status.
USER_ERRORS: tuple[type[Exception], ...] = (BenchError, RobotError, MethodConfigError)
