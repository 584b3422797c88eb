import os

import pytest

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
