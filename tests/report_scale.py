"""How `bench report` grows with the rows (not a test: it prints numbers).

    python -m tests.report_scale [--from results/campaign] [--sizes 1000,10000,100000]
                                 [--store csv|parquet] [--traces]

For each size N it writes a results folder of N rows made from the real rows of
`--from` (cycled, each copy with new seeds from 1 000 000 on and its own run_id; a last
partial copy holds some methods of a seed only, which the report may count as unsolved
seeds), as runs.csv or (`--store parquet`) as the columnar store's parts of
`columnar_writer.BATCH_RUNS` rows; with `--traces`, each row keeps its source row's
trace (the committed campaign's are `--traces timing`: the step times the report
pools), one `.npz` a run or one trace part a batch.  Then it times `bench report --in
FOLDER` in a subprocess, as a user runs it: wall time and the peak resident memory of
the process (`resource.getrusage` of the child), and counts the folder's files and
bytes.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mmbench.bench.store import columnar, columnar_traces, load_runs
from mmbench.bench.store.columnar_writer import BATCH_RUNS
from mmbench.bench.store.runs_file import RUNS_FILE, run_id, typed
from mmbench.bench.store.traces import TRACE_DIR, read_trace_file, trace_file


def synthetic(
    source: Path, n: int, folder: Path, store: str = "csv", with_traces: bool = False
) -> None:
    """A folder of n rows made from `source`'s (see the module docstring)."""
    rows = load_runs(source)
    reps = -(-n // len(rows))
    big = rows.loc[np.tile(rows.index.to_numpy(), reps)[:n]].reset_index(drop=True)
    copy = np.repeat(np.arange(reps), len(rows))[:n]
    big["seed"] = big["seed"].to_numpy() + 1_000_000 * (copy + 1)
    big["run_id"] = [
        run_id(r.method, r.settings, r.scenario, r.robot, r.seed) for r in big.itertuples()
    ]
    sources = big["trace"].copy()
    big["trace"] = ""
    folder.mkdir(parents=True)
    if store == "parquet":
        _parquet(source, big, sources, folder, with_traces)
    else:
        if with_traces:
            (folder / TRACE_DIR).mkdir()
            for i, (rid, src) in enumerate(zip(big["run_id"], sources, strict=True)):
                if src:
                    shutil.copyfile(source / src, folder / trace_file(rid))
                    big.loc[i, "trace"] = trace_file(rid)
        big.to_csv(folder / RUNS_FILE, index=False)
    meta = source / "runs.meta.json"
    if meta.exists():
        shutil.copy(meta, folder / meta.name)


def _parquet(
    source: Path, big: pd.DataFrame, sources: pd.Series, folder: Path, with_traces: bool
) -> None:
    """`big` as row parts of BATCH_RUNS rows, with their traces as one part a batch."""
    (folder / columnar.ROWS_DIR).mkdir()
    (folder / columnar.TRACES_DIR).mkdir()
    cache: dict[str, pd.DataFrame] = {}
    rows = typed(big)
    for b, start in enumerate(range(0, len(rows), BATCH_RUNS)):
        batch = rows.iloc[start : start + BATCH_RUNS].copy()
        name = f"{columnar.PART_PREFIX}synthetic-{b:05d}.parquet"
        if with_traces:
            frames, per_run = [], {}
            for i, rid in zip(batch.index, batch["run_id"], strict=True):
                src = str(sources.iloc[i])
                if not src:
                    continue
                if src not in cache:
                    cache[src] = read_trace_file(source / src)
                per_run[rid] = list(cache[src].columns)
                frames.append(cache[src].assign(run_id=rid))
                batch.loc[i, "trace"] = f"{columnar.TRACES_DIR}/{name}"
            if frames:
                table = pd.concat(frames, ignore_index=True)
                table = table[["run_id", *[c for c in table.columns if c != "run_id"]]]
                meta = {columnar_traces.COLUMNS_KEY.decode(): json.dumps(per_run)}
                columnar.write_parquet(folder / columnar.TRACES_DIR / name, table, meta)
        columnar.write_parquet(folder / columnar.ROWS_DIR / name, batch)


def _size(folder: Path) -> tuple[int, int]:
    """(files, bytes) under `folder`."""
    files = [p for p in folder.rglob("*") if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files)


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
    p.add_argument("--store", choices=("csv", "parquet"), default="csv")
    p.add_argument("--traces", action="store_true")
    a = p.parse_args(argv)
    print("| rows | store | traces | files | MB | bench report [s] | peak memory [MiB] |")
    print("|--:|:--|:--|--:|--:|--:|--:|")
    for n in (int(x) for x in a.sizes.split(",")):
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp) / f"rows_{n}"
            synthetic(a.source, n, folder, a.store, a.traces)
            files, size = _size(folder)
            seconds, mib = timed_report(folder)
        kept = "timing" if a.traces else "none"
        line = f"| {n:,} | {a.store} | {kept} | {files:,} | {size / 1e6:.1f} | {seconds:.1f} | {mib:.0f} |"
        print(line.replace(",", " "), flush=True)


if __name__ == "__main__":
    main()
