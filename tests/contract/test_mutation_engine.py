"""The mutation check's engine (tests/mutation/engine.py) on a tiny fake checkout: stale
text is refused, a real bug is caught, a change that alters nothing is not, and the
scratch copy is what the tests import."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.mutation import engine
from tests.mutation.engine import Mutation, StaleMutation
from tests.mutation.mutations import MUTATIONS

THING = """def double(x):
    # twice x
    return 2 * x
"""
TEST = """from mmbench.bench.thing import double


def test_double():
    assert double(2) == 4
"""


@pytest.fixture
def fake_root(tmp_path: Path) -> Path:
    """A checkout with one source file, bench/thing.py, and one test of it."""
    root = tmp_path / "checkout"
    for layer in engine.LAYERS:
        (root / layer).mkdir(parents=True)
        (root / layer / "__init__.py").write_text("")
    (root / "bench" / "thing.py").write_text(THING)
    (root / "tests").mkdir()
    (root / "tests" / "test_thing.py").write_text(TEST)
    return root


def mutation(old: str, new: str, tests: tuple[str, ...] = ("tests/test_thing.py",)) -> Mutation:
    return Mutation("m", "bench/thing.py", old, new, tests, "a test mutation")


@pytest.mark.parametrize("old", ["not in the file", "x"])  # 0 times, several times
def test_text_that_is_not_there_exactly_once_is_stale(fake_root, tmp_path, old):
    tree = engine.scratch_copy(tmp_path / "tree", fake_root)
    with pytest.raises(StaleMutation, match="times, not once"):
        engine.apply(mutation(old, "y"), tree)
    with pytest.raises(StaleMutation):
        engine.check_source(mutation(old, "y"), fake_root)
    assert (tree / "mmbench" / "bench" / "thing.py").read_text() == THING  # untouched
    outcome = engine.run_one(mutation(old, "y"), root=fake_root)
    assert outcome.status == engine.STALE and not outcome.acceptable


@pytest.mark.slow
def test_a_real_bug_is_caught_and_names_the_failing_test(fake_root):
    outcome = engine.run_one(mutation("return 2 * x", "return 3 * x"), root=fake_root)
    assert outcome.status == engine.CAUGHT, outcome.detail
    assert outcome.failed_tests == ("tests/test_thing.py::test_double",)
    assert (fake_root / "bench" / "thing.py").read_text() == THING  # only the copy changed


@pytest.mark.slow
def test_a_change_that_alters_nothing_survives(fake_root):
    m = mutation("# twice x", "# x, twice")
    outcome = engine.run_one(m, root=fake_root)
    assert outcome.status == engine.SURVIVED and not outcome.acceptable
    marked = Mutation(m.name, m.path, m.old, m.new, m.tests, m.what, equivalent="a comment")
    assert engine.run_one(marked, root=fake_root).acceptable


@pytest.mark.slow
def test_a_hanging_mutant_is_caught_by_the_timeout(fake_root):
    m = mutation("return 2 * x", "while True:\n        pass")
    outcome = engine.run_one(m, timeout=3.0, root=fake_root)
    assert outcome.status == engine.CAUGHT


@pytest.mark.slow
def test_a_selection_that_names_no_test_is_broken_not_caught(fake_root):
    m = mutation("return 2 * x", "return 3 * x", ("tests/test_thing.py::test_nope",))
    outcome = engine.run_one(m, root=fake_root)
    assert outcome.status == engine.BROKEN and "exit 4" in outcome.detail


def test_a_k_expression_runs_in_its_own_call():
    calls = engine.pytest_calls(("tests/a.py::t", "-k b and c", "tests/d.py"))
    assert calls == [["tests/a.py::t", "tests/d.py"], ["tests", "-k", "b and c"]]
    with pytest.raises(ValueError, match="at most one -k"):
        Mutation("m", "bench/thing.py", "a", "b", ("-k a", "-k b"), "two")


def test_the_scratch_copy_shadows_the_installed_package(tmp_path):
    tree = engine.scratch_copy(tmp_path / "tree")
    out = subprocess.run(
        [sys.executable, "-c", "import mmbench.bench.run.plant as p; print(p.__file__)"],
        env={"PYTHONPATH": str(tree), "PATH": ""},
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert Path(out).is_relative_to(tree)


def test_the_mutation_list_is_named_uniquely_and_applies_to_the_checkout():
    names = [m.name for m in MUTATIONS]
    assert len(names) == len(set(names)) and len(names) >= 20
    for m in MUTATIONS:
        engine.check_source(m)  # StaleMutation if the source moved on
        assert not m.path.startswith("tests/"), f"{m.name}: mutate the source, not the tests"
