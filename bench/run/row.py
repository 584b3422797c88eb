"""A run's `runs.csv` row, assembled once, in one place, from complete inputs: who ran
(identity), how it ended (outcome), what it ran (scenario), what it measured
(`metrics.metric_columns`), the verdict (`metrics.success_columns`), where it came from
(provenance) and how it was made (context: the runs beside it, whether its trace is
kept).  Nothing fills a cell of it later.

The row must have exactly the schema's columns: a metric without its schema entry, or a
schema entry nothing fills, is an error here, not a silently empty column.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.run import metrics
from mmbench.bench.scenario.model import Scenario
from mmbench.bench.store.provenance import environment_id, git_state, now_utc
from mmbench.bench.store.scenario_doc import to_doc
from mmbench.bench.store.schema import SCHEMA
from mmbench.bench.store.traces import trace_file


@dataclass(frozen=True)
class Identity:
    """The row's key (and run_id, computed from it by the caller)."""

    run_id: str
    method: str
    settings: str
    scenario: str
    robot: str
    seed: int


@dataclass(frozen=True)
class Origins:
    """Where the method and the robot come from (outside the row's key).

    Attributes:
        method: `plugins.Origin.text()`: "mmbench 0.1.0", "entry point DIST VERSION",
            "module MOD (DIST VERSION)" or "file NAME sha256:HEX".
        robot_sha256: Of the robot file the robot was read from.
    """

    method: str = ""
    robot_sha256: str = ""


@dataclass(frozen=True)
class Outcome:
    """How the run ended.

    Attributes:
        status: One of `runs_file.STATUSES`.
        message: Why it ended early ("" if it did not).
        diverged_step: The step it diverged at (NaN otherwise).
        setup_time_ms: Wall time of `method.reset` [ms].
    """

    status: str
    message: str
    diverged_step: float
    setup_time_ms: float


# `bench run --traces`: which runs' traces are kept (see `keeps_trace`)
TRACE_POLICIES: tuple[str, ...] = ("all", "failed", "timing", "none")


@dataclass(frozen=True)
class Context:
    """How the run was made, as its row records it.

    Attributes:
        jobs: Runs executing at once beside it (1: alone).
        traces: The `--traces` policy: whether the run's trace is kept, and so whether
            the row's `trace` names its file (`none` for a run made outside `bench run`,
            whose trace is its caller's to keep).
    """

    jobs: int = 1
    traces: str = "none"


def keeps_trace(policy: str, success: bool) -> bool:
    """Whether `--traces policy` keeps (some of) the trace of a run: `all` and `timing`
    every run's, `failed` only those that are not a success, `none` no run's."""
    return policy in ("all", "timing") or (policy == "failed" and not success)


def scenario_columns(sc: Scenario) -> dict[str, Any]:
    return {
        "dt_s": sc.dt,
        "scenario_source": sc.source,
        "scenario_sha256": sc.sha256,
        "scenario_doc": to_doc(sc),
    }


def provenance_columns(run_id: str, success: bool, context: Context) -> dict[str, Any]:
    commit, dirty = git_state()
    return {
        "trace": trace_file(run_id) if keeps_trace(context.traces, success) else "",
        "commit": commit,
        "dirty": dirty,
        "env_id": environment_id(),
        "created_utc": now_utc(),
        "jobs": int(context.jobs),
    }


def build_row(
    who: Identity,
    outcome: Outcome,
    sc: Scenario,
    trace: pd.DataFrame,
    context: Context | None = None,
    origins: Origins | None = None,
) -> dict[str, Any]:
    """The row of a run of the resolved scenario `sc` with this trace, made as `context`
    says (default: alone, the trace not kept), its method and robot from `origins`, in
    schema order."""
    context = context or Context()
    origins = origins or Origins()
    row: dict[str, Any] = {
        "run_id": who.run_id,
        "method": who.method,
        "settings": who.settings,
        "scenario": who.scenario,
        "robot": who.robot,
        "seed": int(who.seed),
        "status": outcome.status,
        "message": outcome.message,
        "diverged_step": outcome.diverged_step,
        "setup_time_ms": outcome.setup_time_ms,
        "method_origin": origins.method,
        "robot_sha256": origins.robot_sha256,
        **scenario_columns(sc),
        **metrics.metric_columns(trace, sc),
    }
    row.update(metrics.success_columns(row, sc))
    row.update(provenance_columns(who.run_id, bool(row["success"]), context))
    unknown, unfilled = set(row) - set(SCHEMA), set(SCHEMA) - set(row)
    if unknown or unfilled:
        raise ResultsError(
            f"row columns differ from the schema: not in it {sorted(unknown)}, "
            f"not filled {sorted(unfilled)}"
        )
    return {c: row[c] for c in SCHEMA}
