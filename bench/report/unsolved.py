"""A family's unsolved instances: the seeds on which no method succeeded, each with every
method's reason (its `success_reason`), and the warning `bench report` gives when more
than `WARN_FRACTION` of a family's seeds are unsolved: such seeds say more about the
family or the rule than about the methods (a target out of reach, a sphere on it)."""

from __future__ import annotations

import pandas as pd

from mmbench.bench.report.tables import MESSAGE_CHARS, one_line

WARN_FRACTION = 0.05  # unsolved seeds of a family above this share: a warning


def unsolved_seeds(rows: pd.DataFrame) -> list[int]:
    """The seeds of one family's rows that no row (no method, no settings) succeeded on."""
    solved = rows.groupby("seed")["success"].agg(lambda s: bool(s.astype(bool).any()))
    return sorted(int(s) for s, ok in solved.items() if not ok)


def unsolved_table(rows: pd.DataFrame, labels: list[str]) -> pd.DataFrame:
    """One row per unsolved seed: the seed, then each label's reason (`missing` where
    it has no run on that seed)."""
    seeds = unsolved_seeds(rows)
    out = {"seed": [str(s) for s in seeds]}
    for lb in labels:
        by_seed = rows[rows["label"] == lb].set_index("seed")["success_reason"]
        out[lb] = [
            one_line(str(by_seed.loc[s]), MESSAGE_CHARS) if s in by_seed.index else "missing"
            for s in seeds
        ]
    return pd.DataFrame(out)


def warning(name: str, rows: pd.DataFrame) -> str:
    """The warning for family `name`, or "" when at most `WARN_FRACTION` of its seeds are
    unsolved."""
    n, k = rows["seed"].nunique(), len(unsolved_seeds(rows))
    if not n or k / n <= WARN_FRACTION:
        return ""
    return (
        f"{name}: {k} of {n} seeds ({100 * k / n:.0f} %) are solved by no method, more than "
        f"{100 * WARN_FRACTION:g} %: see the family's unsolved seeds and each method's reason"
    )
