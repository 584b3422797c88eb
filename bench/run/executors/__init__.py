"""How `bench run` makes its runs: one after another (`serial`), in a local process pool
(`pool`, `--jobs N`) or on a Dask cluster (`dask_`, `--executor dask`).  Each takes the
list of `RunSpec`s and yields `work.Finished` runs as they finish; the caller alone
writes their rows and traces.  `make_executor` picks one from the command line.
"""

from __future__ import annotations

from typing import Protocol

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_JOBS
from mmbench.bench.run.executors.worker import TRACE_POLICIES, Finished, keeps_trace
from mmbench.bench.run.single import RunSpec

EXECUTORS = ("local", "dask")


class Executor(Protocol):
    name: str
    jobs: int  # runs executing at once

    def results(self, specs: list[RunSpec], timeout_s: float | None, policy: str): ...

    def close(self) -> None: ...


def check_options(executor: str = "local", jobs: int = 1, scheduler: str | None = None,
                  traces: str = "all") -> None:  # fmt: skip
    """`UsageError` for options that cannot work (before any run): an unknown executor
    or trace policy, fewer than one job, a scheduler without Dask, Dask not installed."""
    if executor not in EXECUTORS:
        raise UsageError(f"--executor {executor!r}: not one of {', '.join(EXECUTORS)}")
    if traces not in TRACE_POLICIES:
        raise UsageError(f"--traces {traces!r}: not one of {', '.join(TRACE_POLICIES)}")
    if not 1 <= jobs <= MAX_JOBS:
        raise UsageError(f"--jobs {jobs}: must be at least 1 and at most {MAX_JOBS}")
    if scheduler is not None and executor != "dask":
        raise UsageError("--scheduler needs --executor dask")
    if executor == "dask":
        from mmbench.bench.run.executors.dask_ import import_distributed

        import_distributed()


def make_executor(executor: str = "local", jobs: int = 1, scheduler: str | None = None) -> Executor:
    """The executor `--executor executor --jobs jobs [--scheduler ADDRESS]` asks for."""
    check_options(executor, jobs, scheduler)
    if executor == "dask":
        from mmbench.bench.run.executors.dask_ import DaskExecutor

        return DaskExecutor(jobs, scheduler)
    if jobs == 1:
        from mmbench.bench.run.executors.serial import SerialExecutor

        return SerialExecutor()
    from mmbench.bench.run.executors.pool import PoolExecutor

    return PoolExecutor(jobs)


__all__ = [
    "EXECUTORS",
    "TRACE_POLICIES",
    "Executor",
    "Finished",
    "check_options",
    "keeps_trace",
    "make_executor",
]
