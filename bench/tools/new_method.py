"""`bench new method NAME --dir DIR`: a pip-installable package holding a new method.

The package is the templates in `method_template/` filled in: a pyproject with the
`mmbench.methods` entry point, the method module (a damped least-squares tracker with
its frozen `Settings`, a starting point that keeps the contract), a test that runs
`bench check NAME`, and a README.  Installed as it is (`pip install -e DIR`), it shows
in `bench list` and passes `bench check`.
"""

from __future__ import annotations

import keyword
import re
import sys
from pathlib import Path
from string import Template

from mmbench.bench.errors import UsageError
from mmbench.methods.registry import all_names

TEMPLATES = Path(__file__).resolve().parent / "method_template"
NAME_RE = re.compile(r"[a-z][a-z0-9_]{0,63}")
# template -> where it goes in the package folder ($package: the module's folder)
FILES = {
    "pyproject.toml.tmpl": "pyproject.toml",
    "README.md.tmpl": "README.md",
    "__init__.py.tmpl": "$package/__init__.py",
    "method.py.tmpl": "$package/method.py",
    "test_check.py.tmpl": "tests/test_check.py",
}


def check_name(name: str) -> None:
    """`UsageError` unless NAME can be a method's name, its package's and its module's."""
    shown = name if len(name) <= 70 else f"{name[:60]}..."
    if not NAME_RE.fullmatch(name) or keyword.iskeyword(name):
        raise UsageError(
            f"new method {shown!r}: a name is a lower-case letter, then up to 63 of "
            "[a-z0-9_] (it names the method, its package and its module)"
        )
    if name in all_names():
        raise UsageError(f"new method {name!r}: a method of that name exists (see `bench list`)")
    if name in sys.stdlib_module_names or name in ("mmbench", "numpy", "pinocchio", "pin"):
        raise UsageError(f"new method {name!r}: the name of a module it would hide; choose another")


def fields(name: str) -> dict[str, str]:
    """The templates' fields for method NAME."""
    words = name.split("_")
    return {
        "name": name,
        "package": name,
        "cls": "".join(w.capitalize() for w in words if w) or name,
        "dist": "mmbench-" + name.replace("_", "-"),
        "title": " ".join(w for w in words if w).capitalize(),
    }


def write_package(name: str, folder: Path) -> list[Path]:
    """Write the package of method NAME into `folder` (new, or empty); the files written."""
    check_name(name)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise UsageError(f"new method: --dir {folder}: exists and is not an empty folder")
    values = fields(name)
    written = []
    for template, target in FILES.items():
        path = folder / Template(target).substitute(values)
        text = Template((TEMPLATES / template).read_text()).substitute(values)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        written.append(path)
    return written
