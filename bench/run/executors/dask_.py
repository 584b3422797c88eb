"""The runs on a `dask.distributed` cluster (`bench run --executor dask`).

The cluster is the one at `--scheduler ADDRESS`, else at `DASK_SCHEDULER_ADDRESS`, else
a `LocalCluster` started here (`--jobs` worker processes of one thread each).  Runs go
in batches of `batch_size` (8 to 32 for a big campaign), so a campaign of 10 000 runs is
some hundreds of tasks, not 10 000; each batch's rows and traces come back to this
process, which alone writes runs.csv.  Workers must have mmbench installed at the same
commit (the rows record the commit each worker ran).

A Dask worker runs tasks in a thread, where no signal handler can be installed: there
`--timeout` is checked between steps only (a step stuck in native code is not cut).
A worker that dies has its tasks made again elsewhere (the scheduler's own rule); a
batch whose workers keep dying (`KilledWorker`) is made again run by run, and a run
whose task still kills its worker is a `crashed` row.

`distributed` is the optional extra `mmbench[dask]`; without it this is a usage error
with the install hint.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Iterator
from typing import Any

from mmbench.bench.errors import UsageError
from mmbench.bench.run.executors.worker import Finished, make_runs, unfinished_run
from mmbench.bench.run.single import RunSpec

ADDRESS_VARIABLE = "DASK_SCHEDULER_ADDRESS"
INSTALL_HINT = "pip install 'mmbench[dask]' (or: pip install 'distributed>=2024.1')"
MAX_BATCH = 32
BATCHES_PER_WORKER = 4  # enough tasks to balance the load, few enough to cost nothing


def import_distributed() -> Any:
    """The `distributed` package, or a `UsageError` saying how to install it."""
    try:
        import distributed
    except ImportError:
        raise UsageError(
            f"--executor dask needs dask.distributed, which is not installed: {INSTALL_HINT}"
        ) from None
    return distributed


def batch_size(runs: int, workers: int) -> int:
    """Runs per task: about `BATCHES_PER_WORKER` tasks a worker, at most `MAX_BATCH` runs
    each."""
    return max(1, min(MAX_BATCH, math.ceil(runs / (BATCHES_PER_WORKER * max(1, workers)))))


class DaskExecutor:
    """A client of a running cluster, or of a LocalCluster of `jobs` workers."""

    name = "dask"

    def __init__(self, jobs: int, scheduler: str | None = None) -> None:
        distributed = import_distributed()
        self._dist = distributed
        self._cluster = None
        self._futures: list[Any] = []
        address = scheduler or os.environ.get(ADDRESS_VARIABLE) or None
        try:
            if address is None:
                self._cluster = distributed.LocalCluster(
                    n_workers=jobs,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
                self._client = distributed.Client(self._cluster)
            else:
                self._client = distributed.Client(address, timeout="10s")
        except (OSError, TimeoutError) as exc:
            where = "a LocalCluster" if address is None else f"the scheduler at {address}"
            raise UsageError(f"--executor dask: cannot reach {where} ({exc})") from None
        self.jobs = max(1, sum(self._client.nthreads().values()))

    def results(
        self, specs: list[RunSpec], timeout_s: float | None, policy: str
    ) -> Iterator[Finished]:
        indexed = list(enumerate(specs))
        size = batch_size(len(indexed), self.jobs)
        jobs = min(self.jobs, len(indexed)) if indexed else 1
        batches = [indexed[i : i + size] for i in range(0, len(indexed), size)]
        self._futures = [self._submit(b, timeout_s, policy, jobs) for b in batches]
        of = {fut.key: b for fut, b in zip(self._futures, batches, strict=True)}
        done = self._dist.as_completed(self._futures)
        for fut in done:
            self._futures.remove(fut)
            try:
                yield from fut.result()
            except self._dist.KilledWorker as exc:
                batch = of[fut.key]
                if len(batch) > 1:  # which run killed it: each again, alone
                    for run in batch:
                        single = self._submit([run], timeout_s, policy, jobs)
                        of[single.key] = [run]
                        self._futures.append(single)
                        done.add(single)
                    continue
                index, spec = batch[0]
                message = f"its Dask worker died during the run, every time it was tried ({exc})"
                yield unfinished_run(index, spec, "crashed", message[:300], policy, jobs)

    def _submit(
        self, batch: list[tuple[int, RunSpec]], timeout_s: float | None, policy: str, jobs: int
    ) -> Any:
        return self._client.submit(make_runs, batch, timeout_s, policy, jobs, pure=False)

    def close(self) -> None:
        if self._futures:
            self._client.cancel(self._futures)
            self._futures = []
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
