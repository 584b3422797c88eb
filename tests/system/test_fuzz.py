"""Fuzzing (issue 11, defect 9): scenario files drawn from the grammar parse; broken ones,
and damaged runs.csv files, are a clean `BenchError` naming the problem, and the CLI
says so in one line with exit 2 and no traceback.

hypothesis draws the cases, derandomized so CI is reproducible: about 900 generated
cases in all (the `N_*` below), in well under a minute.  Every case that ever failed
is kept in tests/fuzz_corpus/ and replayed by `test_corpus_*`: to add one, save the
file there with a first line `# expect: <a fragment of the message>` (runs.csv cases
go in fuzz_corpus/runs_csv/, their fragment in its expect.toml).
"""

from __future__ import annotations

import csv
import io
import math
import os
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmbench.bench.cli.main import main
from mmbench.bench.errors import USER_ERRORS, ResultsError, ScenarioError
from mmbench.bench.run.suite import run_suite
from mmbench.bench.scenario.model import load_scenario_file, parse_scenario
from mmbench.bench.store import load_runs, read_runs_file
from mmbench.bench.store.schema import CONTRACT_COLUMNS, SCHEMA
from tests import fuzz_grammar as g

CORPUS = Path(__file__).resolve().parents[1] / "fuzz_corpus"
RUNS_CORPUS = CORPUS / "runs_csv"

N_VALID, N_BROKEN, N_JUNK, N_CLI, N_RUNS = 150, 120, 60, 40, 60


def fuzz(n: int, **kw):
    return settings(max_examples=n, derandomize=True, deadline=None, database=None, **kw)


def parse(text: str) -> None:
    parse_scenario(text, "fuzz.toml")


