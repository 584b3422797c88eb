"""`--set` and `--grid`: each selected method's settings, or the product of a grid's.

Scoping is the same for both: `KEY=...` applies to every selected method, and KEY must
be a setting of each of them; `METHOD.KEY=...` (split at the first dot) applies to
METHOD only, which must be selected, and wins over an unscoped KEY, whatever their order
on the command line.  `--grid KEY=V1,V2,...` runs every combination of its keys' values
(the first key varies slowest), each an ordinary settings object; a key that both
`--set` and `--grid` give at the same scope is a usage error, and a scoped one wins over
an unscoped one as above.  Everything is coerced and checked here, before any run.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from typing import Any, TypeVar

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_GRID_POINTS, MAX_GRID_VALUES, MAX_SET_CHARS
from mmbench.methods.base import settings_dict
from mmbench.methods.registry import make_settings

V = TypeVar("V")


def per_method(values: dict[str, V], methods: Sequence[str], flag: str) -> dict[str, dict[str, V]]:
    """{METHOD: {KEY: value}} from `[METHOD.]KEY` keys, by the scoping rule above."""
    per: dict[str, dict[str, V]] = {m: {} for m in methods}
    for key, val in values.items():
        if "." not in key:
            for m in methods:
                per[m][key] = val
    for key, val in values.items():
        if "." not in key:
            continue
        m, k = key.split(".", 1)
        if m not in per:
            shown = val if isinstance(val, str) else ",".join(val)  # type: ignore[arg-type]
            raise UsageError(
                f"{flag} {key}={shown}: method {m!r} is not selected ({', '.join(methods)})"
            )
        per[m][k] = val
    return per


def parse_grid(items: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """`--grid KEY=V1,V2,... ...` as {KEY: (V1, V2, ...)}, in order; each KEY once, each
    value once, at most `limits.MAX_GRID_VALUES` values."""
    out: dict[str, tuple[str, ...]] = {}
    for item in items:
        shown = item if len(item) <= 60 else f"{item[:50]}... ({len(item)} characters)"
        key, sep, raw = item.partition("=")
        key = key.strip()
        values = tuple(v.strip() for v in raw.split(","))
        if not sep or not key or not all(values):
            raise UsageError(f"--grid {shown!r}: expected KEY=V1,V2,... (no empty value)")
        if len(key) > MAX_SET_CHARS or any(len(v) > MAX_SET_CHARS for v in values):
            raise UsageError(
                f"--grid {shown!r}: KEY and each value may have at most {MAX_SET_CHARS} characters"
            )
        if len(values) > MAX_GRID_VALUES:
            raise UsageError(f"--grid {shown!r}: {len(values)} values; at most {MAX_GRID_VALUES}")
        if len(set(values)) != len(values):
            raise UsageError(f"--grid {shown!r}: a value is repeated")
        if key in out:
            raise UsageError(f"--grid {key}: given twice; give all its values in one --grid")
        out[key] = values
    return out


def _conflicts(sets: dict[str, str], grid: dict[str, tuple[str, ...]]) -> None:
    for key in sets.keys() & grid.keys():
        raise UsageError(
            f"--set {key}={sets[key]} and --grid {key}={','.join(grid[key])}: the same "
            "setting twice; drop one (or scope one as METHOD.KEY)"
        )


def settings_grid(
    sets: dict[str, str], grid: dict[str, tuple[str, ...]], methods: Sequence[str]
) -> list[tuple[str, Any]]:
    """(method, settings) for every selected method and every point of its grid, method
    by method; without a grid, one per method (the `--set` values)."""
    _conflicts(sets, grid)
    set_per, grid_per = per_method(sets, methods, "--set"), per_method(grid, methods, "--grid")
    out: list[tuple[str, Any]] = []
    for m in methods:
        axes = {k: v for k, v in grid_per[m].items() if k not in _scoped_sets(sets, m)}
        fixed = {k: v for k, v in set_per[m].items() if k not in axes}
        points = 1
        for values in axes.values():
            points *= len(values)
        if points > MAX_GRID_POINTS:
            raise UsageError(
                f"--grid: {points} settings of {m} (the product of its keys' values); at "
                f"most {MAX_GRID_POINTS}"
            )
        seen: dict[str, dict[str, str]] = {}
        for combo in itertools.product(*axes.values()):
            point = dict(zip(axes, combo, strict=True))
            settings = make_settings(m, {**fixed, **point})
            _unique(seen, m, point, settings)
            out.append((m, settings))
    return out


def _scoped_sets(sets: dict[str, str], method: str) -> set[str]:
    """The keys a scoped `--set METHOD.KEY` gives `method` (they win over a grid's
    unscoped KEY)."""
    return {k.split(".", 1)[1] for k in sets if k.startswith(f"{method}.")}


def _unique(seen: dict[str, dict[str, str]], method: str, point: dict, settings: Any) -> None:
    key = json.dumps(settings_dict(settings), sort_keys=True)
    if key in seen:
        a, b = (", ".join(f"{k}={v}" for k, v in p.items()) for p in (seen[key], point))
        raise UsageError(
            f"--grid: {a} and {b} give {method} the same settings (one run, one row); "
            "drop one of the values"
        )
    seen[key] = point
