"""The user's baseline-accuracy test: every registered method x every shipped scenario,
compared with the thresholds committed in tests/baselines.toml."""

import math
import tomllib
from functools import cache
from pathlib import Path

import pytest

from mmbench.bench.runner import run
from mmbench.bench.scenario import load_scenario, scenario_names
from mmbench.methods.registry import METHODS, availability

BASELINES_FILE = Path(__file__).with_name("baselines.toml")


@cache
def baselines() -> dict:
    return tomllib.loads(BASELINES_FILE.read_text())


def check_row(row: dict, expected: dict) -> list[str]:
    """Differences between a run's row and its baseline (empty when it meets them)."""
    problems = []
    for key, want in expected.items():
        got = row.get(key)
        if key == "status":
            if got != want:
                problems.append(f"status {got!r} != {want!r} ({row.get('message')})")
        elif key == "success":
            if bool(got) != want:
                problems.append(f"success {got} != {want}")
        elif key == "min_obstacle_distance_m":
            if not (got is not None and got >= want):
                problems.append(f"{key} {got} < {want}")
        elif key.endswith("_error_m"):
            if got is None or math.isnan(got) or got > want:
                problems.append(f"{key} {got} > {want}")
        elif key == "diverged_step_max":
            step = row.get("diverged_step")
            if step is None or math.isnan(step) or step > want:
                problems.append(f"diverged_step {step} > {want}")
        else:
            problems.append(f"unknown baseline key {key!r}")
    return problems


def test_baselines_file_covers_only_known_names():
    scenarios = set(scenario_names())
    for method, rows in baselines().items():
        assert method in METHODS, f"baselines.toml: unknown method {method!r}"
        for sc in rows:
            assert sc in scenarios, f"baselines.toml: unknown scenario {method}.{sc}"


def test_check_row_can_fail():
    row = {"status": "ok", "rms_error_m": 0.2, "min_obstacle_distance_m": 0.01, "message": ""}
    assert check_row(row, {"status": "ok", "rms_error_m": 0.3}) == []
    assert (
        len(
            check_row(
                row, {"status": "diverged", "rms_error_m": 0.1, "min_obstacle_distance_m": 0.05}
            )
        )
        == 3
    )


@pytest.mark.parametrize("scenario", scenario_names())
@pytest.mark.parametrize("method", sorted(METHODS))
def test_method_meets_its_baseline(method, scenario):
    why = availability()[method]
    if why is not None:
        pytest.skip(why)
    expected = baselines().get(method, {}).get(scenario)
    assert expected is not None, f"no baseline: add [{method}.{scenario}] to tests/baselines.toml"
    row = run(method, load_scenario(scenario)).row
    problems = check_row(row, expected)
    assert not problems, f"{method} on {scenario}: " + "; ".join(problems)
