"""Which cases and seeds a call names: NAMES (a name, a list or `all`) and SEEDS (N, a
list or a range), each within `bench.limits`.  The command line (`--method`,
`--scenario`, `--seed`) and the suite, which checks seeds given by a caller other than
`--seed`, both use it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_SEED, MAX_SEEDS


def split_names(value: str, universe: Sequence[str], kind: str) -> list[str]:
    """NAMES: a name, a comma-separated list or `all` (all of `universe`)."""
    if value.strip() == "all":
        return list(universe)
    names = [v.strip() for v in value.split(",") if v.strip()]
    if not names:
        raise UsageError(f"empty {kind} list {value!r}")
    return names


_SEED_PART = re.compile(r"\A\s*(\d{1,20})\s*(?:-\s*(\d{1,20})\s*)?\Z", re.ASCII)


def seed_type(value: str) -> Seeds:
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
    return Seeds(seeds)  # within the limits, checked above


def _union_size(ranges: Sequence[tuple[int, int]]) -> int:
    """How many integers the inclusive ranges cover together (overlaps once)."""
    total, end = 0, -1
    for a, b in sorted(ranges):
        if b > end:
            total += b - max(a, end + 1) + 1
            end = b
    return total


class Seeds(tuple[int, ...]):
    """Seeds within the limits: made by `seed_type` (`--seed`) or `Seeds.of` (a caller's
    list), so a function given `Seeds` does not check them again."""

    __slots__ = ()

    @classmethod
    def of(cls, seeds: Sequence[int]) -> Seeds:
        """`seeds` as `Seeds`, checked (`check_seeds`) unless they already are."""
        if isinstance(seeds, Seeds):
            return seeds
        check_seeds(seeds)
        return cls(seeds)


def check_seeds(seeds: Sequence[int]) -> None:
    """Seeds given by a caller other than `--seed`: the same limits."""
    if not seeds:
        raise UsageError("seeds: need one or more")
    if len(seeds) > MAX_SEEDS:
        raise UsageError(f"seeds: {len(seeds)}; at most {MAX_SEEDS} in one call")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or not 0 <= s <= MAX_SEED:
            raise UsageError(f"seed {s!r}: must be an integer in [0, {MAX_SEED}]")
