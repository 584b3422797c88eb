"""The report as a list of blocks, rendered to Markdown (`report.md`) or to one HTML page
(`report.html`) that opens from disk: both from the same blocks, so they say the same.

A table is always preceded by its one-line title (`Table: ...`, pandoc's caption
syntax), so two reports diff line by line; images are referenced by relative path.
Every heading has an anchor (GitHub's: lower case, spaces to `-`, punctuation dropped,
`-1`, `-2` for repeats), the same in both renderings, and a `Toc` block lists the
headings as links.  In HTML each table sits in its own scrolling box, text columns are
left-aligned and numbers right-aligned, and a figure links to its full-size PNG.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass

import pandas as pd

from mmbench.bench.report.formatting import plain


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2


@dataclass(frozen=True)
class Toc:
    """The table of contents: links to every heading of level 2 (and 3, inline) below it."""

    title: str = "Contents"


@dataclass(frozen=True)
class Text:
    text: str


@dataclass(frozen=True)
class Table:
    """`frame` holds strings only: the formatting is decided by tables."""

    title: str
    frame: pd.DataFrame
    # per row, text shown in HTML under a <details> in the last cell (the full settings JSON)
    details: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Image:
    path: str  # relative to the report's folder, '/'-separated
    caption: str


@dataclass(frozen=True)
class Row:
    """Figures that sit side by side on a wide page and stack on a narrow one."""

    images: tuple[Image, ...]


Block = Heading | Text | Table | Image | Toc | Row


_NOT_NUMBERS = {"n/a", "missing", ""}


def _numeric(cells: pd.Series) -> bool:
    """A column of numbers (or of their placeholders) is right-aligned."""
    for c in cells:
        c = plain(str(c))
        if c in _NOT_NUMBERS:
            continue
        try:
            float(c)
        except (TypeError, ValueError):
            return False
    return True


def slug(text: str) -> str:
    """GitHub's anchor of a heading: lower case, code marks and punctuation dropped,
    spaces to `-`."""
    s = text.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def anchors(blocks: list[Block]) -> dict[int, str]:
    """Block index -> the anchor of each heading, unique as GitHub makes them."""
    seen: dict[str, int] = {}
    out: dict[int, str] = {}
    for i, b in enumerate(blocks):
        if isinstance(b, Heading):
            base = slug(b.text)
            n = seen.get(base, 0)
            seen[base] = n + 1
            out[i] = base if n == 0 else f"{base}-{n}"
    return out


def _toc_entries(blocks: list[Block], ids: dict[int, str]) -> list[tuple[str, str, list]]:
    """[(text, anchor, [(text, anchor) of its level-3 headings])] for level-2 headings."""
    entries: list[tuple[str, str, list]] = []
    for i, b in enumerate(blocks):
        if not isinstance(b, Heading) or b.level < 2:
            continue
        if b.level == 2:
            entries.append((b.text, ids[i], []))
        elif b.level == 3 and entries:
            entries[-1][2].append((b.text, ids[i]))
    return entries


def _toc_markdown(b: Toc, blocks: list[Block], ids: dict[int, str]) -> str:
    lines = [f"**{b.title}**", ""]
    for text, anchor, subs in _toc_entries(blocks, ids):
        lines.append(f"- [{text}](#{anchor})")
        if subs:
            lines.append("  - " + " · ".join(f"[{t}](#{a})" for t, a in subs))
    return "\n".join(lines)


def _toc_html(b: Toc, blocks: list[Block], ids: dict[int, str]) -> str:
    items = []
    for text, anchor, subs in _toc_entries(blocks, ids):
        sub = ""
        if subs:
            links = " · ".join(f'<a href="#{a}">{_inline(t)}</a>' for t, a in subs)
            sub = f'<div class="toc-sub">{links}</div>'
        items.append(f'<li><a href="#{anchor}">{_inline(text)}</a>{sub}</li>')
    return f'<nav class="toc"><p class="toc-title">{_inline(b.title)}</p><ul>{"".join(items)}</ul></nav>'


def table_markdown(t: Table) -> str:
    align = ["right" if _numeric(t.frame[c]) else "left" for c in t.frame.columns]
    # disable_numparse: the cells are formatted already and must be printed as they are
    body = t.frame.to_markdown(index=False, disable_numparse=True, colalign=align)
    return f"Table: {t.title}\n\n{body}"


def to_markdown(blocks: list[Block]) -> str:
    parts = []
    ids = anchors(blocks)
    for b in blocks:
        if isinstance(b, Toc):
            parts.append(_toc_markdown(b, blocks, ids))
        elif isinstance(b, Heading):
            parts.append("#" * b.level + " " + b.text)
        elif isinstance(b, Text):
            parts.append(b.text)
        elif isinstance(b, Table):
            parts.append(table_markdown(b))
        elif isinstance(b, Row):
            parts.append("\n\n".join(f"[![{i.caption}]({i.path})]({i.path})" for i in b.images))
        else:
            parts.append(f"[![{b.caption}]({b.path})]({b.path})")
    return "\n\n".join(parts) + "\n"


_STYLE = """
* { box-sizing: border-box; }
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1500px; padding: 0 1em;
       color: #222; line-height: 1.4; overflow-wrap: break-word; }
