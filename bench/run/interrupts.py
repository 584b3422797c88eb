"""Ctrl-C and the per-run time limit, told apart however a library wraps them.

While `guarded()` is active (the suite holds it over all its runs, `run.single.execute` over
one), SIGINT is recorded, then raised as `KeyboardInterrupt`, and SIGALRM is the current
run's time limit (`TimeLimit`).  A library may turn the KeyboardInterrupt into something
else (CasADi's IPOPT callback returns a `SystemError`, "returned a result with an
exception set"), swallow it (a solver that stops early and reports a failed solve), or a
method's `except Exception` may take the wrapper for its own failure.  The record
survives all of that: the runner asks `cause(exc)` after any exception of a method and
`interrupted()` after each step, so an interrupt is never a row.

The alarm raises `RunTimedOut`, a `BaseException` (a method's `except Exception` does
not swallow it), and only while method code runs (`enter_method` to `leave_method`);
elsewhere it records, and the runner's check between steps ends the run.  It fires again each second, for a
method that swallows the first.  A step stuck in native code that never returns to the
interpreter cannot be stopped from inside the process: no Python signal handler runs
until it does; kill the process.

A C library that takes SIGINT for itself during a call (its own `sigaction`: OSQP) leaves
no Python trace; for those listed in `NATIVE_LISTENERS` the runner reads the library's
own "interrupted" flag after each step.  An unlisted one can still swallow a Ctrl-C (the
run then goes on; a second Ctrl-C, landing outside the library, stops it).

SIGINT left ignored by the caller (`nohup`, `cmd &` in a script) stays ignored; SIGTERM
keeps its default, which ends the process at once and leaves no partial row.  In a
thread other than the main one no handler can be installed: interrupts are then known
by their exceptions only, and the time limit is checked between steps only.
"""

from __future__ import annotations

import ctypes
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from types import FrameType, ModuleType
from typing import Final, Literal, NoReturn

INTERRUPT: Final = "interrupt"
TIMEOUT: Final = "timeout"
Cause = Literal["interrupt", "timeout"]

ALARM_REPEAT_S = 1.0  # the alarm fires again this often until the run ends


class RunTimedOut(BaseException):
    """Raised by the alarm inside method code when the run is past its time limit."""


class _State:
    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.depth = 0  # nesting of guarded()
        self.handles_sigint = False
        self.handles_alarm = False
        self.interrupted = False
        self.deferring = 0  # nesting of deferred()
        self.timed_out = False
        self.in_method = False


_state = _State()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _state.interrupted = True
    if not _state.deferring:
        raise KeyboardInterrupt


def _on_alarm(signum: int, frame: FrameType | None) -> None:
    _state.timed_out = True
    if _state.in_method:
        raise RunTimedOut


class guarded:  # noqa: N801 (used as a context manager, like contextlib's)
    """Install the SIGINT and SIGALRM handlers (main thread only); restore the previous
    ones on leaving.  Nested use is a no-op."""

    def __enter__(self) -> None:
        _state.depth += 1
        if _state.depth > 1 or threading.current_thread() is not threading.main_thread():
            return
        self._previous: dict[int, object] = {}
        for sig, handler in ((signal.SIGINT, _on_sigint), (signal.SIGALRM, _on_alarm)):
            old = signal.getsignal(sig)
            if sig == signal.SIGINT and old == signal.SIG_IGN:
                continue  # the caller asked for Ctrl-C to be ignored
            self._previous[sig] = signal.SIG_DFL if old is None else old
            signal.signal(sig, handler)
        _state.handles_sigint = signal.SIGINT in self._previous
        _state.handles_alarm = True
        _probe_cache.clear()  # re-armed for this guard: a flag set before it is stale
        _probe_list.clear()

    def __exit__(self, *exc: object) -> None:
        _state.depth -= 1
        if _state.depth:
            return
        if _state.handles_alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
        for sig, old in getattr(self, "_previous", {}).items():
            signal.signal(sig, old)
        _state.reset()


class deferred:  # noqa: N801
    """A section Ctrl-C does not cut (saving a row and its trace): an interrupt that
    arrives inside is raised on leaving it."""

    def __enter__(self) -> None:
        _state.deferring += 1

    def __exit__(self, exc_type: type[BaseException] | None, *rest: object) -> None:
        _state.deferring -= 1
        if exc_type is None and not _state.deferring and _state.interrupted:
            raise KeyboardInterrupt


def interrupted() -> bool:
    """Whether a SIGINT arrived (even one a library swallowed); call it after method code."""
    if not _state.interrupted:
        for probe in _probes():  # a loop, not any(generator): this runs every step
            if probe.caught():
                _state.interrupted = True
                break
    return _state.interrupted


