"""`bench check METHOD`: the `Method` contract checked clause by clause (`run.check`),
one line each with its evidence; exit 0 if no clause fails, 1 if one does."""

from __future__ import annotations

import argparse
import textwrap

from mmbench.bench.cli.options import parse_sets
from mmbench.bench.run.check import CLAUSES, check_method

NAME = "check"
SUMMARY = "check a method against the Method contract, clause by clause"
HELP = (
    "Run METHOD on a short scenario of each base type it claims (Method.base_types: "
    "paper_mm for diff_drive, paper_mm_holonomic for holonomic) and print one line per "
    "clause of the Method contract, PASS, FAIL or SKIP (not checkable: every run ended "
    "with the method's own failure at step 0) with its evidence.  Exit 0 if no clause "
    "fails, 1 if one does, 2 for an unknown method or a bad setting.  What "
    "each clause checks and how to read a failure: docs/check.md.",
    "clauses:\n"
    + "\n".join(
        textwrap.fill(c.checks, 78, initial_indent=f"  {c.name:<12} ", subsequent_indent=" " * 15)
        for c in CLAUSES
    )
    + """

examples:
  bench check qp_ik
  bench check qp_ik --set kp=20
  bench check path/to/my_method.py:MyMethod""",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "method",
        metavar="METHOD",
        help="a name from `bench list`, package.module:Class or path/file.py:Class",
    )
    p.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting of the method (repeatable); default: its own",
    )


def main(args: argparse.Namespace) -> int:
    """`bench check`: every clause's line, then a summary; 0 if none fails, else 1."""
    report = check_method(args.method, parse_sets(args.sets))
    for verdict in report.verdicts:
        print(verdict.line(), flush=True)
    print(report.summary())
    return 0 if report.passed else 1
