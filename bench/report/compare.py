"""`bench report --compare DIR_A DIR_B`: what changed per (method, scenario, robot, seed)
from one results folder to another, as `compare.md` (tables in `tables`)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mmbench.bench.report import tables
from mmbench.bench.report.doc import Block, Heading, Table, Text, to_markdown
from mmbench.bench.report.runs import read_runs
from mmbench.bench.store.folder import Part, check_out_dir
from mmbench.bench.store.meta_file import latest, read_meta

COMPARE_MD = "compare.md"


def _folder_line(tag: str, folder: Path, runs: pd.DataFrame, meta: dict | None) -> str:
    commits = ", ".join(
        f"`{c[:12]}`" + (" (dirty)" if d else "")
        for c, d in sorted(set(zip(runs["commit"], runs["dirty"], strict=True)))
    )
    date = latest(meta).get("date", "unknown")
    return (
        f"{tag} = `{folder}`: {len(runs)} run(s), commits {commits or 'unknown'}, written {date}."
    )


def _environment_note(a: pd.DataFrame, b: pd.DataFrame) -> list[Block]:
    """First lines when A's and B's rows do not all come from one environment."""
    envs = sorted(set(a["env_id"].astype(str)) | set(b["env_id"].astype(str)))
    if len(envs) < 2:
        return []
    return [
        Text(
            f"Note: the rows come from {len(envs)} environments (env_id "
            f"{', '.join(f'`{e}`' for e in envs)}): a change of step time between "
            "them is the machine's as much as the code's."
        )
    ]


def compare_blocks(dir_a: Path, dir_b: Path) -> list[Block]:
    ra, rb = read_runs(dir_a), read_runs(dir_b)
    a, b = ra.frame, rb.frame
    cmp = tables.compare_runs(a, b)
    blocks: list[Block] = [
        Heading("mmbench compare", 1),
        *_environment_note(a, b),
        Text(_folder_line("A", dir_a, a, read_meta(dir_a))),
        Text(_folder_line("B", dir_b, b, read_meta(dir_b))),
        *ra.note(dir_a),
        *rb.note(dir_b),
        Table(
            "per (method, scenario, robot, seed): changed, unchanged, or only in one folder",
            cmp.summary,
        ),
    ]
    if cmp.changes.empty:
        blocks.append(Text("No metric changed."))
    else:
        blocks.append(
            Table(
                f"what changed, B - A (errors, distances and saturation beyond {tables.VALUE_TOLERANCE:g} relative; "
                f"median step time beyond {tables.TIMING_TOLERANCE['step_time_median_us']:.0%}, p95 beyond "
                f"{tables.TIMING_TOLERANCE['step_time_p95_us']:.0%}, deadline misses beyond "
                f"{tables.DEADLINE_MISS_TOLERANCE:.0%} of the steps: smaller timing changes are noise)",
                cmp.changes,
            )
        )
    return blocks


def write_compare(dir_a: Path, dir_b: Path, out_dir: Path) -> tuple[Path, str]:
    blocks = compare_blocks(Path(dir_a), Path(dir_b))  # reads (and checks) both folders
    out_dir = Path(out_dir)
    check_out_dir(out_dir, (Part(COMPARE_MD),))
    text = to_markdown(blocks)
    path = out_dir / COMPARE_MD
    path.write_text(text)
    return path, text
