"""How `bench report` grows with the rows (not a test: it prints numbers).

    python -m tests.report_scale [--from results/campaign] [--sizes 1000,10000,100000]

For each size N it writes a results folder of N rows made from the real rows of
`--from` (cycled, each copy with new seeds from 1 000 000 on and its own run_id; no
traces: the report's step-time pools and figures drawn from traces have none to read;
a last partial copy holds some methods of a seed only, which the report may count as
unsolved seeds),
then times `bench report --in FOLDER` in a subprocess, as a user runs it: wall time
and the peak resident memory of the process (`resource.getrusage` of the child).
"""

from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mmbench.bench.store import load_runs
from mmbench.bench.store.runs_file import RUNS_FILE, run_id


def synthetic(source: Path, n: int, folder: Path) -> None:
    """`folder/runs.csv` with n rows made from `source`'s (see the module docstring)."""
    rows = load_runs(source)
    reps = -(-n // len(rows))
    big = rows.loc[np.tile(rows.index.to_numpy(), reps)[:n]].reset_index(drop=True)
    copy = np.repeat(np.arange(reps), len(rows))[:n]
    big["seed"] = big["seed"].to_numpy() + 1_000_000 * (copy + 1)
    big["run_id"] = [
        run_id(r.method, r.settings, r.scenario, r.robot, r.seed) for r in big.itertuples()
    ]
    big["trace"] = ""
    folder.mkdir(parents=True)
    big.to_csv(folder / RUNS_FILE, index=False)
    meta = source / "runs.meta.json"
    if meta.exists():
        shutil.copy(meta, folder / meta.name)


def timed_report(folder: Path) -> tuple[float, float]:
    """(seconds, peak resident MiB) of `bench report --in folder` in a child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "mmbench.bench", "report", "--in", str(folder)],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    # ru_maxrss of the children is the largest of any child so far [KiB on Linux]
    return seconds, max(peak, before) / 1024


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--from", dest="source", type=Path, default=Path("results/campaign"))
    p.add_argument("--sizes", default="1000,10000,100000")
    a = p.parse_args(argv)
    print("| rows | bench report [s] | peak memory [MiB] |")
    print("|--:|--:|--:|")
    for n in (int(x) for x in a.sizes.split(",")):
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp) / f"rows_{n}"
            synthetic(a.source, n, folder)
            seconds, mib = timed_report(folder)
        print(f"| {n:,} | {seconds:.1f} | {mib:.0f} |".replace(",", " "))


if __name__ == "__main__":
    main()
