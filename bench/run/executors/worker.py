"""What a worker does with the runs it is sent: make each, keep its trace or not (by the
`--traces` policy), and hand back small picklable results.  The same code runs in this
process (serial), in a process pool's workers and on Dask workers, so a run's row is the
same wherever it ran: everything is built from its `RunSpec` (method name, settings,
scenario, robot, seed), nothing from the state of the process.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mmbench.bench.run.row import TRACE_POLICIES, Context, keeps_trace
from mmbench.bench.run.single import RunResult, RunSpec, execute, unfinished
from mmbench.bench.store.provenance import environment
from mmbench.bench.store.traces import TIMING_COLUMNS, encode_trace

__all__ = [
    "TRACE_POLICIES",
    "Finished",
    "keeps_trace",
    "make_run",
    "make_runs",
    "unfinished_run",
]


@dataclass(frozen=True)
class Finished:
    """One finished run, as sent back to the process that writes runs.csv.

    Attributes:
        index: The run's position in the list of runs the executor was given.
        row: Its runs.csv row, whole (its `jobs` and `trace` included).
        trace: Its per-step trace as trace-file bytes (`traces.encode_trace`: compressed
            by the worker, not by the one process that writes), or None when the policy
            keeps none for it.
        environment: Where it ran (`provenance.environment()`, keyed by the row's
            `env_id`), for runs.meta.json: a remote worker's may not be the caller's.
    """

    index: int
    row: dict[str, Any]
    trace: bytes | None
    environment: dict[str, Any] | None = None


def kept_trace(policy: str, trace: Any) -> Any:
    """The part of a run's trace `--traces policy` keeps: with `timing` the step, its
    time and its step time only (`TIMING_COLUMNS`, ~5 KB a 1000-step run, what the
    campaign statistics pool), else the whole trace."""
    return trace[list(TIMING_COLUMNS)] if policy == "timing" else trace


def make_run(
    index: int, spec: RunSpec, timeout_s: float | None, policy: str, jobs: int
) -> Finished:
    """Make one run; its row records `jobs`, the runs executing beside it, and names its
    trace file if `policy` keeps it (the bytes of which come with it)."""
    return _finished(
        index, execute(spec, timeout_s=timeout_s, context=Context(jobs, policy)), policy
    )


def unfinished_run(
    index: int, spec: RunSpec, status: str, message: str, policy: str, jobs: int
) -> Finished:
    """The `Finished` of a run its worker could not finish (`single.unfinished`), made
    by the process that watched the worker."""
    return _finished(index, unfinished(spec, status, message, Context(jobs, policy)), policy)


def _finished(index: int, result: RunResult, policy: str) -> Finished:
    keep = bool(result.row["trace"])
    trace = encode_trace(kept_trace(policy, result.trace)) if keep else None
    return Finished(index, result.row, trace, environment())


def make_runs(
    batch: list[tuple[int, RunSpec]], timeout_s: float | None, policy: str, jobs: int
) -> list[Finished]:
    """`make_run` of each (index, spec) of a batch (one Dask task), in order."""
    return [make_run(i, spec, timeout_s, policy, jobs) for i, spec in batch]
