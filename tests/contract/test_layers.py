"""The house's shape: layers that only point down, no import circle, one import name,
and modules and functions small enough to read."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("robots", "methods", "bench")  # bottom to top
MAX_FILE_LINES = 400
MAX_FUNCTION_LINES = 80


def _sources(*folders: str) -> list[Path]:
    return sorted(p for f in folders for p in (ROOT / f).rglob("*.py"))


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(["mmbench", *parts])


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in the file, at any depth (lazy imports count)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                own = _module_name(path)
                package = own if path.name == "__init__.py" else own.rsplit(".", 1)[0]
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
            # `from mmbench.bench import report_figures` imports a module too
            out += [(node.lineno, f"{mod}.{a.name}") for a in node.names]
    return out


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if len(parts) >= 2 and parts[0] == "mmbench" and parts[1] in PACKAGES:
        return parts[1]
    return None


@pytest.mark.parametrize("folder", ["robots", "methods"])
def test_lower_layers_never_import_a_higher_one(folder):
    allowed = PACKAGES[: PACKAGES.index(folder) + 1]
    bad = [
        f"{p.relative_to(ROOT)}:{line} imports {mod}"
        for p in _sources(folder)
        for line, mod in _imports(p)
        if (_layer(mod) or "") not in ("", *allowed) or mod.split(".")[0] in PACKAGES
    ]
    assert not bad, "\n".join(bad)


def test_the_import_finder_sees_lazy_relative_and_from_imports(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "import os\n"
        "def f():\n"
        "    from mmbench.bench.errors import UsageError\n"
        "    import bench.cli\n"
    )
    mods = [m for _, m in _imports(src)]
    assert {"os", "mmbench.bench.errors", "bench.cli"} <= set(mods)
    assert _layer("mmbench.bench.errors") == "bench" and _layer("numpy") is None


def test_everything_is_imported_through_the_one_import_name():
    """`bench`, `methods` and `robots` are folders here, not importable names."""
    bad = [
        f"{p.relative_to(ROOT)}:{line} imports {mod}"
        for p in _sources("bench", "methods", "robots", "tests")
        for line, mod in _imports(p)
        if mod.split(".")[0] in PACKAGES
    ]
    assert not bad, "\n".join(bad)


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in _sources(*PACKAGES)}
    graph: dict[str, set[str]] = {m: set() for m in files}
    for m, p in files.items():
        for _, mod in _imports(p):
            if mod in files and mod != m:
                graph[m].add(mod)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_circle():
    """Every import counts, lazy ones inside functions too; a package's __init__ is an
    edge only where it is imported by name."""
    assert _cycles(_graph()) == []


def test_the_circle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("path", _sources(*PACKAGES), ids=lambda p: str(p.relative_to(ROOT)))
def test_modules_and_functions_are_small(path):
    text = path.read_text(encoding="utf-8")
    n = len(text.splitlines())
    assert n <= MAX_FILE_LINES, f"{path.relative_to(ROOT)}: {n} lines > {MAX_FILE_LINES}"
    long = [
        f"{node.name} (line {node.lineno}): {node.end_lineno - node.lineno + 1} lines"
        for node in ast.walk(ast.parse(text))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    ]
    assert not long, f"{path.relative_to(ROOT)}: functions over {MAX_FUNCTION_LINES} lines: {long}"


# the method families: packages or modules of methods/ that the registry names
FAMILIES = ("lm_net", "nmpc", "pink_ik", "pinv_nullspace", "qp_ik")


def test_the_shared_method_code_imports_no_method_family():
    """`methods/common/` is below every family: it may use robots and `methods.base`,
    never a family's module."""
    bad = [
        f"{p.relative_to(ROOT)}:{line} imports {mod}"
        for p in _sources("methods/common")
        for line, mod in _imports(p)
        if mod.startswith("mmbench.methods.")
        and mod.split(".")[2] in (*FAMILIES, "pinv_data", "registry")
    ]
    assert not bad, "\n".join(bad)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("module", "not_loaded"),
    # qp_ik imports qpsolvers (which loads every backend it finds, piqp among them) only
    # for a solver it does not call through the solver's own API
    [
        (
            "mmbench.methods.qp_ik",
            (
                "mmbench.methods.nmpc",
                "mmbench.methods.lm_net",
                "mmbench.methods.pinv_nullspace",
                "piqp",
                "qpsolvers",
            ),
        ),
        ("mmbench.methods.pinv_nullspace", ("mmbench.methods.nmpc", "piqp", "qpsolvers")),
        ("mmbench.methods.lm_net", ("mmbench.methods.nmpc", "piqp", "qpsolvers")),
        ("mmbench.methods.nmpc", ("mmbench.methods.qp_ik", "mmbench.methods.lm_net")),
    ],
)
def test_a_method_module_loads_no_other_family(module, not_loaded):
    """In a fresh interpreter, importing one family's module loads the shared code it
    needs and not another family (nor that family's solvers)."""
    import subprocess
    import sys

    code = (
        f"import sys, {module}\n"
        f"print('\\n'.join(sorted(m for m in sys.modules if m.startswith({not_loaded!r}))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT.parent
    ).stdout.split()
    assert out == [], f"import {module} loaded {out}"


# bench's stages and what each may import besides itself: the command on top, then the
# tools, then running and reporting side by side (neither imports the other), then the
# file formats, then the scenario model.  The loose modules at bench/'s top (errors,
# limits, tolerances) are below every stage; `__main__` is the entry, above them all.
STAGES = {
    "cli": ("tools", "run", "report", "store", "scenario"),
    "tools": ("run", "report", "store", "scenario"),
    "run": ("store", "scenario"),
    "report": ("store", "scenario"),
    "store": ("scenario",),
    "scenario": (),
    "loose": (),
}
LOOSE = ("__init__", "__main__", "errors", "limits", "tolerances")


def _stage(module: str) -> str | None:
    """A bench module's stage ("loose" for the top-level modules); None outside bench."""
    parts = module.split(".")
    if parts[:2] != ["mmbench", "bench"]:
        return None
    if len(parts) > 2 and parts[2] in STAGES:
        return parts[2]
    return "entry" if parts[2:3] == ["__main__"] else "loose"


def test_bench_has_stage_folders_and_few_loose_modules():
    loose = sorted(p.stem for p in (ROOT / "bench").glob("*.py"))
    folders = sorted(
        p.name for p in (ROOT / "bench").iterdir() if p.is_dir() and (p / "__init__.py").is_file()
    )
    assert loose == sorted(LOOSE)
    assert folders == sorted(s for s in STAGES if s != "loose")


@pytest.mark.parametrize("stage", list(STAGES))
def test_a_bench_stage_imports_only_the_stages_below_it(stage):
    allowed = (None, stage, *STAGES[stage], "loose")
    bad = [
        f"{p.relative_to(ROOT)}:{line} imports {mod}"
        for p in _sources("bench")
        if _stage(_module_name(p)) == stage
        for line, mod in _imports(p)
        if _stage(mod) not in allowed
    ]
    assert not bad, "\n".join(bad)


def test_the_stage_finder_knows_each_stage():
    assert _stage("mmbench.bench.run.single") == "run"
    assert _stage("mmbench.bench.errors") == "loose" and _stage("mmbench.bench") == "loose"
    assert _stage("mmbench.bench.__main__") == "entry" and _stage("numpy") is None
