"""`bench perf`: its options, checked before anything is timed; the measurement is
`run.perf`'s, the table printed `summary.perf_text`."""

from __future__ import annotations

import argparse
from pathlib import Path

from mmbench.bench.cli.summary import perf_text
from mmbench.bench.errors import UsageError
from mmbench.bench.run.perf import measure
from mmbench.bench.run.suite import resolve_methods
from mmbench.bench.store.folder import check_out_dir, out_folder
from mmbench.bench.store.perf_file import PERF_PARTS, write_perf

NAME = "perf"
SUMMARY = "time every method's step in one process, interleaved"
HELP = (
    "Time every method's step in one process, interleaved on the same states (those of "
    "the --driver's run of --scenario), and write OUT/perf.csv, with the kinematics "
    "floor (forward kinematics + Jacobian) as a row named `floor`.",
    """examples:
  bench perf
  bench perf --method pinv_nullspace,qp_ik --repeats 5
  bench perf --robot tiago --scenario tiago_line --out /tmp/perf""",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        default="paper_mm",
        metavar="NAME|PATH.toml",
        help="robot: a name or a robot file (default paper_mm)",
    )
    p.add_argument(
        "--method",
        "--methods",
        dest="methods",
        default="all",
        metavar="NAMES",
        help="NAME, NAME,NAME,... or all (default all)",
    )
    p.add_argument(
        "--scenario",
        default="obstacle",
        help="scenario whose states are replayed (default obstacle)",
    )
    p.add_argument("--driver", default="pinv_nullspace", help="method whose run records the states")
    p.add_argument(
        "--repeats", type=int, default=3, help="passes over the recorded states (default 3)"
    )
    p.add_argument(
        "--block",
        type=int,
        default=50,
        help="consecutive states a method steps through before the next one takes its turn "
        "(default 50; 1 = switch at every state)",
    )
    p.add_argument(
        "--out", type=out_folder, default="results", help="folder for perf.csv (default results/)"
    )


def main(args: argparse.Namespace) -> int:
    """`bench perf`: check the options, measure, write perf.csv and print its table."""
    if args.repeats < 1:
        raise UsageError(f"--repeats {args.repeats}: must be >= 1")
    if args.block < 1:
        raise UsageError(f"--block {args.block}: must be >= 1")
    check_out_dir(Path(args.out), PERF_PARTS)  # before measuring: nothing timed is lost
    names = resolve_methods(args.methods)
    df = measure(names, args.robot, args.scenario, args.driver, args.repeats, args.block)
    path = write_perf(Path(args.out), df)
    print(perf_text(df, args.robot, args.scenario, path))
    return 0
