"""`success` means the task was done safely: finished, back on the path, at the target,
and, with obstacles, the safety margin R_E kept (within a small tolerance)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmbench.bench.errors import ScenarioError
from mmbench.bench.run.metrics import success_columns
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import Success, load_scenario, load_scenario_file, parse_scenario

OK = {
    "status": "ok",
    "tail_tracked_max_error_m": 0.002,
    "final_error_m": 0.001,
    "rms_error_m": 0.05,
    "min_obstacle_distance_m": 0.1,
}

# written by hand as a new user would: a sphere beside the paper's line, no [success]
HAND_WRITTEN = """
name = "my_obstacle"
robot = "paper_mm"
duration = 10.0
dt = 0.01

[trajectory]
kind = "line"
start = [1.0, 1.0, 0.2]
end = [5.0, 5.0, 0.5]

[[obstacles]]
center = [3.1, 2.9, 0.35]
radius = 0.15
"""


def _verdict(row: dict, toml_extra: str = "", obstacles: bool = True) -> dict:
    text = HAND_WRITTEN if obstacles else HAND_WRITTEN.split("[[obstacles]]")[0]
    return success_columns(row, parse_scenario(text + toml_extra, "t.toml"))


def test_a_detour_is_not_a_tracking_failure_with_obstacles():
    assert _verdict(OK) == {"success": True, "success_reason": ""}  # RMS 50 mm ignored
    assert _verdict(OK, obstacles=False)["success_reason"] == "RMS error 50 mm > 10 mm"


def test_rms_counts_with_obstacles_where_the_scenario_asks():
    v = _verdict(OK, "[success]\nrms_error_m = 0.03\n")
    assert v == {"success": False, "success_reason": "RMS error 50 mm > 30 mm"}


@pytest.mark.parametrize(
    ("clearance", "success"), [(0.1, True), (0.0995, True), (0.099, True), (0.0989, False)]
)
def test_the_safety_margin_is_kept_within_one_millimetre(clearance, success):
    v = _verdict({**OK, "min_obstacle_distance_m": clearance})
    assert v["success"] is success
    if not success:
        assert v["success_reason"] == "clearance 98.9 mm < 99 mm (R_E - 1 mm)"


@pytest.mark.parametrize(
    ("column", "value", "reason"),
    [
        (
            "tail_tracked_max_error_m",
            0.011,
            "tail error 11 mm > 10 mm (reference ±1 s clear of the spheres)",
        ),
        ("final_error_m", 0.02, "final error 20 mm > 10 mm"),
        ("final_error_m", math.nan, "final error nan mm > 10 mm"),
    ],
)
def test_off_the_path_or_the_target_is_not_a_success(column, value, reason):
    assert _verdict({**OK, column: value}) == {"success": False, "success_reason": reason}


def test_a_tail_with_no_step_to_judge_is_not_judged_and_the_final_error_decides():
    none = {**OK, "tail_tracked_max_error_m": math.nan}
    assert _verdict(none) == {"success": True, "success_reason": ""}
    v = _verdict({**none, "final_error_m": 0.02})
    assert v == {"success": False, "success_reason": "final error 20 mm > 10 mm"}


def test_without_obstacles_the_tail_note_is_not_shown():
    v = _verdict({**OK, "tail_tracked_max_error_m": 0.011, "rms_error_m": 0.001}, obstacles=False)
    assert v["success_reason"] == "tail error 11 mm > 10 mm"


def test_the_settling_time_is_a_success_key_with_its_limits():
    sc = parse_scenario(HAND_WRITTEN + "[success]\nsettle_s = 2.5\n", "t.toml")
    assert sc.success.settle_s == 2.5
    assert "±2.5 s" in sc.success.criteria(True, 0.1)[0].note
    with pytest.raises(ScenarioError, match=r"success\.settle_s.*-1"):
        parse_scenario(HAND_WRITTEN + "[success]\nsettle_s = -1\n", "t.toml")


@pytest.mark.parametrize(
    ("column", "bound", "sign"),
    [
        ("tail_tracked_max_error_m", 0.01, 1),
        ("final_error_m", 0.01, 1),
        ("min_obstacle_distance_m", 0.099, -1),
    ],
)
def test_a_value_a_last_bit_past_its_bound_still_meets_it(column, bound, sign):
    """Another CPU's last bits never flip a criterion (CRITERION_RTOL = 1e-9 of the bound);
    1e-6 of the bound past it always fails."""
    for steps, success in ((0, True), (4, True), (None, False)):
        value = bound
        for _ in range(steps or 0):
            value = np.nextafter(value, sign * np.inf)
        if steps is None:
            value = bound * (1 + sign * 1e-6)
        assert _verdict({**OK, column: value})["success"] is success, (column, value)


def test_a_failed_run_is_never_a_success():
    assert _verdict({**OK, "status": "diverged"}) == {
        "success": False,
        "success_reason": "status diverged",
    }


def test_an_explicit_clearance_bound_replaces_the_margin_rule():
    v = _verdict(
        {**OK, "min_obstacle_distance_m": 0.03}, "[success]\nmin_obstacle_distance_m = 0.02\n"
    )
    assert v["success"] is True
    assert Success().criteria(True, 0.1)[-1].describe() == "clearance >= 99 mm (R_E - 1 mm)"


def test_a_hand_written_obstacle_scenario_separates_safe_and_unsafe_methods(tmp_path):
    """The audit's case: with no [success] table, the methods that keep R_E succeed and
    the one that cuts into it does not, with the reason in its row."""
    path = tmp_path / "my_obstacle.toml"
    path.write_text(HAND_WRITTEN)
    sc = load_scenario_file(path)
    # pinv_nullspace with its damper acting only inside the safety sphere cuts into it
    unsafe = {"influence": "0", "margin": "0"}
    rows = {
        "qp_ik": run("qp_ik", sc).row,
        "pinv_nullspace": run("pinv_nullspace", sc, overrides=unsafe).row,
    }
    assert rows["qp_ik"]["success"], rows["qp_ik"]["success_reason"]
    assert rows["qp_ik"]["min_obstacle_distance_m"] >= sc.ee_radius - 1e-3
    bad = rows["pinv_nullspace"]
    assert bad["status"] == "ok" and bad["min_obstacle_distance_m"] < sc.ee_radius - 1e-3
    assert not bad["success"] and bad["success_reason"].startswith("clearance ")


@pytest.mark.parametrize("name", ["obstacle", "two_obstacles", "obstacle_centered"])
def test_shipped_obstacle_scenarios_use_the_margin_rule(name):
    crit = load_scenario(name).success.criteria(True, 0.1)
    assert [c.column for c in crit] == [
        "tail_tracked_max_error_m",
        "final_error_m",
        "min_obstacle_distance_m",
    ]
    assert crit[-1].bound == pytest.approx(0.099)
