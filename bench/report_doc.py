"""The report as a list of blocks, rendered to Markdown (`report.md`) or to one HTML page
(`report.html`) that opens from disk: both from the same blocks, so they say the same.

A table is always preceded by its one-line title (`Table: ...`, pandoc's caption
syntax), so two reports diff line by line; images are referenced by relative path.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import pandas as pd


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2


@dataclass(frozen=True)
class Text:
    text: str


@dataclass(frozen=True)
class Table:
    """`frame` holds strings only: the formatting is decided by report_tables."""

    title: str
    frame: pd.DataFrame


@dataclass(frozen=True)
class Image:
    path: str  # relative to the report's folder, '/'-separated
    caption: str


Block = Heading | Text | Table | Image


_NOT_NUMBERS = {"n/a", "missing", ""}


def _numeric(cells: pd.Series) -> bool:
    """A column of numbers (or of their placeholders) is right-aligned."""
    for c in cells:
        if c in _NOT_NUMBERS:
            continue
        try:
            float(c)
        except (TypeError, ValueError):
            return False
    return True


def table_markdown(t: Table) -> str:
    align = ["right" if _numeric(t.frame[c]) else "left" for c in t.frame.columns]
    # disable_numparse: the cells are formatted already and must be printed as they are
    body = t.frame.to_markdown(index=False, disable_numparse=True, colalign=align)
    return f"Table: {t.title}\n\n{body}"


def to_markdown(blocks: list[Block]) -> str:
    parts = []
    for b in blocks:
        if isinstance(b, Heading):
            parts.append("#" * b.level + " " + b.text)
        elif isinstance(b, Text):
            parts.append(b.text)
        elif isinstance(b, Table):
            parts.append(table_markdown(b))
        else:
            parts.append(f"![{b.caption}]({b.path})")
    return "\n\n".join(parts) + "\n"


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1500px; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.3em 0 1.5em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f0f0f0; }
td:first-child, th:first-child { text-align: left; }
p.title { font-weight: 600; margin-bottom: 0.2em; }
figure { margin: 0.5em 0 1.5em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def _inline(text: str) -> str:
    """Escaped text with Markdown `code` spans as <code>."""
    out = []
    for i, piece in enumerate(text.split("`")):
        e = html.escape(piece)
        out.append(f"<code>{e}</code>" if i % 2 else e)
    return "".join(out)


def to_html(blocks: list[Block], title: str) -> str:
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{_STYLE}</style></head><body>",
    ]
    for b in blocks:
        if isinstance(b, Heading):
            parts.append(f"<h{b.level}>{_inline(b.text)}</h{b.level}>")
        elif isinstance(b, Text):
            parts.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Table):
            parts.append(f'<p class="title">{_inline(b.title)}</p>')
            parts.append(b.frame.to_html(index=False, escape=True, border=0))
        else:
            cap = html.escape(b.caption)
            parts.append(
                f'<figure><img src="{html.escape(b.path)}" alt="{cap}" loading="lazy">'
                f"<figcaption>{cap}</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
