"""How a campaign's rankings differ from the single-scenario ranking.

    python -m mmbench.bench.tools.rank_compare [--single results/published] [--campaign results/campaign]

For each family in the campaign folder, the methods are ranked as the report ranks them
(`campaign.ranking`: success rate, then the median RMS error with a run that is
not a success counted +inf), and so are the same methods over the single scenarios (one
seed each) of the single folder on the family's robot.  The two orders are compared by
Kendall's tau (scipy.stats.kendalltau: 1 the same order, -1 reversed), and the method
that moved most is named.  Prints a Markdown table, least agreement first.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
from scipy import stats as sps

from mmbench.bench.report.campaign import ranking, split_campaign
from mmbench.bench.store import load_runs


def _ranked(rows: pd.DataFrame) -> list[str]:
    return ranking(rows.assign(label=rows["method"].astype(str)))


def compare(single: pd.DataFrame, campaign: pd.DataFrame) -> pd.DataFrame:
    """One row per family: tau, the two orders and the method that moved most."""
    out = []
    for family, fam in campaign.groupby("scenario"):
        robot = str(fam["robot"].iloc[0])
        methods = set(fam["method"].astype(str))
        ref = single[(single["robot"] == robot) & single["method"].isin(methods)]
        common = sorted(methods & set(ref["method"].astype(str)))
        if len(common) < 2:
            continue
        a = _ranked(ref[ref["method"].isin(common)])
        b = _ranked(fam[fam["method"].isin(common)])
        tau = sps.kendalltau([a.index(m) for m in common], [b.index(m) for m in common]).statistic
        moves = {m: b.index(m) - a.index(m) for m in common}
        mover = max(common, key=lambda m: (abs(moves[m]), m))
        out.append(
            {
                "family": family,
                "robot": robot,
                "methods": len(common),
                "scenarios": ref["scenario"].nunique(),
                "kendall_tau": round(float(tau), 3),
                "single-scenario order": " > ".join(a),
                "family order": " > ".join(b),
                "moved most": f"{mover} ({a.index(mover) + 1} -> {b.index(mover) + 1})",
            }
        )
    return pd.DataFrame(out).sort_values("kendall_tau", kind="stable").reset_index(drop=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m mmbench.bench.tools.rank_compare", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--single", type=Path, default=Path("results/published"))
    ap.add_argument("--campaign", type=Path, default=Path("results/campaign"))
    args = ap.parse_args(argv)
    single, _ = split_campaign(load_runs(args.single))
    _, campaign = split_campaign(load_runs(args.campaign))
    print(compare(single, campaign).to_markdown(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
