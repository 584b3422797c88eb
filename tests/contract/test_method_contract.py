"""Every registered method keeps the `Method` contract: `bench check`'s clauses
(bench/run/check.py, docs/check.md), one test per method; and a method refuses, with
`OutOfDomain`, the base types it does not claim."""

from __future__ import annotations

import pytest

from mmbench.bench.run.check import CLAUSES, check_method
from mmbench.bench.run.check_runs import CASES, DURATION_S, short
from mmbench.bench.run.single import run
from mmbench.methods.registry import METHODS, availability, method_class
from mmbench.robots.model import load_robot

# a method whose clauses cannot all be checked, by design: exactly these, and why
NOT_CHECKABLE = {
    "lm_net_paper": (
        {"command", "timing"},
        "the paper's rule as printed diverges at step 0 (its baseline): no command to "
        "check, no step to time",
    ),
}
# whose check takes more than ~5 s on the shared 2-core machine (measured 2026-12-22:
# nmpc_ms 12 s, nmpc_ipopt 17 s, nmpc 5 s; the others 0.3-1.1 s)
SLOW = {"nmpc_ms", "nmpc_ipopt", "nmpc"}


def _param(name: str):
    return pytest.param(name, marks=pytest.mark.slow) if name in SLOW else name


@pytest.mark.parametrize("method", [_param(m) for m in sorted(METHODS)])
def test_a_registered_method_keeps_the_contract(method):
    why = availability()[method]
    if why is not None:
        pytest.skip(why)
    report = check_method(method)
    shown = "\n".join(v.line() for v in report.verdicts)
    assert [v.clause for v in report.verdicts] == [c.name for c in CLAUSES]
    expected, reason = NOT_CHECKABLE.get(method, (set(), ""))
    assert report.passed, shown
    skipped = {v.clause for v in report.verdicts if v.passed is None}
    assert skipped == expected, f"{shown}\n(expected not checkable: {sorted(expected)} {reason})"


def test_the_uncheckable_clauses_name_registered_methods_and_clauses():
    names = {c.name for c in CLAUSES}
    for method, (clauses, _) in NOT_CHECKABLE.items():
        assert method in METHODS and clauses <= names, method
    assert SLOW <= set(METHODS)


def test_a_method_refuses_the_base_types_it_does_not_claim():
    """A base left out of `Method.base_types` is one the method cannot drive: its run
    there ends at reset with `OutOfDomain` (the claim is not too narrow)."""
    available = [m for m, why in availability().items() if why is None and m in METHODS]
    refused = []
    for method in available:
        for base in sorted(set(CASES) - set(method_class(method).base_types)):
            case = CASES[base]
            row = run(method, short(case.scenario, load_robot(case.robot), DURATION_S)).row
            assert row["status"] == "error" and row["steps"] == 0, (method, base, row["message"])
            assert row["message"].startswith("out of domain: "), (method, base, row["message"])
            refused.append((method, base))
    assert {m for m, _ in refused} >= {"lm_net", "lm_net_local", "lm_net_paper"} & set(available)
