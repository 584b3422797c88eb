"""The columns of the results files: one `Column` each, with its dtype, unit, meaning,
label and how it is shown.

`RUNS` is `runs.csv` (the contract columns of docs/runs_csv.md first, in the contract's order, then
the extensions; a new column goes at the end), `PERF` is `perf.csv`.  The readers'
dtypes, the report's tables and headers (`bench.report.formatting` renders each column
by its `kind`), `bench run`'s summary, `bench perf`'s table, `bench report --compare`
and the column table in docs/runs_csv.md (`schema_markdown`) all come from here: a
column is described once.
"""

from __future__ import annotations

from dataclasses import dataclass

FLOOR = "floor"  # perf.csv's row of the kinematics floor (FK + frame Jacobian)
PEER = "pink_ik"  # perf.csv's ratios are also taken against this method's median
_SCALES = {("m", "mm"): 1e3, ("s", "ms"): 1e3, ("s", "us"): 1e6, ("ms", "us"): 1e3}

# How a number column is shown (its `kind`; `bench.report.formatting` renders each): the
# shown unit follows from the kind, and a column's cells share one number of decimals.
LENGTH = "length"  # stored in m: shown in µm or mm by range
CLEARANCE = "clearance"  # stored in m: shown in mm (R_E is 100 mm; compare against it)
RATE = "rate"  # a fraction 0-1: shown in %
TIME_US = "time_us"  # stored in µs
RATIO = "ratio"  # dimensionless
KINDS = (LENGTH, CLEARANCE, RATE, TIME_US, RATIO)
_KIND_UNITS = {LENGTH: "m", CLEARANCE: "m", RATE: "", TIME_US: "us", RATIO: ""}


@dataclass(frozen=True)
class Column:
    """One column of a results file.

    Attributes:
        name: The CSV header.
        dtype: pandas dtype on load: string, int64, float64 or bool.
        unit: SI unit of the stored value ("" for none: names, counts, fractions).
        meaning: One line for docs/runs_csv.md and the report.
        label: Short human header; tables append the shown unit in brackets.
        kind: How the report, `bench run`'s summary and `bench perf` show it (one of
            `KINDS`; "" for a column not shown as a number).
        better: Which end is best where a table marks it: "low", "high" or None.
    """

    name: str
    dtype: str
    unit: str
    meaning: str
    label: str = ""
    kind: str = ""
    better: str | None = None

    def scale(self, unit: str) -> float:
        """Factor from the stored unit to `unit` (1e3 from m to mm); `ValueError` if none."""
        if unit == self.unit:
            return 1.0
        try:
            return _SCALES[(self.unit, unit)]
        except KeyError:
            raise ValueError(
                f"column {self.name!r} [{self.unit}] cannot be shown in [{unit}]"
            ) from None

    def header(self, unit: str | None = None) -> str:
        """`label [unit]` with the stored unit, or `unit` if the table rescales it."""
        shown = self.unit if unit is None else unit
        label = self.label or self.name
        return f"{label} [{shown}]" if shown else label


def _c(
    name: str,
    dtype: str,
    unit: str,
    meaning: str,
    label: str = "",
    kind: str = "",
    better: str | None = None,
) -> Column:
    return Column(name, dtype, unit, meaning, label or name.replace("_", " "), kind, better)


