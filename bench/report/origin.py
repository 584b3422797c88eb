"""Where the rows of a report come from: their origins, one per (environment, commit).

Step times measured on two machines, or by two versions of the code, are not comparable.
When `runs.csv` holds rows of more than one origin (its rows' `env_id` and `commit`), the
report says so in its first lines (`Origins.blocks`), and every table and figure of step
times marks each run of an origin but the first (the one with the most rows) with
`[origin N]`, under a note saying what that means (`Origins.tag`, `Origins.note`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import pandas as pd

from mmbench.bench.report.doc import Block, Table, Text

_LISTED = 6  # runs named per origin; the rest are counted


@dataclass(frozen=True)
class Origin:
    """The runs of one (environment, commit), numbered from 1 by how many runs it has."""

    number: int
    env_id: str
    commit: str
    run_ids: tuple[str, ...]
    names: tuple[str, ...]  # "METHOD on SCENARIO" (with the seed, where it varies), sorted


@dataclass(frozen=True)
class Origins:
    """The origins of a report's runs, and which origin each run (by run_id) has."""

    groups: tuple[Origin, ...]
    of_run: dict[str, int]

    @property
    def mixed(self) -> bool:
        return len(self.groups) > 1

    def tag(self, run_ids: Iterable[str]) -> str:
        """ " [origin 2]" (" [origins 1+2]" when pooled) for runs not all of origin 1; ""
        when they are, or when every run has the same origin."""
        numbers = sorted({self.of_run[str(r)] for r in run_ids})
        if not self.mixed or numbers in ([], [1]):
            return ""
        if len(numbers) == 1:
            return f" [origin {numbers[0]}]"
        return f" [origins {'+'.join(str(n) for n in numbers)}]"

    def note(self, pooled: bool = False) -> str:
        """What the tags under a table mean; `pooled`: the table pools a label's runs."""
        first = self.groups[0]
        text = (
            f"[origin N] marks runs made in another environment or at another commit than "
            f"origin 1 (env_id `{first.env_id}`, commit `{first.commit[:12]}`, "
            f"{len(first.run_ids)} run(s)); see the origins at the top. Their step times "
            "are not comparable with the unmarked ones."
        )
        if pooled:
            text += " [origins 1+2] marks a method whose runs have several origins: its mean pools them."
        return text

    def blocks(self) -> list[Block]:
        """The report's first lines when the runs have several origins; none otherwise."""
        if not self.mixed:
            return []
        n_env = len({g.env_id for g in self.groups})
        n_commit = len({g.commit for g in self.groups})
        text = (
            f"Note: these runs come from {n_env} environment(s) and {n_commit} commit(s), "
            f"{len(self.groups)} origins in all (below). Step times are comparable only "
            "within one origin: every table and figure of step times marks the runs of "
            "origins 2 and up with [origin N]."
        )
        rows = []
        for g in self.groups:
            listed = ", ".join(g.names[:_LISTED])
            more = len(g.names) - _LISTED
            rows.append(
                [
                    str(g.number),
                    g.env_id,
                    g.commit[:12],
                    str(len(g.run_ids)),
                    listed + (f" and {more} more" if more > 0 else ""),
                ]
            )
        table = pd.DataFrame(rows, columns=["origin", "env_id", "commit", "runs", "which runs"])
        return [
            Text(text),
            Table("origins of the runs: one per (env_id, commit) in runs.csv", table),
        ]


def origins(runs: pd.DataFrame) -> Origins:
    """The origins of `runs` (runs.csv rows): most runs first, ties by env_id, commit."""
    seeds = runs.groupby("method")["seed"].transform("nunique")
    names = runs["method"].astype(str) + " on " + runs["scenario"].astype(str)
    names = names.where(seeds <= 1, names + " seed " + runs["seed"].astype(str))
    keyed = pd.DataFrame(
        {
            "run_id": runs["run_id"].astype(str),
            "name": names,
            "env_id": runs["env_id"].astype(str),
            "commit": runs["commit"].astype(str),
        }
    )
    sizes = keyed.groupby(["env_id", "commit"]).size().reset_index(name="n")
    sizes = sizes.sort_values(["n", "env_id", "commit"], ascending=[False, True, True])
    groups, of_run = [], {}
    for number, (env_id, commit) in enumerate(
        zip(sizes["env_id"], sizes["commit"], strict=True), 1
    ):
        sub = keyed[(keyed["env_id"] == env_id) & (keyed["commit"] == commit)]
        groups.append(
            Origin(number, env_id, commit, tuple(sub["run_id"]), tuple(sorted(sub["name"])))
        )
        of_run.update(dict.fromkeys(sub["run_id"], number))
    return Origins(tuple(groups), of_run)


def mark(table: pd.DataFrame, label_runs: dict[str, list[str]], o: Origins) -> bool:
    """Tag, in place, each `method` cell of `table` (a label) whose runs (`label_runs`)
    are not all of origin 1; True if any was."""
    tags = [o.tag(label_runs.get(str(label), [])) for label in table["method"]]
    table["method"] = [str(label) + t for label, t in zip(table["method"], tags, strict=True)]
    return any(tags)
