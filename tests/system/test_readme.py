"""The README is the front door and says only what is true: a line per registered method
with a note in docs/methods/, links that resolve, the way to bring a method, measured
numbers only in the generated block (anything hand-typed is dated and names its command),
and generated blocks that are current."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mmbench.bench.tools import readme_block
from mmbench.methods.registry import METHODS

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
NOTES = ROOT / "docs" / "methods"
DOCS = sorted((ROOT / "docs").rglob("*.md"))
# the errata are maths checked against the paper, not measurements; left as they are
MEASURED_DOCS = [README, *(d for d in DOCS if d.name != "paper_errata.md")]

ROW = re.compile(r"^\| `([a-z0-9_]+)` \| ([a-z0-9_]+) \| (.+) \| \[[^\]]+\]\(([^)]+)\) \|$")
FIGURE = re.compile(r"\d(?:[\d.,]*\d)?\s?(?:mm|us|µs|ms|min)\b")
DATE = re.compile(r"\b20\d\d-\d\d-\d\d\b")
COMMAND = re.compile(r"`(?:bench|python|time) [^`]+`")


def section(text: str, heading: str) -> str:
    """The text under a `## ` heading, up to the next one."""
    start = text.index(f"\n{heading}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end >= 0 else len(text)]


def methods_table() -> dict[str, tuple[str, str, str]]:
    """method -> (family, what, link) from the README's methods table."""
    rows = {}
    for line in section(README.read_text(), "## Methods").splitlines():
        m = ROW.match(line)
        if m:
            rows[m.group(1)] = (m.group(2), m.group(3), m.group(4))
    return rows


def family(name: str) -> str:
    """The method's family: its module or package under mmbench.methods."""
    return METHODS[name].module.removeprefix("mmbench.methods.").split(".")[0]


@pytest.mark.parametrize("name", sorted(METHODS))
def test_every_method_has_a_line_and_a_note(name: str) -> None:
    rows = methods_table()
    assert name in rows, f"README's methods table has no line for {name!r}"
    fam, what, link = rows[name]
    assert fam == family(name)
    assert what.strip()
    assert link == f"docs/methods/{family(name)}.md"
    note = ROOT / link
    assert note.is_file(), f"{link} does not exist"
    assert f"`{name}`" in note.read_text(), f"{link} does not name {name!r}"


def test_table_has_no_stale_lines_and_every_note_is_linked() -> None:
    rows = methods_table()
    assert set(rows) == set(METHODS)
    linked = {ROOT / link for _, _, link in rows.values()}
    assert set(NOTES.glob("*.md")) == linked


@pytest.mark.parametrize("doc", [README, *DOCS], ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(doc: Path) -> None:
    text = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://|#", target):
            continue
        assert (doc.parent / target.split("#")[0]).exists(), f"{doc.name}: broken link {target}"


@pytest.mark.parametrize("doc", [README, *DOCS], ids=lambda p: str(p.relative_to(ROOT)))
def test_every_committed_file_a_doc_cites_exists(doc: Path) -> None:
    """A results file named in prose or in a command (a trace whose run_id changed with a
    rename, a report) is there to open."""
    for path in re.findall(
        r"results/(?:published|campaign|delay)/[\w./-]+\.(?:npz|csv|md|json)", doc.read_text()
    ):
        assert (ROOT / path).exists(), f"{doc.name}: {path} is not committed"


def prose_sections(doc: Path) -> list[str]:
    """The doc's sections (split at headings) without code blocks or generated blocks."""
    text = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)
    for begin, end in (readme_block.RESULTS, readme_block.COLUMNS, readme_block.SCENARIOS):
        text = re.sub(re.escape(begin) + ".*?" + re.escape(end), "", text, flags=re.S)
    return re.split(r"\n(?=#+ )", text)


