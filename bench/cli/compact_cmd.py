"""`bench compact`: fold a columnar store's part files into one (`store.columnar_compact`)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from mmbench.bench.store.columnar_compact import compact
from mmbench.bench.store.folder import out_folder

NAME = "compact"
SUMMARY = "fold a --store parquet folder's part files into one row part and one trace part"
HELP = (
    "Fold the row parts, journals and pending traces of a results folder written with "
    "`bench run --store parquet` into one row part and one trace part "
    "(docs/campaigns.md#the-columnar-store). Everything is checked first: a damaged "
    "file is refused and nothing is written. Run it once no `bench run` writes there.",
    """examples:
  bench compact --in results/sweep
  bench compact --in /scratch/campaign_2026""",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--in",
        dest="in_dir",
        type=out_folder,
        required=True,
        metavar="DIR",
        help="the results folder (holding runs.parquet/)",
    )


def main(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    rows, traces, removed = compact(Path(args.in_dir))
    print(
        f"compacted {args.in_dir}: {rows} row(s) and {traces} trace(s) into one part each, "
        f"{removed} file(s) folded, in {time.perf_counter() - t0:.1f} s"
    )
    return 0
