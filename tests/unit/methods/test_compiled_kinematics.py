"""The compiled per-step kinematics (`methods.compiled_kinematics`, `qp_ik.data`): the
input Jacobian equals Pinocchio's on every registered robot, the methods that use it give
the same rows compiled or interpreted, and no compiler is a one-line note."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pandas as pd
import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import initial_state, load_scenario
from mmbench.bench.store.schema import TIMING
from mmbench.bench.store.traces import MEASURED
from mmbench.methods.common import codegen
from mmbench.methods.common.compiled_kinematics import input_jacobian
from mmbench.methods.pinv_data import smallest_eigenvalue_3x3
from mmbench.methods.registry import make_method
from mmbench.robots import robot_names
from mmbench.robots.model import load_robot

# the methods whose step data is one compiled function
COMPILED_STEP = ["lm_net", "pinv_nullspace", "qp_ik", "qp_ik_daqp"]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(codegen.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.mark.parametrize("name", robot_names())
def test_input_jacobian_equals_pinocchio(name):
    robot = load_robot(name)
    s = ca.SX.sym("s", robot.n_state)
    f = ca.Function("pj", [s], list(input_jacobian(robot, s)))
    rng = np.random.default_rng(3)
    lo, hi = robot.limits.q_lower, robot.limits.q_upper
    for _ in range(5):
        state = np.concatenate(
            [rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(lo, hi)]
        )
        p, J = (np.asarray(v) for v in f(state))
        p_pin, J_pin = robot.ee_position_jacobian(state)
        np.testing.assert_allclose(p.ravel(), p_pin, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J, J_pin, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", COMPILED_STEP)
def test_compiled_rows_equal_the_virtual_machine_rows(method, cache):
    sc = dataclasses.replace(load_scenario("obstacle"), duration=2.0)
    compiled = run(method, sc, overrides={"codegen": "true"})
    vm = run(method, sc, overrides={"codegen": "false"})
    assert any(cache.glob("*.so"))
    skip = {*TIMING, "run_id", "settings", "created_utc"}

    def cells(row):
        return {k: str(v) for k, v in row.items() if k not in skip}

    assert cells(compiled.row) == cells(vm.row)
    pd.testing.assert_frame_equal(
        compiled.trace.drop(columns=list(MEASURED)), vm.trace.drop(columns=list(MEASURED))
    )


@pytest.mark.parametrize("method", COMPILED_STEP)
def test_no_compiler_is_one_line_and_the_virtual_machine(method, cache, monkeypatch, capsys):
    monkeypatch.setattr(codegen, "compiler", lambda: None)
    monkeypatch.setattr(codegen, "_NOTED", set())
    sc = load_scenario("line")
    robot = load_robot(sc.robot)
    m = make_method(method)
    m.reset(robot, sc.task(), initial_state(sc, robot))
    err = capsys.readouterr().err.strip().splitlines()
    compiled = m.rule._compiled if method == "lm_net" else m.data
    assert compiled.codegen is None and not any(cache.glob("*"))
    assert len(err) == 1 and "no C compiler found" in err[0]


def test_smallest_eigenvalue_3x3_equals_numpys_down_to_a_singular_matrix():
    M = ca.SX.sym("M", 3, 3)
    f = ca.Function("emin", [M], [smallest_eigenvalue_3x3(M)])
    rng = np.random.default_rng(5)
    for scale in (1.0, 1e-2, 1e-4, 0.0):  # the smallest singular value of a 3 x 6 J
        J = rng.normal(size=(3, 6))
        U, sv, Vt = np.linalg.svd(J, full_matrices=False)
        sv[-1] *= scale
        A = (U * sv) @ Vt @ ((U * sv) @ Vt).T
        want = np.linalg.eigvalsh(A)[0]
        assert float(f(A)) == pytest.approx(want, abs=1e-12 * np.linalg.norm(A))
    assert float(f(np.eye(3) * 2.0)) == 2.0  # three equal eigenvalues: p = 0


@pytest.mark.slow
@pytest.mark.parametrize("method", ["lm_net", "lm_net_local"])
@pytest.mark.parametrize("scenario", ["line", "obstacle"])
def test_lm_net_compiled_loop_gives_the_python_loops_rows(method, scenario, cache, monkeypatch):
    """The compiled training loop against `LmRule.train`'s Python loop, every step."""
    from mmbench.methods.lm_net import learning

    sc = dataclasses.replace(load_scenario(scenario), duration=3.0)
    compiled = run(method, sc)
    monkeypatch.setattr(learning, "CompiledTraining", lambda *args: None)
    python = run(method, sc)
    skip = {*TIMING, "run_id", "created_utc"}
    assert {k: str(v) for k, v in compiled.row.items() if k not in skip} == {
        k: str(v) for k, v in python.row.items() if k not in skip
    }
    pd.testing.assert_frame_equal(
        compiled.trace.drop(columns=list(MEASURED)),
        python.trace.drop(columns=list(MEASURED)),
        check_exact=True,
    )
