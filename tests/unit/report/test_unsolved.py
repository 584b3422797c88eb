"""A family's unsolved seeds: named with every method's reason, and a warning past 5 %."""

from __future__ import annotations

import pandas as pd

from mmbench.bench.report import unsolved


def _rows(unsolved_seeds: set[int], n: int = 20) -> pd.DataFrame:
    rows = []
    for seed in range(n):
        for label in ("a", "b [kp=5]"):
            ok = seed not in unsolved_seeds and (label == "a" or seed % 2 == 0)
            reason = "" if ok else f"tail error {seed + 11} mm > 10 mm"
            rows.append({"seed": seed, "label": label, "success": ok, "success_reason": reason})
    return pd.DataFrame(rows)


def test_a_seed_is_unsolved_only_when_no_method_solved_it():
    rows = _rows({3, 12})
    assert unsolved.unsolved_seeds(rows) == [3, 12]  # odd seeds: b misses, a solves
    table = unsolved.unsolved_table(rows, ["a", "b [kp=5]"])
    assert table.to_dict("list") == {
        "seed": ["3", "12"],
        "a": ["tail error 14 mm > 10 mm", "tail error 23 mm > 10 mm"],
        "b [kp=5]": ["tail error 14 mm > 10 mm", "tail error 23 mm > 10 mm"],
    }


def test_a_label_without_a_run_on_the_seed_is_missing():
    rows = _rows({3})
    rows = rows[~((rows["label"] == "a") & (rows["seed"] == 3))]
    assert unsolved.unsolved_table(rows, ["a", "b [kp=5]"])["a"].tolist() == ["missing"]


def test_the_warning_is_past_five_percent_of_the_seeds():
    assert unsolved.warning("fam", _rows(set())) == ""
    assert unsolved.warning("fam", _rows({3})) == ""  # 1 of 20: 5 %, not past it
    said = unsolved.warning("fam", _rows({3, 12}))
    assert said.startswith("fam: 2 of 20 seeds (10 %) are solved by no method, more than 5 %")
