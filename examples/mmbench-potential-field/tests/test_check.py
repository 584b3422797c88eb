"""PotentialField keeps mmbench's method contract: `bench check potential_field` passes."""

import subprocess
import sys


def test_bench_check_passes():
    done = subprocess.run(
        [sys.executable, "-m", "mmbench.bench", "check", "potential_field"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
