"""What the report says and draws about a scenario, from the copy its runs recorded
(`scenario_doc`), never from a scenario file: that may have changed or gone since."""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from mmbench.bench.errors import ResultsError
from mmbench.bench.scenario.model import Scenario
from mmbench.bench.store.scenario_doc import from_doc


@dataclass(frozen=True)
class Geometry:
    """A scenario as the figures draw it; `scenario` None when the runs carry no copy."""

    scenario: Scenario | None
    note: str


def _text(value: object) -> str:
    return "" if value is None or pd.isna(value) else str(value)


def scenario_geometry(rows: pd.DataFrame) -> Geometry:
    """The scenario of these runs (one scenario name) from the first run that recorded
    it; None, with a note saying so, when none did or the copy is unreadable."""
    name = str(rows.iloc[0]["scenario"])
    docs = [d for d in rows["scenario_doc"].map(_text) if d]
    if not docs:
        return Geometry(
            None,
            f"The runs of `{name}` carry no copy of their scenario (a "
            "runs.csv from before the scenario_doc column, whose scenario "
            "file with the recorded sha256 is gone): figures are drawn "
            "without obstacles.",
        )
    first = rows[rows["scenario_doc"].map(_text) != ""].iloc[0]
    try:
        sc = from_doc(docs[0], _text(first["scenario_source"]), _text(first["scenario_sha256"]))
    except ResultsError as exc:
        return Geometry(
            None,
            f"The recorded scenario of `{name}` is unreadable ({exc}): "
            "figures are drawn without obstacles.",
        )
    shas = {_text(s) for s in rows["scenario_sha256"]} - {""}
    note = ""
    if len(shas) > 1:
        note = (
            f"The runs of `{name}` used {len(shas)} different scenario files (sha256); "
            f"obstacles are drawn from the one of {first['method']}'s run."
        )
    return Geometry(sc, note)


def scenario_text(name: str, g: Geometry, rows: pd.DataFrame) -> str:
    """One paragraph: description, robot, duration, dt, obstacles and success criteria."""
    sc = g.scenario
    if sc is None:
        dt = ", ".join(sorted({f"{d:g}" for d in rows["dt_s"]}))
        return f"dt = {dt} s. {g.note}"
    crit = ", ".join(c.describe() for c in sc.success.criteria(bool(sc.obstacles), sc.ee_radius))
    obst = (
        f"{len(sc.obstacles)} obstacle(s), R_E = {sc.ee_radius:g} m"
        if sc.obstacles
        else "no obstacles"
    )
    desc = sc.description.rstrip(".")
    desc = desc[:1].upper() + desc[1:] + ". " if desc else ""
    text = (
        f"{desc}Robot `{sc.robot}`, {sc.duration:g} s at dt = {sc.dt:g} s, {obst}. "
        f"Success: status ok and {crit}."
    )
    return f"{text} {g.note}".strip()