@pytest.mark.parametrize("doc", MEASURED_DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_hand_typed_figures_are_dated_with_their_command(doc: Path) -> None:
    for sec in prose_sections(doc):
        figures = FIGURE.findall(sec)
        if figures:
            title = sec.strip().splitlines()[0]
            assert DATE.search(sec), f"{doc.name} {title!r}: {figures} without a date"
            assert COMMAND.search(sec), f"{doc.name} {title!r}: {figures} without a command"


def test_figure_check_catches_an_undated_number() -> None:
    assert FIGURE.findall("the step takes 41.6 us and 2 min") == ["41.6 us", "2 min"]
    assert not FIGURE.findall("R_E = 0.1 m, kp = 10 1/s, errors in [mm]")


def test_generated_blocks_are_current() -> None:
    stale = readme_block.stale()
    assert not stale, f"out of date: {stale}; run python -m mmbench.bench.tools.readme_block"


def test_readme_holds_measured_numbers_only_in_the_block_and_stays_short() -> None:
    text = README.read_text()
    assert text.count(readme_block.RESULTS[0]) == 1
    assert len(text.encode()) < 12_000, "README over 12 KB: move details to docs/"


REPORT = """# report

Latest write of `runs.csv`: 2026-01-02T03:04:05Z, commit `abc`.

## Summary

Table: success per method

|   method | ok |
|:---------|---:|
| a        |  1 |

## Scenarios

### obstacle

Table: scenario obstacle: one row per method

| method | rms |
|:--|--:|
| a | 0.5 |

### other

Table: not copied
"""


def test_render_copies_provenance_and_tables() -> None:
    body = readme_block.render_results(REPORT)
    assert "2026-01-02T03:04:05Z, commit `abc`" in body
    assert "**success per method**" in body and "| a | 1 |" in body and "| :-- | --: |" in body
    assert "**scenario obstacle: one row per method**" in body and "| a | 0.5 |" in body
    assert "not copied" not in body


@pytest.mark.parametrize("cut", ["## Summary", "### obstacle", "Latest write"])
def test_render_names_a_missing_section(cut: str) -> None:
    broken = REPORT.replace(cut, "gone")
    with pytest.raises(readme_block.ReadmeBlockError, match="report"):
        readme_block.render_results(broken)


def test_replace_block_keeps_the_rest_and_needs_its_markers() -> None:
    b, e = readme_block.RESULTS
    assert (
        readme_block.replace_block(f"x\n{b}\nold\n{e}\ny", (b, e), "new") == f"x\n{b}\nnew\n{e}\ny"
    )
    for bad in ("no markers", f"{e}\n{b}", f"{b}{b}{e}"):
        with pytest.raises(readme_block.ReadmeBlockError):
            readme_block.replace_block(bad, (b, e), "new")


def test_check_fails_when_stale_and_passes_after_a_rewrite(tmp_path: Path) -> None:
    readme, report, cols = tmp_path / "README.md", tmp_path / "report.md", tmp_path / "cols.md"
    b, e = readme_block.RESULTS
    readme.write_text(f"# x\n{b}\nstale\n{e}\n")
    report.write_text(REPORT)
    cols.write_text("\n".join(readme_block.COLUMNS))
    argv = ["--readme", str(readme), "--report", str(report), "--columns", str(cols)]
    assert readme_block.main([*argv, "--check"]) == 1
    assert readme_block.main(argv) == 0
    assert "stale" not in readme.read_text() and "| a | 0.5 |" in readme.read_text()
    assert "`run_id`" in cols.read_text()
    assert readme_block.main([*argv, "--check"]) == 0
    report.write_text(REPORT.replace("0.5", "0.6"))
    assert readme_block.main([*argv, "--check"]) == 1
    report.write_text("no tables")
    assert readme_block.main(argv) == 2


def test_readme_shows_how_to_bring_a_method() -> None:
    """The way in for a method author: the generator, the check and the tutorial (whose
    every command tests/system/test_tutorial.py runs; the generated method's own test is
    tests/unit/tools/test_new_method.py)."""
    text = section(README.read_text(), "## Layout, adding a robot or a method")
    for said in (
        "`bench new method",
        "`bench check",
        "docs/your_method.md",
        "package.module:Class",
    ):
        assert said in text, f"README's layout section does not say {said}"


ARCHITECTURE = ROOT / "docs" / "architecture.md"
_HOP = re.compile(r"`((?:[a-z_]+/)*[a-z_]+\.py):([A-Za-z_][A-Za-z_.]*)")


def _hops(text: str) -> list[tuple[str, str]]:
    """Each `path.py:name` the architecture's walk names (a path relative to the
    project or to bench/)."""
    return _HOP.findall(text)


def _defined(path: Path, dotted: str) -> bool:
    """Whether `dotted` (a function, class, or Class.method) is defined in the file."""
    import ast

    tree = ast.parse(path.read_text(encoding="utf-8"))
    scope: list[ast.stmt] = tree.body
    for part in dotted.split("."):
        found = [
            n
            for n in scope
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
            and n.name == part
            or isinstance(n, ast.Assign | ast.AnnAssign)
            and part
            in {
                t.id
                for t in getattr(n, "targets", [getattr(n, "target", None)])
                if isinstance(t, ast.Name)
            }
        ]
        if not found:
            return False
        node = found[0]
        scope = node.body if isinstance(node, ast.ClassDef) else []
    return True


def test_the_architectures_walk_names_only_code_that_exists() -> None:
    hops = _hops(ARCHITECTURE.read_text())
    assert len(hops) >= 20
    missing = []
    for rel, name in hops:
        path = next((p for p in (ROOT / rel, ROOT / "bench" / rel) if p.is_file()), None)
        if path is None or not _defined(path, name):
            missing.append(f"{rel}:{name}")
    assert not missing, f"docs/architecture.md names code that is not there: {missing}"


def test_the_walk_check_catches_a_stale_name(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text("X = 1\nclass A:\n    def f(self): pass\ndef g(): pass\n")
    assert _defined(src, "A.f") and _defined(src, "g") and _defined(src, "X")
    assert not _defined(src, "A.h") and not _defined(src, "h")
    assert _hops("`run/single.py:execute` and `bench/cli/main.py:main`") == [
        ("run/single.py", "execute"),
        ("bench/cli/main.py", "main"),
    ]
