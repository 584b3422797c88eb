"""The figures' colours and line styles, and the run record they draw from.

A method keeps one colour in every figure: the colour is fixed by the method's place in
the sorted registry, not by which methods a report happens to contain.  The colours are
Paul Tol's "muted" scheme, nine colours told apart by colour-blind readers; a tenth
method and on repeats them a shade darker.  Methods whose curves are identical (within
`IDENTICAL_TOL_M` or `IDENTICAL_REL`) get distinct line styles (`identical_groups`,
`distinguish`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from mmbench.bench.store import traces

DPI = 100

_LINESTYLES = ("-", "--", "-.", ":")
# Paul Tol's muted scheme: nine qualitative colours distinct under colour-blindness
TOL_MUTED = (
    "#CC6677",
    "#332288",
    "#DDCC77",
    "#117733",
    "#88CCEE",
    "#882255",
    "#44AA99",
    "#999933",
    "#AA4499",
)
# error traces this close at every step (absolute [m] or relative) look the same on the
# log axis: they are drawn with distinct line styles and named as identical
IDENTICAL_TOL_M = 1e-6
IDENTICAL_REL = 0.02


def method_colours(extra: list[str] | None = None) -> dict[str, tuple[float, ...]]:
    """method -> RGBA colour: registry methods by their sorted position in `TOL_MUTED`,
    other methods (in runs.csv but no longer registered) after them, in sorted order;
    past nine, the colours repeat a shade darker."""
    from matplotlib.colors import to_rgba

    from mmbench.methods.registry import METHODS

    names = sorted(METHODS)
    names += sorted(set(extra or []) - set(names))
    out: dict[str, tuple[float, ...]] = {}
    for i, n in enumerate(names):
        r, g, b, a = to_rgba(TOL_MUTED[i % len(TOL_MUTED)])
        k = 0.65 ** (i // len(TOL_MUTED))
        out[n] = (r * k, g * k, b * k, a)
    return out


@dataclass(frozen=True)
class RunTrace:
    """One run as the figures need it.  `trace` is None when its file is missing."""

    label: str
    method: str
    scenario: str
    status: str
    dt: float
    trace: pd.DataFrame | None


@dataclass(frozen=True)
class Style:
    """A label's line: its method's colour, a line style per variant of the method, and
    a width that shrinks along the sorted labels so that identical paths stay visible
    (a thinner line on top of a thicker one)."""

    colour: tuple[float, ...]
    linestyle: str
    width: float


def styles(runs: list[RunTrace], colours: dict[str, tuple[float, ...]]) -> dict[str, Style]:
    """label -> style: the method's colour, and a line style per variant of a method."""
    out: dict[str, Style] = {}
    seen: dict[str, int] = {}
    for n, (label, method) in enumerate(sorted({(r.label, r.method) for r in runs})):
        i = seen.get(method, 0)
        seen[method] = i + 1
        colour = colours.get(method, (0.5, 0.5, 0.5, 1.0))
        out[label] = Style(colour, _LINESTYLES[i % len(_LINESTYLES)], max(0.7, 2.6 - 0.3 * n))
    return out


def _legend_name(r: RunTrace) -> str:
    return r.label if r.status == "ok" else f"{r.label} ({r.status})"


def save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def identical_groups(
    runs: list[RunTrace], tol: float = IDENTICAL_TOL_M, rel: float = IDENTICAL_REL
) -> list[list[str]]:
    """Labels whose error traces agree within `tol` [m] or `rel` at every step (groups of
    two or more)."""
    errs = {}
    for r in runs:
        if r.trace is not None and len(r.trace) > 1:
            errs[r.label] = r.trace[traces.ERROR].to_numpy(dtype=float)
    groups: list[list[str]] = []
    for label in sorted(errs):
        for g in groups:
            ref = errs[g[0]]
            e = errs[label]
            if ref.shape == e.shape and np.allclose(ref, e, rtol=rel, atol=tol, equal_nan=True):
                g.append(label)
                break
        else:
            groups.append([label])
    return [g for g in groups if len(g) > 1]


def distinguish(st: dict[str, Style], groups: list[list[str]]) -> dict[str, Style]:
    """Styles where each member of a group of identical curves after the first is dashed,
    dotted, ... and thinner, so that all of them stay visible."""
    out = dict(st)
    for g in groups:
        for i, label in enumerate(g[1:], start=1):
            s = out[label]
            out[label] = Style(s.colour, _LINESTYLES[i % len(_LINESTYLES)], max(0.8, s.width * 0.8))
    return out
