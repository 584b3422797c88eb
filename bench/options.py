"""The values the `bench` command's options take: NAMES, SEEDS and KEY=VALUE.

Below both the CLI and the suite (it imports only the error types and the limits), so
either can use it without importing the other.  The limits are `bench.limits`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_SEED, MAX_SEEDS, MAX_SET_CHARS, MAX_STEPS_CEILING


def split_names(value: str, universe: Sequence[str], kind: str) -> list[str]:
    """NAMES: a name, a comma-separated list or `all` (all of `universe`)."""
    if value.strip() == "all":
        return list(universe)
    names = [v.strip() for v in value.split(",") if v.strip()]
    if not names:
        raise UsageError(f"empty {kind} list {value!r}")
    return names


_SEED_PART = re.compile(r"\A\s*(\d{1,20})\s*(?:-\s*(\d{1,20})\s*)?\Z", re.ASCII)


def seed_type(value: str) -> tuple[int, ...]:
    """SEEDS: N, a comma-separated list N,M,... or a range A-B (inclusive), in order,
    each seed once.

    Each seed is within [0, `limits.MAX_SEED`] and there are at most `limits.MAX_SEEDS`
    of them, counted from the ranges before any list is built (`0-999999999` is refused
    at once, not after building a billion seeds).
    """
    allowed = (
        f"must be a non-negative integer N <= {MAX_SEED}, a list N,M,... or a range A-B "
        f"(at most {MAX_SEEDS} seeds)"
    )
    shown = value if len(value) <= 60 else f"{value[:50]}..."
    ranges: list[tuple[int, int]] = []
    for part in value.split(","):
        m = _SEED_PART.match(part)
        if m is None:
            raise UsageError(f"--seed {shown!r}: {allowed}")
        a = int(m[1])
        b = int(m[2]) if m[2] is not None else a
        if b < a or b > MAX_SEED:
            raise UsageError(f"--seed {shown!r}: {allowed}")
        ranges.append((a, b))
    count = _union_size(ranges)
    if count > MAX_SEEDS:
        raise UsageError(f"--seed {shown!r}: {count} seeds; at most {MAX_SEEDS} in one call")
    seeds: dict[int, None] = {}
    for a, b in ranges:
        seeds.update(dict.fromkeys(range(a, b + 1)))
    return tuple(seeds)


def _union_size(ranges: Sequence[tuple[int, int]]) -> int:
    """How many integers the inclusive ranges cover together (overlaps once)."""
    total, end = 0, -1
    for a, b in sorted(ranges):
        if b > end:
            total += b - max(a, end + 1) + 1
            end = b
    return total


def check_seeds(seeds: Sequence[int]) -> None:
    """Seeds given by a caller other than `--seed`: the same limits."""
    if not seeds:
        raise UsageError("seeds: need one or more")
    if len(seeds) > MAX_SEEDS:
        raise UsageError(f"seeds: {len(seeds)}; at most {MAX_SEEDS} in one call")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or not 0 <= s <= MAX_SEED:
            raise UsageError(f"seed {s!r}: must be an integer in [0, {MAX_SEED}]")


def max_steps_type(value: str) -> int:
    """`--max-steps N`: the most steps (duration / dt) a scenario may have."""
    try:
        n = int(value) if len(value) <= 20 else -1
    except ValueError:
        n = -1
    if not 1 <= n <= MAX_STEPS_CEILING:
        raise UsageError(
            f"--max-steps {value[:30]!r}: must be an integer in [1, {MAX_STEPS_CEILING}]"
        )
    return n


def parse_sets(items: Sequence[str]) -> dict[str, str]:
    """`--set KEY=VALUE ...` as {KEY: VALUE}, in order (a repeated KEY: the last wins).

    Values stay strings here; each method's settings coerce them once.  KEY and VALUE
    are at most `limits.MAX_SET_CHARS` characters each.
    """
    out: dict[str, str] = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set {item[:60]!r}: expected KEY=VALUE")
        if len(key) > MAX_SET_CHARS or len(val) > MAX_SET_CHARS:
            raise UsageError(
                f"--set {item[:40]!r}... ({len(item)} characters): KEY and VALUE may have "
                f"at most {MAX_SET_CHARS} characters each"
            )
        out[key.strip()] = val.strip()
    return out
