"""Checks for values read from a TOML file: each failure is a `ScenarioError` that names
the file, the key (dotted path) and the bad value."""

from __future__ import annotations

import math

from mmbench.bench.errors import ScenarioError


class Checker:
    """Validates the values of one file; `path` names the file in every error."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, key: str, value: object, allowed: str) -> ScenarioError:
        return ScenarioError(self.path, key, value, allowed)

    def keys(self, table: dict, prefix: str, allowed: set[str], required: set[str]) -> None:
        for k in table:
            if k not in allowed:
                raise self.fail(
                    f"{prefix}{k}", table[k], f"unknown key (allowed: {', '.join(sorted(allowed))})"
                )
        for k in sorted(required):
            if k not in table:
                raise self.fail(f"{prefix}{k}", None, "required key is missing")

    def number(self, v: object, key: str, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(key, v, "must be a number")
        x = float(v)
        if not math.isfinite(x):
            raise self.fail(key, v, "must be finite")
        if positive and x <= 0:
            raise self.fail(key, v, "must be > 0")
        if nonneg and x < 0:
            raise self.fail(key, v, "must be >= 0")
        return x

    def vector(self, v: object, key: str, n: int | None = 3) -> tuple[float, ...]:
        if not isinstance(v, list) or (n is not None and len(v) != n):
            want = f"a list of {n} numbers" if n else "a list of numbers"
            raise self.fail(key, v, f"must be {want}")
        return tuple(self.number(x, f"{key}[{i}]") for i, x in enumerate(v))

    def string(self, v: object, key: str) -> str:
        if not isinstance(v, str):
            raise self.fail(key, v, "must be a string")
        return v

    def table(self, v: object, key: str) -> dict:
        if not isinstance(v, dict):
            raise self.fail(key, v, "must be a table")
        return v
