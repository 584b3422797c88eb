"""mypy over the three packages: `python -m tests.typecheck` from the repository's root.

The folders bench/, methods/ and robots/ install as mmbench.bench, mmbench.methods and
mmbench.robots through setuptools' package-dir mapping, which mypy cannot follow. So this
lays out a temporary folder holding an `mmbench/` of three symlinks to them (an implicit
namespace package, as installed) and runs mypy there on the three packages, with the
[tool.mypy] settings of pyproject.toml. Extra arguments go to mypy as they are. It prints
mypy's report, each file named by its path in the repository (bench/run/grid.py, not
mmbench/bench/run/grid.py), and exits with mypy's status (2 when mypy is not installed).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("robots", "methods", "bench")


def _repo_paths(report: str) -> str:
    """mypy's lines name mmbench/bench/x.py: the file is bench/x.py in the repository."""
    lines = report.splitlines(keepends=True)
    for i, line in enumerate(lines):
        for name in PACKAGES:
            if line.startswith(f"mmbench/{name}/"):
                lines[i] = line[len("mmbench/") :]
    return "".join(lines)


def main(argv: list[str] | None = None) -> int:
    try:
        from mypy import api
    except ImportError as exc:
        print(f"typecheck: mypy is not installed (pip install -e '.[dev]'): {exc}", file=sys.stderr)
        return 2
    extra = list(sys.argv[1:] if argv is None else argv)
    start = time.perf_counter()
    old_cwd = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="mmbench-mypy-") as tmp:
        pkg = Path(tmp) / "mmbench"
        pkg.mkdir()
        for name in PACKAGES:
            (pkg / name).symlink_to(ROOT / name, target_is_directory=True)
        args = [
            "--config-file",
            str(ROOT / "pyproject.toml"),
            "--namespace-packages",
            "--explicit-package-bases",
            "--cache-dir",
            str(Path(tmp) / ".mypy_cache"),
        ]
        for name in PACKAGES:
            args += ["-p", f"mmbench.{name}"]
        os.chdir(tmp)  # mypy finds `mmbench` from the working folder
        try:
            stdout, stderr, status = api.run(args + extra)
        finally:
            os.chdir(old_cwd)
    sys.stdout.write(_repo_paths(stdout))
    sys.stdout.flush()  # the report before the lines on stderr
    sys.stderr.write(stderr)
    print(f"typecheck: mypy took {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
