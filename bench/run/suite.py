"""Many runs: resolve names, validate everything up front, run with progress, save each
row as soon as it exists (so nothing computed is lost), print the summary table."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_STEPS
from mmbench.bench.run.batch import run_specs
from mmbench.bench.run.executors import Options, make_executor
from mmbench.bench.run.grid import settings_grid
from mmbench.bench.run.single import DEFAULT_TIMEOUT_S, RunSpec, robot_key
from mmbench.bench.scenario.cases import resolve_cases
from mmbench.bench.scenario.model import Scenario
from mmbench.bench.scenario.select import Seeds, split_names
from mmbench.bench.store import load_runs
from mmbench.bench.store.columnar import pyarrow_modules
from mmbench.bench.store.folder import check_out_dir
from mmbench.bench.store.runs_file import RUN_PARTS, has_rows, store_of
from mmbench.methods.errors import MethodConfigError
from mmbench.methods.registry import METHODS, get_entry, method_class


def resolve_methods(value: str) -> list[str]:
    """NAMES of methods: names and references (`methods.registry`); `all`, alone or in
    the list, is every available shipped method, and each one left out (an optional
    extra is not installed) is named on stderr with its install hint.  Methods from
    outside are named, never part of `all` (`--method all,my_method`)."""
    names: list[str] = []
    for ref in split_names(value, ["all"], "method"):
        if ref == "all":
            names += _available_shipped()
            continue
        method_class(ref)  # unknown or unavailable -> one line, with the pip hint
        names.append(get_entry(ref).name)
    return list(dict.fromkeys(names))  # each once, in order


def _available_shipped() -> list[str]:
    names = []
    for name in sorted(METHODS):
        try:
            method_class(name)
            names.append(name)
        except MethodConfigError as exc:
            print(f"bench: note: skipping {exc}", file=sys.stderr)
    return names


def _resumable(previous: dict[str, str], scenarios: list[Scenario], keep_changed: bool) -> set[str]:
    """The run_ids `--resume` skips: rows made from the scenario file as it is now (a
    row's `scenario_sha256` is that of its file's text, which holds the unique name), or,
    with `keep_changed`, every row already there."""
    if keep_changed:
        return set(previous)
    now = {sc.sha256 for sc in scenarios}
    return {rid for rid, sha in previous.items() if sha in now}


def run_suite(
    methods: str,
    scenarios: str,
    *,
    robot: str | None = None,
    seeds: tuple[int, ...] = (0,),
    overrides: dict[str, str] | None = None,
    grid: dict[str, tuple[str, ...]] | None = None,
    out_dir: Path = Path("results"),
    rerun: bool = True,
    keep_changed: bool = False,
    max_steps: int = MAX_STEPS,
    timeout_s: float | None = DEFAULT_TIMEOUT_S,
    quiet: bool = False,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    traces: str = "all",
    isolate: bool = False,
    store: str | None = None,
) -> pd.DataFrame:
    """`bench run`: everything resolved and checked before the first run.

    With `rerun` False (`--resume`), a run whose row exists is skipped, unless its
    scenario file has changed since (the row's `scenario_sha256` differs): that one is
    rerun, with a note, unless `keep_changed` (`--keep-changed`).  The runs are made by
    `executor` (local: serial, or a pool of `jobs` processes; dask: at `scheduler` or a
    LocalCluster of `jobs` workers), keeping the traces `traces` asks for (all, failed,
    none); see docs/campaigns.md.
    """
    seeds = Seeds.of(seeds)  # once: `--seed`'s are already
    options = Options(executor, jobs, scheduler, traces, isolate)
    names = resolve_methods(methods)
    if not names:
        raise UsageError("no method available (see `bench list`)")
    cases = resolve_cases(scenarios, seeds, max_steps)  # a family: one instance per seed
    scs = [c.scenario for c in cases]
    robot_name, robot_file = robot_key(robot) if robot is not None else (None, None)
    variants = settings_grid(overrides or {}, grid or {}, names)  # (method, settings)
    check_out_dir(out_dir, RUN_PARTS)  # writable, and no damaged file to merge into
    store = chosen_store(out_dir, store)
    existing: set[str] = set()
    previous: dict[str, str] = {}
    if has_rows(out_dir):  # runs.csv or the columnar store
        old = load_runs(out_dir)
        previous = dict(zip(old["run_id"], old["scenario_sha256"], strict=True))
        if not rerun:
            existing = _resumable(previous, scs, keep_changed)
    specs = [
        RunSpec(
            m, st, c.scenario, robot_name or c.scenario.robot, c.seed, robot_file, get_entry(m).ref
        )
        for c in cases
        for m, st in variants
    ]
    todo = [spec for spec in specs if spec.run_id not in existing]
    fixed = {c.scenario.name: c.scenario for c in cases if c.family is None}
    note_inert_seeds(list(fixed.values()), seeds)  # a family's seed is its instance
    runner = make_executor(options) if todo else None
    rows = run_specs(
        todo,
        out_dir,
        previous,
        timeout_s=timeout_s,
        quiet=quiet,
        executor=runner,
        traces=traces,
        store=store,
    )
    df = pd.DataFrame(rows)
    df.attrs["skipped"] = len(specs) - len(todo)  # rows already there (--resume)
    return df


def chosen_store(out_dir: Path, asked: str | None) -> str:
    """`--store`: the folder's own store when it has rows (a different one asked for is
    a `UsageError`: one store a folder), else the one asked for, else csv; parquet
    needs pyarrow (a one-line `UsageError` if it is missing)."""
    have = store_of(out_dir)
    if asked is not None and have is not None and asked != have:
        raise UsageError(
            f"--store {asked}: {out_dir} already keeps its rows as {have} "
            f"({'runs.parquet/' if have == 'parquet' else 'runs.csv'}); a folder keeps one "
            "store: give another --out, or leave --store out"
        )
    store = asked or have or "csv"
    if store == "parquet":
        pyarrow_modules()
    return store


def note_inert_seeds(scenarios: list[Scenario], seeds: tuple[int, ...]) -> None:
    """One line on stderr naming the scenarios for which several seeds change nothing: the
    seed only draws the measurement noise and the plant's slip, and they have neither."""
    still = [sc.name for sc in scenarios if not sc.noise.active and not sc.plant.slip_std > 0]
    if len(seeds) < 2 or not still:
        return
    more = f" and {len(still) - 5} more" if len(still) > 5 else ""
    names = ", ".join(repr(n) for n in still[:5]) + more
    print(
        f"bench: note: the {len(seeds)} seeds change nothing for {names} (no [noise] or "
        "slip; no shipped method uses the seed): their runs are repeats, only the timings "
        "differ",
        file=sys.stderr,
    )
