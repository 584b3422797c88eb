"""`bench new method NAME`: the package it writes holds a method that tracks, by the same
contract as a registered one, and every bad name or folder is a one-line usage error."""

from __future__ import annotations

import importlib.util
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.errors import UsageError
from mmbench.bench.tools.new_method import FILES, write_package
from mmbench.methods.base import Method, Observation
from mmbench.methods.task import Task
from mmbench.robots import ROBOTS
from mmbench.robots.model import Robot


class Line:
    """A reference moving at 0.1 m/s along x from a start point."""

    def __init__(self, p0: np.ndarray) -> None:
        self.p0 = p0

    def position(self, t: float) -> np.ndarray:
        return self.p0 + np.array([0.1, 0.0, 0.0]) * t


def _load(path: Path, module: str, monkeypatch: pytest.MonkeyPatch) -> object:
    spec = importlib.util.spec_from_file_location(module, path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, module, mod)  # a dataclass looks its module up
    spec.loader.exec_module(mod)
    return mod


def test_the_package_has_every_file_and_its_entry_point(tmp_path: Path) -> None:
    written = write_package("my_ctrl", tmp_path / "pkg")
    assert len(written) == len(FILES) and all(p.is_file() for p in written)
    meta = tomllib.loads((tmp_path / "pkg" / "pyproject.toml").read_text())
    assert meta["project"]["name"] == "mmbench-my-ctrl"
    eps = meta["project"]["entry-points"]["mmbench.methods"]
    assert eps == {"my_ctrl": "my_ctrl.method:MyCtrl"}
    for path in written:
        assert "$" not in path.read_text().replace("$$", ""), f"{path}: a field left unfilled"


@pytest.mark.parametrize("robot_name", ["paper_mm", "paper_mm_holonomic"])
def test_the_written_method_tracks_the_reference(
    tmp_path: Path, robot_name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    write_package("my_ctrl", tmp_path)
    cls = _load(tmp_path / "my_ctrl" / "method.py", "my_ctrl_method", monkeypatch).MyCtrl  # type: ignore[attr-defined]
    assert isinstance(cls, type) and issubclass(cls, Method)
    spec = ROBOTS[robot_name]
    robot = Robot(spec)
    state = robot.state([0.3, 0.1, 0.78], spec.home)
    p, J = robot.ee_position_jacobian(state)
    task = Task(dt=0.01, steps=10, reference=Line(p + [0.0, 0.0, 0.01]))
    method = cls()
    method.reset(robot, task, state)
    cmd = method.step(Observation(k=0, t=0.0, state=state))
    assert cmd.u.shape == (robot.nu,) and np.all(np.isfinite(cmd.u))
    # damped least squares: J u is the wanted velocity up to the damping's shrink
    wanted = np.array([0.1, 0.0, 0.0]) + method.settings.gain * np.array([0.0, 0.0, 0.01])
    s = np.linalg.svd(J, compute_uv=False)
    shrink = (s.min() ** 2) / (s.min() ** 2 + method.settings.damping**2)
    assert np.dot(J @ cmd.u, wanted) / np.dot(wanted, wanted) >= shrink - 1e-9
    assert np.linalg.norm(J @ cmd.u - wanted) <= (1 - shrink) * np.linalg.norm(wanted) + 1e-9


@pytest.mark.parametrize(
    ("name", "said"),
    [
        ("My_Ctrl", "a lower-case letter"),
        ("1ctrl", "a lower-case letter"),
        ("class", "a lower-case letter"),
        ("qp_ik", "a method of that name exists"),
        ("json", "a module it would hide"),
        ("x" * 80, "a lower-case letter"),
    ],
)
def test_a_bad_name_is_a_usage_error(tmp_path: Path, name: str, said: str) -> None:
    with pytest.raises(UsageError, match=said) as e:
        write_package(name, tmp_path / "pkg")
    assert "\n" not in str(e.value) and not (tmp_path / "pkg").exists()


def test_a_folder_in_use_is_refused_and_left_as_it_was(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("mine")
    with pytest.raises(UsageError, match="exists and is not an empty folder"):
        write_package("my_ctrl", tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_bench_new_exits_2_on_a_bad_name_and_0_with_the_next_step(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["new", "method", "Bad-Name", "--dir", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Bad-Name" in err
    assert main(["new", "method", "my_ctrl", "--dir", str(tmp_path / "b")]) == 0
    assert "bench check my_ctrl" in capsys.readouterr().out
