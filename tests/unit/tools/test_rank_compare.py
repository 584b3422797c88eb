"""`python -m mmbench.bench.tools.rank_compare`: Kendall's tau between a family's ranking and
the single-scenario ranking of the same methods on the same robot."""

from __future__ import annotations

import pandas as pd

from mmbench.bench.tools.rank_compare import compare


def _rows(scenario: str, seeds: int, rms: dict[str, float], robot: str = "paper_mm") -> list[dict]:
    return [
        {
            "scenario": scenario,
            "seed": s,
            "robot": robot,
            "method": m,
            "status": "ok",
            "success": True,
            "rms_error_m": v * (1 + 0.01 * s),
        }
        for m, v in rms.items()
        for s in range(seeds)
    ]


def test_same_order_is_tau_1_and_reversed_is_minus_1():
    order = {"a": 1.0, "b": 2.0, "c": 3.0}
    single = pd.DataFrame(_rows("line", 1, order) + _rows("circle", 1, order))
    same = pd.DataFrame(_rows("fam_same", 5, order))
    rev = pd.DataFrame(_rows("fam_rev", 5, {"a": 3.0, "b": 2.0, "c": 1.0}))
    table = compare(single, pd.concat([same, rev])).set_index("family")
    assert table.loc["fam_same", "kendall_tau"] == 1.0
    assert table.loc["fam_rev", "kendall_tau"] == -1.0
    assert list(table.index) == ["fam_rev", "fam_same"]  # least agreement first
    assert table.loc["fam_rev", "moved most"] == "c (3 -> 1)"


def test_a_family_is_compared_with_its_own_robot_only():
    single = pd.DataFrame(
        _rows("line", 1, {"a": 1.0, "b": 2.0})
        + _rows("tiago_line", 1, {"a": 2.0, "b": 1.0}, robot="tiago")
    )
    fam = pd.DataFrame(_rows("tiago_fam", 4, {"a": 2.0, "b": 1.0}, robot="tiago"))
    row = compare(single, fam).iloc[0]
    assert row["kendall_tau"] == 1.0 and row["scenarios"] == 1
