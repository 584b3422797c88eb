"""docs/your_method.md runs: every ```bash block of the page, in order, in a temporary
folder, as a reader would type them, so the tutorial cannot rot.

The reader's environment is a fresh virtual environment that sees this one's packages
(mmbench among them) and has its own pip and `bench`: `pip install -e my-ctrl` there
installs the new package into it alone, never into the environment the tests run in.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PAGE = REPO / "docs" / "your_method.md"
BLOCK = re.compile(r"^```bash\n(.*?)^```", re.M | re.S)


def command_blocks(text: str) -> list[str]:
    return BLOCK.findall(text)


def test_the_page_has_the_commands_the_issue_asks_for():
    script = "\n".join(command_blocks(PAGE.read_text()))
    for needed in (
        "bench new method",
        "pip install -e",
        "bench check",
        "bench run",
        "bench report",
    ):
        assert needed in script, needed


def _reader_venv(folder: Path) -> Path:
    """A virtual environment with pip that also sees this environment's site-packages
    (their .pth files processed, so mmbench's editable install is found), with a `bench`
    of its own."""
    venv = folder / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    ours = sysconfig.get_paths()["purelib"]
    (Path(purelib) / "_outer_env.pth").write_text(f"import site; site.addsitedir({ours!r})\n")
    bench = venv / "bin" / "bench"
    bench.write_text(
        f"#!{python}\nimport sys\nfrom mmbench.bench.cli.console import main\nsys.exit(main())\n"
    )
    bench.chmod(0o755)
    return venv


@pytest.mark.slow
def test_every_command_block_of_the_tutorial_runs(tmp_path):
    venv = _reader_venv(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    script = "set -euo pipefail\n" + "\n".join(command_blocks(PAGE.read_text()))
    env = {
        **os.environ,
        "PATH": f"{venv / 'bin'}{os.pathsep}{os.environ['PATH']}",
        "VIRTUAL_ENV": str(venv),
        "PIP_DISABLE_PIP_VERSION_CHECK": "1",
    }
    env.pop("PYTHONPATH", None)
    done = subprocess.run(
        ["bash", "-c", script], cwd=work, env=env, capture_output=True, text=True, timeout=1200
    )
    assert done.returncode == 0, f"{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    assert "every clause passes" in done.stdout
    import pandas as pd

    rows = pd.read_csv(work / "results" / "mine" / "runs.csv")
    mine = rows[rows["method"] == "my_ctrl"]
    assert len(mine) == 10 and set(rows["method"]) == {"my_ctrl", "qp_ik", "pinv_nullspace"}
    assert set(mine["method_origin"]) == {"entry point mmbench-my-ctrl 0.1.0"}
    report = (work / "results" / "mine" / "report.md").read_text()
    assert "my_ctrl" in report
    # the reader's package went into the reader's environment, not this one
    listed = subprocess.run(
        [sys.executable, "-m", "pip", "list"], capture_output=True, text=True, check=True
    )
    assert "mmbench-my-ctrl" not in listed.stdout
