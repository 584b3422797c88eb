"""Many runs: resolve names, validate everything up front, run with progress, save each
row as soon as it exists (so nothing computed is lost), print the summary table."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_STEPS
from mmbench.bench.options import check_seeds, split_names
from mmbench.bench.results import load_runs, save_runs, save_trace
from mmbench.bench.results.folder import check_out_dir
from mmbench.bench.results.runs_file import RUN_PARTS
from mmbench.bench.results.schema import COLUMNS
from mmbench.bench.runner import RunSpec, execute
from mmbench.bench.scenario import Scenario, load_scenario, scenario_names
from mmbench.methods.registry import METHODS, availability, get_entry, make_settings, method_class
from mmbench.robots import get_spec

# `bench run`'s summary: column -> the unit shown (None: as stored); headers from the schema
SUMMARY_COLUMNS: dict[str, str | None] = dict.fromkeys(
    ("method", "scenario", "seed", "status", "success", "rms_error_m", "max_error_m",
     "final_error_m", "min_obstacle_distance_m", "step_time_median_us", "saturation_rate")
) | {"rms_error_m": "mm", "max_error_m": "mm", "final_error_m": "mm"}  # fmt: skip


def resolve_methods(value: str) -> list[str]:
    """NAMES of methods; `all` is every available one, and each one left out (an optional
    extra is not installed) is named on stderr with its install hint."""
    if value.strip() == "all":
        names = []
        for name, why in availability().items():
            if why is None:
                names.append(name)
            else:
                print(f"bench: note: skipping {why}", file=sys.stderr)
        return names
    names = split_names(value, sorted(METHODS), "method")
    for n in names:
        get_entry(n)
        method_class(n)  # unavailable -> UsageError with the pip hint
    return names


def resolve_scenarios(value: str, max_steps: int = MAX_STEPS) -> list[Scenario]:
    """NAMES of scenarios (or paths), each once, with at most `max_steps` steps.

    Two different files with the same `name` are a usage error: a row's key holds the
    name, so one file's rows would silently replace the other's.  The same file twice
    (or two copies of it) runs once.
    """
    by_name: dict[str, Scenario] = {}
    for n in split_names(value, scenario_names(), "scenario"):
        sc = load_scenario(n, max_steps)
        first = by_name.setdefault(sc.name, sc)
        if first.sha256 != sc.sha256:
            raise UsageError(
                f"--scenario: {first.source} and {sc.source} both have name = {sc.name!r}; "
                "rows are keyed by the name, so give each file its own"
            )
    return list(by_name.values())


def _resumable(previous: dict[str, str], scenarios: list[Scenario], keep_changed: bool) -> set[str]:
    """The run_ids `--resume` skips: rows made from the scenario file as it is now (a
    row's `scenario_sha256` is that of its file's text, which holds the unique name), or,
    with `keep_changed`, every row already there."""
    if keep_changed:
        return set(previous)
    now = {sc.sha256 for sc in scenarios}
    return {rid for rid, sha in previous.items() if sha in now}


def method_settings(overrides: dict[str, str], methods: list[str]) -> dict[str, Any]:
    """Each selected method's settings object, parsed and coerced once from the `--set`
    values.

    `KEY=V` applies to every selected method, and KEY must be a setting of each of them
    (else a usage error naming the method and its valid keys).  `METHOD.KEY=V` (split at
    the first dot) applies to METHOD only, which must be selected; it wins over an
    unscoped `KEY=V`, whatever their order on the command line.
    """
    per: dict[str, dict[str, Any]] = {m: {} for m in methods}
    scoped = [(key, val) for key, val in overrides.items() if "." in key]
    for key, val in overrides.items():
        if "." not in key:
            for m in methods:
                per[m][key] = val
    for key, val in scoped:
        m, k = key.split(".", 1)
        if m not in per:
            raise UsageError(
                f"--set {key}={val}: method {m!r} is not selected ({', '.join(methods)})"
            )
        per[m][k] = val
    # every key and value is checked here, before any run starts
    return {m: make_settings(m, per[m]) for m in methods}


def run_suite(
    methods: str,
    scenarios: str,
    *,
    robot: str | None = None,
    seeds: tuple[int, ...] = (0,),
    overrides: dict[str, str] | None = None,
    out_dir: Path = Path("results"),
    rerun: bool = True,
    keep_changed: bool = False,
    max_steps: int = MAX_STEPS,
    quiet: bool = False,
) -> pd.DataFrame:
    """`bench run`: everything resolved and checked before the first run.

    With `rerun` False (`--resume`), a run whose row exists is skipped, unless its
    scenario file has changed since (the row's `scenario_sha256` differs): that one is
    rerun, with a note, unless `keep_changed` (`--keep-changed`).
    """
    check_seeds(seeds)
    names = resolve_methods(methods)
    if not names:
        raise UsageError("no method available (see `bench list`)")
    scs = resolve_scenarios(scenarios, max_steps)
    if robot is not None:
        get_spec(robot)
    settings = method_settings(overrides or {}, names)
    check_out_dir(out_dir, RUN_PARTS)  # writable, and no damaged file to merge into
    jobs = [(m, sc, seed) for sc in scs for seed in seeds for m in names]
    existing: set[str] = set()
    previous: dict[str, str] = {}
    if (out_dir / "runs.csv").exists():
        old = load_runs(out_dir)
        previous = dict(zip(old["run_id"], old["scenario_sha256"], strict=True))
        if not rerun:
            existing = _resumable(previous, scs, keep_changed)
    rows = []
    bar = tqdm(jobs, desc="runs", unit="run", disable=quiet or len(jobs) < 2, file=sys.stderr)
    for m, sc, seed in bar:
        bar.set_postfix_str(f"{m} on {sc.name}" + (f" seed {seed}" if len(seeds) > 1 else ""))
        spec = RunSpec(m, settings[m], sc, robot or sc.robot, seed)
        rid = spec.run_id
        if rid in existing:
            continue
        if rid in previous and previous[rid] != sc.sha256:
            tqdm.write(
                f"bench: note: replacing the row of {m} on {sc.name!r}, which came from a "
                f"different scenario file ({sc.source})",
                file=sys.stderr,
            )
        result = execute(spec)
        row = dict(result.row)
        row["trace"] = save_trace(out_dir, row["run_id"], result.trace)
        save_runs(out_dir, pd.DataFrame([row]))
        rows.append(row)
    df = pd.DataFrame(rows)
    if not quiet and not df.empty:
        print(summary_table(df))
        print(f"\n{len(df)} run(s) written to {out_dir / 'runs.csv'}")
    return df


def summary_table(df: pd.DataFrame) -> str:
    cols = [c for c in SUMMARY_COLUMNS if c != "seed" or df["seed"].nunique() > 1]
    t = df[cols].copy()
    shown = {c: u for c, u in SUMMARY_COLUMNS.items() if c in cols}
    for c, unit in shown.items():
        if unit is not None:
            t[c] = t[c] * COLUMNS[c].scale(unit)
    headers = {c: COLUMNS[c].header(unit) for c, unit in shown.items()}
    t = t.astype(object).where(t.notna(), None).rename(columns=headers)
    # a failed run's metrics are not measured: say so rather than print nan
    return t.to_markdown(index=False, floatfmt=".4g", missingval="n/a")
