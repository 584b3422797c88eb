"""The paper's headline results as this toolkit reproduces them, pinned within +-5 %.

The paper tracks P1(1, 1, 0.2) -> P2(5, 5, 0.5) with its operation network trained
online by Levenberg-Marquardt (scenario `line`).  More LM iterations per control step
track better; the printed rule (`lm_net_paper`) runs away at once (ERRATA).  The values
were measured on 2026-12-15 with
`bench run --method lm_net --scenario line --set iterations=N` (N = 1, 5, 20) and
`bench run --method lm_net_paper --scenario line,line_min_jerk`; a change of more than
5 % is a change of the reproduced result and must be a reviewed edit here.
"""

from __future__ import annotations

import pytest

from mmbench.bench.run.single import run
from mmbench.bench.scenario.model import load_scenario

# iterations -> RMS tracking error [m] on `line`
LINE_RMS_M = {1: 1.10194e-3, 5: 2.78074e-4, 20: 5.23607e-5}


@pytest.mark.parametrize("iterations", sorted(LINE_RMS_M))
def test_lm_net_line_rms_at_n_iterations(iterations):
    row = run("lm_net", load_scenario("line"), overrides={"iterations": iterations}).row
    assert row["status"] == "ok"
    assert row["rms_error_m"] == pytest.approx(LINE_RMS_M[iterations], rel=0.05)


@pytest.mark.parametrize(("scenario", "step"), [("line", 0), ("line_min_jerk", 1)])
def test_the_printed_rule_diverges_at_its_step(scenario, step):
    row = run("lm_net_paper", load_scenario(scenario)).row
    assert row["status"] == "diverged"
    assert row["diverged_step"] == step and row["steps"] == step
    assert "the learning rule raised E_p" in row["message"]
