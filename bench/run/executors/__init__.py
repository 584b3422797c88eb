"""How `bench run` makes its runs: one after another (`serial`), in a local process pool
(`pool`, `--jobs N`) or on a Dask cluster (`dask_`, `--executor dask`).  Each takes the
list of `RunSpec`s and yields `worker.Finished` runs as they finish; the caller alone
writes their rows and traces.  `Options` holds the command line's choice, checked once
when it is made; `make_executor` makes the executor it names.
"""

from __future__ import annotations

from dataclasses import dataclass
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


@dataclass(frozen=True)
class Options:
    """`bench run`'s executor options (`--executor`, `--jobs`, `--scheduler`, `--traces`,
    `--isolate`),
    checked once, when made: `UsageError` for options that cannot work (before any run):
    an unknown executor or trace policy, a number of jobs outside [1, MAX_JOBS], a
    scheduler without Dask, Dask not installed."""

    executor: str = "local"
    jobs: int = 1
    scheduler: str | None = None
    traces: str = "all"
    isolate: bool = False  # --isolate: even one job in a watched worker process

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise UsageError(f"--executor {self.executor!r}: not one of {', '.join(EXECUTORS)}")
        if self.traces not in TRACE_POLICIES:
            raise UsageError(f"--traces {self.traces!r}: not one of {', '.join(TRACE_POLICIES)}")
        if not 1 <= self.jobs <= MAX_JOBS:
            raise UsageError(f"--jobs {self.jobs}: must be at least 1 and at most {MAX_JOBS}")
        if self.scheduler is not None and self.executor != "dask":
            raise UsageError("--scheduler needs --executor dask")
        if self.executor == "dask":
            from mmbench.bench.run.executors.dask_ import import_distributed

            import_distributed()


def make_executor(options: Options) -> Executor:
    """The executor the (checked) `options` ask for."""
    if options.executor == "dask":
        from mmbench.bench.run.executors.dask_ import DaskExecutor

        return DaskExecutor(options.jobs, options.scheduler)
    if options.jobs == 1 and not options.isolate:
        from mmbench.bench.run.executors.serial import SerialExecutor

        return SerialExecutor()
    from mmbench.bench.run.executors.pool import PoolExecutor

    return PoolExecutor(options.jobs)


__all__ = [
    "EXECUTORS",
    "TRACE_POLICIES",
    "Executor",
    "Finished",
    "Options",
    "keeps_trace",
    "make_executor",
]
