"""The values the `bench` command's options take: NAMES, SEEDS and KEY=VALUE.

Below both the CLI and the suite (it imports only the error types), so either can use
it without importing the other.
"""

from __future__ import annotations

from collections.abc import Sequence

from mmbench.bench.errors import UsageError


def split_names(value: str, universe: Sequence[str], kind: str) -> list[str]:
    """NAMES: a name, a comma-separated list or `all` (all of `universe`)."""
    if value.strip() == "all":
        return list(universe)
    names = [v.strip() for v in value.split(",") if v.strip()]
    if not names:
        raise UsageError(f"empty {kind} list {value!r}")
    return names


def seed_type(value: str) -> tuple[int, ...]:
    """SEEDS: N, a comma-separated list N,M,... or a range A-B (inclusive)."""
    allowed = "must be a non-negative integer N, a list N,M,... or a range A-B"
    seeds: list[int] = []
    for part in value.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise UsageError(f"--seed {value!r}: {allowed}") from None
        if a < 0 or b < a:
            raise UsageError(f"--seed {value!r}: {allowed}")
        seeds.extend(range(a, b + 1))
    return tuple(dict.fromkeys(seeds))


def parse_sets(items: Sequence[str]) -> dict[str, str]:
    """`--set KEY=VALUE ...` as {KEY: VALUE}, in order (a repeated KEY: the last wins).

    Values stay strings here; each method's settings coerce them once.
    """
    out: dict[str, str] = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set {item!r}: expected KEY=VALUE")
        out[key.strip()] = val.strip()
    return out
