"""The name a run goes by in the report's tables and legends: its method, plus what
tells it apart from the other runs of that method (its robot, seed, or the values of
the settings that differ: `qp_ik [kp=5]`)."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pandas as pd

from mmbench.bench.report import stats
from mmbench.bench.store.scenario_doc import doc_robot


def settings_tag(settings: str) -> str:
    """A short stable tag of a settings JSON string (6 hex digits)."""
    return hashlib.sha1(settings.encode()).hexdigest()[:6]


def _value(v: object) -> str:
    """A setting's value as a person reads it: `5` for 5.0, `0.05`, `true`, `daqp`."""
    if isinstance(v, np.generic):  # a column of parsed settings holds numpy scalars
        v = v.item()
    if isinstance(v, str):
        return v
    if isinstance(v, float) and math.isfinite(v):
        short = f"{v:g}"
        return short if float(short) == v else repr(v)
    return json.dumps(v, separators=(",", ":"))


def swept_labels(settings: pd.Series) -> pd.Series:
    """Each of one method's settings JSON strings named by what tells it apart from the
    others: the keys whose values differ among them (`stats.swept_keys`), `kp=5` or
    `kp=5, w_v=0.1` (a key one of them lacks shows `-`).  A string that is not a JSON
    object falls back to `settings <tag>` (`settings_tag`)."""
    text = settings.astype(str)
    unique = pd.Series(text.unique())
    try:
        values = stats.settings_values(unique)
    except (ValueError, TypeError):
        return "settings " + text.map(settings_tag)
    keys = stats.swept_keys(unique)
    if not keys:
        return "settings " + text.map(settings_tag)
    named = {
        s: ", ".join(f"{k}={_value(v[k]) if k in v and not _absent(v[k]) else '-'}" for k in keys)
        for s, (_, v) in zip(unique, values.iterrows(), strict=True)
    }
    return text.map(named)


def _absent(v: object) -> bool:
    """A key a settings object lacks (pandas fills it with NaN)."""
    return isinstance(v, float) and math.isnan(v)


def run_labels(runs: pd.DataFrame) -> pd.Series:
    """The name a run goes by in tables and legends: its method, plus what tells it
    apart from other runs of the same method (robot, seed, settings tag) when needed."""
    labels = pd.Series(runs["method"].astype(str).to_numpy(), index=runs.index, dtype=object)
    # a run on its scenario's own robot is the method itself; only a `--robot` override is
    # a variant (tiago_line on tiago and line on paper_mm are both plain `qp_ik`)
    if "scenario" in runs:
        docs = runs["scenario_doc"] if "scenario_doc" in runs else pd.Series("", index=runs.index)
        native = docs.fillna("").astype(str).map(doc_robot)
        # a run without a recorded scenario: its scenario's most common robot stands for its own
        common = runs.groupby("scenario")["robot"].transform(lambda r: r.astype(str).mode().iloc[0])
        native = native.fillna(common.astype(str))
    else:
        native = pd.Series(runs["robot"].astype(str).mode().iloc[0], index=runs.index)
    robot_tag = np.where(
        native.isna() | (native == runs["robot"].astype(str)),
        "",
        "robot " + runs["robot"].astype(str),
    )
    robot_tag = pd.Series(robot_tag, index=runs.index)
    for _, g in runs.groupby("method", sort=False):
        parts: list[pd.Series] = []
        if (robot_tag[g.index] != "").any():
            parts.append(robot_tag[g.index].replace("", "own robot"))
        if g["seed"].nunique() > 1:
            parts.append("seed " + g["seed"].astype(str))
        if g["settings"].nunique() > 1:
            parts.append(swept_labels(g["settings"]))
        if parts:
            suffix = parts[0]
            for p in parts[1:]:
                suffix = suffix + ", " + p
            labels.loc[g.index] = g["method"].astype(str) + " [" + suffix + "]"
    return labels


def with_labels(runs: pd.DataFrame) -> pd.DataFrame:
    out = runs.copy()
    out["label"] = run_labels(runs)
    return out
