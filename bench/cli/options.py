"""The values of the `bench` command's options that only the command parses: `--max-steps
N` and `--set KEY=VALUE`.  NAMES and SEEDS, which the suite checks too, are
`scenario.select`'s; the limits are `bench.limits`.
"""

from __future__ import annotations

from collections.abc import Sequence

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_SET_CHARS, MAX_STEPS_CEILING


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
