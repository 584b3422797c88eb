"""The tests' shared fixtures: fake methods registered for one test (`fake_methods`), a
results folder (`results_dir`) and the one short scenario (`short_scenario`); the
baseline tests' `--baseline-rows` option."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from mmbench.methods import registry
from mmbench.methods.registry import MethodEntry
from tests.run_helpers import scenario_text

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--baseline-rows",
        metavar="DIR",
        default=None,
        help="also save the rows the baseline tests made into DIR/runs.csv (a results "
        "folder: `python -m tests.machine_diff A B` compares two of them)",
    )


@pytest.fixture(scope="session")
def baseline_rows(request: pytest.FixtureRequest):
    """A list the baseline tests append their rows to; saved into --baseline-rows DIR at
    the end of the session (nothing is kept without the option)."""
    rows: list[dict] = []
    yield rows
    out = request.config.getoption("--baseline-rows")
    if out and rows:
        import pandas as pd

        from mmbench.bench.store.runs_file import save_runs

        save_runs(os.path.abspath(out), pd.DataFrame(rows))


@pytest.fixture
def fake_methods(monkeypatch: pytest.MonkeyPatch):
    """`fake_methods(boom="Boom", ...)` registers each class of tests/fake_methods.py under
    its name, for this test only."""

    def register(**classes: str) -> None:
        for name, cls in classes.items():
            entry = MethodEntry(name, "tests.fake_methods", cls)
            monkeypatch.setitem(registry.METHODS, name, entry)

    return register


@pytest.fixture
def results_dir(tmp_path: Path) -> Path:
    """A results folder (`--out`) for this test, not made yet: a run makes it."""
    return tmp_path / "results"


class ShortScenario:
    """The tests' short scenario: the paper's line (or a shipped copy of it, `base`) cut to
    its first `duration` [s] at its own speed, from the paper's start pose; a quick run
    that tracks as the whole one does. `values` replace the file's own (`robot`,
    `description`, `dt`, `end`, ...); `extra` is TOML appended (obstacles, noise)."""

    def text(
        self,
        name: str = "short",
        duration: float = 0.3,
        *,
        base: str = "line",
        extra: str = "",
        **values: Any,
    ) -> str:
        f = duration / 10.0  # the shipped line: (1, 1, 0.2) -> (5, 5, 0.5) in 10 s
        end = [round(1 + 4 * f, 6), round(1 + 4 * f, 6), round(0.2 + 0.3 * f, 6)]
        text = scenario_text(base, name, **{"duration": duration, "end": end, **values})
        return text + ("\n" + extra if extra else "")

    def write(
        self, folder: Path, name: str = "short", duration: float = 0.3, **kwargs: Any
    ) -> Path:
        """`folder/name.toml` with `text(name, duration, **kwargs)`."""
        path = folder / f"{name}.toml"
        path.write_text(self.text(name, duration, **kwargs))
        return path


@pytest.fixture(scope="session")
def short_scenario() -> ShortScenario:
    """The short scenario, as TOML text (`.text`) or a file (`.write(folder, ...)`)."""
    return ShortScenario()
