"""The runs one after another in this process (`--jobs 1`, the default)."""

from __future__ import annotations

from collections.abc import Iterator

from mmbench.bench.run.executors.worker import Finished, make_run
from mmbench.bench.run.single import RunSpec


class SerialExecutor:
    """Runs in order, here; a Ctrl-C ends the one in progress with no row (the runner)."""

    name = "serial"
    jobs = 1

    def results(
        self, specs: list[RunSpec], timeout_s: float | None, policy: str
    ) -> Iterator[Finished]:
        for i, spec in enumerate(specs):
            yield make_run(i, spec, timeout_s, policy, 1)

    def close(self) -> None:
        pass
