"""Methods from outside the package (`methods.plugins`): a file, a module, an entry point
of an installed distribution; each an ordinary row with its origin, and every mistake a
one-line error."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.store import load_runs

REPO = Path(__file__).resolve().parents[3]
EXAMPLE = REPO / "examples" / "mmbench-potential-field"
EXAMPLE_FILE = EXAMPLE / "mmbench_potential_field" / "method.py"

# a method a researcher might write: a proportional pull with the reference's velocity
METHOD_SOURCE = '''
from dataclasses import dataclass

import numpy as np

from mmbench.methods.base import Command, Method


@dataclass(frozen=True)
class Settings:
    gain: float = 4.0


class {cls}(Method):
    """A test's outside method: DLS pull to the reference."""

    {name_line}
    Settings = Settings

    def reset(self, robot, task, state):
        self.robot, self.task = robot, task

    def step(self, obs):
        p, J = self.robot.ee_position_jacobian(obs.state)
        p_ref = self.task.reference.position(obs.t)
        ff = (self.task.reference.position(obs.t + self.task.dt) - p_ref) / self.task.dt
        v = ff + self.settings.gain * (p_ref - p)
        return Command(J.T @ np.linalg.solve(J @ J.T + 0.0025 * np.eye(3), v))
'''


def write_method(folder: Path, stem: str, cls: str, name: str | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    name_line = f"name = {name!r}" if name else ""
    path = folder / f"{stem}.py"
    path.write_text(METHOD_SOURCE.format(cls=cls, name_line=name_line))
    return path


def short(tmp_path: Path) -> str:
    """The paper's line cut to its first second (conftest's short scenario)."""
    from tests.conftest import ShortScenario

    return str(ShortScenario().write(tmp_path, "short_line", 1.0))


def test_a_file_method_is_an_ordinary_row_with_its_origin(tmp_path, capsys):
    path = write_method(tmp_path / "mine", "tracker", "FileTracker")
    out = tmp_path / "res"
    ref = f"{path}:FileTracker"
    args = ["run", "--method", f"{ref},pinv_nullspace", "--scenario", short(tmp_path)]
    assert main([*args, "--set", "file_tracker.gain=3", "--out", str(out)]) == 0
    rows = load_runs(out).set_index("method")
    mine = rows.loc["file_tracker"]
    assert mine["status"] == "ok" and json.loads(mine["settings"]) == {"gain": 3.0}
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    assert mine["method_origin"] == f"file tracker.py sha256:{sha}"
    assert rows.loc["pinv_nullspace", "method_origin"].startswith("mmbench ")
    assert len(mine["robot_sha256"]) == 64
    meta = json.loads((out / "runs.meta.json").read_text())
    assert meta["methods"]["file_tracker"]["sha256"] == sha
    assert meta["methods"]["file_tracker"]["kind"] == "file"


def test_a_file_method_runs_the_same_in_worker_processes(tmp_path):
    """Its settings travel to a worker as a dict, made again after its file is loaded."""
    path = write_method(tmp_path / "mine", "tracker2", "PoolTracker")
    args = ["run", "--method", f"{path}:PoolTracker", "--scenario", short(tmp_path)]
    grid = ["--grid", "gain=2,5", "--seed", "0-1"]
    assert main([*args, *grid, "--out", str(tmp_path / "serial")]) == 0
    assert main([*args, *grid, "--jobs", "2", "--out", str(tmp_path / "pool")]) == 0
    a, b = (load_runs(tmp_path / d).sort_values("run_id") for d in ("serial", "pool"))
    assert len(a) == 4 and set(a["status"]) == {"ok"}
    cols = ["run_id", "settings", "rms_error_m", "final_error_m", "method_origin"]
    pd.testing.assert_frame_equal(a[cols].reset_index(drop=True), b[cols].reset_index(drop=True))


def test_a_module_method_is_named_by_its_name_attribute(tmp_path, monkeypatch):
    pkg = tmp_path / "lab_ctrl"
    write_method(pkg, "ctrl", "Tracker", name="lab_tracker")
    (pkg / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "res"
    args = ["run", "--method", "lab_ctrl.ctrl:Tracker", "--scenario", short(tmp_path)]
    assert main([*args, "--out", str(out)]) == 0
    row = load_runs(out).iloc[0]
    assert row["method"] == "lab_tracker" and row["method_origin"] == "module lab_ctrl.ctrl"


@pytest.mark.parametrize(
    ("source", "ref", "expected"),
    [
        (None, "nowhere.py:Tracker", "cannot read nowhere.py"),
        (None, "no_such_module_x:Tracker", "import of no_such_module_x failed"),
        ("x = 1\n", "{file}:Tracker", "has no 'Tracker'"),
        ("class Tracker:\n    pass\n", "{file}:Tracker", "is not a subclass of mmbench's Method"),
        ("raise RuntimeError('boom')\n", "{file}:Tracker", "failed to import: RuntimeError: boom"),
        (
            "from mmbench.methods.base import Method\nclass Tracker(Method):\n"
            "    class Settings:\n        pass\n",
            "{file}:Tracker",
            "Settings must be a frozen dataclass",
        ),
        ("clash", "{file}:Tracker", "its name 'qp_ik' is a registered method's"),
        ("badname", "{file}:Tracker", "must match [a-z0-9_]{1,64}"),
    ],
)
def test_a_bad_outside_method_is_one_line_and_exit_2(tmp_path, capsys, source, ref, expected):
    file = tmp_path / "bad.py"
    if source == "clash":
        write_method(tmp_path, "bad", "Tracker", name="qp_ik")
    elif source == "badname":
        write_method(tmp_path, "bad", "Tracker", name="Not A Name")
    elif source is not None:
        file.write_text(source)
    ref = ref.format(file=file)
    assert main(["run", "--method", ref, "--scenario", "line", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err and "Traceback" not in err
    assert not (tmp_path / "runs.csv").exists()


def _fake_distribution(site: Path, dist: str, entries: dict[str, str], modules: dict) -> None:
    """An installed distribution as importlib.metadata finds one on sys.path: its
    dist-info (METADATA, entry_points.txt) and its modules."""
    info = site / f"{dist}-0.3.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.3\n")
    lines = "".join(f"{k} = {v}\n" for k, v in entries.items())
    (info / "entry_points.txt").write_text(f"[mmbench.methods]\n{lines}")
    for name, text in modules.items():
        (site / f"{name}.py").write_text(text)


def _bench(site: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    environ = {**os.environ, "PYTHONPATH": str(site), **env}
    return subprocess.run(
        [sys.executable, "-m", "mmbench.bench", *args],
        capture_output=True,
        text=True,
        env=environ,
        timeout=300,
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """Three distributions: a good plugin, one whose import fails, one that clashes."""
    site = tmp_path_factory.mktemp("site")
    good = METHOD_SOURCE.format(cls="GoodTracker", name_line="")
    _fake_distribution(
        site, "goodplugin", {"good_tracker": "goodmod:GoodTracker"}, {"goodmod": good}
    )
    broken = "raise ImportError('needs libfoo, which is not installed')\n"
    _fake_distribution(site, "brokenplugin", {"broken_one": "brokenmod:X"}, {"brokenmod": broken})
    _fake_distribution(site, "clashplugin", {"qp_ik": "goodmod:GoodTracker"}, {})
    return site


@pytest.mark.slow
def test_entry_points_show_in_bench_list_with_their_reasons(site):
    done = _bench(site, "list")
    assert done.returncode == 0, done.stderr
    lines = {ln.split()[0]: ln for ln in done.stdout.splitlines() if ln.startswith("  ")}
    assert "[entry point goodplugin 0.3]" in lines["good_tracker"]
    assert "unavailable" in lines["broken_one"] and "needs libfoo" in lines["broken_one"]
    # the registered qp_ik is still there, and works; the clashing entry point says why
    assert "unavailable" not in lines["qp_ik"]
    assert "pinv_nullspace" in lines and "unavailable" not in lines["pinv_nullspace"]
    off = _bench(site, "list", MMBENCH_DISABLE_PLUGINS="1")
    assert "good_tracker" not in off.stdout and "broken_one" not in off.stdout


@pytest.mark.slow
def test_an_entry_point_method_runs_as_a_row_of_its_distribution(site, tmp_path):
    sc = short(tmp_path)
    done = _bench(
        site, "run", "--method", "good_tracker,qp_ik", "--scenario", sc, "--out", str(tmp_path)
    )
    assert done.returncode == 0, done.stderr
    rows = load_runs(tmp_path).set_index("method")
    assert rows.loc["good_tracker", "method_origin"] == "entry point goodplugin 0.3"
    assert rows.loc["good_tracker", "status"] == "ok"
    broken = _bench(site, "run", "--method", "broken_one", "--scenario", sc, "--out", str(tmp_path))
    assert broken.returncode == 2 and "needs libfoo" in broken.stderr
    assert "Traceback" not in broken.stderr
    off = _bench(
        site,
        "run",
        "--method",
        "good_tracker",
        "--scenario",
        sc,
        "--out",
        str(tmp_path),
        MMBENCH_DISABLE_PLUGINS="1",
    )
    assert off.returncode == 2 and "unknown method 'good_tracker'" in off.stderr


def test_the_example_package_is_a_method_by_its_file(tmp_path):
    """examples/ holds a method package outside the wheel; by its file it runs anywhere."""
    out = tmp_path / "res"
    ref = f"{EXAMPLE_FILE}:PotentialField"
    assert main(["run", "--method", ref, "--scenario", short(tmp_path), "--out", str(out)]) == 0
    row = load_runs(out).iloc[0]
    assert row["method"] == "potential_field" and row["status"] == "ok"
    text = (EXAMPLE / "pyproject.toml").read_text()
    assert 'potential_field = "mmbench_potential_field.method:PotentialField"' in text


def test_bench_list_method_shows_origin_and_settings(tmp_path, capsys):
    path = write_method(tmp_path, "listed", "ListedTracker")
    assert main(["list", "--method", f"qp_ik,{path}:ListedTracker"]) == 0
    out = capsys.readouterr().out
    assert "qp_ik: QP differential IK" in out and "origin: mmbench " in out
    assert "listed_tracker:" in out and "gain = 4.0" in out and "sha256:" in out
