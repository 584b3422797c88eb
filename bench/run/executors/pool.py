"""The runs in local worker processes the parent watches (`bench run --jobs N`, N > 1,
or `--isolate`).

Each run goes to a worker process as its `RunSpec` (small, picklable; CasADi and
Pinocchio objects are not, so the worker builds the method and loads the robot itself)
and comes back as its row and trace, which the calling process alone writes.  The row
and trace come back in a file of the pool's temporary folder; only its path goes
through the worker's pipe (a path is one write, which a pipe makes atomic: a worker
killed in the middle of a long message left the reader waiting for the rest).  Workers
start from a forkserver that has imported the harness already (spawn where there is no
forkserver), never by forking a process that holds solvers and threads.

A worker makes one run at a time, and the parent watches each one:
- a worker that dies in a run (a segfault or abort in a method's C code, the kernel's
  out-of-memory killer) makes that run a `crashed` row, the signal in its message;
- a run not back `GRACE_S` (plus a tenth of the limit) past `--timeout` is stuck where
  the worker's own alarm cannot reach it (native code that never returns to Python): its
  worker is killed and the run is a `timeout` row;
in both cases a fresh worker takes the next run, and the campaign goes on.

Workers ignore SIGINT and sit in their own process group: a Ctrl-C reaches the parent
only, which ends the workers; no row is made for a run that did not finish.  A worker
whose parent is gone (kill -9) exits within a second.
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
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any

from mmbench.bench.run import interrupts
from mmbench.bench.run.executors.worker import Finished, make_run, unfinished_run
from mmbench.bench.run.single import RunSpec

PRELOAD = ["mmbench.bench.run.executors.worker"]  # imported once by the forkserver
WATCH_S = 0.5  # how often a worker looks whether its parent is still there
POLL_S = 0.2  # the parent's wait for a result, between looks for a Ctrl-C [s]
GRACE_S = 2.0  # past --timeout (and a tenth of it) a run not back is stuck: its worker killed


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


def _serve(conn: Connection, parent: int, folder: str) -> None:
    """A worker's life: make each run it is sent, send back the path of its result, until
    it is sent None or its parent is gone."""
    _worker_start(parent)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        conn.send(_make_run_file(folder, *msg))


def _read(path: str) -> Finished:
    with open(path, "rb") as f:
        done: Finished = pickle.load(f)
    os.remove(path)
    return done


def death(exitcode: int | None) -> str:
    """What ended a worker process, for its run's message."""
    if exitcode is None:
        return "its worker process died"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        hint = " (as the kernel's out-of-memory killer ends a process)" if name == "SIGKILL" else ""
        return f"its worker process was killed by {name}{hint}"
    return f"its worker process exited with code {exitcode}"


@dataclass
class _Worker:
    """One worker process, its end of the pipe, and the run it is making (None: idle)."""

    process: BaseProcess
    conn: Connection
    index: int | None = None
    since: float = 0.0


class PoolExecutor:
    """`jobs` watched worker processes; results in the order runs finish."""

    name = "pool"

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        self._workers: list[_Worker] = []
        self._folder: str | None = None
        self._timeout_s: float | None = None
        self._ctx: Any = _context()

    def results(
        self, specs: list[RunSpec], timeout_s: float | None, policy: str
    ) -> Iterator[Finished]:
        if not specs:
            return
        self.jobs = max(1, min(self.jobs, len(specs)))
        _sweep_orphans()
        self._folder = tempfile.mkdtemp(prefix=f"{FOLDER_PREFIX}{os.getpid()}-")
        queue = deque(enumerate(specs))
        self._timeout_s = timeout_s
        limit = None if timeout_s is None else timeout_s * 1.1 + GRACE_S
        # a Ctrl-C while a worker starts could leave one not yet known to `close`: it is
        # raised once all are known
        with interrupts.deferred():
            self._workers = [self._start() for _ in range(self.jobs)]
        while True:
            for w in self._workers:
                if w.index is None and queue:
                    index, spec = queue.popleft()
                    w.conn.send((index, spec, timeout_s, policy, self.jobs))
                    w.index, w.since = index, time.monotonic()
            busy = [w for w in self._workers if w.index is not None]
            if not busy:
                return
            # a Ctrl-C is raised on leaving, within POLL_S
            with interrupts.deferred():
                wait([x for w in busy for x in (w.conn, w.process.sentinel)], POLL_S)
            done = [d for w in busy if (d := self._look(w, specs, limit, policy)) is not None]
            yield from sorted(done, key=lambda finished: finished.index)

    def _look(
        self, w: _Worker, specs: list[RunSpec], limit: float | None, policy: str
    ) -> Finished | None:
        """The run of busy worker `w` if it is over: its result, or the row of a worker
        that died or was killed past the limit (then replaced); None while it runs."""
        index = w.index
        assert index is not None
        if w.conn.poll():
            try:
                path = w.conn.recv()
            except (EOFError, OSError):  # it died writing: the sentinel says how
                pass
            else:
                w.index = None
                return _read(path)
        if w.process.is_alive():
            if limit is None or time.monotonic() - w.since <= limit:
                return None
            w.process.kill()
            w.process.join()
            message = (
                f"past the time limit of {self._timeout_s:g} s (--timeout) and not back "
                f"{limit:.3g} s after it started: stuck in native code, its worker killed"
            )
            status = "timeout"
        else:
            w.process.join()
            status, message = "crashed", f"{death(w.process.exitcode)} during the run"
        self._replace(w)
        return unfinished_run(index, specs[index], status, message, policy, self.jobs)

    def _start(self) -> _Worker:
        assert self._folder is not None
        mine, theirs = self._ctx.Pipe()
        process = self._ctx.Process(
            target=_serve, args=(theirs, os.getpid(), self._folder), daemon=True
        )
        process.start()
        theirs.close()
        return _Worker(process, mine)

    def _replace(self, w: _Worker) -> None:
        """A fresh worker in the place of `w` (dead or killed)."""
        w.conn.close()
        with interrupts.deferred():
            fresh = self._start()
        self._workers[self._workers.index(w)] = fresh

    def close(self) -> None:
        """End the workers: at once, dropping unfinished runs, if any are left (Ctrl-C,
        an error), else by telling each to stop."""
        workers, self._workers = self._workers, []
        folder, self._folder = self._folder, None
        for w in workers:
            if w.index is not None or not w.process.is_alive():
                w.process.kill()
            else:
                try:
                    w.conn.send(None)
                except OSError:
                    w.process.kill()
        for w in workers:
            w.process.join(timeout=5)
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            w.conn.close()
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)
