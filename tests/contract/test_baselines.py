"""The user's baseline-accuracy test: every registered method x every shipped scenario,
checked against the bounds committed in tests/baselines.toml (the rule that sets them is
at the top of that file and in tests/baselines.py)."""

import math

import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario, scenario_names
from mmbench.methods.registry import METHODS, availability
from tests.baselines import ERRORS, check_row, committed, count_bound, proposed
from tests.helpers import scenario_slice


def test_baselines_file_covers_only_known_names():
    scenarios = set(scenario_names())
    for method, rows in committed().items():
        assert method in METHODS, f"baselines.toml: unknown method {method!r}"
        for sc in rows:
            assert sc in scenarios, f"baselines.toml: unknown scenario {method}.{sc}"


@pytest.mark.parametrize("scenario", scenario_names())
@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_row_bounds_what_the_rule_says(method, scenario):
    """A finished run bounds every error, the saturation and fallbacks (and clearance
    with obstacles); a failure pins its steps and message."""
    exp = committed().get(method, {}).get(scenario)
    assert exp is not None, f"no baseline: add [{method}.{scenario}] to tests/baselines.toml"
    if exp["status"] == "ok":
        need = {*ERRORS, "success", "saturation_rate_max", "fallback_steps_max"}
        if load_scenario(scenario).obstacles:
            need.add("min_obstacle_distance_m")
    else:
        need = {"steps_min", "steps_max", "message"}
    assert need <= set(exp), f"[{method}.{scenario}] lacks {sorted(need - set(exp))}"


OK_ROW = {
    "status": "ok",
    "success": True,
    "rms_error_m": 0.2,
    "max_error_m": 0.3,
    "final_error_m": 1e-5,
    "tail_max_error_m": 0.01,
    "min_obstacle_distance_m": 0.1,
    "saturation_rate": 0.0,
    "fallback_steps": 0,
    "steps": 1000,
    "message": "",
}


def test_a_row_meets_the_bounds_the_rule_gives_it_and_fails_just_past_them():
    bounds = proposed(OK_ROW, has_obstacles=True)
    assert check_row(OK_ROW, bounds) == []
    assert bounds["rms_error_m"] == pytest.approx(0.25)  # 1.25 x
    assert bounds["final_error_m"] == pytest.approx(3e-5)  # 3 x: solver-noise-sized
    assert 0.1 - 1e-3 <= bounds["min_obstacle_distance_m"] < 0.1
    for key, worse in [
        ("rms_error_m", 0.26),
        ("final_error_m", 4e-5),
        ("max_error_m", math.nan),
        ("min_obstacle_distance_m", 0.0989),
        ("saturation_rate", 0.01),
        ("fallback_steps", 4),
        ("success", False),
    ]:
        assert len(check_row({**OK_ROW, key: worse}, bounds)) == 1, key


@pytest.mark.parametrize(
    ("count", "bound"),
    [(0, 3), (1, 4), (8, 11), (12, 15), (13, 17), (16, 20), (100, 125), (101, 127)],
)
def test_a_count_may_grow_by_three_steps_or_a_quarter_whichever_is_more(count, bound):
    assert count_bound(count) == bound
    steps = 1000
    bounds = proposed(
        {**OK_ROW, "saturation_rate": count / steps, "fallback_steps": count, "steps": steps},
        has_obstacles=False,
    )
    at = {**OK_ROW, "saturation_rate": bound / steps, "fallback_steps": bound, "steps": steps}
    assert check_row(at, bounds) == []  # another machine's few steps more pass
    past = {**at, "saturation_rate": (bound + 1) / steps, "fallback_steps": bound + 1}
    assert len(check_row(past, bounds)) == 2  # one step past each bound fails


def test_a_failure_is_pinned_by_its_step_and_message():
    row = {
        **OK_ROW,
        "status": "error",
        "steps": 1101,
        "message": "step 1101: out of domain: the reference state's theta = 3.2 rad",
    }
    bounds = proposed(row, has_obstacles=False)
    assert bounds == {
        "status": "error",
        "steps_min": 1098,
        "steps_max": 1104,
        "message": "out of domain: the reference",
    }
    assert check_row(row, bounds) == []
    assert check_row({**row, "steps": 0}, bounds)  # failing at step 0 is a regression
    assert check_row({**row, "message": "step 1101: RuntimeError: boom"}, bounds)
    assert check_row({**row, "status": "diverged"}, bounds)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_runs_the_first_second_of_the_line_as_its_baseline_says(method):
    """The quick tier's look at every registered method: the paper's line cut to 1 s (100
    steps) ends as the whole line's baseline does; a finished run stays within the whole
    run's committed maximum error (its first second is the whole run's first second)."""
    why = availability()[method]
    if why is not None:
        pytest.skip(why)
    expected = committed()[method]["line"]
    row = run(method, scenario_slice("line", 1.0)).row
    if expected["status"] != "ok":
        problems = check_row(row, expected)  # the same status, step and message
        assert not problems, f"{method} on the line's first second: " + "; ".join(problems)
        return
    assert row["status"] == "ok", row["message"]
    assert row["steps"] == row["steps_planned"] == 100
    assert row["max_error_m"] <= expected["max_error_m"], row["max_error_m"]
    assert row["rms_error_m"] <= row["max_error_m"]


@pytest.mark.slow
@pytest.mark.parametrize("scenario", scenario_names())
@pytest.mark.parametrize("method", sorted(METHODS))
def test_method_meets_its_baseline(method, scenario, baseline_rows):
    why = availability()[method]
    if why is not None:
        pytest.skip(why)
    expected = committed().get(method, {}).get(scenario)
    assert expected is not None, f"no baseline: add [{method}.{scenario}] to tests/baselines.toml"
    row = run(method, load_scenario(scenario)).row
    baseline_rows.append(row)
    problems = check_row(row, expected)
    assert not problems, f"{method} on {scenario}: " + "; ".join(problems)