# C libraries that, during a call, take SIGINT for themselves (their own sigaction, so
# no Python handler runs), stop early and say so only in their own status, which a
# method reads as a failed solve: (module, exported function that returns non-zero after
# the library caught one).  OSQP: qp_ik's solver (through qpsolvers), pink_ik's.
NATIVE_LISTENERS: tuple[tuple[str, str], ...] = (("osqp.ext_builtin", "osqp_is_interrupted"),)


class _Probe:
    """One library's "I caught a SIGINT" flag.  It stays set until the library's next
    call, so a value already set when the guard starts (a caught signal from before) is
    ignored until the library has cleared it."""

    def __init__(self, read: Callable[[], int]) -> None:
        self.read = read
        self.armed = read() == 0

    def caught(self) -> bool:
        value = self.read()
        if not self.armed:
            self.armed = value == 0
            return False
        return value != 0


_probe_cache: dict[str, _Probe | None] = {}
_probe_list: list[_Probe] = []  # the cache's probes (not None)


def _probes() -> list[_Probe]:
    """The probes of the listed libraries loaded so far (armed as they are first seen);
    the listed ones not loaded yet are looked for again at each call."""
    if len(_probe_cache) < len(NATIVE_LISTENERS):
        for module, function in NATIVE_LISTENERS:
            if module not in _probe_cache and module in sys.modules:
                _probe_cache[module] = _load_probe(sys.modules[module], function)
                _probe_list[:] = [p for p in _probe_cache.values() if p is not None]
    return _probe_list


def _load_probe(module: ModuleType, function: str) -> _Probe | None:
    try:
        read = getattr(ctypes.CDLL(module.__file__), function)  # the already loaded library
    except (OSError, AttributeError, TypeError):
        return None  # another build of it: nothing to read
    read.restype, read.argtypes = ctypes.c_int, []
    return _Probe(read)


def enter_method() -> None:
    """Method code runs from here (to `leave_method`): where the alarm may raise."""
    _state.in_method = True


def leave_method() -> None:
    _state.in_method = False


class TimeLimit:
    """One run's wall-clock limit [s] (`None`: none), from entering to `expired()`."""

    def __init__(self, seconds: float | None) -> None:
        self.seconds = seconds
        self._deadline = math.inf

    def __enter__(self) -> TimeLimit:
        _state.timed_out = False
        if self.seconds is not None:
            self._deadline = time.monotonic() + self.seconds
            if _state.handles_alarm:
                signal.setitimer(signal.ITIMER_REAL, self.seconds, ALARM_REPEAT_S)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.seconds is not None and _state.handles_alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
        _state.timed_out = False

    def expired(self) -> bool:
        return _state.timed_out or time.monotonic() >= self._deadline


def _chain(exc: BaseException) -> Iterator[BaseException]:
    """`exc`, its causes and contexts (and an exception group's members), each once."""
    todo, seen = [exc], set()
    while todo:
        e = todo.pop()
        if id(e) in seen:
            continue
        seen.add(id(e))
        yield e
        todo += [c for c in (e.__cause__, e.__context__) if c is not None]
        if isinstance(e, BaseExceptionGroup):
            todo += list(e.exceptions)


def _says_interrupt(e: BaseException) -> bool:
    """A wrapper whose text is all that is left of a KeyboardInterrupt (C extensions)."""
    return isinstance(e, SystemError | RuntimeError) and "KeyboardInterrupt" in str(e)


def cause(exc: BaseException) -> Cause | None:
    """Whether `exc`, however wrapped, is a user's interrupt or the run's time limit
    (`None`: neither, the method's own failure).  A recorded Ctrl-C wins over the limit."""
    if _state.interrupted:
        return INTERRUPT
    chain = list(_chain(exc))
    # before the text test: a library may word any exception of its interrupt check
    # (the alarm's too) as a "KeyboardInterrupt"; a real Ctrl-C was recorded above
    if _state.timed_out or any(isinstance(e, RunTimedOut) for e in chain):
        return TIMEOUT
    if any(isinstance(e, KeyboardInterrupt) or _says_interrupt(e) for e in chain):
        return INTERRUPT
    return None


def raise_as_interrupt(exc: BaseException) -> NoReturn:
    """Raise `exc` if it is a KeyboardInterrupt, else a KeyboardInterrupt from it."""
    if isinstance(exc, KeyboardInterrupt):
        raise exc
    raise KeyboardInterrupt(f"interrupted (arrived as {type(exc).__name__})") from exc


__all__ = [
    "INTERRUPT",
    "TIMEOUT",
    "RunTimedOut",
    "TimeLimit",
    "cause",
    "deferred",
    "enter_method",
    "guarded",
    "interrupted",
    "leave_method",
    "raise_as_interrupt",
]
