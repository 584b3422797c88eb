"""A damaged results folder is refused, never rewritten, never a traceback (issue 11,
defect 3); `--out` is checked before any work by run, perf and report (defect 6); a
report over rows of several environments or commits says so and marks them (defect 7).

Each damaged case is made from one small valid folder (two runs of a tiny scenario).
"""

from __future__ import annotations

import csv
import io
import multiprocessing
import shutil
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

from mmbench.bench.cli.main import main as cli_main
from mmbench.bench.errors import ResultsError, UsageError
from mmbench.bench.report import build as report
from mmbench.bench.report import compare as report_compare
from mmbench.bench.report.origin import origins
from mmbench.bench.run import perf
from mmbench.bench.run.executors import worker as work
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario_file
from mmbench.bench.store import (
    META_FILE,
    RUNS_FILE,
    load_runs,
    read_meta,
    runs_append,
    save_trace,
)
from mmbench.bench.store.folder import LOCK_FILE, check_out_dir
from mmbench.bench.store.perf_file import PERF_FILE, read_perf, write_perf
from mmbench.bench.store.runs_file import RUN_PARTS, layout, run_id, save_runs, typed
from mmbench.bench.store.schema import PERF_SCHEMA, SCHEMA

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def rows(tmp_path_factory: pytest.TempPathFactory, short_scenario) -> tuple[dict, pd.DataFrame]:
    """A real run's row and trace, and the row again as seed 1 (its own run_id)."""
    folder = tmp_path_factory.mktemp("scenario")
    path = short_scenario.write(folder, "tiny_line", 0.3, description="a short line")
    res = run("pinv_nullspace", load_scenario_file(path))
    return dict(res.row), res.trace


def _write_folder(folder: Path, rows: tuple[dict, pd.DataFrame], *changes: dict) -> Path:
    """A valid results folder: the run as seed 0 and once more per `changes` (by
    default: as seed 1), each with its own run_id and trace."""
    row, trace = rows
    out = []
    for change in ({}, *(changes or ({"seed": 1},))):
        r = dict(row, **change)
        r["run_id"] = run_id(r["method"], r["settings"], r["scenario"], r["robot"], r["seed"])
        r["trace"] = save_trace(folder, r["run_id"], trace)
        out.append(r)
    save_runs(folder, pd.DataFrame(out))
    return folder


@pytest.fixture(scope="module")
def valid(rows, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_folder(tmp_path_factory.mktemp("valid") / "results", rows)


# --- the damaged cases ------------------------------------------------------------------


def _csv_rows(folder: Path) -> list[list[str]]:
    return list(csv.reader(io.StringIO((folder / RUNS_FILE).read_text(), newline="")))


def _write_csv_rows(folder: Path, records: list[list[str]]) -> None:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(records)
    (folder / RUNS_FILE).write_text(out.getvalue())


def _cell(column: str, value: str, line: int = 3) -> Callable[[Path], None]:
    """Set `column` of the row on `line` (1 = the header) to `value`."""

    def damage(folder: Path) -> None:
        records = _csv_rows(folder)
        records[line - 1][records[0].index(column)] = value
        _write_csv_rows(folder, records)

    return damage


def _text(name: str, edit: Callable[[str], str]) -> Callable[[Path], None]:
    def damage(folder: Path) -> None:
        path = folder / name
        path.write_text(edit(path.read_text()))

    return damage


def _replace(name: str, by: str) -> Callable[[Path], None]:
    """Put a folder (`by` = "folder") or a file (`by` = "file") where `name` is."""

    def damage(folder: Path) -> None:
        path = folder / name
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)
        if by == "folder":
            path.mkdir()
        else:
            path.write_text("not what bench put here\n")

    return damage


def _fewer_fields(folder: Path) -> None:
    records = _csv_rows(folder)
    records[2] = records[2][:-3]
    _write_csv_rows(folder, records)


def _same_key_other_run_id(folder: Path) -> None:
    records = _csv_rows(folder)
    records.append([*records[1]])
    records[-1][records[0].index("run_id")] = "0123456789ab"
    _write_csv_rows(folder, records)


def _cut_in_a_quote(text: str) -> str:
    lines = text.splitlines(keepends=True)
    return "".join(lines[:2]) + lines[2][: lines[2].index('"') + 5] + "\n"


