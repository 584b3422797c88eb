"""The consecutive-failure counter every solver-based method keeps."""

from __future__ import annotations

from mmbench.methods.errors import SolverFailure

__all__ = ["FailureCounter"]


class FailureCounter:
    """Counts consecutive failed solves; the `limit`-th in a row ends the run.

    A method falls back (holds still, or applies its last plan) on a failed solve and
    calls `failed`; a good solve calls `succeeded`.  `failed` raises `SolverFailure`
    once `limit` failures have come in a row, so one bad step never ends a run, and a
    solver that has stopped working always does.
    """

    def __init__(self, limit: int, solver: str = "") -> None:
        if limit < 1:
            raise ValueError(f"max_failures = {limit}: must be >= 1")
        self.limit = limit
        self.solver = solver
        self.prefix = f"{solver}: " if solver else ""
        self.count = 0

    def failed(
        self,
        detail: str,
        *,
        status: str | None = None,
        code: float | None = None,
        step: int | None = None,
    ) -> None:
        """Record a failed solve; `detail` (the last status, as text) ends the message.
        `status` and `code` (the solve's status and the solver's own code) and `step`
        are the `SolverFailure`'s evidence."""
        self.count += 1
        if self.count >= self.limit:
            raise SolverFailure(
                f"{self.prefix}{self.count} consecutive failed solves ({detail})",
                solver=self.solver,
                failures=self.count,
                last_status=status,
                last_code=code,
                step=step,
            )

    def succeeded(self) -> None:
        self.count = 0