.table-box { overflow-x: auto; max-width: 100%; margin: 0.3em 0 1.5em; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.wrap { min-width: 16em; max-width: 40em; }
p.title { font-weight: 600; margin-bottom: 0.2em; }
p.toc-title { font-weight: 600; margin: 0.2em 0; }
nav.toc { background: #f7f7f7; border: 1px solid #ddd; padding: 0.5em 1em; margin: 1em 0; }
nav.toc ul { margin: 0.2em 0; padding-left: 1.2em; columns: 2 22em; column-gap: 2em; }
nav.toc li { break-inside: avoid; }
.toc-sub { font-size: 0.9em; margin: 0.1em 0 0.3em; }
figure { margin: 0.5em 0 1.5em; max-width: 100%; }
.fig-row { display: flex; flex-wrap: wrap; gap: 1em; margin: 0.5em 0 1.5em; }
.fig-row figure { flex: 1 1 440px; min-width: 0; margin: 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; }
code { background: #f4f4f4; padding: 0 0.2em; overflow-wrap: anywhere; }
details summary { cursor: pointer; color: #555; }
details code { display: block; white-space: pre-wrap; word-break: break-all; }
"""


def _inline(text: str) -> str:
    """Escaped text with Markdown `code` spans as <code> and `**bold**` as <strong>."""
    out = []
    for i, piece in enumerate(text.split("`")):
        e = html.escape(piece)
        if i % 2:
            out.append(f"<code>{e}</code>")
        else:
            out.append(re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", e))
    return "".join(out)


def _table_html(t: Table) -> str:
    cols = list(t.frame.columns)
    numeric = [_numeric(t.frame[c]) for c in cols]
    long = [
        not n and t.frame[c].astype(str).str.len().max() > 60 if len(t.frame) else False
        for c, n in zip(cols, numeric, strict=True)
    ]

    def cls(j: int) -> str:
        return ' class="num"' if numeric[j] else (' class="wrap"' if long[j] else "")

    head = "".join(f"<th{cls(j)}>{_inline(str(c))}</th>" for j, c in enumerate(cols))
    rows = []
    for i, row in enumerate(t.frame.itertuples(index=False)):
        cells = []
        for j, v in enumerate(row):
            inner = _inline(str(v))
            if t.details is not None and j == len(cols) - 1 and t.details[i]:
                inner += (
                    f"<details><summary>full JSON</summary><code>"
                    f"{html.escape(t.details[i])}</code></details>"
                )
            cells.append(f"<td{cls(j)}>{inner}</td>")
        rows.append(f"<tr>{''.join(cells)}</tr>")
    return (
        f'<div class="table-box"><table><thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(rows)}</tbody></table></div>"
    )


def _figure(b: Image) -> str:
    cap = html.escape(b.caption)
    src = html.escape(b.path)
    return (
        f'<figure><a href="{src}"><img src="{src}" alt="{cap}"></a>'
        f"<figcaption>{cap} (click for full size)</figcaption></figure>"
    )


def to_html(blocks: list[Block], title: str) -> str:
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{_STYLE}</style></head><body>",
    ]
    ids = anchors(blocks)
    for i, b in enumerate(blocks):
        if isinstance(b, Toc):
            parts.append(_toc_html(b, blocks, ids))
        elif isinstance(b, Heading):
            parts.append(f'<h{b.level} id="{ids[i]}">{_inline(b.text)}</h{b.level}>')
        elif isinstance(b, Text):
            parts.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Table):
            parts.append(f'<p class="title">{_inline(b.title)}</p>')
            parts.append(_table_html(b))
        elif isinstance(b, Row):
            parts.append(f'<div class="fig-row">{"".join(_figure(i) for i in b.images)}</div>')
        else:
            parts.append(_figure(b))
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
