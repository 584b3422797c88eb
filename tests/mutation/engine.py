"""Apply one source mutation to a scratch copy of the package and run the tests that
should catch it.  A mutation is caught when those tests fail; a mutation whose text is
no longer in the source is an error, so the list cannot go stale silently."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LAYERS = ("bench", "methods", "robots")
NAME = re.compile(r"^[a-z0-9_]+$")
# a hung mutant is caught, but must not eat the CI budget waiting for it [s]
TIMEOUT_S = 240.0

# outcome statuses
CAUGHT = "caught"
SURVIVED = "survived"
STALE = "stale"  # the mutation's text is not (once) in its file
BROKEN = "broken"  # pytest could not run the selection: a wrong node id, no tests, ...


@dataclass(frozen=True)
class Mutation:
    """One deliberate bug.

    Attributes:
        name: Short id, [a-z0-9_]+.
        path: Source file, relative to the repository root.
        old: Text that occurs exactly once in that file.
        new: What it becomes.
        tests: pytest node ids, and at most one `-k` expression (a string starting with
            "-k "), that must fail with the mutation in place.  Node ids run in one
            pytest call; the `-k` expression in its own, over tests/.
        what: One line: the bug, as a reviewer would describe it.
        equivalent: Why the mutation cannot change any observable behaviour ("" if it
            can, which is nearly always): such a mutation may survive without failing
            the check.
    """

    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    what: str
    equivalent: str = ""

    def __post_init__(self) -> None:
        if not NAME.match(self.name):
            raise ValueError(f"mutation name {self.name!r}: use [a-z0-9_]+")
        if self.old == self.new:
            raise ValueError(f"{self.name}: old and new are the same text")
        if not self.tests:
            raise ValueError(f"{self.name}: no tests to catch it")
        if sum(t.startswith("-k ") for t in self.tests) > 1:
            raise ValueError(f"{self.name}: at most one -k expression (pytest keeps the last)")


@dataclass(frozen=True)
class Outcome:
    """What running a mutation's tests gave.

    Attributes:
        status: CAUGHT, SURVIVED, STALE or BROKEN.
        failed_tests: Node ids that failed (or errored) with the mutation in place.
        seconds: Wall time, copy and pytest included [s].
        detail: For STALE and BROKEN, why (the end of pytest's output for BROKEN).
    """

    mutation: Mutation
    status: str
    failed_tests: tuple[str, ...]
    seconds: float
    detail: str = ""

    @property
    def caught(self) -> bool:
        return self.status == CAUGHT

    @property
    def acceptable(self) -> bool:
        """Caught, or survived with a stated reason why it is equivalent."""
        return self.caught or (self.status == SURVIVED and bool(self.mutation.equivalent))


class StaleMutation(RuntimeError):
    """A mutation's text is not (exactly once) in its file: the list needs updating."""


def scratch_copy(dest: Path, root: Path = ROOT) -> Path:
    """The package (as `mmbench/`) and the tests of the checkout at `root`, copied under
    `dest`; returns `dest`."""
    pkg = dest / "mmbench"
    pkg.mkdir(parents=True)
    # a regular package here, so it shadows the editable install on sys.path
    (pkg / "__init__.py").write_text("")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for layer in LAYERS:
        shutil.copytree(root / layer, pkg / layer, ignore=ignore)
    shutil.copytree(root / "tests", dest / "tests", ignore=ignore)
    return dest


def source_file(mutation: Mutation, tree: Path) -> Path:
    """Where the mutation's file is in a tree laid out as `scratch_copy` lays it out."""
    rel = Path(mutation.path)
    return tree / "mmbench" / rel if rel.parts[0] in LAYERS else tree / rel


def check_text(mutation: Mutation, text: str) -> None:
    """`StaleMutation` unless `mutation.old` occurs exactly once in `text`."""
    count = text.count(mutation.old)
    if count != 1:
        raise StaleMutation(
            f"{mutation.name}: {mutation.path} holds its text {count} times, not once"
        )


def check_source(mutation: Mutation, root: Path = ROOT) -> None:
    """`StaleMutation` unless the mutation applies to the file of the checkout at `root`."""
    path = root / mutation.path
    if not path.is_file():
        raise StaleMutation(f"{mutation.name}: {mutation.path} does not exist")
    check_text(mutation, path.read_text(encoding="utf-8"))


def apply(mutation: Mutation, tree: Path) -> Path:
    """Write the mutated file into the scratch `tree`; returns the file."""
    target = source_file(mutation, tree)
    if not target.is_file():
        raise StaleMutation(f"{mutation.name}: {mutation.path} does not exist")
    text = target.read_text(encoding="utf-8")
    check_text(mutation, text)
    target.write_text(text.replace(mutation.old, mutation.new), encoding="utf-8")
    return target


def pytest_calls(tests: tuple[str, ...]) -> list[list[str]]:
    """The pytest argument lists for a selection: the node ids together, a `-k`
    expression on its own over tests/ (it would filter the node ids too)."""
    ids = [t for t in tests if not t.startswith("-k ")]
    calls = [ids] if ids else []
    calls += [["tests", "-k", t[3:]] for t in tests if t.startswith("-k ")]
    return calls


@dataclass(frozen=True)
class PytestResult:
    """One pytest call in a scratch tree: its exit code, failed node ids and output."""

    code: int
    failed: tuple[str, ...]
    output: str
    timed_out: bool = False


def run_pytest(tree: Path, args: list[str], timeout: float = TIMEOUT_S) -> PytestResult:
    """pytest on `args` with the scratch `tree` first on the path (its `mmbench` shadows
    the editable install), one BLAS thread (two mutants share two cores)."""
    env = {
        **os.environ,
        "PYTHONPATH": str(tree),
        "MPLBACKEND": "Agg",
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
    }
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "-rfE",
        "--tb=line",
        "-p",
        "no:cacheprovider",
        "-o",
        "addopts=",
        "--rootdir",
        str(tree),
        *args,
    ]
    try:
        proc = subprocess.run(
            cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return PytestResult(1, (), f"timeout after {timeout:g} s", timed_out=True)
    out = proc.stdout + proc.stderr
    failed = tuple(
        line.split(" ", 1)[1].split(" - ")[0]
        for line in proc.stdout.splitlines()
        if line.startswith(("FAILED ", "ERROR "))
    )
    return PytestResult(proc.returncode, failed, out)


def _judge(results: list[PytestResult]) -> tuple[str, tuple[str, ...], str]:
    """Status, failed tests and detail from the pytest calls of one mutation."""
    failed = tuple(t for r in results for t in r.failed)
    # exit 1: tests failed (or a timeout: a mutant that hangs the tests is caught)
    if any(r.timed_out or (r.code == 1 and r.failed) for r in results):
        return CAUGHT, failed or ("(timeout)",), ""
    # 0: passed; 5: nothing collected, 2-4: interrupted, usage or internal error
    bad = [r for r in results if r.code != 0]
    if bad:
        tail = "\n".join(bad[0].output.strip().splitlines()[-15:])
        return BROKEN, failed, f"pytest exit {bad[0].code}:\n{tail}"
    return SURVIVED, (), ""


def run_one(mutation: Mutation, timeout: float = TIMEOUT_S, root: Path = ROOT) -> Outcome:
    """Apply `mutation` in a fresh scratch copy of `root` and run its tests there."""
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"mutant_{mutation.name}_") as tmp:
        tree = scratch_copy(Path(tmp), root)
        try:
            apply(mutation, tree)
        except StaleMutation as exc:
            return Outcome(mutation, STALE, (), time.perf_counter() - start, str(exc))
        results = [run_pytest(tree, args, timeout) for args in pytest_calls(mutation.tests)]
    status, failed, detail = _judge(results)
    return Outcome(mutation, status, failed, time.perf_counter() - start, detail)


def run_clean(
    tests: tuple[str, ...], timeout: float = TIMEOUT_S, root: Path = ROOT
) -> PytestResult:
    """Run a selection on an unmutated scratch copy of `root`: a catch means something
    only if these tests pass without the mutation."""
    with tempfile.TemporaryDirectory(prefix="mutant_clean_") as tmp:
        tree = scratch_copy(Path(tmp), root)
        results = [run_pytest(tree, args, timeout) for args in pytest_calls(tests)]
    failed = tuple(t for r in results for t in r.failed)
    code = max((r.code for r in results), default=0)
    return PytestResult(code, failed, "\n".join(r.output for r in results))
