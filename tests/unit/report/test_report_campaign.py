"""The report's Campaigns section on a small real campaign (three methods x a short noisy
line x 8 seeds, plus a kp grid), and its pieces on hand-made rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.cli.main import main as cli_main
from mmbench.bench.report import build as report
from mmbench.bench.report import campaign as report_campaign
from mmbench.bench.store import RUNS_FILE, load_runs, save_runs

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
METHODS = ("pinv_nullspace", "qp_ik", "lm_net")
SEEDS = 8

NOISE = """[noise]
base_xy_m = 0.002
heading_rad = 0.002
joints = 0.002
"""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory, short_scenario) -> Path:
    """A results folder: 3 methods x 8 seeds of a noisy line, one of them failed by
    hand, and qp_ik's kp swept over 3 values on 2 seeds."""
    root = tmp_path_factory.mktemp("campaign")
    description = "a short line with measurement noise; the seed draws it"
    sc = short_scenario.write(root, "tiny_noisy", 0.6, description=description, extra=NOISE)
    out = root / "results"
    args = ["run", "--method", ",".join(METHODS), "--scenario", str(sc), "--seed", f"0-{SEEDS - 1}"]
    assert cli_main([*args, "--out", str(out)]) == 0
    grid = root / "grid"
    for kp in ("5", "10", "20"):
        run = ["run", "--method", "qp_ik", "--scenario", str(sc), "--seed", "0-1"]
        assert cli_main([*run, "--set", f"kp={kp}", "--out", str(grid)]) == 0
    runs = load_runs(out)
    bad = (runs["method"] == "lm_net") & (runs["seed"] == 3)
    runs.loc[bad, ["status", "success", "message"]] = ["diverged", False, "made up"]
    save_runs(out, runs)
    return root


def test_report_has_the_campaign_section(campaign: Path, tmp_path: Path) -> None:
    files = report.build_report(campaign / "results", tmp_path)
    md = files.markdown.read_text()
    assert "## Campaigns" in md and "### tiny_noisy" in md
    # the answer first: the per-family table comes before the profiles and the paired tests
    table = md.index("Table: tiny_noisy: per method over 8 seeds")
    assert table < md.index("profile_tiny_noisy.png") < md.index("paired comparison")
    # single-run sections are not drawn for the family's 24 rows
    assert "## Scenarios" not in md and "[seed 3]" not in md
    assert "24 run(s) of 1 scenario(s) over several seeds" in md
    profile = tmp_path / "figures" / "profile_tiny_noisy.png"
    assert profile in files.figures and profile.read_bytes()[:8] == PNG_MAGIC
    dist = tmp_path / "figures" / "distribution_tiny_noisy.png"
    assert dist in files.figures and dist.read_bytes()[:8] == PNG_MAGIC
    assert "campaign overview: success rate per method and family" in md
    assert "Wilson" in md and "CVaR 90 %" in md and "Wilcoxon p" in md
    # lm_net failed once: 7/8 successes, Wilson [0.5291, 0.9776], ranked after the others
    family = md.split("Table: tiny_noisy: per method over 8 seeds", 1)[1].split("\n\n")[1]
    lines = family.splitlines()
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    row = [c.strip() for c in next(ln for ln in lines if "lm_net" in ln).strip("|").split("|")]
    assert row[0] == "3" and row[2] == "8" and row[3] == "87.5 [52.9, 97.8]" and row[4] == "7"
    cvar = next(i for i, h in enumerate(head) if h.startswith("CVaR"))
    assert row[cvar] == "inf"  # CVaR: its failure is the worst 10 % (1 of 8)
    assert not any(h.startswith("clearance") for h in head)  # no obstacles: never applies
    assert files.aggregate["method"].tolist()[-1] == "lm_net"
    html = files.html.read_text()
    assert "profile_tiny_noisy.png" in html


def test_paired_table_counts_the_seeds(campaign: Path) -> None:
    runs = load_runs(campaign / "results")
    rows = runs.assign(label=runs["method"])
    times = {str(r): None for r in rows["run_id"]}
    f = report_campaign.family_stats("tiny_noisy", rows, times)
    assert f.order[-1] == "lm_net"
    assert set(f.table["runs timed"]) == {"0 (8 without trace)"}
    pairs = report_campaign.paired_blocks(f)[0].frame
    last = pairs.iloc[-1]
    assert last["A vs B (next in rank)"].endswith("vs lm_net")
    assert int(last["seeds"]) == SEEDS
    assert int(last["A better"]) + int(last["B better"]) + int(last["ties"]) == SEEDS
    assert int(last["A better"]) >= 1  # seed 3: lm_net failed


def test_pooled_step_times_come_from_the_traces(campaign: Path) -> None:
    folder = campaign / "results"
    runs = load_runs(folder)
    row = runs.iloc[0]
    t = report_campaign.step_times(folder, row)
    assert t is not None and t.size == int(row["steps"]) - 5  # warm-up left out
    assert np.median(t) == pytest.approx(float(row["step_time_median_us"]))


def test_one_seed_per_scenario_is_not_a_campaign(campaign: Path) -> None:
    runs = load_runs(campaign / "results")
    single, many = report_campaign.split_campaign(runs[runs["seed"] == 0])
    assert many.empty and len(single) == len(METHODS)


def test_grid_figure(campaign: Path, tmp_path: Path) -> None:
    files = report.build_report(campaign / "grid", tmp_path)
    md = files.markdown.read_text()
    assert "## Settings grids" in md
    fig = tmp_path / "figures" / "grid_tiny_noisy_qp_ik_kp.png"
    assert fig in files.figures and fig.read_bytes()[:8] == PNG_MAGIC
    # the three kp variants are three labelled rows of the family table
    assert all(f"| qp_ik [kp={kp}]" in md for kp in (5, 10, 20)), md
    assert "settings of the method variants in the families" in md


@pytest.mark.slow
def test_origins_are_marked_in_the_family_table(campaign: Path, tmp_path: Path) -> None:
    folder = tmp_path / "in"
    folder.mkdir()
    runs = load_runs(campaign / "results")
    other = runs["method"] == "qp_ik"
    runs.loc[other & (runs["seed"] < 4), "commit"] = "f" * 40  # half of qp_ik elsewhere
    for name in (RUNS_FILE, "runs.meta.json"):
        (folder / name).write_bytes((campaign / "results" / name).read_bytes())
    save_runs(folder, runs)
    md = report.build_report(folder, tmp_path / "out").markdown.read_text()
    assert "| qp_ik [origins 1+2]" in md
    assert "Their step times are not comparable" in md
    # the header says it first, in bold, before the contents
    warning = "**Warning: the rows come from 1 environment(s) and 2 commit(s).**"
    assert md.index(warning) < md.index("**Contents**")
    plain = report.build_report(campaign / "results", tmp_path / "plain").markdown.read_text()
    assert "Warning: the rows come from" not in plain
    assert "Report made " in plain and " in 1 environment(s): " in plain


def test_campaign_labels_tell_settings_apart() -> None:
    rows = pd.DataFrame(
        {
            "method": ["a", "a", "b"],
            "settings": ['{"k":1}', '{"k":2}', "{}"],
            "robot": ["r", "r", "r"],
        }
    )
    labels = report_campaign.campaign_labels(rows).tolist()
    assert labels == ["a [k=1]", "a [k=2]", "b"]


def test_p_values_are_printed_for_people() -> None:
    from mmbench.bench.report.campaign import _p

    assert _p(2.4e-05) == "< 0.001" and _p(0.0183) == "0.018" and _p(float("nan")) == "n/a"
