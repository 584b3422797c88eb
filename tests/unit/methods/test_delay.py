"""Delay compensation (`methods.common.delay`, the `delay_steps` setting): the state it
predicts is the plant's over the commands in flight; 0 changes nothing; and each method
that has the setting, told the plant's delay, tracks and keeps its margin where without
it the nmpc family does not (docs/methods/nmpc.md, "Delay")."""

from __future__ import annotations

import numpy as np
import pytest

from mmbench.bench.cli.main import main
from mmbench.bench.run.plant import Plant
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario
from mmbench.methods.base import Observation
from mmbench.methods.common.delay import DelayCompensation, check_delay_steps
from mmbench.methods.registry import make_settings, method_class
from mmbench.robots.model import load_robot

DELAYED = ["qp_ik", "qp_ik_daqp", "pinv_nullspace", "nmpc", "nmpc_ms", "nmpc_ipopt"]
SLOW = {"nmpc_ms", "nmpc_ipopt"}  # 10-20 s a run on the shared 2-core machine


@pytest.mark.parametrize("robot_name", ["paper_mm", "paper_mm_holonomic"])
def test_the_prediction_is_the_plant_over_the_commands_in_flight(robot_name):
    robot = load_robot(robot_name)
    rng = np.random.default_rng(3)
    d = DelayCompensation(3, robot, 0.01)
    commands = [rng.uniform(-2, 2, robot.nu) * robot.limits.u_upper for _ in range(3)]
    for u in commands:  # some past their limits: the plant clips them, so must it
        d.sent(u)
    s0 = robot.state([0.3, 0.1, 0.7], np.asarray(robot.limits.q_lower) * 0.5)
    plant, s = Plant(robot.limits), s0
    for u in commands:
        s = plant.step(s, u, 0.01).state
    np.testing.assert_allclose(d.predict(s0), s, rtol=0, atol=1e-12)
    obs = d.ahead(Observation(k=7, t=0.07, state=s0))
    assert obs.k == 7 and obs.t == pytest.approx(0.1)


def test_no_delay_is_the_identity():
    d = DelayCompensation(0, load_robot("paper_mm"), 0.01)
    obs = Observation(k=0, t=0.0, state=np.zeros(6))
    assert d.ahead(obs) is obs
    d.sent(np.ones(5))
    assert not d.queue


@pytest.mark.parametrize("bad", [-1, 1001, 1.5, True])
def test_a_bad_delay_is_refused(bad):
    with pytest.raises(ValueError, match="delay_steps"):
        check_delay_steps(bad)


def test_a_bad_delay_setting_is_one_line_and_exit_2(capsys, tmp_path):
    argv = ["run", "--method", "qp_ik", "--scenario", "line", "--set", "delay_steps=-2"]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "delay_steps" in err and "-2" in err


@pytest.mark.parametrize("method", DELAYED)
def test_every_method_with_the_setting_assumes_no_delay_by_default(method):
    assert method_class(method).Settings().delay_steps == 0
    assert make_settings(method, {"delay_steps": "2"}).delay_steps == 2


@pytest.mark.parametrize(
    "method", [pytest.param(m, marks=pytest.mark.slow) if m in SLOW else m for m in DELAYED]
)
@pytest.mark.parametrize("scenario", ["line_delay", "obstacle_delay"])
def test_told_the_plant_s_delay_a_method_tracks_and_keeps_its_margin(method, scenario):
    sc = load_scenario(scenario)
    assert sc.plant.delay_steps == 2
    row = run(method, sc, overrides={"delay_steps": "2"}).row
    assert row["status"] == "ok" and row["success"], row["success_reason"]
    assert row["tail_tracked_max_error_m"] <= 0.01
    if sc.obstacles:
        assert row["min_obstacle_distance_m"] >= sc.ee_radius - 1e-3
