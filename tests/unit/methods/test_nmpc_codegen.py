"""The nmpc family compiled (`common.codegen`): the same rows as CasADi's virtual machine, a cache
that loads the second time, a one-line note and the virtual machine where no compiler
exists or it fails, and a step bounded in iterations and wall time."""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import initial_state
from mmbench.bench.store.schema import TIMING
from mmbench.bench.store.traces import MEASURED
from mmbench.methods.common import codegen
from mmbench.methods.nmpc import piqp_step
from mmbench.methods.nmpc.solver import QP_OPTIONS
from mmbench.methods.registry import make_method
from mmbench.robots.model import load_robot
from tests.helpers import scenario_slice


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(codegen.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def _reset(name: str, sc, **settings):
    robot = load_robot(sc.robot)
    method = make_method(name, settings)
    method.reset(robot, sc.task(), initial_state(sc, robot))
    return method


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["nmpc_ms", "nmpc_ipopt", "nmpc"])
def test_compiled_rows_equal_the_virtual_machine_rows(variant):
    """On the user's cache (the compile into an empty one is the next test's): the
    method's libraries compiled or loaded, never the virtual machine's fallback."""
    sc = scenario_slice("obstacle", 1.5)
    method = _reset(variant, sc, codegen=True)
    assert method.codegen is not None and (method.codegen.compiled or method.codegen.loaded)
    compiled = run(variant, sc, overrides={"codegen": "true"})
    vm = run(variant, sc, overrides={"codegen": "false"})
    skip = {*TIMING, "run_id", "settings", "created_utc"}  # settings: codegen true / false

    def cells(row):
        return {k: str(v) for k, v in row.items() if k not in skip}

    assert cells(compiled.row) == cells(vm.row)
    pd.testing.assert_frame_equal(
        compiled.trace.drop(columns=list(MEASURED)), vm.trace.drop(columns=list(MEASURED))
    )


@pytest.mark.slow
def test_second_reset_loads_from_the_cache_and_instances_share_a_library(cache):
    first = _reset("nmpc_ms", scenario_slice("obstacle", 0.2))
    # two libraries: sqpmethod's functions, and the step's own (the PIQP retry's QP
    # data among them)
    assert len(first.codegen.compiled) == 2 and not first.codegen.loaded
    assert len(list(cache.glob("nmpc_nlp_sqp_*.so"))) == 1
    # the obstacle is a parameter: another obstacle, the same compiled problem
    sc = scenario_slice("obstacle", 0.2)
    moved = dataclasses.replace(
        sc.obstacles[0], center=tuple(c + 0.05 for c in sc.obstacles[0].center)
    )
    second = _reset("nmpc_ms", dataclasses.replace(sc, obstacles=(moved,)))
    assert second.codegen.loaded and not second.codegen.compiled


def test_no_compiler_is_one_line_and_the_virtual_machine(cache, monkeypatch, capsys):
    monkeypatch.setattr(codegen, "compiler", lambda: None)
    monkeypatch.setattr(codegen, "_NOTED", set())
    method = _reset("nmpc_ms", scenario_slice("line", 0.1))
    err = capsys.readouterr().err.strip().splitlines()
    assert method.codegen is None and not any(cache.glob("*"))
    assert len(err) == 1 and "no C compiler found" in err[0]


def test_a_failing_compiler_falls_back_with_its_message(cache, monkeypatch, capsys):
    monkeypatch.setattr(codegen, "FLAGS", ("-fno-such-flag-mmbench", "-shared"))
    monkeypatch.setattr(codegen, "_NOTED", set())
    method = _reset("nmpc_ms", scenario_slice("line", 0.1))
    err = capsys.readouterr().err.strip().splitlines()
    assert method.codegen is None
    assert len(err) == 1 and "failed on" in err[0] and "no-such-flag" in err[0]


def test_an_unwritable_cache_falls_back_with_its_message(tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(codegen.CACHE_ENV, str(blocker / "cache"))
    monkeypatch.setattr(codegen, "_NOTED", set())
    method = _reset("nmpc_ms", scenario_slice("line", 0.1))
    err = capsys.readouterr().err.strip().splitlines()
    assert method.codegen is None
    assert len(err) == 1 and "not compiled into" in err[0]


def test_every_inner_solver_has_an_iteration_limit():
    assert QP_OPTIONS["qrqp"]["max_iter"] <= 100
    assert piqp_step.MAX_ITER <= 100  # PIQP's own default: 250


@pytest.mark.slow
def test_a_step_past_its_wall_time_limit_falls_back_and_is_counted():
    """IPOPT given 1e-9 control periods stops at its max_wall_time: every step falls back
    (the shifted plan), counted, and max_failures of them end the run.  The user's own
    cache (an empty one cost this test a 25 s compile; the compile is tested above)."""
    result = run("nmpc_ipopt", scenario_slice("line", 0.5), overrides={"step_limit": "1e-9"})
    row, trace = result.row, result.trace
    assert row["status"] == "solver_failure" and row["fallback_steps"] == row["steps"]
    assert (trace["info_timed_out"].dropna() == 1.0).all()
    assert "Maximum_WallTime_Exceeded" in row["message"]
