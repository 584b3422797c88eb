"""`runs.meta.json` names the robot files and URDFs it records without an absolute path:
a shipped file as `mmbench:<layer>/<path>`, an example-robot-data URDF as a robot file's
`erd:<path>`, a user's file relative to the current folder (else by its name); the SHA-256
beside each identifies the file."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import tomllib
from pathlib import Path

from mmbench.bench.run.suite import run_suite
from mmbench.bench.store.meta_file import META_FILE, write_meta
from mmbench.bench.store.provenance import portable_path
from mmbench.robots import ROBOTS

ROBOT_DIR = Path(__file__).resolve().parents[3] / "robots"


def _strings(value: object) -> list[str]:
    """Every string in a JSON value, keys included."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for k, v in value.items() for s in (*_strings(k), *_strings(v))]
    if isinstance(value, list):
        return [s for v in value for s in _strings(v)]
    return []


def _my_robot(folder: Path) -> Path:
    """A user's robot file with its own URDF, in `folder`, outside the package."""
    folder.mkdir(parents=True)
    shutil.copy(ROBOT_DIR / "paper_mm.urdf", folder / "mine.urdf")
    text = (ROBOT_DIR / "paper_mm_holonomic.toml").read_text()
    text = text.replace('name = "paper_mm_holonomic"', 'name = "my_robot"')
    text = text.replace('urdf = "paper_mm.urdf"', 'urdf = "mine.urdf"')
    assert 'name = "my_robot"' in text and 'urdf = "mine.urdf"' in text
    path = folder / "my_robot.toml"
    path.write_text(text)
    return path


def test_a_run_writes_no_absolute_path_into_runs_meta_json(
    tmp_path, monkeypatch, short_scenario, results_dir
):
    monkeypatch.chdir(tmp_path)
    mine = _my_robot(tmp_path / "robots")
    short_scenario.write(tmp_path, "tiny_line", 0.2, robot="paper_mm_holonomic")
    out = results_dir
    df = run_suite(
        "pinv_nullspace",
        "tiny_line.toml",
        robot="robots/my_robot.toml",
        out_dir=out,
        quiet=True,
        traces="none",
    )
    assert list(df["robot"]) == ["my_robot"] and list(df["status"]) == ["ok"]
    text = (out / META_FILE).read_text()
    meta = json.loads(text)
    absolute = [s for s in _strings(meta) if s.startswith("/") or Path(s).is_absolute()]
    assert not absolute, absolute
    assert (
        subprocess.run(
            ["grep", "-c", '"/', str(out / META_FILE)], capture_output=True, text=True
        ).stdout.strip()
        == "0"
    )
    robots = meta["robots"]
    assert robots["my_robot"] == {
        "file": "robots/my_robot.toml",
        "sha256": hashlib.sha256(mine.read_bytes()).hexdigest(),
        "urdf": "robots/mine.urdf",
        "urdf_sha256": hashlib.sha256((mine.parent / "mine.urdf").read_bytes()).hexdigest(),
    }
    assert robots["paper_mm"]["file"] == "mmbench:robots/paper_mm.toml"
    assert robots["paper_mm"]["urdf"] == "mmbench:robots/paper_mm.urdf"
    for name, spec in ROBOTS.items():  # every registered robot, with both SHA-256s kept
        entry = robots[name]
        assert entry["file"] == f"mmbench:robots/{name}.toml"
        assert entry["sha256"] == hashlib.sha256(spec.source.read_bytes()).hexdigest()
        assert entry["urdf_sha256"] == hashlib.sha256(spec.urdf.read_bytes()).hexdigest()
        urdf = tomllib.loads(spec.source.read_text())["urdf"]
        # an example-robot-data URDF reads as the robot file names it
        assert entry["urdf"] == (urdf if urdf.startswith("erd:") else f"mmbench:robots/{urdf}")


def test_a_robot_file_outside_the_current_folder_goes_by_its_name(tmp_path):
    here = tmp_path / "here"
    here.mkdir()
    assert portable_path(tmp_path / "elsewhere" / "r.toml", cwd=here) == "r.toml"
    assert portable_path(here / "sub" / "r.toml", cwd=here) == "sub/r.toml"
    erd = "/opt/venv/lib/python3.12/site-packages/cmeel.prefix/share/example-robot-data/robots"
    assert portable_path(f"{erd}/pr2_description/urdf/pr2.urdf", cwd=here) == (
        "erd:pr2_description/urdf/pr2.urdf"
    )
    assert portable_path(ROBOT_DIR / "tiago.toml", cwd=here) == "mmbench:robots/tiago.toml"


def test_an_older_files_absolute_paths_are_made_portable_when_rewritten(tmp_path):
    """Entries of robots this process does not know stay, their paths made portable."""
    erd = "/tmp/rvenv/lib/python3.11/site-packages/cmeel.prefix/share/example-robot-data/robots"
    old = {
        "robots": {
            "gone": {
                "file": "/home/someone/robots/gone.toml",
                "sha256": "ab",
                "urdf": f"{erd}/tiago_description/robots/tiago_no_hand.urdf",
                "urdf_sha256": "cd",
            }
        }
    }
    (tmp_path / META_FILE).write_text(json.dumps(old))
    write_meta(tmp_path)
    text = (tmp_path / META_FILE).read_text()
    assert '"/' not in text
    assert json.loads(text)["robots"]["gone"] == {
        "file": "gone.toml",
        "sha256": "ab",
        "urdf": "erd:tiago_description/robots/tiago_no_hand.urdf",
        "urdf_sha256": "cd",
    }


def test_kernels_forced_older_are_an_environment_of_their_own(monkeypatch):
    """OPENBLAS_CORETYPE and NPY_DISABLE_CPU_FEATURES change a row's last bits: set, they
    are recorded (and give another env_id); unset, the environment has no such entry."""
    from mmbench.bench.store import provenance

    for k in provenance.KERNEL_VARIABLES:
        monkeypatch.delenv(k, raising=False)
    provenance.environment.cache_clear()
    plain = provenance.environment()
    assert "kernels" not in plain
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Sandybridge")
    provenance.environment.cache_clear()
    try:
        older = provenance.environment()
        assert older["kernels"] == {"OPENBLAS_CORETYPE": "Sandybridge"}
        assert provenance.environment_id(older) != provenance.environment_id(plain)
    finally:
        monkeypatch.undo()
        provenance.environment.cache_clear()