# fmt: off
RUNS: tuple[Column, ...] = (
    _c("run_id", "string", "", "hash of (method, settings, scenario, robot, seed): the row's key"),
    _c("method", "string", "", "method registry name"),
    _c("settings", "string", "", "the method's settings used, compact JSON"),
    _c("scenario", "string", "", "scenario (or family) name"),
    _c("robot", "string", "", "robot the run was made on"),
    _c("seed", "int64", "", "seed of the run (measurement noise, family instance)"),
    _c("status", "string", "", "ok, diverged, solver_failure, timeout (past --timeout) or error"),
    _c("success", "bool", "",
       "status ok, tail and final error within thresholds and, with obstacles, clearance "
       ">= R_E - 1 mm (RMS only without obstacles or if the scenario asks)"),
    _c("steps", "int64", "", "control steps made"),
    _c("dt_s", "float64", "s", "control period", "dt"),
    _c("rms_error_m", "float64", "m", "RMS of |p_EE - p_ref| over the steps", "RMS error",
       LENGTH, "low"),
    _c("max_error_m", "float64", "m", "largest |p_EE - p_ref| over the steps", "max error",
       LENGTH, "low"),
    _c("final_error_m", "float64", "m", "|p_EE - p_ref| after the last step", "final error",
       LENGTH, "low"),
    _c("min_obstacle_distance_m", "float64", "m",
       "min over steps and obstacles of |p_EE - c(t)| - R_o, c(t) the centre at the step's "
       "time (empty without obstacles)",
       "clearance", CLEARANCE),
    _c("step_time_median_us", "float64", "us", "median wall time of method.step, warm-up excluded",
       "step time median", TIME_US, "low"),
    _c("step_time_p95_us", "float64", "us", "95th percentile of the step time", "step time p95",
       TIME_US, "low"),
    _c("step_time_max_us", "float64", "us", "largest step time", "step time max", TIME_US, "low"),
    _c("deadline_miss_rate", "float64", "", "fraction of steps slower than dt",
       "deadline misses", RATE, "low"),
    _c("saturation_rate", "float64", "", "fraction of steps the plant saturated the command "
       "(changed it by more than 1e-9 of the limit + 1e-12)", "saturated steps", RATE),
    # extensions
    _c("message", "string", "", "why the run ended early (empty when it did not)"),
    _c("tail_max_error_m", "float64", "m", "largest error over the last 20 % of the steps",
       "tail max error", LENGTH, "low"),
    _c("steps_planned", "int64", "", "steps the scenario asks for (duration / dt)"),
    _c("diverged_step", "float64", "", "step at which the run diverged (empty otherwise)"),
    _c("fallback_steps", "int64", "", "steps the method answered with its fallback"),
    _c("setup_time_ms", "float64", "ms", "wall time of method.reset", "setup time"),
    _c("scenario_source", "string", "", "scenario file the run read"),
    _c("scenario_sha256", "string", "", "sha256 of that file (of the instance, for a family)"),
    _c("trace", "string", "", "per-step trace, relative to runs.csv"),
    _c("commit", "string", "", "git commit of the source"),
    _c("dirty", "bool", "", "the source differed from the commit"),
    _c("env_id", "string", "", "key of the environment in runs.meta.json"),
    _c("created_utc", "string", "", "when the row was written (ISO 8601, UTC)"),
    _c("obstacle_active_rate", "float64", "",
       "fraction of steps with the end-effector inside a detection sphere R_d = R_o + R_E "
       "by more than 1 um (empty without obstacles)", "obstacle-active rate", RATE),
    _c("scenario_doc", "string", "",
       "the resolved scenario as compact JSON (the scenario-file keys): what the report draws"),
    _c("success_reason", "string", "",
       "why the run is not a success: its status, or each criterion missed (empty if it is)"),
    _c("jobs", "int64", "",
       "runs executing at once beside it (--jobs, Dask worker threads); step times of a row "
       "with jobs > 1 were measured under parallel load (1 in a file written before the column)"),
    _c("method_origin", "string", "",
       "where the method's code comes from: mmbench VERSION, entry point DIST VERSION, module "
       "MOD (DIST VERSION) or file NAME sha256:HEX (empty in a file written before the column)"),
    _c("robot_sha256", "string", "",
       "sha256 of the robot file the robot was read from (empty in a file written before the "
       "column)"),
    _c("step_time_p999_us", "float64", "us", "99.9th percentile of the step time",
       "step time p99.9", TIME_US, "low"),
    _c("step_cpu_max_us", "float64", "us",
       "largest thread CPU time of method.step (time.thread_time_ns), warm-up excluded",
       "step CPU max", TIME_US, "low"),
    _c("tail_tracked_max_error_m", "float64", "m",
       "largest error over the steps of the last 20 % whose reference is clear of every "
       "detection sphere settle_s either side (the tail error judged; empty: no such step)",
       "tail error judged", LENGTH, "low"),
    _c("tail_tracked_steps", "int64", "",
       "steps the judged tail error covers (0: none; the tail is then not judged)"),
    _c("real_time", "string", "",
       "yes if the step time's p99.9 and the largest step CPU time are within dt, else no "
       "(empty: not measured, or a file written before the column)"),
)

