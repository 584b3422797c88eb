"""Set-up shared by the interrupt, timeout and console tests: fake methods registered
for one test, and scenario files made from a shipped one with another name and length."""

from __future__ import annotations

import re
from pathlib import Path

from mmbench.bench.scenario.model import SCENARIO_DIR
from mmbench.bench.store.traces import TRACE_DIR
from mmbench.methods import registry
from mmbench.methods.registry import MethodEntry


def register(monkeypatch, **classes: str) -> None:
    """Register `name=Class` of tests/fake_methods.py for the test."""
    for name, cls in classes.items():
        monkeypatch.setitem(registry.METHODS, name, MethodEntry(name, "tests.fake_methods", cls))


def scenario_copy(folder: Path, base: str, name: str, **values: float) -> Path:
    """`folder/name.toml`: the shipped scenario `base` named `name`, with the numbers
    `values` (keys as in the file: `duration`, `turns`, ...) in place of its own."""
    text = (SCENARIO_DIR / f"{base}.toml").read_text()
    text = re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', text, count=1)
    for key, value in values.items():
        text, found = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text, count=1)
        if not found:
            raise KeyError(f"{base}.toml has no line {key} = ...")
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


def trace_files(out_dir: Path) -> list[str]:
    """The run_ids of the traces in `out_dir` (whatever the trace file format)."""
    d = out_dir / TRACE_DIR
    return sorted(p.name.split(".")[0] for p in d.iterdir()) if d.exists() else []


def short_line(folder: Path, name: str, duration: float, base: str = "line") -> Path:
    """The paper's line (or `base`, a copy of it) cut to its first `duration` [s], at its
    own speed: a quick run that tracks as the whole one does."""
    f = duration / 10.0  # the shipped line: (1, 1, 0.2) -> (5, 5, 0.5) in 10 s
    end = [round(1 + 4 * f, 6), round(1 + 4 * f, 6), round(0.2 + 0.3 * f, 6)]
    return scenario_copy(folder, base, name, duration=duration, end=end)