def scenario_error(text: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        parse(text)
    msg = str(info.value)
    assert msg.startswith("fuzz.toml: ") and "\n" not in msg and len(msg) < 500, msg
    return info.value


# --- valid documents parse -----------------------------------------------------------


@pytest.mark.slow
@fuzz(N_VALID)
@given(g.scenario_docs())
def test_every_document_of_the_grammar_parses(doc):
    sc = parse_scenario(g.dump(doc), "fuzz.toml")
    assert sc.name == doc["name"] and sc.robot == doc["robot"]
    assert sc.steps == round(doc["duration"] / doc["dt"]) and sc.dt == doc["dt"]
    assert len(sc.obstacles) == len(doc.get("obstacles", []))


# --- broken documents: a clean error naming the key -----------------------------------


@st.composite
def broken(draw: st.DrawFn) -> tuple[str, str | set[str]]:
    """A valid document with one mistake; the text and the key(s) the error must name."""
    doc = draw(g.scenario_docs())
    how = draw(st.sampled_from(("remove", "rename", "retype", "number", "waypoints")))
    if how == "remove":
        path = draw(st.sampled_from(g.required_paths(doc)))
        return g.dump(g.removed(doc, path)), g.dotted(path)
    paths = [p for p, _ in g.leaves(doc)]
    if how == "rename":
        path = draw(st.sampled_from([p for p in paths if isinstance(p[-1], str)]))
        new = (*path[:-1], f"{path[-1]}_{draw(st.sampled_from(('x', 'typo', 's')))}")
        return g.dump(g.renamed(doc, path, str(new[-1]))), {g.dotted(path), g.dotted(new)}
    if how == "retype":
        path = draw(st.sampled_from(paths))
        value = g.get(doc, path)
        if isinstance(value, str):
            wrong = draw(st.sampled_from((1, 2.5, True, [1.0], {"a": 1})))
        elif isinstance(value, int | float):
            wrong = draw(st.sampled_from(("1.0", True, False, [1.0], {"a": 1}, "")))
        else:  # a table, a list: a scalar in its place
            wrong = draw(st.sampled_from((1, 0.5, "x", True)))
        return g.dump(g.replaced(doc, path, wrong)), g.dotted(path)
    if how == "number":
        numbers = [
            p for p in paths if g.bound_of(p) is not None and isinstance(g.get(doc, p), float)
        ]
        path = draw(st.sampled_from(numbers))
        bad = draw(g.outside(g.bound_of(path)))
        return g.dump(g.replaced(doc, path, bad)), g.dotted(path)
    # an empty or one-point waypoint list
    points = draw(st.lists(g.point, max_size=1))
    doc["trajectory"] = {"kind": "waypoints", "points": points}
    return g.dump(doc), "trajectory.points"


@pytest.mark.slow
@fuzz(N_BROKEN * 4)
@given(broken())
def test_a_broken_document_is_an_error_naming_its_key(case):
    text, key = case
    err = scenario_error(text)
    keys = key if isinstance(key, set) else {key}
    assert err.key in keys, (err.key, keys, str(err))


def test_the_mutations_cover_every_kind_of_mistake():
    """Mutations drawn by hand, one of each, so a change to the strategies cannot drop one."""
    doc = {
        "name": "t",
        "robot": "paper_mm",
        "duration": 1.0,
        "dt": 0.01,
        "trajectory": {"kind": "line", "start": [0.0, 0.0, 0.2], "end": [1.0, 0.0, 0.2]},
    }
    parse(g.dump(doc))
    assert scenario_error(g.dump(g.removed(doc, ("dt",)))).key == "dt"
    assert scenario_error(g.dump(g.renamed(doc, ("dt",), "dtt"))).key == "dtt"
    assert scenario_error(g.dump(g.replaced(doc, ("dt",), "0.01"))).key == "dt"
    for bad in (math.nan, math.inf, -math.inf, 10**400, -0.01, 0.0):
        assert scenario_error(g.dump(g.replaced(doc, ("dt",), bad))).key == "dt"
    for points in ([], [[0.0, 0.0, 0.2]]):
        wp = g.replaced(doc, ("trajectory",), {"kind": "waypoints", "points": points})
        assert scenario_error(g.dump(wp)).key == "trajectory.points"


# --- junk: never anything but a ScenarioError ------------------------------------------


def load_bytes(data: bytes) -> None:
    """`data` as a scenario file: it loads, or it is a clean one-line ScenarioError."""
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "junk.toml"
        p.write_bytes(data)
        try:
            load_scenario_file(p)
        except ScenarioError as exc:
            assert "\n" not in str(exc) and str(exc).startswith(str(p)), str(exc)


@pytest.mark.slow
@fuzz(N_JUNK)
@given(st.binary(max_size=4000))
def test_binary_junk_is_a_clean_error(data):
    load_bytes(data)


@pytest.mark.slow
@fuzz(N_JUNK)
@given(g.scenario_docs(), st.data())
def test_junk_inserted_into_a_valid_file_is_a_clean_error_or_still_valid(doc, data):
    text = g.dump(doc).encode()
    at = data.draw(st.integers(0, len(text)))
    junk = data.draw(
        st.binary(min_size=1, max_size=40)
        | st.sampled_from((b"[", b"]", b"=", b'"', b"\x00", b"\n[x]\n"))
    )
    load_bytes(text[:at] + junk + text[at:])


@pytest.mark.slow
@fuzz(N_JUNK)
@given(st.text(max_size=400))
def test_any_text_is_a_clean_error_or_a_scenario(text):
    try:
        parse(text)
    except ScenarioError as exc:
        assert "\n" not in str(exc)


@pytest.mark.slow
@fuzz(N_JUNK // 2)
@given(
    st.sampled_from(("duration", "name", "junk", "trajectory")),
    st.sampled_from((("[", "]"), ("{a = ", "}"))),
    st.integers(1, 60_000),
)
def test_deep_nesting_is_a_clean_error(key, brackets, depth):
    open_, close = brackets
    value = open_ * depth + "1" + close * depth
    text = g.dump(
        {"name": "t", "robot": "paper_mm", "duration": 1.0, "dt": 0.01} | {key: 0}
    ).replace(f"{key} = 0", f"{key} = {value}")
    scenario_error(text)


# --- the CLI: exit 2, one line, no traceback --------------------------------------------


def cli_error(capsys, args: list[str]) -> str:
    capsys.readouterr()
    code = main(args)
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("bench: error: "), (code, err)
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.slow
@fuzz(N_CLI, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(broken())
def test_the_cli_reports_a_broken_file_in_one_line(capsys, case):
    text, _ = case
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "broken.toml"
        p.write_text(text)
        out = Path(d) / "out"
        line = cli_error(
            capsys, ["run", "--method", "pinv_nullspace", "--scenario", str(p), "--out", str(out)]
        )
        assert str(p) in line and not out.exists()


@pytest.mark.slow
@fuzz(N_CLI, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=2000))
def test_the_cli_reports_a_junk_file_in_one_line(capsys, data):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "junk.toml"
        p.write_bytes(data)
        cli_error(capsys, ["run", "--method", "pinv_nullspace", "--scenario", str(p), "--out", d])


# --- damaged runs.csv ----------------------------------------------------------------


@pytest.fixture(scope="module")
def good_runs(tmp_path_factory, short_scenario) -> str:
    """The text of a real runs.csv: three short runs."""
    d = tmp_path_factory.mktemp("runs")
    sc = short_scenario.write(d, "tiny", 0.05)
    run_suite("pinv_nullspace", str(sc), seeds=(0, 1, 2), out_dir=d / "out", quiet=True)
    return (d / "out" / "runs.csv").read_text()


def _rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def _csv(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


# a bad cell per column type; strings that must not be blank (the row's key and provenance)
JUNK = {
    "int64": ("0.5", "x", "", "1e3", str(2**64)),
    "float64": ("abc", "1,5", "--1"),
    "bool": ("maybe", "2", ""),
}
NOT_BLANK = ("run_id", "method", "settings", "scenario", "robot", "status", "env_id")


@st.composite
def damaged(draw: st.DrawFn, text: str) -> bytes:
    rows = _rows(text)
    header = rows[0]
    how = draw(
        st.sampled_from(("cut", "duplicate", "cell", "drop_column", "status", "empty", "junk"))
    )
    if how == "cut":  # cut short anywhere but at a line's end
        at = draw(st.integers(1, len(text) - 1).filter(lambda i: text[i - 1] != "\n"))
        return text[:at].encode()
    if how == "duplicate":
        i = draw(st.integers(1, len(rows) - 1))
        j = draw(st.integers(1, len(rows)))
        return _csv(rows[:j] + [rows[i]] + rows[j:]).encode()
    if how == "cell":
        typed_cols = [c for c in header if SCHEMA.get(c) in JUNK or c in NOT_BLANK]
        col = draw(st.sampled_from(typed_cols))
        value = "" if col in NOT_BLANK else draw(st.sampled_from(JUNK[SCHEMA[col]]))
        r = draw(st.integers(1, len(rows) - 1))
        rows[r][header.index(col)] = value
        return _csv(rows).encode()
    if how == "drop_column":
        k = header.index(draw(st.sampled_from(CONTRACT_COLUMNS)))
        return _csv([row[:k] + row[k + 1 :] for row in rows]).encode()
    if how == "status":
        rows[draw(st.integers(1, len(rows) - 1))][header.index("status")] = draw(
            st.sampled_from(("bogus", "OK", " "))
        )
        return _csv(rows).encode()
    if how == "empty":
        return draw(st.sampled_from((b"", b"\n", b"   \n\n")))
    return draw(st.binary(min_size=1, max_size=2000))


def _refused(folder: Path) -> ResultsError:
    with pytest.raises(ResultsError) as info:
        read_runs_file(folder)
    msg = str(info.value)
    assert "\n" not in msg and str(folder / "runs.csv") in msg, msg
    return info.value


@pytest.mark.slow
@fuzz(N_RUNS, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_a_damaged_runs_csv_is_refused_naming_the_file(good_runs, data):
    bad = data.draw(damaged(good_runs))
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "runs.csv").write_bytes(bad)
        _refused(Path(d))
        assert (Path(d) / "runs.csv").read_bytes() == bad


@pytest.mark.slow
@fuzz(N_RUNS // 2, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_the_cli_refuses_a_damaged_runs_csv_in_one_line_and_keeps_it(capsys, good_runs, data):
    bad = data.draw(damaged(good_runs))
    command = data.draw(st.sampled_from(("run", "report")))
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "runs.csv").write_bytes(bad)
        args = ["run", "--method", "pinv_nullspace", "--scenario", "line", "--out", d, "--resume"]
        if command == "report":
            args = ["report", "--in", d]
        line = cli_error(capsys, args)
        assert "runs.csv" in line
        assert (Path(d) / "runs.csv").read_bytes() == bad  # never rewritten
        assert not (Path(d) / "traces").exists() or command == "report"  # no run computed


def test_runs_csv_that_is_a_folder_is_refused(tmp_path):
    (tmp_path / "runs.csv").mkdir()
    _refused(tmp_path)


def test_the_good_runs_csv_loads(good_runs, tmp_path):
    (tmp_path / "runs.csv").write_text(good_runs)
    assert len(load_runs(tmp_path)) == 3


# --- the corpus: every case that ever failed --------------------------------------------


def _expected(path: Path) -> str:
    first = path.read_bytes().split(b"\n", 1)[0].decode()
    assert first.startswith("# expect: "), f"{path}: first line must be '# expect: <fragment>'"
    return first.removeprefix("# expect: ").strip()


SCENARIO_CASES = sorted(CORPUS.glob("*.toml"))
RUNS_EXPECT = (
    tomllib.loads((RUNS_CORPUS / "expect.toml").read_text()) if RUNS_CORPUS.is_dir() else {}
)


@pytest.mark.parametrize("path", SCENARIO_CASES, ids=lambda p: p.name)
def test_corpus_scenario(path, capsys):
    fragment = _expected(path)
    with pytest.raises(USER_ERRORS) as info:
        load_scenario_file(path)
    assert fragment in str(info.value) and "\n" not in str(info.value)
    with tempfile.TemporaryDirectory() as d:
        line = cli_error(
            capsys, ["run", "--method", "pinv_nullspace", "--scenario", str(path), "--out", d]
        )
        assert fragment in line


@pytest.mark.parametrize("name", sorted(RUNS_EXPECT), ids=str)
def test_corpus_runs_csv(name, tmp_path):
    shutil.copy(RUNS_CORPUS / name, tmp_path / "runs.csv")
    assert RUNS_EXPECT[name] in str(_refused(tmp_path))


def test_the_corpus_holds_the_issue_11_cases():
    names = {p.stem for p in SCENARIO_CASES}
    assert {"huge_integer", "deep_nesting", "duration_1e9", "dt_1e-7", "long_name"} <= names
    assert len(RUNS_EXPECT) >= 5


@pytest.mark.slow
@pytest.mark.parametrize("name", ["huge_integer", "deep_nesting", "binary_junk"])
def test_corpus_through_the_real_command(name, tmp_path):
    """A handful through a real process: one line, exit 2, no traceback."""
    path = CORPUS / f"{name}.toml"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mmbench.bench",
            "run",
            "--method",
            "pinv_nullspace",
            "--scenario",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert _expected(path) in lines[0]