PERF: tuple[Column, ...] = (
    _c("method", "string", "", f"method registry name, or {FLOOR} (FK + frame Jacobian)"),
    _c("robot", "string", "", "robot the states belong to"),
    _c("step_time_median_us", "float64", "us", "median wall time of one step, warm-up excluded",
       "step time median", TIME_US, "low"),
    _c("step_time_p95_us", "float64", "us", "95th percentile of the step time", "step time p95",
       TIME_US, "low"),
    _c("step_time_p99_us", "float64", "us", "99th percentile of the step time", "step time p99",
       TIME_US, "low"),
    _c("step_time_max_us", "float64", "us", "largest step time", "step time max", TIME_US, "low"),
    # extensions
    _c("scenario", "string", "", "scenario whose recorded states were replayed"),
    _c("step_time_mean_us", "float64", "us", "mean step time", "step time mean", TIME_US, "low"),
    _c("ratio_to_floor", "float64", "", f"median / the {FLOOR}'s median", f"median / {FLOOR}",
       RATIO),
    _c(f"ratio_to_{PEER}", "float64", "", f"median / {PEER}'s median", f"median / {PEER}", RATIO),
    _c("samples", "int64", "", "timed steps"),
    _c("status", "string", "", "ok, or how the method failed (timing stopped there)"),
    _c("message", "string", "", "why it failed (empty when it did not)"),
    _c("settings", "string", "", "the method's settings, compact JSON"),
    _c("commit", "string", "", "git commit of the source"),
    _c("dirty", "bool", "", "the source differed from the commit"),
    _c("env_id", "string", "", "key of the environment in runs.meta.json"),
    _c("created_utc", "string", "", "when the file was written (ISO 8601, UTC)"),
    _c("dt_s", "float64", "s", "the scenario's control period", "control period"),
    _c("p99_within_period", "bool", "", "the step time's p99 is at most the control period",
       "p99 <= period"),
    _c("step_time_p999_us", "float64", "us", "99.9th percentile of the step time",
       "step time p99.9", TIME_US, "low"),
)
# fmt: on

# the runs.csv contract (docs/architecture.md, Contracts): outside tools rely on these
# columns, in this order
CONTRACT_COLUMNS = (
    "run_id",
    "method",
    "settings",
    "scenario",
    "robot",
    "seed",
    "status",
    "success",
    "steps",
    "dt_s",
    "rms_error_m",
    "max_error_m",
    "final_error_m",
    "min_obstacle_distance_m",
    "step_time_median_us",
    "step_time_p95_us",
    "step_time_max_us",
    "deadline_miss_rate",
    "saturation_rate",
)
PERF_CONTRACT_COLUMNS = (
    "method",
    "robot",
    "step_time_median_us",
    "step_time_p95_us",
    "step_time_p99_us",
    "step_time_max_us",
)

# the runs.csv columns that measure the machine (two runs of one key differ in them
# wherever they run), and those that say where and when a row was made: the rest is
# the same for the same key on any machine, with any executor
TIMING = (
    "step_time_median_us",
    "step_time_p95_us",
    "step_time_max_us",
    "deadline_miss_rate",
    "setup_time_ms",
    "step_time_p999_us",
    "step_cpu_max_us",
    "real_time",
)
PROVENANCE = ("commit", "dirty", "env_id", "created_utc", "jobs")

SCHEMA: dict[str, str] = {c.name: c.dtype for c in RUNS}  # runs.csv column -> dtype
PERF_SCHEMA: dict[str, str] = {c.name: c.dtype for c in PERF}
# what `bench perf` prints and the report's per-robot table shows, in this order
PERF_SHOWN = (
    "method",
    "status",
    "step_time_median_us",
    "step_time_p99_us",
    "step_time_max_us",
    "step_time_mean_us",
    "ratio_to_floor",
    f"ratio_to_{PEER}",
    "p99_within_period",
    "samples",
)
COLUMNS: dict[str, Column] = {c.name: c for c in RUNS}
PERF_BY_NAME: dict[str, Column] = {c.name: c for c in PERF}

for _cols, _contract in ((RUNS, CONTRACT_COLUMNS), (PERF, PERF_CONTRACT_COLUMNS)):
    _names = tuple(c.name for c in _cols)
    if _names[: len(_contract)] != _contract or len(set(_names)) != len(_names):
        raise ImportError("bench.store.schema: a schema must start with its contract columns")
    for _col in _cols:  # a column shown by its kind is stored in the unit the kind shows from
        if _col.kind and (_col.kind not in KINDS or _col.unit != _KIND_UNITS[_col.kind]):
            raise ImportError(f"bench.store.schema: {_col.name}: {_col.kind!r} in {_col.unit!r}")


def schema_markdown(columns: tuple[Column, ...] = RUNS) -> str:
    """The columns as a Markdown table (column, type, unit, meaning), contract ones marked."""
    contract = set(CONTRACT_COLUMNS if columns is RUNS else PERF_CONTRACT_COLUMNS)
    lines = ["| column | type | unit | meaning |", "|:--|:--|:--|:--|"]
    for c in columns:
        name = f"`{c.name}`" + (" (contract)" if c.name in contract else "")
        meaning = c.meaning.replace("|", "/")
        lines.append(f"| {name} | {c.dtype} | {c.unit or '-'} | {meaning} |")
    return "\n".join(lines) + "\n"
