"""`--scenario NAMES` x `--seed SEEDS` -> the cases to run: (scenario, seed) pairs.

A shipped scenario or a scenario file is one scenario run with every seed; a family
(a shipped name or a family file, `bench.family`) is expanded once per seed, so seed k
runs instance k (`bench.family_expand`).  Either way a row's `scenario` is the name and
its `seed` the seed.  `all` is the shipped scenarios (the default suite); families are
named.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mmbench.bench.errors import UsageError
from mmbench.bench.limits import MAX_STEPS, NAME_PATTERN
from mmbench.bench.scenario.checker import Checker
from mmbench.bench.scenario.expand import expand
from mmbench.bench.scenario.family import Family, family_names, is_family_file, load_family
from mmbench.bench.scenario.model import Scenario, load_scenario, scenario_names
from mmbench.bench.scenario.select import split_names


@dataclass(frozen=True)
class Case:
    """One scenario instance and the seed it runs with.

    Attributes:
        scenario: The scenario (for a family, its instance `seed`).
        seed: The run's seed.
        family: The family's name, or None for a scenario.
    """

    scenario: Scenario
    seed: int
    family: str | None = None


def _is_path(name: str) -> bool:
    return name.endswith(".toml") or "/" in name


def _unknown(name: str) -> UsageError:
    shown = name if len(name) <= 70 else f"{name[:60]}..."
    return UsageError(
        f"unknown scenario {shown!r} (scenarios: {', '.join(scenario_names())}; families: "
        f"{', '.join(family_names())}; or a path to a .toml file; a name matches "
        f"{NAME_PATTERN})"
    )


def load_source(name: str, max_steps: int = MAX_STEPS) -> Scenario | Family:
    """A name or path of `--scenario`: a scenario, or a family."""
    if _is_path(name):
        if is_family_file(Path(name)):
            return load_family(name)
        return load_scenario(name, max_steps)
    if name in family_names():
        return load_family(name)
    if name not in scenario_names():
        raise _unknown(name)
    return load_scenario(name, max_steps)


def instance(fam: Family, seed: int, max_steps: int = MAX_STEPS) -> Scenario:
    """Instance `seed` of `fam`, with at most `max_steps` steps (the limit never changes
    which instance a seed is: a longer one is refused, not redrawn)."""
    sc = expand(fam, seed)
    Checker(sc.source).steps(sc.duration, sc.dt, max_steps)
    return sc


def resolve_sources(value: str, max_steps: int = MAX_STEPS) -> list[Scenario | Family]:
    """NAMES of scenarios and families (or paths), each once.

    Two different files with the same name are a usage error: a row's key holds the
    name, so one file's rows would silently replace the other's.  The same file twice
    (or two copies of it) runs once.
    """
    by_name: dict[str, Scenario | Family] = {}
    for n in split_names(value, scenario_names(), "scenario"):
        src = load_source(n, max_steps)
        first = by_name.setdefault(src.name, src)
        if first.sha256 != src.sha256 or type(first) is not type(src):
            raise UsageError(
                f"--scenario: {first.source} and {src.source} both have name = {src.name!r}; "
                "rows are keyed by the name, so give each file its own"
            )
    return list(by_name.values())


def resolve_cases(value: str, seeds: Sequence[int], max_steps: int = MAX_STEPS) -> list[Case]:
    """The cases of `--scenario value --seed seeds`, scenario by scenario, seed by seed;
    every family instance is expanded and checked here, before any run."""
    cases = []
    for src in resolve_sources(value, max_steps):
        for seed in seeds:
            if isinstance(src, Family):
                cases.append(Case(instance(src, seed, max_steps), seed, src.name))
            else:
                cases.append(Case(src, seed))
    return cases
