"""Scenario text and files made from a shipped scenario with another name and numbers
(tests/conftest.py's short scenario is one), and the traces of a results folder."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from mmbench.bench.scenario.model import SCENARIO_DIR
from mmbench.bench.store.traces import TRACE_DIR


def scenario_text(base: str, name: str, **values: Any) -> str:
    """The text of the shipped scenario `base` named `name`, with `values` (keys as in the
    file: `duration`, `turns`, `robot`, `description`, ...; a string is quoted) in place of
    its own."""
    text = (SCENARIO_DIR / f"{base}.toml").read_text()
    text = re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', text, count=1)
    for key, value in values.items():
        line = f"{key} = {json.dumps(value) if isinstance(value, str) else value}"
        text, found = re.subn(rf"(?m)^{key} = .*$", lambda _, line=line: line, text, count=1)
        if not found:
            raise KeyError(f"{base}.toml has no line {key} = ...")
    return text


def scenario_copy(folder: Path, base: str, name: str, **values: Any) -> Path:
    """`folder/name.toml`: `scenario_text(base, name, **values)`."""
    path = folder / f"{name}.toml"
    path.write_text(scenario_text(base, name, **values))
    return path


def trace_files(out_dir: Path) -> list[str]:
    """The run_ids of the traces in `out_dir` (whatever the trace file format)."""
    d = out_dir / TRACE_DIR
    return sorted(p.name.split(".")[0] for p in d.iterdir()) if d.exists() else []
