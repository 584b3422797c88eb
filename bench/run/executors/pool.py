"""The runs in a local process pool (`bench run --jobs N`, N > 1).

Each run goes to a worker process as its `RunSpec` (small, picklable; CasADi and
Pinocchio objects are not, so the worker builds the method and loads the robot itself)
and comes back as its row and trace, which the calling process alone writes.  The row
and trace come back in a file of the pool's temporary folder; only its path goes
through the pool's pipe.  A trace is hundreds of KB, many writes to a pipe: a worker
killed in the middle of one (Ctrl-C) left half a message, and the pool's result thread
waited for the rest of it for ever, so `bench run --jobs 2` hung after a Ctrl-C.  A path
is one write, which a pipe makes atomic.  Workers
start from a forkserver that has imported the harness already (spawn where there is no
forkserver), never by forking a process that holds solvers and threads.

Workers ignore SIGINT and sit in their own process group: a Ctrl-C reaches the parent
only, which cancels what has not started and ends the workers; no row is made for a run
that did not finish.  A worker whose parent is gone (kill -9) exits within a second: it
would otherwise wait forever on a queue it holds both ends of.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path

from mmbench.bench.run import interrupts
from mmbench.bench.run.executors.worker import Finished, make_run
from mmbench.bench.run.single import RunSpec

PRELOAD = ["mmbench.bench.run.executors.worker"]  # imported once by the forkserver
WATCH_S = 0.5  # how often a worker looks whether its parent is still there
POLL_S = 0.2  # the parent's wait for a result, between looks for a Ctrl-C [s]


def _context() -> mp.context.BaseContext:
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        return ctx
    return mp.get_context("spawn")


def _worker_start(parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        os.setpgrp()  # the terminal's Ctrl-C goes to the parent's group only
    except OSError:
        pass
    threading.Thread(target=_exit_without, args=(parent,), daemon=True).start()


def _exit_without(parent: int) -> None:
    """End this worker once the process that writes its results is gone."""
    while True:
        time.sleep(WATCH_S)
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            os._exit(1)
        except OSError:  # exists, not ours to signal: still there
            pass


FOLDER_PREFIX = "mmbench-pool-"  # then the pid of the `bench` that made the folder


def _sweep_orphans() -> None:
    """Remove the pool folders of `bench` processes that are gone (a kill -9 leaves its
    folder, with the finished runs it had not saved yet: `--resume` makes them again)."""
    for folder in Path(tempfile.gettempdir()).glob(f"{FOLDER_PREFIX}*-*"):
        pid = folder.name[len(FOLDER_PREFIX) :].split("-", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(folder, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, not ours to signal
        return True
    return True


def _make_run_file(
    folder: str, index: int, spec: RunSpec, timeout_s: float | None, policy: str, jobs: int
) -> str:
    """`make_run` in a worker; its `Finished` is written to a file of `folder`, whose path
    is what the worker returns."""
    done = make_run(index, spec, timeout_s, policy, jobs)
    path = os.path.join(folder, f"{index}.pickle")
    with open(path + ".part", "wb") as f:
        pickle.dump(done, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(path + ".part", path)  # whole or absent
    return path


def _load(fut: Future[str]) -> Finished:
    path = fut.result()
    with open(path, "rb") as f:
        done: Finished = pickle.load(f)
    os.remove(path)
    return done


class PoolExecutor:
    """`jobs` worker processes; results in the order runs finish."""

    name = "pool"

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        self._pool: ProcessPoolExecutor | None = None
        self._pending: set[Future[str]] = set()
        self._folder: str | None = None

    def results(
        self, specs: list[RunSpec], timeout_s: float | None, policy: str
    ) -> Iterator[Finished]:
        if not specs:
            return
        self.jobs = max(1, min(self.jobs, len(specs)))
        _sweep_orphans()
        self._folder = tempfile.mkdtemp(prefix=f"{FOLDER_PREFIX}{os.getpid()}-")
        # the workers start in `submit`: a Ctrl-C there could leave one started and not
        # yet known to the pool (not ended by `close`); it is raised once all are known
        with interrupts.deferred():
            self._pool = ProcessPoolExecutor(
                self.jobs, mp_context=_context(), initializer=_worker_start, initargs=(os.getpid(),)
            )
            self._pending = {
                self._pool.submit(
                    _make_run_file, self._folder, i, spec, timeout_s, policy, self.jobs
                )
                for i, spec in enumerate(specs)
            }
        while self._pending:
            # a Ctrl-C must not land inside `wait`, which holds the futures' locks (cancel
            # would then wait on them forever): it is raised on leaving, within POLL_S
            with interrupts.deferred():
                done, self._pending = wait(self._pending, POLL_S, FIRST_COMPLETED)
            # several done at once: in submission order, so the file's order is less
            # arbitrary (a failed future raises here, before any is yielded)
            yield from sorted(map(_load, done), key=lambda finished: finished.index)

    def close(self) -> None:
        """End the pool: at once, dropping unfinished runs, if any are left (Ctrl-C, an
        error), else after its workers exit."""
        pool, self._pool = self._pool, None
        folder, self._folder = self._folder, None
        if pool is not None:
            self._end(pool)
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)

    def _end(self, pool: ProcessPoolExecutor) -> None:
        if self._pending:
            for fut in self._pending:
                fut.cancel()
            for proc in list(getattr(pool, "_processes", {}).values()):
                if proc.is_alive():
                    proc.kill()
            self._pending = set()
        pool.shutdown(wait=True, cancel_futures=True)
