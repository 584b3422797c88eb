"""Robots from files (robots/*.toml, `--robot PATH.toml`) and the holonomic base: the
registry is the files, unchanged in every number; a bad file is one line and exit 2; a
robot added by a file alone runs; the holonomic plant and input Jacobian are exact."""

import dataclasses
import hashlib
import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.run.plant import Plant
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario
from mmbench.methods.errors import OutOfDomain
from mmbench.methods.lm_net.geometry import paper_geometry
from mmbench.robots import ROBOTS, RobotFileError, resolve_spec
from mmbench.robots.kinematics import base_motion, omni_arc, unicycle_arc
from mmbench.robots.model import Robot, load_robot
from mmbench.robots.spec import BASE_TYPES
from mmbench.robots.spec_file import read_robot_file

ROBOT_DIR = Path(__file__).resolve().parents[3] / "robots"
PAPER_URDF = ROBOT_DIR / "paper_mm.urdf"
HOLONOMIC = sorted(n for n, s in ROBOTS.items() if s.base == "holonomic")


def bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mmbench.bench", *args], capture_output=True, text=True, timeout=300
    )


# --- the registry is the files ------------------------------------------------------


def test_every_robot_file_is_registered_under_its_file_name():
    files = sorted(p.stem for p in ROBOT_DIR.glob("*.toml"))
    assert files == sorted(ROBOTS) and list(ROBOTS) == sorted(ROBOTS)
    for name, spec in ROBOTS.items():
        assert spec.source == ROBOT_DIR / f"{name}.toml" and len(spec.sha256) == 64
        assert spec.base in BASE_TYPES


def test_the_registered_robots_keep_their_numbers():
    """paper_mm and tiago as the RobotSpec literals they were before they became files."""
    paper, tiago = ROBOTS["paper_mm"], ROBOTS["tiago"]
    assert (paper.urdf, paper.ee_frame, paper.base) == (PAPER_URDF, "ee_link", "diff_drive")
    assert paper.joints == ("theta1", "theta2", "theta3")
    assert paper.home == (0.2, 0.9273, -0.9273) and paper.locked == ()
    assert (paper.base_limits.v_max, paper.base_limits.omega_max) == (1.0, 2.0)
    assert tiago.urdf.name == "tiago_no_hand.urdf" and tiago.urdf.is_file()
    assert (
        tiago.urdf.parent.name == "robots" and tiago.urdf.parent.parent.name == "tiago_description"
    )
    assert (tiago.ee_frame, tiago.base, tiago.locked) == ("arm_tool_link", "diff_drive", ())
    assert tiago.joints == ("torso_lift_joint", *(f"arm_{i}_joint" for i in range(1, 8)))
    assert tiago.home == (0.15, 0.2, -1.34, -0.2, 1.94, -1.57, 1.37, 0.0)
    assert (tiago.base_limits.v_max, tiago.base_limits.omega_max) == (1.0, 1.0)
    np.testing.assert_array_equal(load_robot("paper_mm").limits.u_upper, [1, 2, 2, 2, 2])


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_bench_list_shows_base_type_and_dof(name, capsys):
    assert main(["list"]) == 0
    robots = capsys.readouterr().out.split("robots:\n")[1].splitlines()
    line = next(x for x in robots if x.split()[0] == name)
    spec = ROBOTS[name]
    nb = BASE_TYPES[spec.base]
    assert line.split()[1] == spec.base
    assert f"{nb + len(spec.joints)} DOF ({nb} base + {len(spec.joints)} arm)" in line


# --- the holonomic plant and input Jacobian -----------------------------------------