# name -> (damage, the file named, what the message says)
DAMAGED: dict[str, tuple[Callable[[Path], None], str, str]] = {
    "truncated last line": (
        _text(RUNS_FILE, lambda t: t[:-40]),
        RUNS_FILE,
        "line 3: the last line is cut short",
    ),
    "row with fewer fields": (
        _fewer_fields,
        RUNS_FILE,
        f"line 3: {len(SCHEMA) - 3} fields, the header has {len(SCHEMA)}: the row is cut short",
    ),
    "row cut inside a quoted field": (
        _text(RUNS_FILE, _cut_in_a_quote),
        RUNS_FILE,
        "line 3: not valid CSV (a quoted field is never closed",
    ),
    "duplicated line": (
        _text(RUNS_FILE, lambda t: t + t.splitlines(keepends=True)[1]),
        RUNS_FILE,
        "line 4: the same run_id as line 2",
    ),
    "same key, other run_id": (
        _same_key_other_run_id,
        RUNS_FILE,
        "line 4: the same (method, settings, scenario, robot, seed) as line 2",
    ),
    "seed 0.5": (_cell("seed", "0.5"), RUNS_FILE, "line 3: seed = '0.5': not an integer"),
    "negative seed": (_cell("seed", "-1"), RUNS_FILE, "line 3: seed = '-1': must be >= 0"),
    "blank env_id": (_cell("env_id", ""), RUNS_FILE, "line 3: env_id = '': empty"),
    "blank method": (_cell("method", " ", line=2), RUNS_FILE, "line 2: method = ' ': empty"),
    "empty steps": (_cell("steps", ""), RUNS_FILE, "line 3: steps = '': empty, needs an integer"),
    "a word for a number": (
        _cell("rms_error_m", "small"),
        RUNS_FILE,
        "line 3: rms_error_m = 'small': not a number",
    ),
    "status not allowed": (
        _cell("status", "finished"),
        RUNS_FILE,
        "line 3: status = 'finished': not one of ok,",
    ),
    "success not a boolean": (
        _cell("success", "yes"),
        RUNS_FILE,
        "line 3: success = 'yes': not a boolean",
    ),
    "dirty not a boolean": (_cell("dirty", "1"), RUNS_FILE, "line 3: dirty = '1': not a boolean"),
    "empty success": (
        _cell("success", ""),
        RUNS_FILE,
        "line 3: success = '': not a boolean (True or False)",
    ),
    "empty dirty": (
        _cell("dirty", ""),
        RUNS_FILE,
        "line 3: dirty = '': not a boolean (True or False)",
    ),
    "contract column missing": (
        _text(RUNS_FILE, lambda t: t.replace("rms_error_m,", "", 1)),
        RUNS_FILE,
        "line 1 (the header): missing columns rms_error_m",
    ),
    "column named twice": (
        _text(RUNS_FILE, lambda t: t.replace("message,", "seed,", 1)),
        RUNS_FILE,
        "line 1 (the header): column 'seed' appears twice",
    ),
    "empty file": (_text(RUNS_FILE, lambda t: ""), RUNS_FILE, "line 1: the file is empty"),
    "not UTF-8": (
        lambda f: (f / RUNS_FILE).write_bytes((f / RUNS_FILE).read_bytes() + b"\xff,\n"),
        RUNS_FILE,
        "line 4: not UTF-8 text",
    ),
    "folder for runs.csv": (
        _replace(RUNS_FILE, "folder"),
        RUNS_FILE,
        "is a folder, expected a file",
    ),
    "meta not JSON": (_text(META_FILE, lambda t: t[: len(t) // 2]), META_FILE, "not valid JSON"),
    "meta empty": (_text(META_FILE, lambda t: ""), META_FILE, "line 1: not valid JSON"),
    "meta a list": (
        _text(META_FILE, lambda t: "[1, 2]\n"),
        META_FILE,
        "line 1: expected a JSON object, found list",
    ),
    "meta environments a list": (
        _text(META_FILE, lambda t: '{"environments": []}\n'),
        META_FILE,
        "environments: expected an object, found list",
    ),
    "meta environment a string": (
        _text(META_FILE, lambda t: '{"environments": {"e1": "x"}}\n'),
        META_FILE,
        "environments.e1: expected an object, found str",
    ),
    "folder for runs.meta.json": (
        _replace(META_FILE, "folder"),
        META_FILE,
        "is a folder, expected a file",
    ),
    "file for traces/": (_replace("traces", "file"), "traces", "is not a folder"),
    "folder for the lock file": (
        _replace(LOCK_FILE, "folder"),
        LOCK_FILE,
        "is a folder, expected a file",
    ),
}


def _snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path under `folder` -> its bytes (None for a folder)."""
    return {
        str(p.relative_to(folder)): (None if p.is_dir() else p.read_bytes())
        for p in sorted(folder.rglob("*"))
    }


@pytest.fixture(params=sorted(DAMAGED), ids=lambda name: name.replace(" ", "_"))
def damaged(request, valid: Path, tmp_path: Path) -> tuple[Path, str, str, dict]:
    """(folder, the damaged file's path, the message fragment, the folder's snapshot)."""
    damage, name, fragment = DAMAGED[request.param]
    folder = tmp_path / "results"
    shutil.copytree(valid, folder)
    damage(folder)
    return folder, str(folder / name), fragment, _snapshot(folder)


def _no_run(*args: object, **kwargs: object) -> None:
    raise AssertionError("a run was computed on a damaged folder")


def test_the_valid_folder_reads(valid: Path) -> None:
    assert len(load_runs(valid)) == 2 and read_meta(valid) is not None
    check_out_dir(valid, RUN_PARTS)


def test_a_damaged_folder_is_refused_naming_the_file_and_the_line(damaged) -> None:
    folder, path, fragment, before = damaged
    with pytest.raises(ResultsError) as err:
        check_out_dir(folder, RUN_PARTS)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and fragment in message and "\n" not in message
    assert _snapshot(folder) == before


def test_save_runs_refuses_a_damaged_folder_and_writes_nothing(damaged, rows) -> None:
    folder, path, fragment, before = damaged
    if path.endswith("traces"):
        pytest.skip("save_runs does not write traces")
    row = dict(rows[0], seed=7, run_id="777777777777")
    with pytest.raises(ResultsError, match="^" + path):
        save_runs(folder, pd.DataFrame([row]))
    assert _snapshot(folder) == before


def test_bench_run_into_a_damaged_folder_exits_2_before_any_run(
    damaged, monkeypatch, capsys
) -> None:
    folder, path, fragment, before = damaged
    monkeypatch.setattr(work, "execute", _no_run)  # where runs are made
    argv = ["run", "--method", "pinv_nullspace", "--scenario", "line", "--out", str(folder)]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"bench: error: {path}: ") and "\n" not in err and fragment in err
    assert _snapshot(folder) == before


def test_bench_report_on_a_damaged_folder_exits_2_with_one_line(damaged, tmp_path, capsys) -> None:
    folder, path, fragment, before = damaged
    out = tmp_path / "report"
    assert cli_main(["report", "--in", str(folder), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bench: error: ") and "\n" not in err and "Traceback" not in err
    assert path in err and fragment in err
    assert not (out / report.REPORT_MD).exists()
    assert _snapshot(folder) == before


# --- an empty boolean cell: never read as a value, by the full read or the append check ---

BOOLEANS = ("success", "dirty")


@pytest.mark.parametrize("column", BOOLEANS)
def test_an_empty_boolean_cell_is_refused_by_the_full_read(column, valid, tmp_path) -> None:
    folder = tmp_path / "results"
    shutil.copytree(valid, folder)
    _cell(column, "")(folder)
    before = _snapshot(folder)
    with pytest.raises(ResultsError) as err:
        load_runs(folder)
    path = folder / RUNS_FILE
    assert str(err.value) == f"{path}: line 3: {column} = '': not a boolean (True or False)"
    assert _snapshot(folder) == before


@pytest.mark.parametrize("column", BOOLEANS)
def test_an_empty_boolean_cell_is_refused_by_the_append_check(
    column, valid, rows, tmp_path
) -> None:
    """Rows appended to a runs.csv this process wrote last are checked as a later reader
    checks them: a row whose boolean is empty (what a None or NaN is written as) is
    refused, and the file is left as it was."""
    folder = tmp_path / "results"
    shutil.copytree(valid, folder)
    save_runs(folder, pd.DataFrame([_with_run_id(rows[0], seed=5)]))  # remembered: appends
    path = folder / RUNS_FILE
    new = typed(pd.DataFrame([_with_run_id(rows[0], seed=6)]))
    new[column] = pd.Series([None], dtype=object)
    written = next(csv.reader(io.StringIO(runs_append.rows_text(new, header=False))))
    assert written[list(new.columns).index(column)] == ""  # the cell the check will see
    before = _snapshot(folder)
    with pytest.raises(ResultsError) as err:
        runs_append.append(path, new, layout())
    assert str(err.value) == (
        f"{path} (to be appended): line 2: {column} = '': not a boolean (True or False)"
    )
    assert _snapshot(folder) == before
    new[column] = False  # the same row, whole: the append is made (the path was live)
    assert runs_append.append(path, new, layout())
    assert sorted(load_runs(folder)["seed"]) == [0, 1, 5, 6]


def _with_run_id(row: dict, **change: object) -> dict:
    r = dict(row, **change)
    r["run_id"] = run_id(r["method"], r["settings"], r["scenario"], r["robot"], r["seed"])
    return r


def test_bench_report_refuses_a_damaged_perf_csv(valid: Path, tmp_path: Path, capsys) -> None:
    folder = tmp_path / "results"
    shutil.copytree(valid, folder)
    (folder / PERF_FILE).write_text(
        "method,robot,step_time_median_us\nfloor,paper_mm,2.5\nfloor,paper_mm,x\n"
    )
    with pytest.raises(
        ResultsError, match=r"perf.csv: line 3: step_time_median_us = 'x': not a number"
    ):
        read_perf(folder)
    assert cli_main(["report", "--in", str(folder), "--out", str(tmp_path / "r")]) == 2
    assert "perf.csv: line 3" in capsys.readouterr().err


def test_an_invalid_meta_is_not_reset_by_bench_perf(valid: Path, tmp_path: Path) -> None:
    folder = tmp_path / "results"
    shutil.copytree(valid, folder)
    (folder / META_FILE).write_text("[]\n")
    row = {
        c: {"string": "x", "int64": 1, "float64": 1.0, "bool": False}[t]
        for c, t in PERF_SCHEMA.items()
    }
    with pytest.raises(ResultsError, match="expected a JSON object"):
        write_perf(folder, pd.DataFrame([row]))
    assert (folder / META_FILE).read_text() == "[]\n" and not (folder / PERF_FILE).exists()


def test_every_committed_results_folder_passes_the_checks() -> None:
    found = sorted((REPO / "results").rglob(RUNS_FILE))
    if not found:
        pytest.skip("no results committed")
    for path in found:
        folder = path.parent
        assert len(load_runs(folder)) > 0
        read_meta(folder)
        read_perf(folder)


# --- --out, before any work ------------------------------------------------------------


def _bad_outs(tmp_path: Path) -> list[tuple[str, str]]:
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    outs = [
        (str(a_file), "exists and is not a folder"),
        (str(a_file / "sub"), "cannot write there"),
        ("", "an empty path is not a folder"),
    ]
    if Path("/proc/self").is_dir():
        outs.append(("/proc/x", "cannot write there"))
    return outs


@pytest.mark.parametrize("command", ["run", "perf", "report", "compare"])
def test_out_is_checked_before_any_work(command, valid, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(work, "execute", _no_run)  # where runs are made
    monkeypatch.setattr(perf, "measure", _no_run)
    monkeypatch.setattr(report.figs, "step_time_figure", _no_run)
    monkeypatch.setattr(report, "to_markdown", _no_run)
    argv = {
        "run": ["run", "--method", "pinv_nullspace", "--scenario", "line"],
        "perf": ["perf", "--method", "pinv_nullspace"],
        "report": ["report", "--in", str(valid)],
        "compare": ["report", "--compare", str(valid), str(valid)],
    }[command]
    for out, fragment in _bad_outs(tmp_path):
        assert cli_main([*argv, "--out", out]) == 2, out
        err = capsys.readouterr().err.strip()
        assert err.startswith("bench: error: ") and "\n" not in err and fragment in err, err


def _probe(folder: str, n: int) -> int:
    failures = 0
    for _ in range(n):
        try:
            check_out_dir(Path(folder))
        except UsageError:
            failures += 1
    return failures


def test_parallel_probes_of_one_folder_never_collide(tmp_path: Path) -> None:
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(3) as pool:
        failures = pool.starmap(_probe, [(str(tmp_path), 200)] * 3)
    assert failures == [0, 0, 0]
    assert list(tmp_path.iterdir()) == []  # every probe removed


# --- a report over several origins -------------------------------------------------------


@pytest.mark.slow
def test_a_report_over_two_environments_says_so_and_marks_their_step_times(rows, tmp_path) -> None:
    other = {"seed": 2, "env_id": "0ther0env000", "commit": "f" * 40}
    folder = _write_folder(tmp_path / "results", rows, {"seed": 1}, other)
    o = origins(load_runs(folder))
    assert o.mixed and [len(g.run_ids) for g in o.groups] == [2, 1]
    built = report.build_report(folder, tmp_path / "report")
    md = built.markdown.read_text()
    top = md.split("## ")[0]
    assert "these runs come from 2 environment(s) and 2 commit(s)" in top
    assert "0ther0env000" in top and "pinv_nullspace on tiny_line seed 2" in top
    # three seeds of one scenario: its Campaigns table pools them, and says so
    section = md.split("### tiny_line")[1]
    table = [line for line in section.splitlines() if "| pinv_nullspace" in line]
    assert any("| pinv_nullspace [origins 1+2] |" in line for line in table)
    assert "[origin N] marks runs made in another environment" in section.split("![")[0]
    assert built.aggregate["method"].str.endswith("[origins 1+2]").any()
    html = built.html.read_text()
    assert "these runs come from 2 environment(s)" in html
    text = report_compare.write_compare(folder, folder, tmp_path / "compare")[1]
    assert "Note: the rows come from 2 environments" in text.split("A = ")[0]


def test_a_report_over_one_origin_marks_nothing(valid: Path, tmp_path: Path) -> None:
    md = report.build_report(valid, tmp_path / "report").markdown.read_text()
    assert "[origin" not in md and "these runs come from" not in md
