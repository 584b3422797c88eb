"""`bench report`: its options, and the report (`report.build`) or the comparison of two
folders (`report.compare`) they ask for, with what it prints."""

from __future__ import annotations

import argparse
from pathlib import Path

from mmbench.bench.report import formatting as rf
from mmbench.bench.report.build import build_report
from mmbench.bench.report.compare import write_compare
from mmbench.bench.report.doc import Table, table_markdown
from mmbench.bench.store.folder import out_folder

NAME = "report"
SUMMARY = "comparison report (Markdown, HTML, PNG) from runs.csv"
HELP = (
    "Write the comparison report (Markdown, HTML and PNG figures) from IN/runs.csv, or, "
    "with --compare, what changed per (method, scenario) from one results folder to "
    "another.",
    """examples:
  bench report
  bench report --in /tmp/results --figures pinv_nullspace:obstacle
  bench report --compare /tmp/before results""",
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--in",
        dest="in_dir",
        type=out_folder,
        default="results",
        help="results folder to report on (default results/)",
    )
    parser.add_argument(
        "--out",
        type=out_folder,
        default=None,
        help="where to write (default: the --in folder; with --compare, DIR_B)",
    )
    parser.add_argument(
        "--figures",
        nargs="+",
        metavar="METHOD:SCENARIO",
        default=None,
        help="runs to draw the paper's figure set for (default lm_net:line lm_net:obstacle)",
    )
    parser.add_argument(
        "--compare",
        nargs=2,
        type=out_folder,
        metavar=("DIR_A", "DIR_B"),
        default=None,
        help="what changed per (method, scenario) from DIR_A to DIR_B; writes compare.md",
    )


def main(args: argparse.Namespace) -> int:
    if args.compare is not None:
        dir_a, dir_b = (Path(d) for d in args.compare)
        path, text = write_compare(dir_a, dir_b, Path(args.out) if args.out else dir_b)
        print(text, end="")
        print(f"\nwritten to {path}")
        return 0
    files = build_report(Path(args.in_dir), Path(args.out) if args.out else None, args.figures)
    console = files.aggregate.map(lambda c: rf.plain(str(c)))
    print(table_markdown(Table("success rate and step time per method", console)))
    if files.origins.mixed:
        print("\n" + files.origins.note(pooled=True))
    for said in files.warnings:
        print(f"\nwarning: {said}")
    print(
        f"\nwrote {files.markdown}, {files.html.name} and {len(files.figures)} figure(s) "
        f"in {files.seconds:.1f} s"
    )
    return 0
