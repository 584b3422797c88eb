"""`bench perf` writes one row per method plus the floor; it is not a timing assertion."""

import pandas as pd

from mmbench.bench.cli.main import main


def test_perf_writes_floor_and_methods(tmp_path, capsys):
    args = ["perf", "--methods", "pinv_nullspace,qp_ik", "--scenario", "line", "--repeats", "1"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    df = pd.read_csv(tmp_path / "perf.csv")
    assert df["method"].tolist() == ["floor", "pinv_nullspace", "qp_ik"]
    assert (df["status"] == "ok").all()
    assert (df["samples"] == 1000 - 5).all()  # one sample per recorded state, warm-up dropped
    for col in ("step_time_median_us", "step_time_p95_us", "ratio_to_floor", "ratio_to_pink_ik"):
        assert col in df.columns
    assert df.loc[0, "ratio_to_floor"] == 1.0
    assert (df["step_time_p95_us"] >= df["step_time_median_us"]).all()
    out = capsys.readouterr().out
    # the table as the report shows it: the schema's headers, the report's units, no 1e+03
    assert "floor" in out and "step time median [µs]" in out and "median / floor" in out
    assert "e+0" not in out
    import json

    meta = json.loads((tmp_path / "runs.meta.json").read_text())
    assert (
        "latest_perf" in meta and "latest" not in meta
    )  # perf does not claim to have written runs.csv
