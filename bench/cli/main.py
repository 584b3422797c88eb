"""The `bench` command: the parser, one subcommand module each (`COMMANDS`), and the
dispatch that turns a user's mistake into one line and exit code 2.

A user's mistake (unknown name, bad option, invalid scenario file) prints one line to
stderr naming the bad value and the valid choices, and exits 2, with no traceback.  The
subcommands are imported here directly: they need only the core dependencies, and a
method that needs an optional extra says which one, with its install hint, when it is
selected (see `mmbench.methods.registry.method_class`).
"""

from __future__ import annotations

import argparse
import os
import sys
import textwrap
from collections.abc import Callable, Sequence
from importlib import metadata
from typing import NoReturn

from mmbench.bench.cli import (
    check_cmd,
    compact_cmd,
    list_cmd,
    new_cmd,
    perf_cmd,
    report_cmd,
    run_cmd,
    scenario_cmd,
)
from mmbench.bench.errors import USER_ERRORS, UsageError

# the subcommands, in `bench --help`'s order: each module has NAME, SUMMARY, HELP
# (description, epilog), add_arguments(parser) and main(args) -> exit status
COMMANDS = (list_cmd, run_cmd, perf_cmd, report_cmd, compact_cmd, scenario_cmd, new_cmd, check_cmd)
EXIT_BROKEN_PIPE = 128 + 13  # what a shell reports for a process ended by SIGPIPE


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse's own usage errors: one line too
        where = self.prog.removeprefix("bench").strip()  # "bench run" -> "run"
        raise UsageError(f"{where}: {message}" if where else message)


def _version() -> str:
    try:
        return metadata.version("mmbench")
    except metadata.PackageNotFoundError:  # a source tree that was never installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="bench", description="mmbench: benchmark motion control of mobile manipulators"
    )
    p.add_argument("--version", action="version", version=f"bench (mmbench) {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    for cmd in COMMANDS:
        description, epilog = cmd.HELP
        sp = sub.add_parser(
            cmd.NAME,
            help=cmd.SUMMARY,
            description=textwrap.fill(description, 78),  # raw below: wrap it as argparse would
            epilog=epilog,
            formatter_class=argparse.RawDescriptionHelpFormatter,  # keeps the examples' lines
        )
        cmd.add_arguments(sp)
        sp.set_defaults(func=cmd.main)
    return p


def _dispatch(argv: Sequence[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser()
        if not argv:
            # pip's convention (git's differs only in exiting 1): a bare `bench` asks what
            # it can do, so the help goes to stdout and the exit status is 0
            parser.print_help()
            return 0
        args = parser.parse_args(argv)
        func: Callable[[argparse.Namespace], int] = args.func
        return func(args)
    except USER_ERRORS as exc:
        print(f"bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bench: interrupted", file=sys.stderr)
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    try:
        try:
            return _dispatch(argv)
        finally:
            sys.stdout.flush()  # a reader that has gone shows here, not at interpreter exit
    except BrokenPipeError:
        # `bench list | head -3`: stop quietly, as a process ended by SIGPIPE does; stdout
        # points at devnull so the interpreter's last flush cannot fail again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