def test_omni_arc_against_a_hand_computation():
    """Body velocity (vx, vy) = (1, 1) m/s turning at pi/2 rad/s for 1 s from the origin:
    vx alone sweeps a quarter circle of radius r = 2/pi to (r, r); vy alone, whose world
    velocity is (-sin wt, cos wt), to (-r, r); together (0, 2r), heading pi/2."""
    r = 2 / math.pi
    np.testing.assert_allclose(
        omni_arc(0, 0, 0, 1, 0, math.pi / 2, 1), [r, r, math.pi / 2], atol=1e-15
    )
    np.testing.assert_allclose(
        omni_arc(0, 0, 0, 0, 1, math.pi / 2, 1), [-r, r, math.pi / 2], atol=1e-15
    )
    np.testing.assert_allclose(
        omni_arc(0, 0, 0, 1, 1, math.pi / 2, 1), [0, 2 * r, math.pi / 2], atol=1e-15
    )
    # no turn: straight along the rotated body velocity, from heading pi/6
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    np.testing.assert_allclose(
        omni_arc(1, 2, math.pi / 6, 0.5, -0.2, 0.0, 0.1),
        [1 + 0.1 * (0.5 * c + 0.2 * s), 2 + 0.1 * (0.5 * s - 0.2 * c), math.pi / 6],
        atol=1e-15,
    )


def test_omni_arc_is_the_integral_of_the_body_velocity():
    """Against a fine midpoint-rule integration, and equal to the unicycle without vy."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, y, phi, vx, vy, w = rng.uniform(-2, 2, 6)
        dt, n = 0.3, 20000
        t = (np.arange(n) + 0.5) * dt / n
        ang = phi + w * t
        ref = [
            x + np.sum(np.cos(ang) * vx - np.sin(ang) * vy) * dt / n,
            y + np.sum(np.sin(ang) * vx + np.cos(ang) * vy) * dt / n,
            phi + w * dt,
        ]
        np.testing.assert_allclose(omni_arc(x, y, phi, vx, vy, w, dt), ref, atol=1e-9)
        np.testing.assert_allclose(
            omni_arc(x, y, phi, vx, 0, w, dt), unicycle_arc(x, y, phi, vx, w, dt), atol=1e-15
        )


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_input_jacobian_matches_finite_differences_through_the_plant(name):
    """J maps u (diff drive: v, omega; holonomic: vx, vy, omega; then arm rates) to the
    end-effector velocity: central differences of Pinocchio's forward kinematics of the
    state the plant's exact base motion reaches."""
    robot = load_robot(name)
    nb = robot.n_base
    rng = np.random.default_rng(1)
    lim = robot.limits
    s = np.concatenate([[0.3, -0.2, 0.4], rng.uniform(lim.q_lower, lim.q_upper)])
    _, J = robot.ee_position_jacobian(s)
    assert J.shape == (3, robot.nu)
    h = 1e-6
    for i in range(robot.nu):
        u = np.zeros(robot.nu)
        u[i] = 1.0

        def moved(sign: float, u: np.ndarray = u) -> np.ndarray:
            base = base_motion(robot.base, s, sign * h * u, 1.0)
            return robot.ee_position(np.concatenate([base, s[3:] + sign * h * u[nb:]]))

        np.testing.assert_allclose((moved(1) - moved(-1)) / (2 * h), J[:, i], atol=1e-7)


@pytest.mark.parametrize("name", HOLONOMIC)
def test_holonomic_plant_moves_sideways_and_saturates_each_base_input(name):
    robot = load_robot(name)
    plant = Plant(robot.limits)
    s = robot.state([1.0, 2.0, math.pi / 2], robot.home)
    u = np.zeros(robot.nu)
    u[1] = 0.5  # vy: sideways in the base frame is -x in the world at heading pi/2
    out = plant.step(s, u, 0.1)
    np.testing.assert_allclose(out.state[:3], [0.95, 2.0, math.pi / 2], atol=1e-15)
    u[:3] = [50.0, -50.0, 50.0]
    out = plant.step(s, u, 0.1)
    np.testing.assert_array_equal(out.u_applied[:3], robot.limits.u_upper[:3] * [1, -1, 1])
    assert out.input_saturated[:3].all() and not out.input_saturated[3:].any()


@pytest.mark.parametrize("name", HOLONOMIC)
def test_lm_net_is_out_of_domain_on_a_holonomic_base(name):
    with pytest.raises(
        OutOfDomain, match="a holonomic base .robot .*: the operation network is the paper"
    ):
        paper_geometry(load_robot(name))


# --- robot files: validation and a robot added by a file alone ----------------------

