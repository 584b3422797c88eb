"""What `pip install mmbench` puts into an environment: one import name, with the
scenarios and URDF it needs."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow  # pip builds the wheel


LAYERS = ("bench", "methods", "robots")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    # built from a clean copy: a stale build/ folder in the checkout must not leak in
    src = tmp_path_factory.mktemp("src")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in LAYERS:
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
            str(src),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if proc.returncode != 0:
        pytest.fail(f"pip wheel failed: {proc.stderr[-2000:]}")
    (path,) = out.glob("mmbench-*.whl")
    return zipfile.ZipFile(path)


def test_the_wheel_installs_one_top_level_name(wheel):
    tops = {n.split("/", 1)[0] for n in wheel.namelist()}
    assert {t for t in tops if not t.endswith(".dist-info")} == {"mmbench"}


def test_the_wheel_holds_the_three_layers_and_their_data(wheel):
    names = set(wheel.namelist())
    sources = {f"mmbench/{p.relative_to(ROOT)}" for n in LAYERS for p in (ROOT / n).rglob("*.py")}
    assert sources and not sources - names, f"not in the wheel: {sorted(sources - names)}"
    for data in ("scenarios", "families"):
        shipped = sorted(p.name for p in (ROOT / "bench" / "scenario" / data).glob("*.toml"))
        assert shipped and all(f"mmbench/bench/scenario/{data}/{n}" in names for n in shipped)
    assert "mmbench/robots/paper_mm.urdf" in names
    entry = wheel.read(next(n for n in names if n.endswith("entry_points.txt"))).decode()
    assert "bench = mmbench.bench.cli.console:main" in entry
