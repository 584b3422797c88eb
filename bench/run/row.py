"""A run's `runs.csv` row, assembled in one place: who ran (identity), how it ended
(outcome), what it ran (scenario), what it measured (`metrics.metric_columns`), the
verdict (`metrics.success_columns`) and where it came from (provenance).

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


def scenario_columns(sc: Scenario) -> dict[str, Any]:
    return {
        "dt_s": sc.dt,
        "scenario_source": sc.source,
        "scenario_sha256": sc.sha256,
        "scenario_doc": to_doc(sc),
    }


def provenance_columns() -> dict[str, Any]:
    commit, dirty = git_state()
    return {
        "trace": "",  # set when the trace is saved
        "commit": commit,
        "dirty": dirty,
        "env_id": environment_id(),
        "created_utc": now_utc(),
        "jobs": 1,  # set by the executor that ran it beside others
    }


def build_row(who: Identity, outcome: Outcome, sc: Scenario, trace: pd.DataFrame) -> dict[str, Any]:
    """The row of a run of the resolved scenario `sc` with this trace, in schema order."""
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
        **scenario_columns(sc),
        **metrics.metric_columns(trace, sc),
        **provenance_columns(),
    }
    row.update(metrics.success_columns(row, sc))
    unknown, unfilled = set(row) - set(SCHEMA), set(SCHEMA) - set(row)
    if unknown or unfilled:
        raise ResultsError(f"row columns differ from the schema: not in it {sorted(unknown)}, "
                           f"not filled {sorted(unfilled)}")  # fmt: skip
    return {c: row[c] for c in SCHEMA}