GOOD = """name = "my_omni"
description = "a test robot"
urdf = "{urdf}"
ee_frame = "ee_link"
base = "holonomic"
joints = ["theta1", "theta2", "theta3"]
home = [0.2, 0.9273, -0.9273]

[base_limits]
v_max = 0.8
vy_max = 0.5
omega_max = 1.5
"""


def _write(tmp_path: Path, text: str | None = None, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    urdf = os.path.relpath(PAPER_URDF, tmp_path)  # the format's relative path
    path.write_text((text or GOOD).replace("{urdf}", urdf))
    return path


@pytest.mark.slow
def test_a_robot_added_by_a_file_alone_runs(tmp_path):
    """No code: a new TOML in tmp_path, run by `--robot PATH.toml`; its rows carry its
    name, runs.meta.json its file's SHA-256, and the plant keeps its own limits."""
    path = _write(tmp_path)
    assert "my_omni" not in ROBOTS
    out = tmp_path / "out"
    r = bench(
        "run",
        "--method",
        "qp_ik,lm_net",
        "--scenario",
        "line_holonomic",
        "--robot",
        str(path),
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    rows = pd.read_csv(out / "runs.csv").set_index("method")
    assert set(rows["robot"]) == {"my_omni"}
    assert rows.loc["qp_ik", "status"] == "ok" and bool(rows.loc["qp_ik", "success"])
    assert rows.loc["qp_ik", "rms_error_m"] < 1e-3
    assert rows.loc["lm_net", "status"] == "error"
    assert "holonomic base" in rows.loc["lm_net", "message"]
    meta = json.loads((out / "runs.meta.json").read_text())
    assert meta["robots"]["my_omni"]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    spec = resolve_spec(str(path))
    assert spec.base_limits.bounds("holonomic") == (0.8, 0.5, 1.5)
    np.testing.assert_array_equal(Robot(spec).limits.u_upper[:3], [0.8, 0.5, 1.5])


def _edit(key: str, value: str) -> str:
    """GOOD with `key = ...` replaced by `key = value` (value None: the line removed)."""
    lines = []
    for line in GOOD.splitlines():
        if line.split(" = ")[0] == key:
            if value is not None:
                lines.append(f"{key} = {value}")
        else:
            lines.append(line)
    return "\n".join(lines) + "\n"


BAD_FILES = [
    # (the file's text, fragments of the one line)
    (_edit("base", '"tracked"'), ["base = 'tracked'", "allowed: diff_drive, holonomic"]),
    (_edit("name", '"My Robot"'), ["name = 'My Robot'", "must match [a-z0-9_]{1,64}"]),
    (_edit("urdf", '"nowhere.urdf"'), ["urdf = 'nowhere.urdf'", "no such file"]),
    (_edit("urdf", '"erd:nope/robots/nope.urdf"'), ["urdf = 'erd:nope", "example-robot-data"]),
    (_edit("ee_frame", '"hand"'), ["ee_frame = 'hand'", "no such frame"]),
    (_edit("joints", '["theta1", "elbow"]'), ["home = [", "must be a list of 2 numbers"]),
    (_edit("home", "[0.2, 0.9]"), ["home = [0.2, 0.9]", "must be a list of 3 numbers"]),
    (_edit("home", "[0.2, 9.0, -0.9]"), ["home[1] = 9", "outside joint 'theta2'"]),
    (_edit("home", '[0.2, "x", -0.9]'), ["home[1] = 'x'", "must be a number"]),
    (_edit("joints", '["theta1", "theta2", "elbow"]'), ["joints[2] = 'elbow'", "no such joint"]),
    (_edit("joints", '["theta2", "theta1", "theta3"]'), ["joints must be listed in the URDF"]),
    (_edit("v_max", "-1.0"), ["base_limits.v_max = -1.0", "(0, 100]"]),
    (_edit("omega_max", "nan"), ["base_limits.omega_max = nan", "finite"]),
    (_edit("omega_max", None), ["base_limits.omega_max = None", "required key is missing"]),
    (_edit("ee_frame", None), ["ee_frame = None", "required key is missing"]),
    (GOOD + "colour = 'red'\n", ["base_limits.colour = 'red'", "unknown key (allowed:"]),
    ("wheels = 4\n" + GOOD, ["wheels = 4", "unknown key (allowed:"]),
    (GOOD + "[lock]\ntheta1 = 0.0\n", ["lock.theta1 = 0.0", "controlled joint"]),
    (GOOD + "[lock]\nknee = 0.0\n", ["lock.knee", "no such joint"]),
    (_edit("base", '"diff_drive"'), ["base_limits.vy_max = 0.5", "unknown key"]),
    (_edit("name", '"paper_mm"'), ["name = 'paper_mm'", "a registered robot's name"]),
    ("name = [", ["not valid TOML"]),
]


@pytest.mark.parametrize("text,fragments", BAD_FILES)
def test_a_bad_robot_file_is_one_line_naming_file_key_value_and_exit_2(
    tmp_path, capsys, text, fragments
):
    path = _write(tmp_path, text)
    code = main(
        [
            "run",
            "--method",
            "qp_ik",
            "--scenario",
            "line",
            "--robot",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("bench: error: "), err
    assert str(path) in err, err
    for f in fragments:
        assert f in err, err
    assert not (tmp_path / "out" / "runs.csv").exists()


def test_robot_file_errors_keep_the_evidence(tmp_path):
    path = _write(tmp_path, _edit("base", '"tracked"'))
    with pytest.raises(RobotFileError) as info:
        read_robot_file(path)
    assert (info.value.path, info.value.key, info.value.value) == (
        str(path.resolve()),
        "base",
        "tracked",
    )


def test_a_missing_robot_file_and_the_perf_command(tmp_path, capsys):
    missing = tmp_path / "none.toml"
    assert main(["run", "--method", "qp_ik", "--scenario", "line", "--robot", str(missing)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(missing) in err and "cannot read" in err
    assert main(["perf", "--robot", str(missing), "--out", str(tmp_path)]) == 2
    assert str(missing) in capsys.readouterr().err


def test_the_robot_file_format_documented_parses():
    """The example at the top of robots/spec_file.py is a valid document for its keys."""
    from mmbench.robots import spec_file

    doc = spec_file.__doc__.split("```toml\n")[1].split("```")[0]
    parsed = tomllib.loads(doc)
    assert set(parsed) <= spec_file._TOP and spec_file._REQUIRED <= set(parsed)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_traces_name_every_input_of_the_robots_base(name):
    """One u_ and one applied_ column per input, named for the base type."""
    short = dataclasses.replace(load_scenario("line_holonomic"), duration=0.05)
    res = run("pinv_nullspace", short, robot_name=name)
    robot = load_robot(name)
    base = ("u_vx", "u_vy", "u_omega") if robot.base == "holonomic" else ("u_v", "u_omega")
    u_cols = [c for c in res.trace.columns if c.startswith("u_")]
    assert u_cols == [*base, *(f"u_{j}" for j in robot.joint_names)]
    assert len([c for c in res.trace.columns if c.startswith("applied_")]) == robot.nu


@pytest.mark.parametrize(
    "method",
    [pytest.param("nmpc_ms", marks=pytest.mark.slow), "pink_ik", "pinv_nullspace", "qp_ik"],
)
def test_the_holonomic_robot_tracks_the_paper_line_moving_sideways(method):
    """Issue 14: these track line_holonomic to <= 1 mm RMS, and it is not the diff-drive
    run again: they use vy."""
    res = run(method, load_scenario("line_holonomic"))
    assert res.row["status"] == "ok" and res.row["rms_error_m"] <= 1e-3
    assert res.trace["applied_vy"].abs().max() > 0.01


def test_a_continuous_joint_locks_at_its_angle():
    """The PR2's forearm roll is continuous (cos, sin in Pinocchio): `[lock]` sets its angle."""
    spec = ROBOTS["pr2"]
    robot = Robot(spec)
    s = robot.state([0.0, 0.0, 0.0], robot.home)
    at = {
        v: Robot(dataclasses.replace(spec, locked=(*spec.locked, ("r_forearm_roll_joint", v))))
        for v in (0.0, 1.0)
    }
    np.testing.assert_allclose(at[0.0].ee_position(s), robot.ee_position(s), atol=1e-15)
    assert np.linalg.norm(at[1.0].ee_position(s) - robot.ee_position(s)) > 0.01
