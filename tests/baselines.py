"""Baselines: the rule that turns a measured row into bounds, the check of a row against
its committed bounds, and a command that proposes bounds from a fresh run.

    python -m tests.baselines propose [--from DIR] [--method M] [--scenario S]
    python -m tests.baselines ratios [--from DIR]
    python -m tests.baselines check --from DIR

`propose` prints, per (method, scenario), the committed bound beside the one the rule
gives for a fresh run (or for the rows of DIR/runs.csv), then the proposed TOML.  It
never writes tests/baselines.toml: changing a baseline stays a reviewed edit.  `ratios`
prints, per metric, the largest ratio of a committed bound to its measured value.
`check` checks each row of DIR/runs.csv against its committed bounds, as the baseline
test does (exit 1 if one misses): a proposed table must hold on another machine's rows.

The rule (also at the top of baselines.toml):
- a run that finished (status ok) bounds every metric that means something for it: the
  RMS, max, final and tail errors from above at ERROR_FACTOR x the measured value
  (NOISE_FACTOR x for solver-noise-sized errors below NOISE_SIZED_M), never below
  FLOOR_M; with obstacles the clearance from below, CLEARANCE_BELOW_M under the measured
  value; the saturation rate and the fallback steps from above, with room for another
  machine: COUNT_SLACK_STEPS steps or COUNT_FACTOR x the measured count, whichever is
  more; and `success`, exactly;
- an expected failure pins its status, the step it stops at (within STEP_SLACK steps)
  and a fragment of its message.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import tomllib
from functools import cache
from pathlib import Path
from typing import Any

from mmbench.bench.tolerances import meets

BASELINES_FILE = Path(__file__).with_name("baselines.toml")

ERROR_FACTOR = 1.25
NOISE_FACTOR = 3.0
NOISE_SIZED_M = 1e-4  # errors below 0.1 mm are set by solver tolerances, not the method
FLOOR_M = 2e-6
CLEARANCE_BELOW_M = 5e-4
# counts (saturated steps, fallback steps): the measured count plus the larger of
# COUNT_SLACK_STEPS steps and (COUNT_FACTOR - 1) x the count, so that a step another CPU
# decides the other way never fails a baseline, and a doubled count always does
COUNT_FACTOR = 1.25
COUNT_SLACK_STEPS = 3
STEP_SLACK = 3

ERRORS = ("rms_error_m", "max_error_m", "final_error_m", "tail_max_error_m")
BOUND_KEYS = (
    "status",
    "success",
    *ERRORS,
    "min_obstacle_distance_m",
    "saturation_rate_max",
    "fallback_steps_max",
    "steps_min",
    "steps_max",
    "message",
)


@cache
def committed() -> dict[str, dict[str, dict[str, Any]]]:
    return tomllib.loads(BASELINES_FILE.read_text())


def _up(x: float) -> float:
    """x rounded up to 3 significant digits (a bound never tighter than the rule's)."""
    if x <= 0 or not math.isfinite(x):
        return x
    e = math.floor(math.log10(x)) - 2
    return math.ceil(x / 10**e - 1e-9) * 10**e


def _down(x: float) -> float:
    if not math.isfinite(x):
        return x
    e = math.floor(math.log10(abs(x))) - 3 if x else 0
    return math.floor(x / 10**e + 1e-9) * 10**e


def message_fragment(message: str) -> str:
    """The stable words of a failure message: its first five after any `step N: `,
    cut before the first number (numbers are what a regression would change)."""
    text = re.sub(r"^step \d+: ", "", message)
    words = text.split()[:5]
    out: list[str] = []
    for w in words:
        if re.search(r"\d", w):
            break
        out.append(w)
    return " ".join(out)


def proposed(row: dict[str, Any], has_obstacles: bool) -> dict[str, Any]:
    """The bounds the rule gives for a measured row."""
    out: dict[str, Any] = {"status": row["status"]}
    if row["status"] != "ok":
        steps = int(row["steps"])
        out["steps_min"] = max(steps - STEP_SLACK, 0)
        out["steps_max"] = steps + STEP_SLACK
        out["message"] = message_fragment(str(row["message"]))
        return out
    out["success"] = bool(row["success"])
    for key in ERRORS:
        v = float(row[key])
        factor = NOISE_FACTOR if v < NOISE_SIZED_M else ERROR_FACTOR
        out[key] = _up(max(factor * v, FLOOR_M))
    if has_obstacles:
        out["min_obstacle_distance_m"] = _down(
            float(row["min_obstacle_distance_m"]) - CLEARANCE_BELOW_M
        )
    steps = max(int(row["steps"]), 1)
    saturated = round(float(row["saturation_rate"]) * steps)
    out["saturation_rate_max"] = _up(count_bound(saturated) / steps)
    out["fallback_steps_max"] = count_bound(int(row["fallback_steps"]))
    return out


def count_bound(n: int) -> int:
    """The most steps a count measured as `n` may reach: n + max(COUNT_SLACK_STEPS,
    (COUNT_FACTOR - 1) x n), rounded up."""
    return n + max(COUNT_SLACK_STEPS, math.ceil((COUNT_FACTOR - 1) * n - 1e-9))


def check_row(row: dict[str, Any], expected: dict[str, Any]) -> list[str]:
    """Differences between a run's row and its baseline (empty when it meets them)."""
    problems = []
    for key, want in expected.items():
        got = row.get(key)
        if key == "status":
            if got != want:
                problems.append(f"status {got!r} != {want!r} ({row.get('message')})")
        elif key == "success":
            if bool(got) != want:
                problems.append(f"success {got} != {want} ({row.get('success_reason')})")
        elif key == "message":
            if want not in str(got):
                problems.append(f"message {got!r} lacks {want!r}")
        elif key == "min_obstacle_distance_m":
            if got is None or not got >= want:
                problems.append(f"{key} {got} < {want}")
        elif key in ERRORS:
            if got is None or not got <= want:  # NaN fails
                problems.append(f"{key} {got} > {want}")
        elif key in ("saturation_rate_max", "fallback_steps_max"):
            col = key.removesuffix("_max")
            # a rate's bound is a count over the steps, rounded: within a last bit is met
            if not meets(float(row.get(col, math.nan)), want, at_least=False):
                problems.append(f"{col} {row.get(col)} > {want}")
        elif key in ("steps_min", "steps_max"):
            steps = row.get("steps")
            if steps is None or (steps < want if key == "steps_min" else steps > want):
                problems.append(
                    f"steps {steps} outside [{expected.get('steps_min')}, "
                    f"{expected.get('steps_max')}]"
                )
        else:
            problems.append(f"unknown baseline key {key!r}")
    return problems


def _rows(source: Path | None, methods: str, scenarios: str) -> list[dict[str, Any]]:
    if source is not None:
        from mmbench.bench.store import load_runs

        df = load_runs(source)
        return df.to_dict("records")
    import tempfile

    from mmbench.bench.run.suite import run_suite

    with tempfile.TemporaryDirectory() as tmp:
        return run_suite(methods, scenarios, out_dir=Path(tmp), quiet=True).to_dict("records")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _has_obstacles(name: str) -> bool:
    from mmbench.bench.scenario.model import load_scenario

    return bool(load_scenario(name).obstacles)


def propose(rows: list[dict[str, Any]]) -> str:
    """The side-by-side table and the proposed TOML for `rows`."""
    lines, toml = [], []
    base = committed()
    for r in sorted(rows, key=lambda r: (r["method"], r["scenario"])):
        m, s = r["method"], r["scenario"]
        new = proposed(r, _has_obstacles(s))
        old = base.get(m, {}).get(s, {})
        toml.append(f"[{m}.{s}]")
        for key in BOUND_KEYS:
            if key in new or key in old:
                measured = r.get(key.removesuffix("_max").removesuffix("_min"))
                lines.append(
                    f"{m:<15} {s:<18} {key:<24} committed {_toml_value(old.get(key, '-')):<12}"
                    f" proposed {_toml_value(new.get(key, '-')):<12} measured {measured}"
                )
            if key in new:
                note = (
                    ""
                    if key in ("status", "success", "message")
                    else f"  # measured {measured:.4g}"
                )
                toml.append(f"{key} = {_toml_value(new[key])}{note}")
        toml.append("")
    return "\n".join(lines) + "\n\n# --- proposed ---\n" + "\n".join(toml)


def ratios(rows: list[dict[str, Any]], base: dict | None = None) -> str:
    """Per metric: the largest committed-bound / measured ratio, and where; bounds at the
    2 um floor are counted apart (their ratio only says the error is tiny)."""
    worst: dict[str, tuple[float, str]] = {}
    at_floor: dict[str, int] = {}
    base = committed() if base is None else base
    for r in rows:
        exp = base.get(r["method"], {}).get(r["scenario"], {})
        where = f"{r['method']}.{r['scenario']}"
        for key in ERRORS:
            if key in exp and r["status"] == "ok" and r[key] > 0:
                if exp[key] <= FLOOR_M * 1.001:
                    at_floor[key] = at_floor.get(key, 0) + 1
                    continue
                q = exp[key] / r[key]
                if q > worst.get(key, (0.0, ""))[0]:
                    worst[key] = (q, where)
        if "min_obstacle_distance_m" in exp and r["status"] == "ok":
            gap = (r["min_obstacle_distance_m"] - exp["min_obstacle_distance_m"]) * 1e3
            if gap > worst.get("clearance gap [mm]", (-math.inf, ""))[0]:
                worst["clearance gap [mm]"] = (gap, where)
    return "\n".join(
        f"{k:<22} {v:10.4g}  {where:<34} {at_floor.get(k, 0)} bound(s) at the 2 um floor"
        for k, (v, where) in sorted(worst.items())
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m tests.baselines",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("what", choices=("propose", "ratios", "check"))
    p.add_argument(
        "--from",
        dest="source",
        type=Path,
        default=None,
        help="read the rows of DIR/runs.csv instead of running",
    )
    p.add_argument(
        "--baselines",
        type=Path,
        default=BASELINES_FILE,
        help="the baselines file to compare (default tests/baselines.toml)",
    )
    p.add_argument("--method", default="all")
    p.add_argument("--scenario", default="all")
    args = p.parse_args(argv)
    rows = _rows(args.source, args.method, args.scenario)
    base = tomllib.loads(args.baselines.read_text())
    if args.what == "check":
        return check(rows, base)
    print(propose(rows) if args.what == "propose" else ratios(rows, base))
    return 0


def check(rows: list[dict[str, Any]], base: dict) -> int:
    """Print each row that misses its bounds (or has none); 1 if one does, else 0."""
    missed = 0
    for r in sorted(rows, key=lambda r: (r["method"], r["scenario"])):
        exp = base.get(r["method"], {}).get(r["scenario"])
        problems = ["no baseline"] if exp is None else check_row(r, exp)
        if problems:
            missed += 1
            print(f"{r['method']} on {r['scenario']}: " + "; ".join(problems))
    print(f"{len(rows) - missed} of {len(rows)} rows meet their baselines")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
