"""Methods that misbehave on purpose, for the runner's failure handling tests."""

import os
import signal
import time
from dataclasses import dataclass

import numpy as np

from mmbench.methods.base import Command, Method, Settings


@dataclass(frozen=True)
class FakeSettings(Settings):
    fail_at: int = 50


class Boom(Method):
    """Moves a little, then raises mid-run."""

    Settings = FakeSettings

    def reset(self, robot, task, state):
        self.nu = robot.nu

    def step(self, obs):
        if obs.k == self.settings.fail_at:
            raise RuntimeError("boom")
        return Command(np.zeros(self.nu))


class NanCommand(Boom):
    def step(self, obs):
        u = np.zeros(self.nu)
        if obs.k >= self.settings.fail_at:
            u[0] = np.nan
        return Command(u)


class BareArray(Boom):
    """Returns an ndarray instead of a Command (a common slip in a user's first method)."""

    def step(self, obs):
        return np.zeros(self.nu)


class BadInfo(Boom):
    def step(self, obs):
        return Command(np.zeros(self.nu), info=None)


class OddStatus(Boom):
    def step(self, obs):
        from mmbench.methods.errors import MethodFailure

        raise MethodFailure("exploded", "not a runs.csv status")


class Recorder(Boom):
    """Keeps what the runner handed it, so a test can check the method's view."""

    seen: list = []

    def reset(self, robot, task, state):
        super().reset(robot, task, state)
        Recorder.seen.append(task)

    def step(self, obs):
        return Command(np.zeros(self.nu))


@dataclass(frozen=True)
class SleepSettings(Settings):
    sleep_ms: float = 0.0
    at: int = -1  # the one step that takes `sleep_ms` (-1: every step)
    spin: bool = False  # compute (a busy loop) for `sleep_ms` instead of sleeping


class Sleeper(Method):
    """Holds still, taking `sleep_ms` per step (or at step `at` only): a known step
    time, waited (wall time, as a preempted step) or, with `spin`, computed (CPU time)."""

    Settings = SleepSettings

    def reset(self, robot, task, state):
        self.nu = robot.nu

    def step(self, obs):
        s = self.settings
        if s.sleep_ms and s.at in (-1, obs.k):
            if s.spin:
                end = time.thread_time() + s.sleep_ms / 1e3
                while time.thread_time() < end:
                    pass
            else:
                time.sleep(s.sleep_ms / 1e3)
        return Command(np.zeros(self.nu))


@dataclass(frozen=True)
class InterruptSettings(Settings):
    form: str = "plain"
    at: int = 3  # the step; -1: in reset


class Interrupter(Method):
    """A user's Ctrl-C at step `at` (-1: in reset), in the form a library may hand it on.

    Forms: `plain` KeyboardInterrupt; `system_error` from it (CasADi's callback: "returned
    a result with an exception set"); `runtime_text`, a RuntimeError that only names it;
    `while_handling`, another exception raised while handling it; `signal`, a real SIGINT
    to this process; `swallowed`, a real SIGINT whose exception the method eats and goes
    on (a solver that stops early and reports a failed solve).
    """

    Settings = InterruptSettings

    def reset(self, robot, task, state):
        self.nu = robot.nu
        if self.settings.at == -1:
            self._interrupt()

    def step(self, obs):
        if obs.k == self.settings.at:
            self._interrupt()
        return Command(np.zeros(self.nu))

    def _interrupt(self):
        form = self.settings.form
        if form == "plain":
            raise KeyboardInterrupt
        if form == "system_error":
            raise SystemError(
                "<built-in function _function_buffer_eval> returned a result with an exception set"
            ) from KeyboardInterrupt()
        if form == "runtime_text":
            raise RuntimeError("Error in Function::call for 'solver': KeyboardInterrupt")
        if form == "while_handling":
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt:
                raise ValueError("cleanup failed") from None  # context kept, cause hidden
        if form in ("signal", "swallowed"):
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(5)  # the handler raises in here, or before
            except BaseException:
                if form == "signal":
                    raise
            return
        raise ValueError(f"unknown form {form!r}")


@dataclass(frozen=True)
class HangSettings(Settings):
    at: int = 2  # the step that hangs; -1: reset
    sleep_ms: float = 0.0  # every other step's time
    form: str = "hang"


class Hang(Method):
    """Takes `sleep_ms` per step, and at step `at` (-1: in reset) does one of, by `form`:
    `hang`, sleep for an hour (a solver that never returns); `swallow`, sleep until the
    alarm, catch what it raises and return a command as if nothing happened; `wrap`,
    catch it and raise a RuntimeError from it, as a library might."""

    Settings = HangSettings

    def reset(self, robot, task, state):
        self.nu = robot.nu
        if self.settings.at == -1:
            self._hang()

    def step(self, obs):
        if obs.k == self.settings.at:
            self._hang()
        elif self.settings.sleep_ms:
            time.sleep(self.settings.sleep_ms / 1e3)
        return Command(np.zeros(self.nu))

    def _hang(self):
        form = self.settings.form
        try:
            time.sleep(3600)
        except BaseException as exc:
            if form == "hang":
                raise
            if form == "wrap":
                raise RuntimeError("solver stopped") from exc


class Chatty(Boom):
    """Fails with a long message over several lines (a solver's log)."""

    def step(self, obs):
        if obs.k == self.settings.fail_at:
            raise RuntimeError("first line\nsecond line\n" + "x" * 300)
        return Command(np.zeros(self.nu))


class OsqpInterrupted(Boom):
    """At step `fail_at`, an OSQP solve that would run for a minute and a real SIGINT
    0.2 s into it: OSQP takes the signal for itself (its own sigaction), stops, and says
    so only in its status; the method goes on as after any failed solve."""

    def step(self, obs):
        if obs.k == self.settings.fail_at:
            import threading

            import osqp
            import scipy.sparse as sp

            n = 50
            solver = osqp.OSQP()
            # no termination check: it stops at max_iter only
            solver.setup(
                sp.eye(n, format="csc"),
                np.ones(n),
                sp.eye(n, format="csc"),
                -np.ones(n),
                np.ones(n),
                verbose=False,
                max_iter=10**9,
                check_termination=0,
            )
            timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT))
            timer.start()
            self.status = solver.solve(raise_error=False).info.status
            timer.join()
        return Command(np.zeros(self.nu))


@dataclass(frozen=True)
class CrashSettings(Settings):
    how: str = "segfault"  # segfault, abort, killed (as the out-of-memory killer), hang
    at: int = 5  # the step
    seed_only: int = -1  # crash only on the run of this seed (-1: every run)


class Crasher(Method):
    """Takes its process down at step `at`, as C code can: `segfault` (a read of address
    0 through ctypes), `abort` (os.abort), `killed` (SIGKILL to itself: what the kernel's
    out-of-memory killer sends), or `hang` (stuck where no alarm reaches it: SIGALRM
    blocked, then a long sleep, as native code that never returns to Python)."""

    Settings = CrashSettings

    def reset(self, robot, task, state):
        self.nu = robot.nu
        self.seed = task.seed

    def step(self, obs):
        s = self.settings
        if obs.k == s.at and s.seed_only in (-1, self.seed):
            if s.how == "segfault":
                import ctypes

                ctypes.string_at(0)
            elif s.how == "abort":
                os.abort()
            elif s.how == "killed":
                os.kill(os.getpid(), signal.SIGKILL)
            elif s.how == "hang":
                signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
                time.sleep(3600)
        return Command(np.zeros(self.nu))
