"""Many runs through an executor, each row (and trace) saved by this process as soon as
its run finishes, whichever executor made it: so a kill -9 at any moment loses only the
runs in progress, and `--resume` finds every row saved before it.

Ctrl-C (however a method's library wraps it) ends the call with KeyboardInterrupt: the
executor is closed (pending runs cancelled, workers ended), no row is made for a run
that did not finish, the rows saved before stay.  A row being saved when it arrives is
saved whole first.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from mmbench.bench.run import interrupts
from mmbench.bench.run.executors import Executor, Finished
from mmbench.bench.run.executors.serial import SerialExecutor
from mmbench.bench.run.single import RunSpec
from mmbench.bench.store import columnar_writer, save_runs, save_trace
from mmbench.bench.store.runs_file import layout, rows_name, typed


def label(spec: RunSpec, with_seed: bool) -> str:
    return f"{spec.method} on {spec.scenario.name}" + (f" seed {spec.seed}" if with_seed else "")


def _note_replaced(specs: list[RunSpec], previous: dict[str, str]) -> None:
    for spec in specs:
        if previous.get(spec.run_id, spec.scenario.sha256) != spec.scenario.sha256:
            tqdm.write(
                f"bench: note: replacing the row of {spec.method} on {spec.scenario.name!r}, "
                f"which came from a different scenario file ({spec.scenario.source})",
                file=sys.stderr,
            )


def save_finished(out_dir: Path, done: Finished, store: str = "csv") -> dict[str, Any]:
    """Save one finished run: its trace (if kept: the file its row names) and then its
    row, as it came; in the columnar store (`store` parquet) its writer's journal and
    pending trace, its row's `trace` naming the part the trace goes into."""
    row = done.row
    env = done.environment
    if store == "parquet":
        saved = columnar_writer.writer(out_dir).save(
            typed(pd.DataFrame([row])), done.trace, layout(), env
        )
        return {**row, "trace": saved["trace"].iloc[0]}
    if done.trace is not None:
        save_trace(out_dir, row["run_id"], done.trace)
    save_runs(out_dir, pd.DataFrame([row]), {row["env_id"]: env} if env else None)
    return row


class _Progress:
    """Where the call is, for the message a Ctrl-C prints."""

    def __init__(self, specs: list[RunSpec], executor: Executor) -> None:
        self.specs = specs
        self.serial = isinstance(executor, SerialExecutor)
        self.with_seed = len({spec.seed for spec in specs}) > 1
        self.started = False  # the executor was asked for its first run
        self.saving: int | None = None  # index of the run whose row is being saved

    def where(self, saved_rows: int) -> str:
        if not self.started:
            return "before the first run"
        left = len(self.specs) - saved_rows
        if self.saving is not None:  # a deferred interrupt: that row was saved whole
            saved = f"after saving the row of {label(self.specs[self.saving], self.with_seed)}"
            return (
                saved if self.serial else f"{saved}, with {left} run(s) unfinished: no row for them"
            )
        if self.serial and saved_rows < len(self.specs):
            return f"during {label(self.specs[saved_rows], self.with_seed)}: no row for it"
        return f"with {left} run(s) unfinished: no row for them"


def run_specs(
    specs: list[RunSpec],
    out_dir: Path,
    previous: dict[str, str],
    *,
    timeout_s: float | None,
    quiet: bool,
    executor: Executor | None = None,
    traces: str = "all",
    store: str = "csv",
) -> list[dict[str, Any]]:
    """Make each run with `executor` (serial if None) and save its row and trace as soon
    as it exists; `previous` maps the run_ids already in runs.csv to their
    scenario_sha256; `traces` is the `--traces` policy (all, failed, none)."""
    executor = executor or SerialExecutor()
    rows: list[dict[str, Any]] = []
    # frames of a bar are `\r`-joined: in a redirected log they are one long line of noise
    draw = not quiet and len(specs) > 1 and sys.stderr.isatty()
    progress = _Progress(specs, executor)
    try:
        with (
            interrupts.guarded(),
            tqdm(
                total=len(specs), desc="runs", unit="run", disable=not draw, file=sys.stderr
            ) as bar,
        ):
            _note_replaced(specs, previous)
            progress.started = True
            failed = 0  # runs that did not end ok so far, shown in the bar
            for done in executor.results(specs, timeout_s, traces):
                progress.saving = done.index
                with interrupts.deferred():  # the row and its trace: both or neither
                    rows.append(save_finished(out_dir, done, store))
                progress.saving = None
                failed += done.row["status"] != "ok"
                bar.update(1)
                bar.set_postfix_str(
                    f"failed {failed}, last {label(specs[done.index], progress.with_seed)}"
                )
    except KeyboardInterrupt:
        print(
            f"bench: note: interrupted {progress.where(len(rows))}; {len(rows)} row(s) of "
            f"this call saved in {out_dir / rows_name(out_dir)}",
            file=sys.stderr,
        )
        raise
    finally:
        executor.close()
        if store == "parquet":  # the journal's rows into a part, also on an interrupt
            columnar_writer.close_writers(layout())
    return rows
