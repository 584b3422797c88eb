"""The step time in a row is the wall time of `method.step` alone: what the plant, the
reference or the metrics cost around it never shows up in it."""

from __future__ import annotations

import time

import pytest

from mmbench.bench.run import plant as plant_module
from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario

SLEEP_S = 0.002


@pytest.fixture
def sleeper(fake_methods):
    fake_methods(sleeper="Sleeper")


def _short_line():
    import dataclasses

    sc = load_scenario("line")
    return dataclasses.replace(sc, duration=40 * sc.dt)  # 40 steps, 35 timed


def test_a_slow_plant_is_not_in_the_step_time(sleeper, monkeypatch):
    original = plant_module.Plant.advance  # the runner's step of the plant

    def slow_step(self, s, u, dt):
        time.sleep(SLEEP_S)
        return original(self, s, u, dt)

    monkeypatch.setattr(plant_module.Plant, "advance", slow_step)
    row = run("sleeper", _short_line()).row
    assert row["status"] == "ok" and row["steps"] == 40
    assert row["step_time_median_us"] < 0.25 * SLEEP_S * 1e6


def test_a_slow_forward_kinematics_is_not_in_the_step_time(sleeper, monkeypatch):
    from mmbench.robots.model import Robot

    original = Robot.ee_position

    def slow_fk(self, s):
        time.sleep(SLEEP_S)
        return original(self, s)

    monkeypatch.setattr(Robot, "ee_position", slow_fk)
    row = run("sleeper", _short_line()).row
    assert row["step_time_median_us"] < 0.25 * SLEEP_S * 1e6


def test_a_slow_method_is_in_the_step_time(sleeper):
    row = run("sleeper", _short_line(), overrides={"sleep_ms": SLEEP_S * 1e3}).row
    assert row["step_time_median_us"] >= SLEEP_S * 1e6  # sleep never returns early
