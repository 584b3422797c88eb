"""The report's numbers: one unit and one number of decimals per column, chosen for
the column's range, never in scientific notation (bench/report/formatting.py)."""

from __future__ import annotations

import math

import pytest

from mmbench.bench.report import formatting as rf


def test_errors_below_a_millimetre_are_in_micrometres() -> None:
    f = rf.column([2.488e-7, 6.603e-11, 4.1e-6], rf.LENGTH)
    assert f.unit.name == "µm"
    assert f.cells == ["0.249", "0.000", "4.100"]
    g = rf.column([0.04359, 0.2033, 4.782e-5], rf.LENGTH)
    assert g.unit.name == "mm" and g.cells == ["43.6", "203.3", "0.0"]


def test_one_number_of_decimals_per_column_and_no_exponent() -> None:
    f = rf.column([41.7, 3552.0, 181581.0, 848.1], rf.TIME_US)
    assert f.unit.name == "µs"
    assert {len(c.split(".")[1]) if "." in c else 0 for c in f.cells} == {f.decimals}
    assert not any("e" in c for c in f.cells)
    assert rf.column([1e-12, 3.0], rf.RATIO).cells[0] == "0.00"  # never "1e-12"


def test_rates_are_percent_and_clearance_millimetres() -> None:
    assert rf.column([0.001005, 0.5, 1.0], rf.RATE).cells == ["0.1", "50.0", "100.0"]
    f = rf.column([0.09999, 0.1044], rf.CLEARANCE)
    assert f.unit.name == "mm" and f.cells == ["100.0", "104.4"]


@pytest.mark.parametrize("missing", [None, math.nan, math.inf, "n/a", "oops"])
def test_no_value_is_never_blank(missing: object) -> None:
    assert rf.column([missing, 0.001], rf.LENGTH).cells[0] == "n/a"
    assert rf.column(["missing", 0.001], rf.LENGTH).cells[0] == "missing"


def test_negative_zero_has_no_sign() -> None:
    assert rf.number(-0.00001, 2) == "0.00" and rf.number(-0.5, 1) == "-0.5"


def test_best_marks_every_tie_and_skips_words() -> None:
    assert rf.best(["3.0", "1.0", "n/a", "1.0"]) == ["3.0", "**1.0**", "n/a", "**1.0**"]
    assert rf.best(["3.0", "1.0"], lower_is_better=False) == ["**3.0**", "1.0"]
    assert rf.best(["n/a", "missing"]) == ["n/a", "missing"]
    assert rf.plain("**1.0**") == "1.0" and rf.plain("1.0") == "1.0"


def test_value_in_a_sentence_carries_its_unit() -> None:
    assert rf.value(0.1, rf.CLEARANCE) == "100.0 mm"
    assert rf.value(181581.0, rf.TIME_US) == "181581 µs"


def test_unknown_kind_names_the_allowed_ones() -> None:
    with pytest.raises(ValueError, match="length"):
        rf.unit_for("furlongs", [1.0])


def test_compare_shows_each_metric_in_its_kind_s_unit_under_its_schema_label() -> None:
    """`bench report --compare` takes label and unit from the column's descriptor: a
    clearance in mm, a rate in %, a step time in µs (the stored values m, 0-1, µs)."""
    import pandas as pd

    from mmbench.bench.report.tables import compare_runs

    key = dict(method="m", scenario="s", robot="r", seed=0, settings="{}", status="ok")
    base = dict(key, success=True, rms_error_m=0.001, max_error_m=0.002, final_error_m=0.001)
    base.update(min_obstacle_distance_m=0.1, saturation_rate=0.0, deadline_miss_rate=0.0)
    base.update(step_time_median_us=10.0, step_time_p95_us=20.0)
    changed = dict(base, min_obstacle_distance_m=0.09, saturation_rate=0.25)
    changed.update(step_time_median_us=20.0)
    cmp = compare_runs(pd.DataFrame([base]), pd.DataFrame([changed]))
    got = {r["metric"]: (r["A"], r["B"]) for _, r in cmp.changes.iterrows()}
    assert got == {
        "clearance [mm]": ("100", "90"),
        "saturated steps [%]": ("0", "25"),
        "step time median [µs]": ("10", "20"),
    }
