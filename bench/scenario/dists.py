"""The distributions of a family file's keys: `Dist` for a number, `Pick` for a string.

A number key is a number (fixed), or a table with exactly one of `uniform = [lo, hi]`
(continuous), `int = [lo, hi]` (integers, both ends included) or `choice = [v, ...]`
(one of 1 to `limits.MAX_CHOICES` values, equally likely), every value within the
key's `Bound`.  A string key (a trajectory's kind or timing, a family's robot) is a
string (fixed), or a table `choice = [s, ...]` of strings.  A fixed value takes nothing
from the generator; every mistake is a `ScenarioError` naming the file, the key and the
value (docs/families.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mmbench.bench.limits import MAX_CHOICES, Bound
from mmbench.bench.scenario.checker import Checker

__all__ = ["Dist", "Pick", "one_of", "parse_dist", "parse_pick", "parse_value"]

_DIST_KINDS = ("uniform", "int", "choice")


@dataclass(frozen=True)
class Dist:
    """One number's distribution.

    Attributes:
        kind: "value" (fixed), "uniform" (continuous on [lo, hi]), "int" (integers
            lo..hi, both included) or "choice" (one of the values, equally likely).
        values: The value; lo, hi; or the choices.
    """

    kind: str
    values: tuple[float, ...]

    def draw(self, rng: np.random.Generator) -> float:
        """One value; a fixed value draws nothing from `rng`."""
        if self.kind == "value":
            return self.values[0]
        if self.kind == "uniform":
            lo, hi = self.values
            return float(rng.uniform(lo, hi))
        if self.kind == "int":
            lo, hi = self.values
            return float(rng.integers(int(lo), int(hi), endpoint=True))
        return self.values[int(rng.integers(len(self.values)))]

    def describe(self) -> str:
        """As docs/families.md shows it, e.g. "uniform [0.5, 1.5]"."""
        if self.kind == "value":
            return f"{self.values[0]:g}"
        if self.kind == "choice":
            return "one of " + ", ".join(f"{v:g}" for v in self.values)
        return f"{self.kind} [{self.values[0]:g}, {self.values[1]:g}]"


@dataclass(frozen=True)
class Pick:
    """One string's distribution.

    Attributes:
        kind: "value" (fixed) or "choice" (one of the values, equally likely).
        values: The value, or the choices, as the file gives them.
    """

    kind: str
    values: tuple[str, ...]

    def draw(self, rng: np.random.Generator) -> str:
        """One value; a fixed value draws nothing from `rng`."""
        if self.kind == "value":
            return self.values[0]
        return self.values[int(rng.integers(len(self.values)))]

    def describe(self) -> str:
        """As docs/families.md shows it, e.g. "one of line, circle"."""
        if self.kind == "value":
            return self.values[0]
        return "one of " + ", ".join(self.values)


def parse_value(c: Checker, v: object, key: str, bound: Bound, integer: bool) -> float:
    """One number within `bound` (an integer when `integer`)."""
    if integer and (isinstance(v, bool) or not isinstance(v, int)):
        raise c.fail(key, v, "must be an integer")
    return c.number(v, key, bound)


def parse_dist(c: Checker, raw: object, key: str, bound: Bound, integer: bool = False) -> Dist:
    """The distribution of the number key `key` (module docstring); `integer`: its
    values are integers (a `uniform` is refused)."""
    kinds = ", ".join(f"{k} = [...]" for k in _DIST_KINDS)
    allowed = f"must be a number or a table with one of {kinds}"
    if not isinstance(raw, dict):
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise c.fail(key, raw, allowed)
        return Dist("value", (parse_value(c, raw, key, bound, integer),))
    if len(raw) != 1 or next(iter(raw)) not in _DIST_KINDS:
        raise c.fail(key, raw, allowed)
    kind, args = next(iter(raw.items()))
    if kind == "choice":
        items = c.items(args, f"{key}.choice", 1, MAX_CHOICES, "numbers")
        return Dist(
            kind,
            tuple(
                parse_value(c, v, f"{key}.choice[{i}]", bound, integer) for i, v in enumerate(items)
            ),
        )
    pair = c.items(args, f"{key}.{kind}", 2, 2, "numbers, [lo, hi]")
    lo, hi = (
        parse_value(c, v, f"{key}.{kind}[{i}]", bound, kind == "int") for i, v in enumerate(pair)
    )
    if lo > hi:
        raise c.fail(f"{key}.{kind}", args, "needs lo <= hi")
    if integer and kind == "uniform":
        raise c.fail(key, raw, "must be an integer, int = [lo, hi] or choice = [...] of integers")
    return Dist(kind, (lo, hi))


def one_of(c: Checker, allowed: tuple[str, ...]) -> Callable[[object, str], str]:
    """A `parse_pick` check: the value is a string in `allowed`."""

    def check(v: object, key: str) -> str:
        s = c.string(v, key)
        if s not in allowed:
            raise c.fail(key, s, f"allowed: {', '.join(allowed)}")
        return s

    return check


def parse_pick(c: Checker, raw: object, key: str, check: Callable[[object, str], str]) -> Pick:
    """The distribution of the string key `key`: a string, or `choice = [...]` of
    strings; `check(value, its key)` validates each (a `ScenarioError`) and returns it."""
    if not isinstance(raw, dict):
        if not isinstance(raw, str):
            raise c.fail(key, raw, "must be a string or a table choice = [...] of strings")
        return Pick("value", (check(raw, key),))
    if list(raw) != ["choice"]:
        raise c.fail(key, raw, "must be a string or a table choice = [...] of strings")
    items = c.items(raw["choice"], f"{key}.choice", 1, MAX_CHOICES, "strings")
    return Pick("choice", tuple(check(v, f"{key}.choice[{i}]") for i, v in enumerate(items)))
