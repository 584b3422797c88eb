"""The report's settings and provenance tables: each method's settings as `key=value`
items (the full JSON kept for a <details> in HTML) with every robot and scenario it ran
on, and the environments and commits the runs were made in.  Pure functions of
`runs.csv` and `runs.meta.json`, as in `tables`."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pandas as pd

from mmbench.bench.report.tables import NA, one_line
from mmbench.bench.store.meta_file import environments


def key_values(settings: str) -> str:
    """A settings JSON object as `key=value` items, space-separated so that they wrap
    (nested values as compact JSON); the text itself when it is not a JSON object."""
    try:
        doc = json.loads(settings)
    except (TypeError, ValueError):
        return one_line(settings, None)
    if not isinstance(doc, dict):
        return one_line(settings, None)
    if not doc:
        return "(defaults: none)"
    items = []
    for k, v in doc.items():
        shown = v if isinstance(v, str) else json.dumps(v, separators=(",", ":"))
        items.append(f"`{k}={shown}`")
    return " ".join(items).replace("|", "/")


@dataclass(frozen=True)
class SettingsTable:
    """The settings table and, per row, the full JSON (shown under a <details> in HTML)."""

    frame: pd.DataFrame
    json: tuple[str, ...]


def settings_table(runs: pd.DataFrame) -> SettingsTable:
    """The settings of every label (a label's runs share them, see `run_labels`), and
    the robots and scenarios it ran on (every one: no run stands for the others)."""
    first = runs.sort_values("label").drop_duplicates("label")
    robots = runs.groupby("label")["robot"].agg(lambda r: ", ".join(sorted(set(map(str, r)))))
    count = runs.groupby("label")["scenario"].nunique()
    frame = pd.DataFrame(
        {
            "method": first["label"].astype(str).to_numpy(),
            "ran on (robots, scenarios)": [
                f"{robots[lb]}; {count[lb]} scenario(s)" for lb in first["label"]
            ],
            "settings": [key_values(str(s)) for s in first["settings"]],
        }
    )
    return SettingsTable(frame, tuple(str(s) for s in first["settings"]))


def provenance_tables(runs: pd.DataFrame, meta: dict | None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(environments, commits): the software and machine of each environment the runs
    were made in (from `runs.meta.json`), and how many runs each commit produced."""
    envs = environments(meta)
    used = [e for e in sorted(runs["env_id"].astype(str).unique())]
    fields: dict[str, dict[str, str]] = {}
    for env_id in used:
        env = envs.get(env_id)
        col: dict[str, str] = {}
        if env is None:
            col["python"] = "(not in runs.meta.json)"
        else:
            for key in ("python", "platform", "cpu", "cpu_count"):
                col[key] = str(env.get(key, NA))
            for pkg, ver in sorted(env.get("packages", {}).items()):
                col[pkg] = "not installed" if ver is None else str(ver)
        fields[env_id] = col
    keys: list[str] = []
    for col in fields.values():
        keys += [k for k in col if k not in keys]
    env_df = pd.DataFrame({"item": keys, **{e: [fields[e].get(k, NA) for k in keys] for e in used}})
    commits = (
        runs.groupby(["commit", "dirty"], sort=True)
        .agg(runs=("run_id", "size"), first=("created_utc", "min"), last=("created_utc", "max"))
        .reset_index()
        .astype(str)
        .rename(columns={"first": "first run (UTC)", "last": "last run (UTC)"})
    )
    return env_df, commits
