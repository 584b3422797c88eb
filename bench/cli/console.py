"""The `bench` console script and `python -m mmbench.bench`: `cli.main`, ended cleanly
by a Ctrl-C at any moment.

- `cli` imports NumPy, Pinocchio, CasADi, SciPy and Matplotlib, about 2 s.  A Ctrl-C in
  that time ends the command as a later one does (`bench: interrupted`, exit 130), not
  with the traceback of whichever import it cut.  A compiled module's initialisation may
  turn the KeyboardInterrupt into its own error (pybind11's `ImportError:
  initialization failed`, seen from Matplotlib's `ft2font`): the SIGINT handler records
  the interrupt, so that error is known for what it is.
- After an interrupt the interpreter is not finalised; the process ends with 130 at once,
  once stdout and stderr are flushed (every row was saved and closed before `cli.main`
  returned).  Finalising a native module an interrupt left half initialised can abort the
  process ("Fatal Python error: PyThreadState_Get", exit -6), and CPython ends itself by
  SIGINT, not with the status returned, when the interrupt passed through a module's own
  `PyRun_String`.
"""

from __future__ import annotations

import os
import sys

EXIT_INTERRUPTED = 130  # 128 + SIGINT, what a shell reports for a Ctrl-C


def main() -> int:
    try:
        from mmbench.bench.run import interrupts  # (ctypes: a first import to be cut too)

        with interrupts.guarded():
            try:
                from mmbench.bench.cli.main import main as cli_main
            except BaseException as exc:
                if interrupts.cause(exc) != interrupts.INTERRUPT:
                    raise
                _interrupted()
    except KeyboardInterrupt:
        _interrupted()
    status = cli_main()
    if status == EXIT_INTERRUPTED:
        _exit_now(status)
    return status


def _interrupted() -> None:
    print("bench: interrupted", file=sys.stderr)
    _exit_now(EXIT_INTERRUPTED)


def _exit_now(status: int) -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe, a closed stream: nothing to keep
            pass
    os._exit(status)
